"""The sampled-data loop: saturation, zero-order hold, encoders, divergence, Ctrl-C, determinism."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from robotctl.build import build
from robotctl.control import build_controller
from robotctl.control.base import Controller
from robotctl.sim import Encoders, simulate
from robotctl.sim.loop import STATUS_DIVERGED, STATUS_INTERRUPTED, STATUS_OK
from robotctl.spec import load_spec
from robotctl.tasks import setpoint

from .conftest import short_spec_file


@pytest.fixture
def atanh_exp(tmp_path: Path):
    """The atanh experiment (it saturates) shortened to 0.3 s."""
    return build(load_spec(short_spec_file(tmp_path, "atanh.yaml", duration=0.3)))


def run_exp(exp, label=None, **kw):
    label = label or next(iter(exp.controllers))
    return simulate(
        exp.robot, exp.controllers[label], exp.schedule, control_dt=exp.control_dt, encoders=exp.encoders, **kw
    )


def test_torque_held_by_mujoco_never_exceeds_a_limit_and_is_constant_between_ticks(atanh_exp) -> None:
    seen = []  # (time, ctrl) at every physics step, read inside mj_step by MuJoCo's control callback
    mujoco.set_mjcb_control(lambda m, d: seen.append((d.time, d.ctrl.copy())))
    try:
        traj = run_exp(atanh_exp)
    finally:
        mujoco.set_mjcb_control(None)
    limits = atanh_exp.robot.torque_limits
    assert (np.abs(traj.tau_cmd) > limits).any(), "this experiment should ask for more than the limits"
    substeps = round(atanh_exp.control_dt / atanh_exp.robot.model.opt.timestep)
    ticks = len(traj.time) - 1
    assert len(seen) == 1 + substeps * ticks  # one mj_forward at the start, then every physics step
    times = np.array([t for t, _ in seen[1:]])
    ctrl = np.array([c for _, c in seen[1:]])
    assert (np.abs(ctrl) <= limits).all()
    held = ctrl.reshape(-1, substeps, 3)
    assert (held == held[:, :1]).all(), "torque changed between two control ticks"
    np.testing.assert_array_equal(held[:, 0], traj.tau_applied[:-1])
    np.testing.assert_allclose(times[::substeps], traj.time[:-1], atol=1e-12)


def test_measured_positions_are_whole_encoder_counts(atanh_exp) -> None:
    traj = run_exp(atanh_exp)
    step = 2 * np.pi / atanh_exp.robot.encoder_counts
    counts = traj.q_meas / step
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    assert (np.abs(traj.q_meas - traj.q_true) <= step / 2 + 1e-12).all()
    assert not np.array_equal(traj.q_meas, traj.q_true)


def test_velocity_is_the_backward_difference_of_measured_positions(atanh_exp) -> None:
    traj = run_exp(atanh_exp)
    np.testing.assert_allclose(traj.qdot_est[1:], np.diff(traj.q_meas, axis=0) / atanh_exp.control_dt, rtol=1e-12)
    assert (traj.qdot_est[0] == 0).all()


def test_same_inputs_give_identical_trajectories(atanh_exp) -> None:
    a, b = run_exp(atanh_exp), run_exp(atanh_exp)
    for name in ("q_true", "tau_cmd", "q_meas"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


class _NanAfter(Controller):
    """Zero torque, then NaN from tick 100 on (a broken user controller)."""

    gain_names = ()

    def reset(self, shape):
        self.k = 0

    def torque(self, error, qdot, gravity):
        self.k += 1
        return np.full(error.shape, np.nan if self.k > 100 else 0.0)


def test_nan_torque_stops_the_run_and_keeps_what_was_computed() -> None:
    from robotctl.robot import Robot

    robot = Robot.load("reyes_3dof")
    traj = simulate(
        robot,
        _NanAfter({}, control_dt=0.0025, gravity_compensation=False),
        setpoint(np.zeros(3), np.ones(3), 2.0),
        control_dt=0.0025,
        encoders=Encoders(None),
    )
    assert traj.status == STATUS_DIVERGED
    assert "diverged at t = 0.2500 s" in traj.message
    assert len(traj.time) == 100  # ticks 0-99; tick 100's NaN torque is not kept
    assert np.isfinite(traj.q_true).all() and np.isfinite(traj.tau_cmd).all()


def test_unstable_physics_is_caught_as_a_mujoco_warning(tmp_path: Path, monkeypatch) -> None:
    from robotctl.robot import Robot

    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT in the working directory

    robot = Robot.load("reyes_3dof", physics_dt=0.0025)
    robot.torque_limits = np.full(3, 1e30)  # no saturation to save it
    robot.model.actuator_ctrlrange[:] = [-1e30, 1e30]
    c = build_controller("pd", {"kp": np.full(3, 1e12), "kv": np.full(3, 1e12)}, control_dt=0.0025)
    traj = simulate(robot, c, setpoint(np.zeros(3), np.ones(3), 2.0), control_dt=0.0025, encoders=Encoders(None))
    assert traj.status == STATUS_DIVERGED
    assert "mjWARN_BAD" in traj.message
    assert len(traj.time) < 801 and np.isfinite(traj.q_true).all()


def test_ctrl_c_keeps_the_finished_ticks(atanh_exp) -> None:
    def interrupt(done, total):
        raise KeyboardInterrupt

    exp = atanh_exp
    exp.schedule = setpoint(exp.schedule.q0, exp.schedule.segments[0].q_d, 2.0)
    traj = run_exp(exp, progress=interrupt)
    assert traj.status == STATUS_INTERRUPTED
    assert len(traj.time) == 400  # one chunk of ticks finished
    assert np.isfinite(traj.tau_cmd).all()


def test_a_clean_run_is_ok(atanh_exp) -> None:
    assert run_exp(atanh_exp).status == STATUS_OK


class _Spy(Controller):
    """PD-like torque; records exactly what the loop handed to it at every tick."""

    gain_names = ()

    def reset(self, shape):
        self.seen = []

    def torque(self, error, qdot, gravity):
        self.seen.append((error.copy(), qdot.copy(), gravity.copy()))
        return 20.0 * error - 2.0 * qdot + gravity


def test_the_controller_sees_encoder_positions_backward_differences_and_gravity_there(atanh_exp) -> None:
    exp = atanh_exp
    spy = _Spy({}, control_dt=exp.control_dt, gravity_compensation=True)
    traj = simulate(exp.robot, spy, exp.schedule, control_dt=exp.control_dt, encoders=exp.encoders)
    error, qdot, gravity = (np.array(x) for x in zip(*spy.seen, strict=True))
    assert len(error) == len(traj.time)
    step = 2 * np.pi / exp.robot.encoder_counts
    q_meas = traj.q_ref - error  # what the controller saw as the measured position
    np.testing.assert_allclose(q_meas / step, np.round(q_meas / step), atol=1e-6)  # whole counts
    assert (np.abs(q_meas - traj.q_true) <= step / 2 + 1e-12).all()  # of the true position
    np.testing.assert_allclose(qdot[1:], np.diff(q_meas, axis=0) / exp.control_dt, rtol=1e-9, atol=1e-9)
    assert (qdot[0] == 0).all()
    np.testing.assert_allclose(gravity, exp.robot.gravity_torque(q_meas), rtol=0, atol=1e-12)
    assert not np.allclose(gravity, exp.robot.gravity_torque(traj.q_true), rtol=0, atol=1e-12)


def test_ctrl_c_in_the_middle_of_a_chunk_keeps_the_ticks_before_it(atanh_exp) -> None:
    class _InterruptAt(_Spy):
        def torque(self, error, qdot, gravity):
            if len(self.seen) == 77:
                raise KeyboardInterrupt
            return super().torque(error, qdot, gravity)

    exp = atanh_exp
    c = _InterruptAt({}, control_dt=exp.control_dt)
    traj = simulate(exp.robot, c, exp.schedule, control_dt=exp.control_dt, encoders=exp.encoders)
    assert traj.status == STATUS_INTERRUPTED and len(traj.time) == 77
    assert np.isfinite(traj.tau_cmd).all() and np.isfinite(traj.q_true).all()


def test_a_control_period_that_is_not_a_whole_number_of_physics_steps_is_refused(atanh_exp) -> None:
    from robotctl.errors import RobotctlError

    exp = atanh_exp
    with pytest.raises(RobotctlError, match="integer multiple of the physics step"):
        simulate(exp.robot, exp.controllers["atanh"], exp.schedule, control_dt=0.0026, encoders=exp.encoders)
