"""Collision-aware IK: answers checked by MuJoCo's own contacts, in_collision, the penalty, --near."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

from robotctl.cli import app
from robotctl.ik import IkSolver
from robotctl.ik.collision import PENALTY_WEIGHT, penalised
from robotctl.robot import Robot

runner = CliRunner()

BEHIND = np.array([-0.06, 0.0, 0.2])
"""Behind the column, 6 cm from its axis: reached by free poses, and by this one folded back through the column."""

THROUGH_COLUMN = np.array([0.0, 0.2444, -2.22, -1.0749])


@pytest.fixture(scope="module")
def solver() -> IkSolver:
    return IkSolver(Robot.load("amiri_5dof"))


def mujoco_penetrations(robot: Robot, q: np.ndarray) -> list[tuple[str, str]]:
    """The geom pairs MuJoCo's full ``mj_forward`` finds penetrating at ``q`` (every controlled joint)."""
    m, d = robot.model, mujoco.MjData(robot.model)
    d.qpos[robot.qpos_adr] = q
    mujoco.mj_forward(m, d)
    return [(m.geom(int(c.geom[0])).name, m.geom(int(c.geom[1])).name) for c in d.contact if c.dist < 0]


def site(robot: Robot, q: np.ndarray) -> np.ndarray:
    d = mujoco.MjData(robot.model)
    d.qpos[robot.qpos_adr] = q
    mujoco.mj_kinematics(robot.model, d)
    return d.site_xpos[robot.end_effector.site].copy()


def test_the_collision_check_is_mujocos_own(solver: IkSolver) -> None:
    rng = np.random.default_rng(0)
    colliding = 0
    for _ in range(300):
        q = solver.lower + (solver.upper - solver.lower) * rng.random(solver.n_free)
        full = solver.full(q)
        m, d = solver.robot.model, mujoco.MjData(solver.robot.model)
        d.qpos[solver.robot.qpos_adr] = full
        mujoco.mj_forward(m, d)
        expected = float(-d.contact.dist[d.contact.dist < 0].sum())
        assert solver.collisions.depth(q) == pytest.approx(expected, abs=1e-15)
        assert {(c.geom1, c.geom2) for c in solver.collisions.contacts(q)} == set(
            mujoco_penetrations(solver.robot, full)
        )
        colliding += expected > 0
    assert 0 < colliding < 300  # the sample has both


def test_a_target_only_colliding_poses_reach_is_in_collision_with_the_pairs_named(tmp_path) -> None:
    result = runner.invoke(app, ["ik", "--target", "0", "0", "0.05", "--json"])
    assert result.exit_code == 1, result.output
    answer = json.loads(result.output)
    assert answer["verdict"] == "in_collision" and not answer["reached"]
    assert answer["message"].startswith("in collision: every pose found that reaches the target collides")
    robot = Robot.load("amiri_5dof")
    q = np.array(list(answer["q"].values()))
    np.testing.assert_allclose(site(robot, q), [0.0, 0.0, 0.05], atol=1e-8)  # the pose reaches the target ...
    pairs = [(c["geom1"], c["geom2"]) for c in answer["contacts"]]
    assert ("link1_column", "link5_jaw_b") in pairs  # ... inside the column, as MuJoCo finds it
    assert sorted(pairs) == sorted(set(mujoco_penetrations(robot, q)))
    free = np.array(list(answer["closest_q"].values()))  # and the closest collision-free point, with its pose
    assert mujoco_penetrations(robot, free) == []
    np.testing.assert_allclose(site(robot, free), answer["closest_point"], atol=1e-12)
    assert answer["closest_distance_m"] == pytest.approx(np.linalg.norm(site(robot, free) - [0, 0, 0.05]))
    table = runner.invoke(app, ["ik", "--target", "0", "0", "0.05"])
    assert table.exit_code == 1 and "in collision" in table.output and "reached:" not in table.output


