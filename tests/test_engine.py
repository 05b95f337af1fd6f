"""The sampled-data engine on real MuJoCo models: one rollout (B = 1) and batches, same numbers.

Saturation, zero-order hold, encoders, backward differences, what the controller is handed,
divergence at its exact tick, Ctrl-C, determinism, and bit-identity between a single run and the
same gains inside a batch.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest

from robotctl.build import build
from robotctl.control import build_controller
from robotctl.control.base import Controller
from robotctl.errors import RobotctlError
from robotctl.logs import Status
from robotctl.robot import Robot
from robotctl.sensors import Encoders
from robotctl.sim import Engine, simulate
from robotctl.spec import load_spec
from robotctl.tasks import setpoint

from .conftest import short_spec_file, write_arm

FIELDS = ("time", "q_ref", "q_meas", "q_true", "qdot_true", "qdot_est", "tau_cmd", "tau_applied")
PAPER_BOX = (np.array([0.58, 1.7, 0.97, 2.4, 3.1, 1.55]), np.array([83.2, 138.6, 5.5, 28.4, 32.3, 3.1]))


@pytest.fixture
def atanh_exp(tmp_path: Path):
    """The atanh experiment (it saturates) shortened to 0.3 s."""
    return build(load_spec(short_spec_file(tmp_path, "atanh.yaml", duration=0.3)))


def experiment(tmp_path: Path, config: str, duration: float = 0.5):
    return build(load_spec(short_spec_file(tmp_path, config, duration=duration)))


def run_exp(exp, label=None, **kw):
    label = label or next(iter(exp.controllers))
    return exp.engine().run(exp.controllers[label], exp.schedule, **kw).trajectory(0)


def assert_bit_identical(a, b) -> None:
    assert a.status == b.status and a.message == b.message
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        assert np.array_equal(x, y, equal_nan=True), (name, np.nanmax(np.abs(x - y)))


def kp_kv(X: np.ndarray) -> dict[str, np.ndarray]:
    return {"kp": X[..., :3], "kv": X[..., 3:]}


def test_torque_applied_by_mujoco_never_exceeds_a_limit_and_is_held_between_ticks(atanh_exp) -> None:
    forces = []  # actuator force of the previous physics step, read at the start of every forward pass
    mujoco.set_mjcb_control(lambda m, d: forces.append(d.actuator_force.copy()))
    try:
        traj = run_exp(atanh_exp)
    finally:
        mujoco.set_mjcb_control(None)
    limits = atanh_exp.robot.torque_limits
    assert (np.abs(traj.tau_cmd) > limits).any(), "this experiment should ask for more than the limits"
    substeps = round(atanh_exp.control_dt / atanh_exp.robot.model.opt.timestep)
    ticks = len(traj.time) - 1
    assert len(forces) == 1 + substeps * ticks  # one mj_forward at the start, then every physics step
    applied = np.array(forces[2:] + [forces[-1]]).reshape(ticks, substeps, 3)  # the last step's is not seen
    assert (np.abs(applied) <= limits).all()
    assert (applied[:, :-1] == applied[:, :1]).all(), "torque changed between two control ticks"
    np.testing.assert_array_equal(applied[:, 0], traj.tau_applied[:-1])
    np.testing.assert_array_equal(traj.tau_applied, np.clip(traj.tau_cmd, -limits, limits))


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


def test_same_inputs_give_identical_trajectories_on_a_reused_or_a_fresh_engine(atanh_exp) -> None:
    engine = atanh_exp.engine()
    c = atanh_exp.controllers["atanh"]
    a, b = (engine.run(c, atanh_exp.schedule).trajectory(0) for _ in range(2))
    assert_bit_identical(a, b)
    assert_bit_identical(a, run_exp(atanh_exp))


class _Spy(Controller):
    """PD-like torque; records exactly what the engine handed to it at every tick."""

    gain_names = ()

    def reset(self, ctx):
        self.seen, self.dt = [], ctx.dt

    def torque(self, ctx):
        self.seen.append(
            (ctx.t, ctx.q_ref.copy(), ctx.q_meas.copy(), ctx.error.copy(), ctx.qdot_est.copy(), ctx.gravity.copy())
        )
        return 20.0 * ctx.error - 2.0 * ctx.qdot_est + ctx.gravity


def test_the_controller_sees_encoder_positions_backward_differences_and_gravity_there(atanh_exp) -> None:
    exp = atanh_exp
    spy = _Spy({}, gravity_compensation=True)
    traj = exp.engine().run(spy, exp.schedule).trajectory(0)
    columns = list(zip(*spy.seen, strict=True))
    t = np.array(columns[0])
    q_ref, q_meas, error, qdot, gravity = (np.array(c)[:, 0] for c in columns[1:])  # (ticks, n) of rollout 0
    assert spy.dt == exp.control_dt  # the engine hands the controller its period
    np.testing.assert_array_equal(t, traj.time)
    np.testing.assert_array_equal(q_ref, traj.q_ref)
    np.testing.assert_array_equal(q_meas, traj.q_meas)
    np.testing.assert_array_equal(error, q_ref - q_meas)
    step = 2 * np.pi / exp.robot.encoder_counts
    np.testing.assert_allclose(q_meas / step, np.round(q_meas / step), atol=1e-6)  # whole counts
    assert (np.abs(q_meas - traj.q_true) <= step / 2 + 1e-12).all()  # of the true position
    np.testing.assert_allclose(qdot[1:], np.diff(q_meas, axis=0) / exp.control_dt, rtol=1e-9, atol=1e-9)
    assert (qdot[0] == 0).all()
    np.testing.assert_allclose(gravity, exp.robot.gravity_torque(q_meas), rtol=0, atol=1e-12)
    assert not np.allclose(gravity, exp.robot.gravity_torque(traj.q_true), rtol=0, atol=1e-12)


def test_gravity_is_not_computed_for_a_controller_that_does_not_use_it(atanh_exp) -> None:
    spy = _Spy({}, gravity_compensation=False)
    atanh_exp.engine().run(spy, atanh_exp.schedule)
    assert all((g == 0).all() for *_, g in spy.seen)


class _NanAfter(Controller):
    """Zero torque, then NaN from tick 100 on (a broken user controller)."""

    gain_names = ()

    def reset(self, ctx):
        self.k = 0

    def torque(self, ctx):
        self.k += 1
        return np.full(ctx.shape, np.nan if self.k > 100 else 0.0)


def test_a_user_laws_nan_torque_stops_the_run_and_keeps_what_was_computed() -> None:
    robot = Robot.load("reyes_3dof")
    traj = simulate(
        robot,
        _NanAfter({}, gravity_compensation=False),
        setpoint(np.zeros(3), np.ones(3), 2.0),
        control_dt=0.0025,
        encoders=Encoders(None),
    )
    assert traj.status == Status.FAILED  # a user law's non-finite torque is its fault, not a divergence
    assert "failed at tick 100 (t = 0.2500 s)" in traj.message and "non-finite torque (nan)" in traj.message
    assert len(traj.time) == 100  # ticks 0-99; tick 100's NaN torque is not kept
    assert np.isfinite(traj.q_true).all() and np.isfinite(traj.tau_cmd).all()


def unstable_robot() -> Robot:
    robot = Robot.load("reyes_3dof", physics_dt=0.0025)
    robot.torque_limits = np.full(3, 1e30)  # no saturation to save it
    return robot


def test_unstable_physics_is_a_mujoco_warning_located_at_its_tick(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT in the working directory
    robot = unstable_robot()
    c = build_controller("pd", {"kp": np.full(3, 1e12), "kv": np.full(3, 1e12)})
    traj = simulate(robot, c, setpoint(np.zeros(3), np.ones(3), 2.0), control_dt=0.0025, encoders=Encoders(None))
    assert traj.status == Status.DIVERGED and "mjWARN_BAD" in traj.message
    assert np.isfinite(traj.q_true).all()
    # an independent replay of the applied torques: the warning comes during the last kept tick
    m = robot.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    warned = None
    for k, tau in enumerate(traj.tau_applied):
        d.ctrl[:] = tau
        mujoco.mj_step(m, d)
        if d.warning.number.any():
            warned = k
            break
    assert warned == len(traj.time) - 1
    assert f"diverged at t = {traj.time[-1]:.4f} s" in traj.message


def test_ctrl_c_keeps_the_finished_ticks(atanh_exp) -> None:
    def interrupt(done, total):
        raise KeyboardInterrupt

    exp = dataclasses.replace(
        atanh_exp, schedule=setpoint(atanh_exp.schedule.q0, atanh_exp.schedule.segments[0].q_d, 2.0)
    )
    traj = run_exp(exp, progress=interrupt)
    assert traj.status == Status.INTERRUPTED
    assert len(traj.time) == 400  # one chunk of ticks finished
    assert np.isfinite(traj.tau_cmd).all()


def test_ctrl_c_in_the_middle_of_a_chunk_keeps_the_ticks_before_it(atanh_exp) -> None:
    class _InterruptAt(_Spy):
        def torque(self, ctx):
            if len(self.seen) == 77:
                raise KeyboardInterrupt
            return super().torque(ctx)

    exp = atanh_exp
    traj = exp.engine().run(_InterruptAt({}), exp.schedule).trajectory(0)
    assert traj.status == Status.INTERRUPTED and len(traj.time) == 77
    assert traj.message == "interrupted at t = 0.1925 s"
    assert np.isfinite(traj.tau_cmd).all() and np.isfinite(traj.q_true).all()


def test_a_clean_run_is_ok(atanh_exp) -> None:
    assert run_exp(atanh_exp).status == Status.OK


def test_a_control_period_that_is_not_a_whole_number_of_physics_steps_is_refused(atanh_exp) -> None:
    with pytest.raises(RobotctlError, match="integer multiple of physics_dt"):
        Engine(atanh_exp.robot, control_dt=0.0026)


@pytest.mark.parametrize("kind", ["asinh", "pd", "atanh"])
def test_a_rollout_in_a_batch_of_25_is_bit_identical_to_the_same_gains_alone(tmp_path: Path, kind: str) -> None:
    exp = experiment(tmp_path, "asinh.yaml")
    rng = np.random.default_rng(3)
    X = PAPER_BOX[0] + (PAPER_BOX[1] - PAPER_BOX[0]) * rng.random((25, 6))
    batch = exp.engine(25, threads=2).run(build_controller(kind, kp_kv(X)), exp.schedule)
    assert batch.q_true.shape == (201, 25, 3)
    for i in (0, 7, 24):
        single = exp.engine().run(build_controller(kind, kp_kv(X[i])), exp.schedule)
        assert_bit_identical(single.trajectory(0), batch.trajectory(i))


def test_batch_pid_without_gravity_amiri_5dof(tmp_path: Path) -> None:
    exp = experiment(tmp_path, "pid_arm5.yaml")
    gains = {k: np.array([[1.0], [0.5], [1.5]]) * v for k, v in exp.controllers["pid"].gains.items()}
    res = exp.engine(3).run(build_controller("pid", gains, gravity_compensation=False), exp.schedule)
    one = build_controller("pid", {k: v[2] for k, v in gains.items()}, gravity_compensation=False)
    assert_bit_identical(exp.engine().run(one, exp.schedule).trajectory(0), res.trajectory(2))


def test_results_do_not_depend_on_threads_or_reuse(tmp_path: Path) -> None:
    exp = experiment(tmp_path, "asinh.yaml", duration=0.25)
    X = np.tile([[37.6, 62.8, 5.4, 13.2, 11.5, 2.64]], (3, 1)) * np.array([[1.0], [0.7], [1.2]])
    ctrl = build_controller("asinh", kp_kv(X))
    runs = []
    for threads in (1, 2):
        engine = exp.engine(3, threads=threads)
        runs += [engine.run(ctrl, exp.schedule) for _ in range(2)]  # an engine is reset at every run
    for other in runs[1:]:
        assert np.array_equal(runs[0].q_true, other.q_true)
        assert np.array_equal(runs[0].tau_cmd, other.tau_cmd)


def test_divergence_is_per_rollout(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warning to MUJOCO_LOG.TXT in the working directory
    exp = experiment(tmp_path, "asinh.yaml", duration=0.25)
    X = np.array([[37.6, 62.8, 5.4, 13.2, 11.5, 2.64]] * 3)
    X[1, 0] = np.nan  # a NaN gain: NaN torque at the first tick
    res = exp.engine(3).run(build_controller("asinh", kp_kv(X)), exp.schedule)
    assert list(res.status) == [Status.OK, Status.DIVERGED, Status.OK]
    for i in range(3):
        single = exp.engine().run(build_controller("asinh", kp_kv(X[i])), exp.schedule).trajectory(0)
        assert_bit_identical(single, res.trajectory(i))
    assert len(res.trajectory(1).time) == 0  # NaN from tick 0


def test_each_rollout_may_follow_its_own_schedule(tmp_path: Path) -> None:
    exp = experiment(tmp_path, "asinh.yaml", duration=0.25)
    schedules = [setpoint(np.full(3, q0), np.full(3, qd), 0.25) for q0, qd in ((0.0, 0.3), (0.1, 0.7), (-0.2, 0.5))]
    c = exp.controllers["asinh"]
    res = exp.engine(3).run(c, schedules)
    for i, sched in enumerate(schedules):
        assert_bit_identical(exp.engine().run(c, sched).trajectory(0), res.trajectory(i))
    with pytest.raises(RobotctlError, match="same length"):
        exp.engine(2).run(c, [schedules[0], setpoint(np.zeros(3), np.ones(3), 0.5)])


def test_each_rollout_may_run_on_its_own_model_with_the_nominal_gravity(tmp_path: Path) -> None:
    exp = experiment(tmp_path, "asinh.yaml", duration=0.25)
    heavy = Robot.load("reyes_3dof").model
    heavy.body_mass[heavy.body("link3").id] *= 1.5  # model error: the controller still compensates the nominal g
    models = [exp.robot.model, heavy]
    c = exp.controllers["asinh"]
    res = Engine(exp.robot, control_dt=exp.control_dt, size=2, sensors=exp.encoders, models=models).run(c, exp.schedule)
    for i, m in enumerate(models):
        alone = Engine(exp.robot, control_dt=exp.control_dt, sensors=exp.encoders, models=[m]).run(c, exp.schedule)
        assert_bit_identical(alone.trajectory(0), res.trajectory(i))
    assert not np.array_equal(res.q_true[:, 0], res.q_true[:, 1])
    with pytest.raises(RobotctlError, match="one per rollout"):
        Engine(exp.robot, control_dt=exp.control_dt, size=3, models=models)


def test_batch_size_is_checked(atanh_exp) -> None:
    with pytest.raises(RobotctlError, match="batch size"):
        Engine(atanh_exp.robot, control_dt=atanh_exp.control_dt, size=0)


@pytest.mark.parametrize("size", [1, 3])
def test_an_engine_keeps_the_model_it_was_made_with(tmp_path: Path, size: int) -> None:
    exp = experiment(tmp_path, "asinh.yaml", duration=0.25)
    c = exp.controllers["asinh"]
    engine = exp.engine(size)
    before = engine.run(c, exp.schedule)
    exp.robot.model.dof_damping[:] *= 10.0  # an edit after the engine was made
    exp.robot.torque_limits = exp.robot.torque_limits / 2
    after = engine.run(c, exp.schedule)
    assert np.array_equal(before.q_true, after.q_true) and np.array_equal(before.tau_cmd, after.tau_cmd)
    assert not np.array_equal(exp.engine(size).run(c, exp.schedule).q_true, before.q_true)  # a new one sees it


def test_every_rollout_of_a_long_batch_of_25_is_bit_identical_alone(tmp_path: Path) -> None:
    """Beyond one chunk (an odd K of 523 ticks): the parity of the measurement buffers, the state saved
    at each chunk's start and the closing sample after a chunk, for every one of the 25."""
    exp = experiment(tmp_path, "asinh.yaml", duration=1.3075)
    rng = np.random.default_rng(11)
    X = PAPER_BOX[0] + (PAPER_BOX[1] - PAPER_BOX[0]) * rng.random((25, 6))
    batch = exp.engine(25).run(build_controller("asinh", kp_kv(X)), exp.schedule)
    assert batch.q_true.shape[0] == 524
    for i in range(25):
        single = exp.engine().run(build_controller("asinh", kp_kv(X[i])), exp.schedule)
        assert_bit_identical(single.trajectory(0), batch.trajectory(i))


