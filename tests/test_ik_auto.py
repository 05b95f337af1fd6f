"""IK ``--method auto`` (dls with restarts, a short swarm when they fail) and orientation targets."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

from robotctl.cli import app
from robotctl.errors import SpecError
from robotctl.ik import IkSolver
from robotctl.ik.options import AutoOptions, resolve_options
from robotctl.robot import Robot

from .conftest import ROOT

ARM6 = ROOT / "mjcf" / "servo_arm_6dof" / "scene.xml"
runner = CliRunner()


def free_poses(solver: IkSolver, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = solver.lower + (solver.upper - solver.lower) * rng.random((4 * n, solver.n_free))
    return np.array([row for row in q if solver.collisions.depth(row) == 0.0][:n])


def site_pose(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's own site position (m) and orientation (unit quaternion) at ``q`` (every controlled joint)."""
    d = mujoco.MjData(robot.model)
    d.qpos[robot.qpos_adr] = q
    mujoco.mj_kinematics(robot.model, d)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, d.site_xmat[robot.end_effector.site])
    return d.site_xpos[robot.end_effector.site].copy(), quat


@pytest.mark.parametrize("arm", ["amiri_5dof", "servo_arm_6dof"])
def test_auto_reaches_random_reachable_targets_without_collision(arm: str) -> None:
    robot = Robot.load("amiri_5dof") if arm == "amiri_5dof" else Robot.load(str(ARM6), actuators="torque")
    solver = IkSolver(robot)
    for i, q in enumerate(free_poses(solver, 60, seed=1)):
        target = solver.position(q)
        r = solver.solve(target, method="auto", seed=i, diagnose=False)
        assert r.verdict == "reached", r.message
        assert np.linalg.norm(site_pose(robot, r.q)[0] - target) <= 1e-9
        assert solver.collisions.depth(r.q[solver.free]) == 0.0


def test_auto_never_reaches_what_the_arm_cannot() -> None:
    solver = IkSolver(Robot.load("amiri_5dof"))
    beyond = solver.solve(solver.centre + [0.0, 0.0, 1.05 * solver.reach], method="auto")
    assert beyond.verdict == "unreachable"
    behind = solver.solve([-0.2, 0.0, 0.1], method="auto")  # inside the reach, outside the yaw limits
    assert behind.verdict == "limits" and behind.closest_distance > 0.01


def test_the_polish_and_the_swarm_finish_when_the_descents_do_not() -> None:
    from robotctl.ik.collision import CollisionFree

    solver = IkSolver(Robot.load("amiri_5dof"))
    target = solver.position(free_poses(solver, 1, seed=4)[0])
    short = {"restarts": 0, "steps": 1}  # one step of dls: the polish (or the swarm) has to do it
    r = solver.solve(target, method="auto", options=short, attempts=1, diagnose=False)
    assert r.verdict == "reached"
    opts = resolve_options("auto", short)
    assert isinstance(opts, AutoOptions) and opts.swarm().population == 20
    q, res, nfev, _ = solver._swarm(target, opts, seed=0, tol=1e-9, guard=CollisionFree(solver.collisions))
    assert res <= 1e-9 and nfev > 0  # the swarm alone, finished by a descent
    with pytest.raises(SpecError, match="IK option swarm_population of auto: expected an integer >= 2"):
        resolve_options("auto", {"swarm_population": 1})


@pytest.mark.parametrize("arm", ["amiri_5dof", "servo_arm_6dof"])
def test_the_swarms_batched_pose_error_is_the_residual_row_by_row_to_the_bit(arm: str) -> None:
    robot = Robot.load("amiri_5dof") if arm == "amiri_5dof" else Robot.load(str(ARM6), actuators="torque")
    solver = IkSolver(robot)
    rng = np.random.default_rng(3)
    Q = solver.lower + (solver.upper - solver.lower) * rng.random((200, solver.n_free))
    target = solver.position(free_poses(solver, 1, seed=5)[0])
    for goal in (site_pose(robot, solver.full(Q[0]))[1], np.array([0.5, -0.5, 0.5, 0.5]), None):
        solver.dls.orientation = goal
        batched = solver.dls.residuals(Q, target)
        if goal is not None:  # the swarm's objective, once the residual of each row in turn
            row_by_row = np.array([solver.residual(q, target) for q in Q])
        else:  # a position alone: the same as MuJoCo's error row by row (the residual uses the compiled chain)
            row_by_row = np.array([np.sqrt(e @ e) for e in (solver.dls.error(q, target) for q in Q)])
        assert batched.shape == (200,) and batched.tobytes() == row_by_row.tobytes()
    solver.dls.orientation = None