def test_where_a_free_pose_exists_the_answer_is_free(solver: IkSolver) -> None:
    robot = solver.robot
    through = solver.full(THROUGH_COLUMN)
    np.testing.assert_allclose(site(robot, through), BEHIND, atol=1e-4)  # a colliding pose reaches the target
    assert mujoco_penetrations(robot, through)
    for method in ("gso", "dls"):
        # dls's first descent starts at the colliding pose itself (near=): it reaches, collides, and restarts
        r = solver.solve(BEHIND, method=method, near=through)
        assert r.verdict == "reached", r.message
        assert np.linalg.norm(site(robot, r.q) - BEHIND) <= 1e-9
        assert mujoco_penetrations(robot, r.q) == []


def test_the_optimisers_objective_adds_the_penetration(solver: IkSolver) -> None:
    distance = solver.kinematics.distance_function(BEHIND)
    objective = penalised(distance, solver.collisions)
    free = solver.solve(BEHIND, method="dls").q[solver.free]
    Q = np.stack([THROUGH_COLUMN, free, solver.lower])
    plain, with_penalty = distance(Q), objective(Q)
    assert with_penalty[0] == pytest.approx(plain[0] + PENALTY_WEIGHT * solver.collisions.depth(THROUGH_COLUMN))
    assert with_penalty[0] > 0.1  # about 0.8 m of penalty for 8 cm of penetration
    assert with_penalty[1] == plain[1] and with_penalty[2] == plain[2]  # free, and far: unchanged


def test_near_prefers_the_arm_in_front_of_a_target_in_front_of_it() -> None:
    # without a preference gso answers with the base turned to -146 deg, folded over
    near = runner.invoke(app, ["ik", "--target", "0.15", "0.10", "0.30", "--json"])
    plain = runner.invoke(app, ["ik", "--target", "0.15", "0.10", "0.30", "--near", "none", "--json"])
    assert near.exit_code == plain.exit_code == 0
    a, b = json.loads(near.output), json.loads(plain.output)
    assert a["q"]["joint1"] == pytest.approx(np.arctan2(0.10, 0.15), abs=1e-6)  # facing the target
    assert a["near_distance_rad"] < 2.6 and b["near_distance_rad"] is None
    assert abs(b["q"]["joint1"]) > 2.0
    home = runner.invoke(app, ["ik", "--target", "0.15", "0.10", "0.30", "--near", "0,0,0,0,0", "--json"])
    assert json.loads(home.output)["q"] == a["q"]  # home is q = 0
    bad = runner.invoke(app, ["ik", "--target", "0.15", "0.10", "0.30", "--near", "0,1"])
    assert bad.exit_code == 2 and "--near '0,1': expected 5 angles" in bad.output


def test_the_in_collision_answer_does_not_hang_on_the_last_bits(monkeypatch: pytest.MonkeyPatch) -> None:
    """On the column's axis every yaw is as good: which pose and which closest point come back must not flip when
    the target and the preferred pose move by 1e-12, nor with numpy's linear solver in place of MuJoCo's."""
    from robotctl.ik import dls as dls_module

    solver = IkSolver(Robot.load("amiri_5dof"))
    home, target = solver.robot.keyframe("home"), np.array([0.0, 0.0, 0.05])
    rng = np.random.default_rng(3)
    answers = [solver.solve(target, near=home)]
    for _ in range(2):
        answers.append(
            solver.solve(target + 1e-12 * rng.standard_normal(3), near=home + 1e-12 * rng.standard_normal(5))
        )
    monkeypatch.setattr(dls_module, "solve_damped", lambda A, e: np.linalg.solve(A, e))
    answers.append(solver.solve(target, near=home))
    first = answers[0]
    assert first.verdict == "in_collision" and first.closest_q is not None
    for other in answers[1:]:
        assert other.verdict == "in_collision"
        assert np.linalg.norm(other.q - first.q) < 1e-6 and np.linalg.norm(other.closest_q - first.closest_q) < 1e-6