def arm_experiment(tmp_path: Path, path: Path, *, kind: str = "asinh", duration: float = 0.6):
    from robotctl.spec import spec_from_dict

    data = {
        "name": "arm",
        "robot": {"model": str(path)},
        "sensors": {"encoder_counts": [1_000_000, 800_000, 2_000_000]},
        "task": {"kind": "setpoint", "q0": 0.1, "q_d": [0.5, 0.4, -0.3], "duration": duration},
        "controllers": [{"kind": kind, "gains": {"kp": [20.0, 30.0, 4.0], "kv": [3.0, 4.0, 0.5]}}],
    }
    return build(spec_from_dict(data))


def test_a_scattered_arm_runs_like_the_same_arm_in_order(tmp_path: Path) -> None:
    """Actuators listed out of joint order and a passive hinge in the middle of qpos: the gather, scatter
    and copied-gravity paths, alone and in a batch, give the numbers of the arm written in order."""
    plain = arm_experiment(tmp_path, write_arm(tmp_path, name="plain"))
    scattered = arm_experiment(tmp_path, write_arm(tmp_path, name="scattered", order=("j3", "j1", "j2")))
    assert scattered.robot.joint_names == ("j3", "j1", "j2")
    order = [plain.robot.joint_names.index(j) for j in scattered.robot.joint_names]
    mine = plain.controllers["asinh"]
    theirs = build_controller("asinh", {k: v[order] for k, v in mine.gains.items()})
    scattered = dataclasses.replace(
        scattered,
        schedule=setpoint(plain.schedule.q0[order], plain.schedule.segments[0].q_d[order], 0.6),
        encoders=Encoders(plain.encoders.counts[order]),
    )
    a = plain.engine().run(mine, plain.schedule).trajectory(0)
    b = scattered.engine().run(theirs, scattered.schedule).trajectory(0)
    np.testing.assert_array_equal(a.q_true[:, order], b.q_true)
    np.testing.assert_array_equal(a.tau_cmd[:, order], b.tau_cmd)
    batch = scattered.engine(3).run(
        build_controller("asinh", {k: np.tile(v, (3, 1)) for k, v in theirs.gains.items()}), scattered.schedule
    )
    assert_bit_identical(b, batch.trajectory(2))