@pytest.mark.parametrize("method", ["dls", "auto"])
def test_an_orientation_target_is_reached_in_position_and_orientation(method: str) -> None:
    robot = Robot.load(str(ARM6), actuators="torque")
    solver = IkSolver(robot)
    hits = 0
    for i, q in enumerate(free_poses(solver, 30, seed=2)):
        point, quat = site_pose(robot, solver.full(q))
        r = solver.solve(point, method=method, orientation=quat, seed=i, diagnose=False)
        if r.verdict != "reached":
            continue  # a rare miss is the method's (counted below)
        hits += 1
        got_p, got_q = site_pose(robot, r.q)
        assert np.linalg.norm(got_p - point) <= 1e-9
        rot = np.zeros(3)
        mujoco.mju_subQuat(rot, got_q, quat)  # the rotation between them, rad
        assert np.linalg.norm(rot) <= 1e-9 and r.orientation_error <= 1e-9
    assert hits >= 29


def test_a_nearly_singular_pose_is_reached_in_one_attempt() -> None:
    """A nearly singular pose (the site Jacobian's smallest singular value 1e-3): the restarts end in the same
    near misses (5e-6 to 2e-5 away); without the search from uniform starts, three attempts miss it with this seed."""
    robot = Robot.load(str(ARM6), actuators="torque")
    solver = IkSolver(robot)
    point = [-0.052448, -0.032473, 0.608382]
    quat = [-0.046608017546669524, 0.38901244577729194, -0.4384708825336124, 0.8088512192615733]
    r = solver.solve(point, method="auto", seed=18351, orientation=quat, diagnose=False, attempts=1)
    assert r.verdict == "reached", r.message
    got_p, got_q = site_pose(robot, r.q)
    rot = np.zeros(3)
    mujoco.mju_subQuat(rot, got_q, np.array(quat))
    assert np.linalg.norm(got_p - point) <= 1e-9 and np.linalg.norm(rot) <= 1e-9


def test_roll_pitch_yaw_is_the_same_goal_as_its_quaternion_and_only_dls_and_auto_take_one() -> None:
    solver = IkSolver(Robot.load(str(ARM6), actuators="torque"))
    rpy = [0.2, 1.2, -0.4]
    quat = np.zeros(4)
    mujoco.mju_euler2Quat(quat, np.array(rpy), "XYZ")
    a = solver.solve([0.4, 0.1, 0.3], method="dls", orientation=rpy)
    b = solver.solve([0.4, 0.1, 0.3], method="dls", orientation=quat)
    assert a.reached and b.reached
    np.testing.assert_allclose(a.q, b.q, atol=1e-12)
    np.testing.assert_allclose(a.orientation, quat)
    with pytest.raises(SpecError, match="only the dls and auto methods solve orientation targets, not gso"):
        solver.solve([0.4, 0.1, 0.3], method="gso", orientation=rpy)
    cli = runner.invoke(
        app,
        [
            "ik",
            "--robot",
            str(ARM6),
            "--target",
            "0.4",
            "0.1",
            "0.3",
            "-m",
            "auto",
            "--orientation",
            "0,pi/2,0",
            "--json",
        ],
    )
    assert cli.exit_code == 0, cli.output
    assert json.loads(cli.output)["orientation_error_rad"] <= 1e-9
    bad = runner.invoke(app, ["ik", "--robot", str(ARM6), "--target", "0.4", "0.1", "0.3", "--orientation", "1,2"])
    assert bad.exit_code == 2 and "expected w,x,y,z (a quaternion) or roll,pitch,yaw (rad)" in bad.output
