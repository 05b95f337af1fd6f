"""The end effector as a frame on a body: its pose, Jacobian and Jacobian derivative agree with MuJoCo's own."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robotctl.end_effector import EndEffectorFrame, FrameKinematics
from robotctl.robot import Robot

from .conftest import ROOT

ARMS = {"amiri_5dof": {}, str(ROOT / "mjcf" / "servo_arm_6dof" / "scene.xml"): {"actuators": "torque"}}


def random_state(robot: Robot, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    return lo + (hi - lo) * rng.random(robot.n_joints), rng.normal(size=robot.n_joints)


@pytest.mark.parametrize("model", ARMS)
def test_a_site_frame_has_the_sites_pose_and_jacobian(model: str) -> None:
    robot = Robot.load(model, **ARMS[model])
    kinematics, site = FrameKinematics(robot), robot.end_effector.site
    m, d = robot.model, mujoco.MjData(robot.model)
    for seed in range(5):
        q, _ = random_state(robot, seed)
        position, quat = kinematics.pose(q)
        J = kinematics.jacobian()
        d.qpos[robot.qpos_adr] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        jacp, jacr, site_quat = np.zeros((3, m.nv)), np.zeros((3, m.nv)), np.zeros(4)
        mujoco.mj_jacSite(m, d, jacp, jacr, site)
        mujoco.mju_mat2Quat(site_quat, d.site_xmat[site])
        np.testing.assert_allclose(position, d.site_xpos[site], atol=1e-15)
        assert min(np.abs(quat - site_quat).max(), np.abs(quat + site_quat).max()) < 1e-15
        np.testing.assert_allclose(J, np.vstack([jacp, jacr])[:, robot.dof_adr], atol=1e-15)


@pytest.mark.parametrize("model", ARMS)
def test_the_jacobian_derivative_is_the_jacobians_rate_along_the_velocity(model: str) -> None:
    robot = Robot.load(model, **ARMS[model])
    kinematics, h = FrameKinematics(robot), 1e-6
    q, qdot = random_state(robot, 7)
    kinematics.pose(q)
    kinematics.jacobian()
    Jdot = kinematics.jacobian_dot(qdot).copy()
    kinematics.pose(q + h * qdot)
    ahead = kinematics.jacobian().copy()
    kinematics.pose(q - h * qdot)
    np.testing.assert_allclose((ahead - kinematics.jacobian()) / (2 * h), Jdot, atol=1e-8)


def test_a_frame_on_a_body_with_an_offset_is_the_same_point_as_a_site_there() -> None:
    robot = Robot.load("amiri_5dof")
    m, site = robot.model, robot.end_effector.site
    body = int(m.site_bodyid[site])
    of = EndEffectorFrame.of(robot)
    assert of.body == body and np.array_equal(of.pos, m.site_pos[site]) and np.array_equal(of.quat, m.site_quat[site])
    half = EndEffectorFrame(body, 0.5 * np.array(m.site_pos[site]), np.array([1.0, 0.0, 0.0, 0.0]))
    q, _ = random_state(robot, 2)
    at_site, at_half = FrameKinematics(robot).pose(q), FrameKinematics(robot, frame=half).pose(q)
    body_pos = FrameKinematics(robot, frame=EndEffectorFrame(body, np.zeros(3), np.array([1.0, 0, 0, 0]))).pose(q)[0]
    np.testing.assert_allclose(at_half[0], 0.5 * (at_site[0] + body_pos), atol=1e-15)  # halfway along the offset