def test_a_passive_joint_between_the_controlled_ones(tmp_path: Path) -> None:
    exp = arm_experiment(tmp_path, write_arm(tmp_path, passive=True))
    assert not isinstance(exp.robot.qpos_index, slice)  # j1 j2 [slack] j3
    assert not isinstance(exp.robot.actuator_index, slice)  # m1 m2 [hold] m3
    c = exp.controllers["asinh"]
    single = exp.engine().run(c, exp.schedule).trajectory(0)
    batch = exp.engine(2).run(
        build_controller("asinh", {k: np.tile(v, (2, 1)) for k, v in c.gains.items()}), exp.schedule
    )
    assert_bit_identical(single, batch.trajectory(1))
    assert single.status == Status.OK and np.abs(single.q_true[-1] - exp.schedule.segments[0].q_d).max() < 0.2


def test_encoders_of_their_own_per_rollout(tmp_path: Path) -> None:
    exp = experiment(tmp_path, "asinh.yaml", duration=0.25)
    counts = np.array([[1e6, 1e6, 1e6], [2e3, 2e3, 2e3], [5e5, 3e5, 7e5]])
    c = exp.controllers["asinh"]
    res = Engine(exp.robot, control_dt=exp.control_dt, size=3, sensors=Encoders(counts)).run(c, exp.schedule)
    for i in range(3):
        alone = Engine(exp.robot, control_dt=exp.control_dt, sensors=Encoders(counts[i])).run(c, exp.schedule)
        assert_bit_identical(alone.trajectory(0), res.trajectory(i))
    np.testing.assert_array_equal(res.q_meas[:, 1], res.trajectory(1).q_meas)


