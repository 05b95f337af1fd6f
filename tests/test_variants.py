"""Model variants by mujoco.MjSpec: a payload, scaled masses and friction; the controller keeps the nominal g."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from robotctl.build import build
from robotctl.errors import SpecError
from robotctl.robot import Robot
from robotctl.spec import load_spec
from robotctl.variants import ModelEdits, ModelVariants

from .conftest import short_spec_file


def bias(m: mujoco.MjModel, q: np.ndarray) -> np.ndarray:
    d = mujoco.MjData(m)
    d.qpos[: len(q)] = q
    mujoco.mj_forward(m, d)
    return d.qfrc_bias[: len(q)].copy()


def test_a_payload_adds_its_weight_through_the_sites_jacobian() -> None:
    robot = Robot.load("reyes_3dof")
    variants = ModelVariants(robot, payload_site="end_effector")
    q = np.array([0.3, -0.6, 0.9])
    heavy = variants.model(ModelEdits(payload_mass=0.4))
    d = mujoco.MjData(robot.model)
    d.qpos[:3] = q
    mujoco.mj_forward(robot.model, d)
    jac = np.zeros((3, robot.model.nv))
    mujoco.mj_jacSite(robot.model, d, jac, None, robot.end_effector.site)
    weight = -0.4 * robot.model.opt.gravity  # the force that holds the payload up, N
    np.testing.assert_allclose(bias(heavy, q) - bias(robot.model, q), jac.T @ weight, atol=1e-12)
    # the nominal variant carries a massless body: every number as the file's model
    assert variants.nominal().model.nbody == robot.model.nbody + 1
    assert np.array_equal(variants.nominal().gravity_torque(q), robot.gravity_torque(q))


def test_scales_multiply_the_nominal_values() -> None:
    robot = Robot.load("amiri_5dof")
    m = ModelVariants(robot).model(
        ModelEdits(
            mass_scale=np.array([1, 2, 1, 1, 0.5]),
            damping_scale=np.full(5, 3.0),
            frictionloss_scale=np.zeros(5),
            armature_scale=np.full(5, 0.5),
        )
    )
    bodies = robot.model.jnt_bodyid[robot.joint_ids]
    np.testing.assert_allclose(m.body_mass[bodies], robot.model.body_mass[bodies] * [1, 2, 1, 1, 0.5])
    np.testing.assert_allclose(m.body_inertia[bodies[1]], 2 * robot.model.body_inertia[bodies[1]])
    np.testing.assert_array_equal(m.body_ipos, robot.model.body_ipos)  # the centres of mass stay
    np.testing.assert_allclose(m.dof_damping[robot.dof_adr], 3 * robot.model.dof_damping[robot.dof_adr])
    assert not m.dof_frictionloss.any()
    np.testing.assert_allclose(m.dof_armature[robot.dof_adr], 0.5 * robot.model.dof_armature[robot.dof_adr])
    np.testing.assert_array_equal(m.actuator_ctrlrange, robot.model.actuator_ctrlrange)  # still torque-driven


def test_a_spec_payload_is_model_error_the_controller_does_not_know(tmp_path: Path) -> None:
    def exp(**robot):
        return build(load_spec(short_spec_file(tmp_path, "asinh.yaml", robot={"model": "reyes_3dof", **robot})))

    nominal, zero, carried = exp(), exp(payload={"mass": 0.0}), exp(payload={"mass": 0.3})
    assert nominal.plant_model is None and carried.plant_model is not None
    label = "asinh"

    def run(e):
        return e.engine().run(e.controllers[label], e.schedule).trajectory(0)

    np.testing.assert_array_equal(run(nominal).q_true, run(zero).q_true)  # a massless payload changes nothing
    q = np.array([0.2, 0.4, 0.6])
    np.testing.assert_array_equal(carried.robot.gravity_torque(q), nominal.robot.gravity_torque(q))  # nominal g
    assert not np.array_equal(carried.plant.gravity_torque(q), nominal.robot.gravity_torque(q))
    knows = exp(payload={"mass": 0.3}, gravity_model="actual")
    np.testing.assert_array_equal(knows.robot.gravity_torque(q), carried.plant.gravity_torque(q))
    assert run(knows).q_true[-1] @ np.ones(3) != run(carried).q_true[-1] @ np.ones(3)


def test_a_payload_at_a_site_the_arm_lacks_names_the_field(tmp_path: Path) -> None:
    spec = short_spec_file(tmp_path, "asinh.yaml", robot={"model": "reyes_3dof", "payload": {"mass": 1, "site": "x"}})
    with pytest.raises(SpecError, match=r"robot.payload.site: robot 'reyes_3dof' has no site named 'x'; its sites: "):
        build(load_spec(spec))


def test_a_payload_sits_at_a_body_end_effector_and_the_run_follows_its_point() -> None:
    """The 7-DOF test arm has no site: its end effector is its hand, and a payload's default place is there."""
    from robotctl.spec import spec_from_dict

    data = {"name": "hand", "robot": {"model": "redundant_arm_7dof", "actuators": "torque",
                                      "end_effector": {"body": "hand", "offset": [0, 0, 0.05]},
                                      "payload": {"mass": 0.5}},
            "task": {"kind": "setpoint", "q0": "home", "q_d": "home", "duration": 0.01},
            "controllers": [{"kind": "pd", "gains": {"kp": 1.0, "kv": 1.0}}]}  # fmt: skip
    exp = build(spec_from_dict(data))
    robot, plant = exp.robot, exp.plant
    q = robot.keyframe("home")
    d = mujoco.MjData(robot.model)
    d.qpos[robot.qpos_adr] = q
    mujoco.mj_forward(robot.model, d)
    hand = robot.model.body("hand").id
    point = d.xpos[hand] + d.xmat[hand].reshape(3, 3) @ [0, 0, 0.05]
    np.testing.assert_allclose(d.site_xpos[robot.end_effector.site], point, atol=1e-15)
    jac = np.zeros((3, robot.model.nv))
    mujoco.mj_jac(robot.model, d, jac, None, point, hand)
    weight = -0.5 * robot.model.opt.gravity
    extra = plant.gravity_torque(q) - robot.gravity_torque(q)  # the controller's model knows no payload
    np.testing.assert_allclose(extra, (jac.T @ weight)[robot.dof_adr], atol=1e-12)
