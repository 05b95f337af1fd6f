"""Where the check's rules and the verdicts draw their lines, each against an independent oracle.

The verdicts' thresholds are "more than" (a fraction or a count exactly at the threshold does not trip
them); the first tick's torque of a PID is what the engine commands at its first tick; the sampled-data
limits divide by the smallest joint inertia the task visits (MuJoCo's mass matrix at its poses).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robotctl.analysis.check import check_experiment
from robotctl.analysis.verdicts import segment_verdict
from robotctl.build import build
from robotctl.spec import load_spec

from .conftest import CONFIGS

BAND = np.radians(0.5)


def verdict(**kw: object) -> str:
    base = dict(status="ok", final_error=np.zeros(3), band=BAND, saturated_fraction=0.0, saturation_limit=0.1,
                changes=np.zeros(3, dtype=int), max_changes=4)  # fmt: skip
    return segment_verdict(**{**base, **kw})


def test_saturated_means_more_than_the_fraction() -> None:
    assert verdict(saturated_fraction=0.1) == "settled"  # exactly metrics.saturated_fraction: not more
    assert verdict(saturated_fraction=np.nextafter(0.1, 1)) == "saturated"


def test_oscillating_means_more_sign_changes_than_the_count() -> None:
    assert verdict(changes=np.array([4, 0, 0])) == "settled"  # exactly metrics.oscillation_sign_changes
    assert verdict(changes=np.array([5, 0, 0])) == "oscillating"


@pytest.fixture(scope="module")
def pid_arm5():
    exp = build(load_spec(CONFIGS / "pid_arm5.yaml"))
    return exp, check_experiment(exp)


def find(report, name: str, joint: str):  # noqa: ANN001, ANN201
    (c,) = [c for c in report.conditions if (c.name, c.joint) == (name, joint)]
    return c


def test_a_pids_first_tick_torque_is_what_the_engine_commands_at_its_first_tick(pid_arm5) -> None:
    exp, report = pid_arm5
    law = exp.controllers["pid"]
    assert not law.gravity_compensation and law.gains["ki"].min() > 100  # the integral's share is not negligible
    traj = exp.engine().run(law, exp.schedule).trajectory(0)
    for j, joint in enumerate(exp.robot.joint_names):
        first = find(report, "first_tick_torque", joint)
        assert first.lhs == pytest.approx(abs(traj.tau_cmd[0, j]), rel=1e-12)


def test_the_sampling_limits_divide_by_the_smallest_inertia_the_task_visits(pid_arm5) -> None:
    exp, report = pid_arm5
    m, d = exp.robot.model, mujoco.MjData(exp.robot.model)
    full = np.zeros((m.nv, m.nv))
    inertia = []
    for q in (exp.schedule.q0, exp.schedule.segments[0].q_d):  # a set-point task visits these two poses
        d.qpos[exp.robot.qpos_adr] = q
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fullM(m, d, full)
        inertia.append(np.diag(full)[exp.robot.dof_adr])
    smallest, largest = np.min(inertia, axis=0), np.max(inertia, axis=0)
    assert smallest[0] < 0.9 * largest[0]  # the base's inertia depends on the pose: the two limits differ
    kd, dt = exp.controllers["pid"].gains["kd"], exp.control_dt
    for j, joint in enumerate(exp.robot.joint_names):
        assert find(report, "derivative_sampling", joint).lhs == pytest.approx(kd[j] * dt / smallest[j], rel=1e-12)
