"""Where the check's rules and the verdicts draw their lines, each against an independent oracle.

The verdicts' thresholds are "more than" (a share exactly at the threshold does not trip them; an
error exactly at the band's edge is inside); the first tick's torque of a PID is what the engine
commands at its first tick; the sampled-data limits divide by the smallest joint inertia the task
visits (MuJoCo's mass matrix at its poses).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robotctl.analysis.check import check_experiment
from robotctl.analysis.verdicts import VerdictRules, WindowFigures, segment_verdict
from robotctl.build import build
from robotctl.spec import load_spec

from .conftest import CONFIGS

BAND = np.radians(0.5)
RULES = VerdictRules(band=BAND)


def verdict(**kw: object) -> str:
    """The verdict of a three-joint set-point window whose figures are ``kw`` (the rest: settled)."""
    base = dict(start=4.5, length=0.5, max_error=np.zeros(3), limit=np.full(3, BAND), swing_hz=np.zeros(3),
                chatter=np.zeros(3), saturated=0.0, moving=False)  # fmt: skip
    return segment_verdict("ok", WindowFigures(**{**base, **kw}), RULES)


def test_saturated_means_more_than_the_fraction() -> None:
    assert verdict(saturated=RULES.saturated_fraction) == "settled"  # exactly metrics.saturated_fraction: not more
    assert verdict(saturated=np.nextafter(RULES.saturated_fraction, 1)) == "saturated"


def test_chattering_means_more_flips_than_the_share() -> None:
    assert verdict(chatter=np.array([RULES.chatter_share, 0, 0])) == "settled"  # exactly the share: not more
    assert verdict(chatter=np.array([np.nextafter(RULES.chatter_share, 1), 0, 0])) == "chattering"


def test_oscillating_means_a_swing_at_the_rate_or_faster_outside_the_band() -> None:
    outside = np.array([2 * BAND, 0, 0])
    assert verdict(max_error=outside, swing_hz=np.array([RULES.oscillation_min_hz, 0, 0])) == "oscillating"
    slower = np.array([np.nextafter(RULES.oscillation_min_hz, 0), 0, 0])
    assert verdict(max_error=outside, swing_hz=slower) == "not_settled"
    assert verdict(max_error=np.array([BAND, 0, 0])) == "settled"  # at the band's edge: inside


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


def test_the_sampling_limit_reads_the_largest_mode_of_the_smallest_inertia_the_task_visits(pid_arm5) -> None:
    """b = T lambda_max(M^-1 Kd), the largest over the check's poses, with MuJoCo's own mass matrix there."""
    exp, report = pid_arm5
    m, d = exp.robot.model, mujoco.MjData(exp.robot.model)
    full, dofs = np.zeros((m.nv, m.nv)), exp.robot.dof_adr
    kd, dt = np.diag(exp.controllers["pid"].gains["kd"]), exp.control_dt
    inertia, b = [], []
    for p in report.predictions["pid"].poses:
        d.qpos[exp.robot.qpos_adr] = p.pose.q
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fullM(m, d, full)
        M = full[np.ix_(dofs, dofs)]
        inertia.append(M[0, 0])
        b.append(dt * np.max(np.linalg.eigvals(np.linalg.solve(M, kd)).real))
    assert min(inertia) < 0.9 * max(inertia)  # the base's inertia depends on the pose: the poses' b differ
    largest = max(c.lhs for c in report.conditions if c.name == "derivative_sampling")
    assert largest == pytest.approx(max(b), rel=1e-9)


def test_a_stiff_massless_response_integrates_to_what_time_stepping_gives() -> None:
    """The log-of-the-error route (a joint faster than 1e3 /s) against a stiff solver stepping in time."""
    from scipy.integrate import solve_ivp

    from robotctl.analysis.massless import STIFF_RATE, squared_error_integral
    from robotctl.control.regulators import ASINH

    r, e0, duration = 1500.0, 1e-3, 0.5
    assert np.sinh(r * np.arcsinh(e0)) / e0 > STIFF_RATE  # this joint takes the stiff route

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        return np.array([-np.sinh(r * np.arcsinh(y[0])), y[0] ** 2])

    oracle = solve_ivp(rhs, (0.0, duration), [e0, 0.0], method="Radau", rtol=1e-10, atol=1e-16).y[1, -1]
    got = squared_error_integral(ASINH, np.array([r]), np.array([1.0]), np.array([e0]), duration)
    assert got[0] == pytest.approx(oracle, rel=1e-6)
