"""The reyes_3dof model: compiles, steps cleanly, and its gravity torque is the paper's g(q)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robotctl.robot import MJCF_DIR, Robot

SCENE = MJCF_DIR / "reyes_3dof" / "scene.xml"


def paper_gravity(q: np.ndarray) -> np.ndarray:
    """g(q) of the first paper, section 6 (Nm), for q = (q1, q2, q3) rad."""
    q2, q3 = q[..., 1], q[..., 2]
    g3 = 1.0938 * np.sin(q2 + q3) + 0.0667 * np.cos(q2 + q3)
    g2 = g3 + 10.915 * np.sin(q2) - 0.2025 * np.cos(q2)
    return np.stack([np.zeros_like(q2), g2, g3], axis=-1)


@pytest.mark.parametrize("file", ["robot.xml", "scene.xml"])
def test_compiles_and_steps_with_random_torques_without_warning(file: str) -> None:
    m = mujoco.MjModel.from_xml_path(str(MJCF_DIR / "reyes_3dof" / file))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    lo, hi = m.actuator_ctrlrange.T
    for _ in range(round(1.0 / m.opt.timestep)):
        d.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(m, d)
    assert all(d.warning[i].number == 0 for i in range(int(mujoco.mjtWarning.mjNWARNING)))
    assert np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()
    assert d.time == pytest.approx(1.0)


def test_gravity_torque_equals_the_papers_g_at_200_random_poses() -> None:
    robot = Robot.load("reyes_3dof")
    q = np.random.default_rng(1).uniform(-np.pi, np.pi, size=(200, 3))
    np.testing.assert_allclose(robot.gravity_torque(q), paper_gravity(q), atol=1e-3, rtol=0)


def test_motors_encoders_and_joints_are_the_papers() -> None:
    robot = Robot.load("reyes_3dof")
    assert robot.joint_names == ("base", "shoulder", "elbow")
    np.testing.assert_array_equal(robot.torque_limits, [60, 100, 4])
    np.testing.assert_array_equal(robot.encoder_counts, [1_638_400, 1_015_808, 2_621_440])
    assert robot.end_effector is not None
    assert (robot.frictionloss > 0).all() and (robot.damping > 0).all()


def test_hangs_straight_down_at_zero_and_reaches_one_metre() -> None:
    robot = Robot.load("reyes_3dof")
    m = robot.model
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    shoulder = d.xpos[m.body("link2").id]
    tip = d.site_xpos[robot.end_effector.site]
    np.testing.assert_allclose(tip - shoulder, [0, 0, -1.0], atol=1e-12)
