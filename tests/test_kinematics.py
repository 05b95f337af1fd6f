"""Forward kinematics against MuJoCo's own site_xpos, and the reach sphere."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robotctl.kinematics import kinematics_for, reach_sphere
from robotctl.robot import BUILTIN_ROBOTS, Robot

# A deliberately awkward chain: tilted and offset axes, a joint ref (qpos0 != 0), two joints in one
# body, a slide joint, rotated bodies (euler), an uncontrolled joint and a site off every axis.
ODD_ARM = """
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="b1" pos="0.1 -0.2 0.3" euler="0.3 -0.2 0.7">
      <joint name="j1" type="hinge" axis="0.3 0.4 0.866" pos="0.01 0.02 -0.03" ref="0.4" range="-2 2"/>
      <geom type="sphere" size="0.01" mass="0.1"/>
      <body name="b2" pos="0.2 0.05 0.0" quat="0.9 0.1 -0.3 0.2">
        <joint name="j2" type="hinge" axis="1 0 0" range="-2 2"/>
        <joint name="j3" type="hinge" axis="0 1 1" pos="0.05 0 0.02" range="-2 2"/>
        <geom type="sphere" size="0.01" mass="0.1"/>
        <body name="b3" pos="0 0.15 0.1" euler="1.2 0 -0.4">
          <joint name="j4" type="slide" axis="0.2 -1 0.3" range="-0.1 0.2" ref="0.05"/>
          <joint name="passive" type="hinge" axis="0 0 -1"/>
          <geom type="sphere" size="0.01" mass="0.1"/>
          <body name="b4" pos="0.12 -0.03 0.07">
            <joint name="j5" type="hinge" axis="0 -1 0" range="-2 2"/>
            <geom type="sphere" size="0.01" mass="0.1"/>
            <site name="end_effector" pos="0.03 0.04 -0.05"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="j1" ctrlrange="-1 1"/>
    <motor joint="j2" ctrlrange="-1 1"/>
    <motor joint="j3" ctrlrange="-1 1"/>
    <motor joint="j4" ctrlrange="-1 1"/>
    <motor joint="j5" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
"""


def _random_q(lower: np.ndarray, upper: np.ndarray, n: int, seed: int) -> np.ndarray:
    lo = np.where(np.isfinite(lower), lower, -np.pi)
    hi = np.where(np.isfinite(upper), upper, np.pi)
    return lo + (hi - lo) * np.random.default_rng(seed).random((n, lo.size))


def _mujoco_site(m: mujoco.MjModel, site: int, qadr: np.ndarray, Q: np.ndarray) -> np.ndarray:
    d = mujoco.MjData(m)
    out = np.empty((len(Q), 3))
    for i, q in enumerate(Q):
        d.qpos[qadr] = q
        mujoco.mj_kinematics(m, d)
        out[i] = d.site_xpos[site]
    return out


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_fk_equals_mujoco_site_xpos(name: str) -> None:
    robot = Robot.load(name, actuators="kinematic")  # every built-in arm; servos count as joints: no torque needed
    m = robot.model
    joints = [int(m.actuator_trnid[a, 0]) for a in robot.actuator_ids]
    kin = kinematics_for(m, robot.end_effector.site, joints)
    Q = _random_q(robot.joint_limits[:, 0], robot.joint_limits[:, 1], 500, seed=1)
    expected = _mujoco_site(m, robot.end_effector.site, robot.qpos_adr, Q)
    np.testing.assert_allclose(kin.position(Q), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(kin.position(Q[7]), expected[7], rtol=0, atol=1e-12)  # one vector -> (3,)


def test_fk_of_an_awkward_chain_equals_mujoco() -> None:
    m = mujoco.MjModel.from_xml_string(ODD_ARM)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "end_effector")
    joints = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"j{i}") for i in range(1, 6)]
    qadr = m.jnt_qposadr[joints]
    kin = kinematics_for(m, site, joints)
    Q = _random_q(m.jnt_range[joints, 0], m.jnt_range[joints, 1], 300, seed=2)
    d = mujoco.MjData(m)  # the passive joint stays at its qpos0, as in the compiled chain
    expected = np.empty((len(Q), 3))
    for i, q in enumerate(Q):
        d.qpos[:] = m.qpos0
        d.qpos[qadr] = q
        mujoco.mj_kinematics(m, d)
        expected[i] = d.site_xpos[site]
    np.testing.assert_allclose(kin.position(Q), expected, rtol=0, atol=1e-12)


def test_fixed_joints_and_the_distance_objective() -> None:
    robot = Robot.load("amiri_5dof")
    m = robot.model
    joints = [int(m.actuator_trnid[a, 0]) for a in robot.actuator_ids]
    rng = np.random.default_rng(3)
    for wrist in (1.57, -0.4):
        kin = kinematics_for(m, robot.end_effector.site, joints[:4], fixed={joints[4]: wrist})
        Q = _random_q(robot.joint_limits[:4, 0], robot.joint_limits[:4, 1], 200, seed=4)
        full = np.column_stack([Q, np.full(len(Q), wrist)])
        expected = _mujoco_site(m, robot.end_effector.site, robot.qpos_adr, full)
        target = rng.uniform(-0.5, 0.5, 3)
        np.testing.assert_allclose(kin.position(Q), expected, rtol=0, atol=1e-12)
        distance = kin.distance_function(target)(Q)
        np.testing.assert_allclose(distance, np.linalg.norm(expected - target, axis=1), rtol=0, atol=1e-12)


def test_reach_sphere_of_the_5dof_arm_is_centred_on_the_shoulder() -> None:
    robot = Robot.load("amiri_5dof")
    centre, reach = reach_sphere(robot.model, robot.end_effector.site)
    np.testing.assert_allclose(centre, [0.0, 0.0, 0.30], atol=1e-12)  # on top of the 0.30 m column
    assert reach == pytest.approx(0.19 + 0.14 + 0.15 + 0.04, abs=1e-12)  # Table 1, l2 + l3 + l4 + l5
    m = robot.model
    kin = kinematics_for(m, robot.end_effector.site, [int(m.actuator_trnid[a, 0]) for a in robot.actuator_ids])
    Q = _random_q(robot.joint_limits[:, 0], robot.joint_limits[:, 1], 2000, seed=5)
    assert (np.linalg.norm(kin.position(Q) - centre, axis=1) <= reach + 1e-12).all()
    np.testing.assert_allclose(kin.position(np.zeros(5)), [0.52, 0.0, 0.30], atol=1e-12)  # q = 0: stretched


def test_reach_sphere_of_the_3dof_arm() -> None:
    robot = Robot.load("reyes_3dof")
    centre, reach = reach_sphere(robot.model, robot.end_effector.site)
    np.testing.assert_allclose(centre, [0.0, 0.0, 1.2], atol=1e-12)
    assert reach == pytest.approx(1.0, abs=1e-12)


def test_wrong_input_width_is_an_error() -> None:
    robot = Robot.load("amiri_5dof")
    m = robot.model
    kin = kinematics_for(m, robot.end_effector.site, [int(m.actuator_trnid[a, 0]) for a in robot.actuator_ids])
    with pytest.raises(ValueError, match="length 5"):
        kin.position(np.zeros((3, 4)))