def test_ctrl_c_at_the_closing_sample_marks_the_run_interrupted(atanh_exp) -> None:
    class _InterruptLast(_Spy):
        def torque(self, ctx):
            if np.isclose(ctx.t, atanh_exp.schedule.duration):
                raise KeyboardInterrupt
            return super().torque(ctx)

    traj = atanh_exp.engine().run(_InterruptLast({}), atanh_exp.schedule).trajectory(0)
    assert traj.status == Status.INTERRUPTED and len(traj.time) == 120
    assert np.isfinite(traj.tau_cmd).all()


def test_ctrl_c_during_the_divergence_check_keeps_the_checked_ticks(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    robot = unstable_robot()
    c = build_controller("pd", {"kp": np.full(3, 1e12), "kv": np.full(3, 1e12)})
    engine = Engine(robot, control_dt=0.0025, sensors=Encoders(None))

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(engine.physics, "replay", interrupt)
    traj = engine.run(c, setpoint(np.zeros(3), np.ones(3), 2.0)).trajectory(0)
    assert traj.status == Status.INTERRUPTED and len(traj.time) == 0  # the first chunk was not checked yet


def test_a_model_of_another_arm_is_refused_and_variants_are_driven_by_torque(tmp_path: Path) -> None:
    exp = experiment(tmp_path, "asinh.yaml", duration=0.25)
    with pytest.raises(RobotctlError, match=r"models\[0\]: not a variant of robot 'reyes_3dof'"):
        Engine(exp.robot, control_dt=exp.control_dt, models=[Robot.load("amiri_5dof").model])
    geared = Robot.load("reyes_3dof").model
    geared.actuator_gear[:, 0] = 2.0  # the same torque limits, reached at half the control
    geared.actuator_ctrlrange[:] /= 2.0
    c = exp.controllers["asinh"]
    nominal = Engine(exp.robot, control_dt=exp.control_dt, sensors=exp.encoders).run(c, exp.schedule)
    variant = Engine(exp.robot, control_dt=exp.control_dt, sensors=exp.encoders, models=[geared]).run(c, exp.schedule)
    assert_bit_identical(nominal.trajectory(0), variant.trajectory(0))


def test_sensor_noise_is_added_to_the_reading_seeded_per_rollout(tmp_path: Path) -> None:
    exp = experiment(tmp_path, "asinh.yaml", duration=0.25)
    counts, c = exp.robot.encoder_counts, exp.controllers["asinh"]
    std = np.array([1e-3, 2e-3, 0.0])
    noisy = Encoders(counts, noise_std=std, noise_seed=7)
    run = Engine(exp.robot, control_dt=exp.control_dt, sensors=noisy).run(c, exp.schedule).trajectory(0)
    noise = run.q_meas - Encoders(counts).measure(run.q_true)
    expected = np.random.default_rng([7, 0x5E45]).standard_normal((len(run.time), 3)) * std
    np.testing.assert_allclose(noise, expected, atol=1e-15)
    assert np.std(noise[:, 0]) == pytest.approx(1e-3, rel=0.15) and not noise[:, 2].any()
    plain = Engine(exp.robot, control_dt=exp.control_dt, sensors=Encoders(counts)).run(c, exp.schedule).trajectory(0)
    assert not np.array_equal(plain.q_true, run.q_true)  # the controller acted on the noisy readings
    # a batch: each rollout its own seed, and its numbers those of the same seed alone
    batch = Encoders(counts, noise_std=std, noise_seed=[7, 8, 7])
    res = Engine(exp.robot, control_dt=exp.control_dt, size=3, sensors=batch).run(c, exp.schedule)
    assert_bit_identical(run, res.trajectory(0))
    assert_bit_identical(run, res.trajectory(2))
    assert not np.array_equal(res.q_meas[:, 1], res.q_meas[:, 0])
    np.testing.assert_array_equal(res.q_meas[:, 1], res.trajectory(1).q_meas)


def test_a_control_delay_applies_the_torque_of_d_ticks_before(tmp_path: Path) -> None:
    exp = experiment(tmp_path, "atanh.yaml", duration=0.25)  # it saturates: clipping and delay together
    c = exp.controllers["atanh"]

    def run(delay: int, size: int = 1):
        engine = Engine(exp.robot, control_dt=exp.control_dt, size=size, sensors=exp.encoders, delay_ticks=delay)
        return engine.run(c, exp.schedule)

    now, later = run(0).trajectory(0), run(2).trajectory(0)
    assert np.array_equal(later.tau_applied[:2], np.zeros((2, 3)))  # nothing has arrived yet
    limits = exp.robot.torque_limits
    np.testing.assert_array_equal(later.tau_applied[2:], np.clip(later.tau_cmd[:-2], -limits, limits))
    assert np.array_equal(now.q_true[0], later.q_true[0]) and not np.array_equal(now.q_true[1], later.q_true[1])
    # the physics saw the delayed torques: replaying them by hand gives the logged positions
    m = exp.robot.model
    d = mujoco.MjData(m)
    d.qpos[:3] = later.q_true[0]
    mujoco.mj_forward(m, d)
    for k in range(5):
        np.testing.assert_array_equal(d.qpos[:3], later.q_true[k])
        d.ctrl[:3] = later.tau_applied[k]
        mujoco.mj_step(m, d, 5)
    assert_bit_identical(later, run(2, size=3).trajectory(1))  # and in a batch
    with pytest.raises(RobotctlError, match="delay_ticks: expected an integer >= 0"):
        run(-1)


class _DynamicsSpy(Controller):
    """Computed-torque-like law that records the reference's rates and the on-request dynamics it was handed."""

    gain_names = ()
    gravity_compensation_default = None
    needs = frozenset({"mass_matrix", "bias"})

    def reset(self, ctx):
        self.seen = []

    def torque(self, ctx):
        self.seen.append(
            (ctx.q_meas.copy(), ctx.qdot_est.copy(), ctx.qdot_ref.copy(), ctx.qddot_ref.copy(),
             ctx.mass_matrix.copy(), ctx.bias.copy())
        )  # fmt: skip
        a = ctx.qddot_ref + 100.0 * ctx.error + 20.0 * (ctx.qdot_ref - ctx.qdot_est)
        return np.einsum("bij,bj->bi", ctx.mass_matrix, a) + ctx.bias


def _tracking(tmp_path: Path, duration: float = 0.4):
    return build(load_spec(short_spec_file(tmp_path, "tracking_sine.yaml", duration=duration)))


@pytest.mark.parametrize("size", [1, 3])
def test_a_law_that_needs_them_gets_mujocos_mass_matrix_and_bias_at_the_measured_state(tmp_path: Path, size) -> None:
    exp = _tracking(tmp_path)
    spy = _DynamicsSpy({})
    exp.engine(size).run(spy, exp.schedule)
    m = exp.robot.model
    d = mujoco.MjData(m)
    dense, bias = np.zeros((m.nv, m.nv)), np.zeros(m.nv)
    velocity, acceleration = exp.schedule.reference_rates(exp.control_dt)
    for k, (q, qdot, v_ref, a_ref, M, b) in enumerate(spy.seen):
        np.testing.assert_array_equal(v_ref, np.broadcast_to(velocity[k], v_ref.shape))
        np.testing.assert_array_equal(a_ref, np.broadcast_to(acceleration[k], a_ref.shape))
        for i in range(size):
            d.qpos[:], d.qvel[:] = q[i], qdot[i]
            mujoco.mj_forward(m, d)
            mujoco.mj_fullM(m, d, dense)
            mujoco.mj_rne(m, d, 0, bias)  # C(q, qdot) qdot + g(q)
            np.testing.assert_allclose(M[i], dense, rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(b[i], bias, rtol=1e-12, atol=1e-12)
    assert not np.allclose(spy.seen[-1][4][0], spy.seen[0][4][0])  # M follows the arm's pose


def test_a_law_that_declares_nothing_gets_no_dynamics_and_no_evaluator(tmp_path: Path) -> None:
    exp = _tracking(tmp_path)
    seen = []

    class Plain(Controller):
        gain_names = ()

        def torque(self, ctx):
            seen.append((ctx.mass_matrix, ctx.bias))
            return 10.0 * ctx.error

    engine = exp.engine()
    engine.run(Plain({}), exp.schedule)
    assert all(M is None and b is None for M, b in seen)
    assert engine.evaluators._dynamics == {}


class PDPlusGravityAtTheReference(Controller):
    """tau = Kp q~ - Kv qdot + g(q_d): a PD with the gravity of the set-point as feed-forward."""

    gain_names = ("kp", "kv")
    gravity_compensation_default = None  # its law holds g(q_d) itself
    needs = frozenset({"gravity_ref"})

    def reset(self, ctx):
        self.seen = []

    def torque(self, ctx):
        self.seen.append((ctx.q_ref.copy(), ctx.gravity_ref.copy(), ctx.gravity is None or not ctx.gravity.any()))
        return self.gains["kp"] * ctx.error - self.gains["kv"] * ctx.qdot_est + ctx.gravity_ref


@pytest.mark.parametrize("size", [1, 3])
def test_a_pd_plus_gravity_at_the_set_point_gets_g_of_the_reference(tmp_path: Path, size: int) -> None:
    exp = experiment(tmp_path, "pd.yaml", duration=3.0)
    pd = exp.controllers["pd"]
    law = PDPlusGravityAtTheReference({"kp": pd.gains["kp"], "kv": pd.gains["kv"]})
    engine = exp.engine(size)
    run = engine.run(law, exp.schedule).trajectory(size - 1)
    for q_ref, g_ref, no_measured_g in law.seen:
        assert no_measured_g  # g(q_meas) is not computed for a law that does not use it
        for i in range(size):
            np.testing.assert_allclose(g_ref[i], exp.robot.gravity_torque(q_ref[i]), rtol=1e-12, atol=1e-12)
    assert engine._gravity is None and engine.evaluators._dynamics == {}
    q_d = exp.schedule.segments[0].q_d
    assert np.abs(run.q_true[-1] - q_d).max() < np.abs(run.q_true[0] - q_d).max() / 20  # it regulates


class _ReferenceDynamicsSpy(Controller):
    gain_names = ()
    gravity_compensation_default = None
    needs = frozenset({"mass_matrix_ref", "bias_ref"})

    def reset(self, ctx):
        self.seen = []

    def torque(self, ctx):
        self.seen.append((ctx.q_ref.copy(), ctx.qdot_ref.copy(), ctx.mass_matrix_ref.copy(), ctx.bias_ref.copy()))
        assert ctx.mass_matrix is None and ctx.bias is None and ctx.gravity_ref is None
        a = ctx.qddot_ref + 100.0 * ctx.error + 20.0 * (ctx.qdot_ref - ctx.qdot_est)
        return np.einsum("bij,bj->bi", ctx.mass_matrix_ref, a) + ctx.bias_ref


@pytest.mark.parametrize("size", [1, 2])
def test_a_law_may_ask_for_the_mass_matrix_and_bias_at_the_reference(tmp_path: Path, size: int) -> None:
    exp = _tracking(tmp_path)
    spy = _ReferenceDynamicsSpy({})
    exp.engine(size).run(spy, exp.schedule)
    m = exp.robot.model
    d = mujoco.MjData(m)
    dense, bias = np.zeros((m.nv, m.nv)), np.zeros(m.nv)
    for q_ref, v_ref, M, b in spy.seen[::20]:
        for i in range(size):
            d.qpos[:], d.qvel[:] = q_ref[i], v_ref[i]
            mujoco.mj_forward(m, d)
            mujoco.mj_fullM(m, d, dense)
            mujoco.mj_rne(m, d, 0, bias)
            np.testing.assert_allclose(M[i], dense, rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(b[i], bias, rtol=1e-12, atol=1e-12)
    assert np.abs(spy.seen[-1][1]).max() > 0  # the reference moves: the bias holds Coriolis terms


def test_a_law_that_declares_nothing_gets_nothing_at_the_reference(tmp_path: Path) -> None:
    exp = experiment(tmp_path, "pd.yaml", duration=0.1)
    seen = []

    class Plain(Controller):
        gain_names = ()

        def torque(self, ctx):
            seen.append((ctx.gravity_ref, ctx.mass_matrix_ref, ctx.bias_ref))
            return 10.0 * ctx.error

    engine = exp.engine()
    engine.run(Plain({}), exp.schedule)
    assert all(x is None for row in seen for x in row)
    assert engine.evaluators._gravity_ref is None and engine.evaluators._dynamics == {}


@pytest.mark.parametrize("kind", ["computed_torque", "pd_plus"])
def test_a_model_based_rollout_in_a_batch_is_bit_identical_alone(tmp_path: Path, kind: str) -> None:
    exp = _tracking(tmp_path)
    gains = {"kp": np.array([[400.0], [100.0], [50.0], [900.0]]) * np.ones(3), "kv": np.full((4, 3), 30.0)}
    batch = exp.engine(4, threads=2).run(build_controller(kind, gains), exp.schedule)
    for i in (0, 3):
        single = exp.engine().run(build_controller(kind, {k: v[i] for k, v in gains.items()}), exp.schedule)
        assert_bit_identical(single.trajectory(0), batch.trajectory(i))


@pytest.mark.parametrize("size", [1, 2])
def test_the_dynamics_of_the_controlled_joints_of_an_arm_with_a_passive_joint(tmp_path: Path, size: int) -> None:
    exp = arm_experiment(tmp_path, write_arm(tmp_path, passive=True))
    robot, spy = exp.robot, _DynamicsSpy({})
    exp.engine(size).run(spy, exp.schedule)
    m, dofs = robot.model, robot.dof_adr
    d = mujoco.MjData(m)
    dense, bias = np.zeros((m.nv, m.nv)), np.zeros(m.nv)
    for q, qdot, _, _, M, b in spy.seen[::50]:
        d.qpos[:], d.qvel[:] = m.qpos0, 0.0  # the passive joint where the nominal evaluator holds it
        d.qpos[robot.qpos_adr], d.qvel[dofs] = q[-1], qdot[-1]
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, dense)
        mujoco.mj_rne(m, d, 0, bias)
        np.testing.assert_allclose(M[-1], dense[np.ix_(dofs, dofs)], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(b[-1], bias[dofs], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("config", ["pd.yaml", "asinh.yaml", "atanh.yaml"])
@pytest.mark.parametrize("variant", ["as shipped", "exact sensors", "no gravity"])
def test_the_plain_route_of_one_rollout_gives_the_general_routes_numbers(tmp_path: Path, monkeypatch, config, variant):
    """One rollout of a shipped law takes the plain route (no seams); every logged array is what the general
    route of the same tick logs, to the bit."""
    from robotctl.sim import engine as engine_module

    exp = experiment(tmp_path, config, duration=0.4)
    controller = next(iter(exp.controllers.values()))
    if variant == "no gravity":
        controller = type(controller)(controller.gains, gravity_compensation=False)
    sensors = Encoders(None) if variant == "exact sensors" else None
    engine = Engine(exp.robot, control_dt=exp.control_dt, sensors=sensors)
    assert engine_module._Run(engine, controller, exp.schedule).plain
    plain = engine.run(controller, exp.schedule).trajectory(0)
    monkeypatch.setattr(engine_module._Run, "_plain_route", lambda self: False)
    assert_bit_identical(plain, engine.run(controller, exp.schedule).trajectory(0))
