"""Batched rollouts (robotctl.sim.batch) against the single-run loop, on real MuJoCo models.

Every member of a batch must follow simulate()'s tick semantics exactly: same encoders, backward
difference, gravity at its own measured q, clipping, zero-order hold and per-member divergence.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from robotctl.build import build
from robotctl.control import build_controller
from robotctl.errors import RobotctlError
from robotctl.sim import BatchSimulator, simulate, simulate_batch
from robotctl.sim.loop import STATUS_DIVERGED, STATUS_OK
from robotctl.spec import spec_from_dict
from robotctl.tune import CONFIGS_DIR

FIELDS = ("time", "q_ref", "q_meas", "q_true", "qdot_est", "tau_cmd", "tau_applied")


def short_experiment(config: str, duration: float = 0.5):
    data = yaml.safe_load((CONFIGS_DIR / config).read_text())
    data["task"]["duration"] = duration
    return build(spec_from_dict(data, source=CONFIGS_DIR / config))


def assert_same(single, member, tol=1e-12):
    assert single.status == member.status
    assert single.message == member.message
    for name in FIELDS:
        a, b = getattr(single, name), getattr(member, name)
        assert a.shape == b.shape, name
        assert np.allclose(a, b, rtol=0, atol=tol, equal_nan=True), (name, np.nanmax(np.abs(a - b)))


def random_gains(rng, B, lo, hi):
    return lo + (hi - lo) * rng.random((B, lo.size))


@pytest.mark.parametrize("kind", ["asinh", "pd", "atanh"])
def test_batch_member_equals_single_run_reyes(kind):
    exp = short_experiment("asinh.yaml")
    rng = np.random.default_rng(3)
    X = random_gains(rng, 5, np.array([0.58, 1.7, 0.97, 2.4, 3.1, 1.55]), np.array([83.2, 138.6, 5.5, 28.4, 32.3, 3.1]))
    batch = build_controller(kind, {"kp": X[:, :3], "kv": X[:, 3:]}, control_dt=exp.control_dt)
    res = simulate_batch(exp.robot, batch, exp.schedule, control_dt=exp.control_dt, encoders=exp.encoders, workers=2)
    assert res.q_true.shape == (201, 5, 3)
    for i in (0, 3):
        one = build_controller(kind, {"kp": X[i, :3], "kv": X[i, 3:]}, control_dt=exp.control_dt)
        single = simulate(exp.robot, one, exp.schedule, control_dt=exp.control_dt, encoders=exp.encoders)
        assert_same(single, res.trajectory(i))
        # in fact bit-identical: the batch repeats the loop's floating-point operations
        assert np.array_equal(single.q_true, res.trajectory(i).q_true)


def test_batch_pid_without_gravity_amiri_5dof():
    exp = short_experiment("pid_arm5.yaml")
    base = exp.controllers["pid"].gains
    scale = np.array([[1.0], [0.5], [1.5]])
    gains = {k: scale * v for k, v in base.items()}
    batch = build_controller("pid", gains, control_dt=exp.control_dt, gravity_compensation=False)
    res = simulate_batch(exp.robot, batch, exp.schedule, control_dt=exp.control_dt, encoders=exp.encoders)
    one = build_controller(
        "pid", {k: v[2] for k, v in gains.items()}, control_dt=exp.control_dt, gravity_compensation=False
    )
    single = simulate(exp.robot, one, exp.schedule, control_dt=exp.control_dt, encoders=exp.encoders)
    assert_same(single, res.trajectory(2))


def test_results_do_not_depend_on_workers_or_reuse():
    exp = short_experiment("asinh.yaml", duration=0.25)
    X = np.tile([[37.6, 62.8, 5.4, 13.2, 11.5, 2.64]], (3, 1)) * np.array([[1.0], [0.7], [1.2]])
    ctrl = build_controller("asinh", {"kp": X[:, :3], "kv": X[:, 3:]}, control_dt=exp.control_dt)
    runs = []
    for workers in (1, 2):
        sim = BatchSimulator(exp.robot, 3, workers=workers)
        for _ in range(2):  # a simulator is reset at every run
            runs.append(sim.run(ctrl, exp.schedule, control_dt=exp.control_dt, encoders=exp.encoders))
    for other in runs[1:]:
        assert np.array_equal(runs[0].q_true, other.q_true)
        assert np.array_equal(runs[0].tau_cmd, other.tau_cmd)


def test_divergence_is_per_member(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warning to MUJOCO_LOG.TXT in the working directory
    exp = short_experiment("asinh.yaml", duration=0.25)
    X = np.array([[37.6, 62.8, 5.4, 13.2, 11.5, 2.64]] * 3)
    X[1, 0] = np.nan  # a NaN gain: NaN torque at the first tick, as simulate() reports it
    ctrl = build_controller("asinh", {"kp": X[:, :3], "kv": X[:, 3:]}, control_dt=exp.control_dt)
    res = simulate_batch(exp.robot, ctrl, exp.schedule, control_dt=exp.control_dt, encoders=exp.encoders)
    assert list(res.status) == [STATUS_OK, STATUS_DIVERGED, STATUS_OK]
    for i in range(3):
        one = build_controller("asinh", {"kp": X[i, :3], "kv": X[i, 3:]}, control_dt=exp.control_dt)
        single = simulate(exp.robot, one, exp.schedule, control_dt=exp.control_dt, encoders=exp.encoders)
        assert_same(single, res.trajectory(i))
    assert res.trajectory(1).status == STATUS_DIVERGED and len(res.trajectory(1).time) == 0  # NaN from tick 0


def test_batch_size_is_checked():
    exp = short_experiment("asinh.yaml", duration=0.25)
    ctrl = build_controller("asinh", {"kp": np.ones(3), "kv": np.ones(3)}, control_dt=exp.control_dt)
    with pytest.raises(RobotctlError, match="size=B"):
        simulate_batch(exp.robot, ctrl, exp.schedule, control_dt=exp.control_dt, encoders=exp.encoders)
    with pytest.raises(RobotctlError, match="workers"):
        BatchSimulator(exp.robot, 2, workers=0)
