"""The task-space context (the end effector, M^-1, the Cartesian reference) and the osc law that reads it."""

from __future__ import annotations

import numpy as np
import pytest

from robotctl.build import build
from robotctl.control import ControlContext, Controller, OperationalSpace
from robotctl.control.operational import matvec
from robotctl.end_effector import FrameKinematics
from robotctl.errors import SpecError
from robotctl.robot import Robot
from robotctl.sim.physics import Dynamics
from robotctl.sim.task_space import TaskSpace
from robotctl.spec import spec_from_dict

from .conftest import ROOT

ARM6 = {"model": str(ROOT / "mjcf" / "servo_arm_6dof" / "scene.xml"), "actuators": "torque"}
TASK = {
    "kind": "cartesian",
    "path": {"circle": {"centre": [0.45, 0.0, 0.3], "radius": 0.05}},
    "timing": {"profile": "quintic", "duration": 0.5},
}
OSC = {"kind": "osc", "gains": {"kp": 1600, "ko": 1600, "zeta": 1.0, "kn": 10}}


def spec(controllers: list[dict], task: dict = TASK, **extra):
    return spec_from_dict({"name": "ts", "robot": ARM6, "task": task, "controllers": controllers, **extra})


def states(robot: Robot, B: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    return lo + (hi - lo) * rng.random((B, robot.n_joints)), rng.normal(size=(B, robot.n_joints))


def test_the_evaluator_gives_the_frames_pose_jacobian_velocity_and_the_inverse_inertia() -> None:
    robot = Robot.load(**ARM6)
    q, v = states(robot, 3)
    ts, dynamics, kinematics = TaskSpace(robot, 3, inverse_mass=True), Dynamics(robot, 3), FrameKinematics(robot)
    ts.q[...], ts.v[...], dynamics.q[...] = q, v, q
    ts.compute(None)
    dynamics.compute(None)
    for b in range(3):
        position, quat = kinematics.pose(q[b])
        J = kinematics.jacobian()
        np.testing.assert_array_equal(ts.position[b], position)
        np.testing.assert_array_equal(ts.quat[b], quat)
        np.testing.assert_array_equal(ts.jacobian[b], J)
        np.testing.assert_allclose(ts.velocity[b], J @ v[b], rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(ts.inverse_mass_matrix[b] @ dynamics.mass_matrix[b], np.eye(6), atol=1e-10)
    one = TaskSpace(robot, 1, inverse_mass=True)  # a rollout's numbers do not depend on the batch
    one.q[...], one.v[...] = q[2], v[2]
    one.compute(None)
    for name in ("position", "quat", "velocity", "jacobian", "inverse_mass_matrix"):
        np.testing.assert_array_equal(getattr(one, name)[0], getattr(ts, name)[2])


class Probe(Controller):
    """Holds still (zero torque) and keeps a copy of the task-space context at every tick."""

    gain_names = ()
    gravity_compensation_default = False
    needs = frozenset({"task_space"})
    seen: list[dict] = []

    def torque(self, ctx: ControlContext) -> np.ndarray:
        names = ("t", "q_meas", "ee_position", "ee_quat", "ee_velocity", "jacobian", "x_ref", "xdot_ref", "posture")
        Probe.seen.append({k: np.array(getattr(ctx, k)) for k in names} | {"quat_ref": ctx.quat_ref})
        ctx.tau[...] = 0.0
        return ctx.tau


class Plain(Controller):
    """Declares nothing: every task-space field stays None."""

    gain_names = ()
    gravity_compensation_default = False

    def torque(self, ctx: ControlContext) -> np.ndarray:
        assert ctx.jacobian is None and ctx.x_ref is None and ctx.inverse_mass_matrix is None
        ctx.tau[...] = 0.0
        return ctx.tau


def test_a_law_that_declares_the_task_space_gets_it_at_every_tick_and_one_that_does_not_gets_none() -> None:
    exp = build(spec([{"kind": "pd", "gains": {"kp": 1, "kv": 1}}]))
    engine, Probe.seen = exp.engine(), []
    engine.run(Probe({}), exp.schedule)
    engine.run(Plain({}), exp.schedule)
    reference, kinematics = exp.schedule.cartesian_reference(exp.control_dt), FrameKinematics(exp.robot)
    assert len(Probe.seen) == len(reference.position)
    for k in (0, 50, len(Probe.seen) - 1):
        seen = Probe.seen[k]
        position, quat = kinematics.pose(seen["q_meas"][0])
        np.testing.assert_array_equal(seen["ee_position"][0], position)
        np.testing.assert_array_equal(seen["jacobian"][0], kinematics.jacobian())
        np.testing.assert_array_equal(seen["x_ref"][0], reference.position[k])
        np.testing.assert_array_equal(seen["xdot_ref"][0], reference.velocity[k])
        np.testing.assert_array_equal(seen["posture"][0], exp.schedule.q0)
        assert seen["quat_ref"] is None  # the orientation is free
    assert np.abs(Probe.seen[1]["ee_velocity"]).max() > 0  # the arm sags under zero torque: J qdot_est moves


def test_a_task_space_law_on_a_joint_space_task_is_refused_by_name() -> None:
    setpoint = {"kind": "setpoint", "q0": "home", "q_d_offset": 0.1, "duration": 0.1}
    with pytest.raises(SpecError, match=r"controllers\[0\].kind: osc needs the task-space context.*setpoint"):
        build(spec([OSC], task=setpoint))


def test_osc_gains_that_are_one_number_refuse_one_per_joint() -> None:
    bad = {**OSC, "gains": {**OSC["gains"], "kp": [1600, 1600, 1600, 1600, 1600, 1000]}}
    with pytest.raises(SpecError, match=r"controllers\[0\].gains: OperationalSpace: gain kp is one number"):
        build(spec([bad]))


def test_osc_rollouts_in_a_batch_equal_the_single_ones_bit_for_bit() -> None:
    exp = build(spec([OSC]))
    controller = exp.controllers["osc"]
    gains = {k: np.stack([v, 0.5 * v, 2.0 * v]) for k, v in controller.gains.items()}
    batch = exp.engine(3).run(controller.with_gains(gains), exp.schedule)
    for b in range(3):
        one = exp.engine().run(controller.with_gains({k: v[b] for k, v in gains.items()}), exp.schedule)
        np.testing.assert_array_equal(batch.q_true[:, b], one.q_true[:, 0])
        np.testing.assert_array_equal(batch.tau_cmd[:, b], one.tau_cmd[:, 0])


def test_the_posture_term_stays_in_the_null_space_and_the_task_term_gives_the_commanded_acceleration() -> None:
    robot = Robot.load(**ARM6)
    q, v = states(robot, 2, seed=4)
    ts, dynamics = TaskSpace(robot, 2, inverse_mass=True), Dynamics(robot, 2)
    ts.q[...], ts.v[...], dynamics.q[...], dynamics.v[...] = q, v, q, v
    ts.compute(None)
    dynamics.compute(None)
    ctx = ControlContext((2, 6), dt=0.0025)
    ctx.q_meas, ctx.qdot_est[...] = q, v
    ctx.ee_position, ctx.ee_quat, ctx.ee_velocity, ctx.jacobian = ts.position, ts.quat, ts.velocity, ts.jacobian
    ctx.inverse_mass_matrix, ctx.mass_matrix, ctx.bias = ts.inverse_mass_matrix, dynamics.mass_matrix, np.zeros((2, 6))
    ctx.x_ref, ctx.xdot_ref, ctx.xddot_ref = ts.position.copy(), ts.velocity.copy(), np.zeros((2, 6))
    ctx.posture = q + 0.3  # only the posture pulls
    law = OperationalSpace(
        {"kp": np.full(6, 400.0), "ko": np.full(6, 400.0), "zeta": np.ones(6), "kn": np.full(6, 5.0)}
    )
    law.reset(ctx)
    J, minv = ts.jacobian[:, :3], ts.inverse_mass_matrix
    task_acceleration = matvec(J, matvec(minv, law.torque(ctx)))
    np.testing.assert_allclose(task_acceleration, 0.0, atol=1e-10)
    ctx.posture = q.copy()
    ctx.x_ref = ts.position + [0.01, -0.02, 0.0]  # a position error, the velocity matched: accel = Kp e
    expected = 400.0 * np.array([[0.01, -0.02, 0.0]] * 2)
    np.testing.assert_allclose(matvec(J, matvec(minv, law.torque(ctx))), expected, atol=1e-12)
