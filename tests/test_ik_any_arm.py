"""IK on every shipped arm as one ``robotctl ik`` solve runs it (gso, up to 3 runs, the home pose preferred):
reachable targets are reached without collision, and every pose any verdict returns carries the contacts
MuJoCo's own collision detection finds there. The suite solves a few targets per arm; ``-m slow`` the
full sample: 200 reachable, 50 unreachable, 50 in collision."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

from robotctl.cli import app
from robotctl.ik import IkResult, IkSolver
from robotctl.ik.sampling import below_floor_targets, beyond_reach_targets, reachable_targets
from robotctl.robot import Robot
from robotctl.seeds import generator

runner = CliRunner()

ARMS = ("servo_arm_6dof", "redundant_arm_7dof", "gripper_arm_6dof", "amiri_5dof")
"""The test arms, and the paper arm whose geoms collide (reyes_3dof has no collision geometry to speak of)."""


def solver_of(name: str) -> tuple[IkSolver, np.ndarray]:
    """The arm's solver as ``robotctl ik`` makes it, and its preferred pose (the home keyframe)."""
    robot = Robot.load(name, actuators="kinematic")
    return IkSolver(robot), robot.keyframe("home")


def mujoco_contacts(robot: Robot, q: np.ndarray) -> dict[tuple[str, str], float]:
    """The penetrating pairs at ``q`` (every controlled joint) by a full ``mj_forward`` on a fresh MjData:
    (side 1, side 2) -> deepest penetration, m; a side is its geom's name, else its body's."""
    m, d = robot.model, mujoco.MjData(robot.model)
    d.qpos[robot.qpos_adr] = q
    mujoco.mj_forward(m, d)
    out: dict[tuple[str, str], float] = {}
    for c in d.contact[: d.ncon]:
        if c.dist < 0:
            g1, g2 = (int(g) for g in c.geom)
            key = tuple(m.geom(g).name or m.body(int(m.geom_bodyid[g])).name for g in (g1, g2))
            out[key] = max(out.get(key, 0.0), float(-c.dist))
    return out


def assert_contacts_are_mujocos(robot: Robot, result: IkResult) -> None:
    """Every pose the result returns (its q, and the closest collision-free point's pose) carries MuJoCo's contacts."""
    ours = {(c.geom1 or c.body1, c.geom2 or c.body2): c.depth for c in result.contacts}
    theirs = mujoco_contacts(robot, result.q)
    assert ours.keys() == theirs.keys(), result.message
    for key, depth in ours.items():
        assert depth == pytest.approx(theirs[key], abs=1e-12)
    if result.closest_q is not None:
        assert mujoco_contacts(robot, result.closest_q) == {}


def check_reachable(name: str, count: int) -> None:
    solver, home = solver_of(name)
    _, targets = reachable_targets(solver, count, generator(0))
    for i, target in enumerate(targets):
        r = solver.solve(target, seed=i, near=home)
        assert r.verdict == "reached", f"target {i} {target.tolist()}: {r.message}"
        assert r.residual <= 1e-9 and r.contacts == [] and mujoco_contacts(solver.robot, r.q) == {}


def check_unreachable_and_in_collision(name: str, count: int) -> None:
    solver, home = solver_of(name)
    for i, target in enumerate(beyond_reach_targets(solver, count, generator(1))):
        r = solver.solve(target, seed=i, near=home)
        assert r.verdict == "unreachable"
        assert_contacts_are_mujocos(solver.robot, r)
    found, draws = 0, generator(2)
    while found < count:  # below the floor: every pose that reaches such a point collides, or none reaches it
        target = below_floor_targets(solver, 1, draws)[0]
        r = solver.solve(target, seed=found, near=home)
        assert r.verdict in ("in_collision", "limits"), r.message
        assert_contacts_are_mujocos(solver.robot, r)
        if r.verdict == "in_collision":
            found += 1
            assert r.contacts and r.closest_q is not None  # the least penetrating pose, and a free one beside it
            assert r.closest_distance == pytest.approx(np.linalg.norm(r.closest - target))


@pytest.mark.parametrize("name", ARMS)
def test_reachable_targets_are_reached_without_collision(name: str) -> None:
    check_reachable(name, 6)


@pytest.mark.parametrize("name", ARMS)
def test_every_pose_returned_carries_mujocos_contacts(name: str) -> None:
    check_unreachable_and_in_collision(name, 2)


@pytest.mark.slow
@pytest.mark.parametrize("name", ARMS)
def test_200_reachable_targets_are_all_reached_without_collision(name: str) -> None:
    check_reachable(name, 200)


@pytest.mark.slow
@pytest.mark.parametrize("name", ARMS)
def test_50_unreachable_and_50_in_collision_targets_carry_mujocos_contacts(name: str) -> None:
    check_unreachable_and_in_collision(name, 50)


def test_an_arm_with_no_site_answers_for_its_hand() -> None:
    result = runner.invoke(app, ["ik", "--robot", "redundant_arm_7dof", "--target", "0.5", "0.1", "0.4", "--json"])
    assert result.exit_code == 0, result.output
    answer = json.loads(result.output)
    assert answer["verdict"] == "reached"
    assert answer["end_effector"]["kind"] == "body" and answer["end_effector"]["name"] == "hand"
    robot = Robot.load("redundant_arm_7dof", actuators="torque")
    m, d = robot.model, mujoco.MjData(robot.model)
    d.qpos[robot.qpos_adr] = list(answer["q"].values())
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose(d.xpos[m.body("hand").id], [0.5, 0.1, 0.4], atol=1e-9)  # the hand's origin is there
    offset = runner.invoke(
        app, ["ik", "--robot", "redundant_arm_7dof", "--target", "0.5", "0.1", "0.4", "--body", "hand",
              "--offset", "0", "0", "0.05", "--json"],
    )  # fmt: skip
    q = list(json.loads(offset.output)["q"].values())
    d.qpos[robot.qpos_adr] = q
    mujoco.mj_kinematics(m, d)
    b = m.body("hand").id
    np.testing.assert_allclose(d.xpos[b] + d.xmat[b].reshape(3, 3) @ [0, 0, 0.05], [0.5, 0.1, 0.4], atol=1e-9)
