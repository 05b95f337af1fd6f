"""The ``--near`` choice does not hang on the last bits: perturbed inputs, another linear solver, the
example answered with the arm in front of the target."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from robotctl.cli import app
from robotctl.ik import IkSolver
from robotctl.ik import dls as dls_module
from robotctl.ik.collision import CollisionFree
from robotctl.ik.near import nearest
from robotctl.robot import Robot

from .conftest import ROOT

runner = CliRunner()

SAME_FAMILY = 1e-6
"""rad: two answers this close in joint space are the same solution."""


def reachable_free_targets(solver: IkSolver, count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """``count`` (pose, target) pairs: random collision-free poses in the box and where they put the site."""
    rng = np.random.default_rng(seed)
    guard = CollisionFree(solver.collisions)
    pairs = []
    while len(pairs) < count:
        q = solver.lower + (solver.upper - solver.lower) * rng.random(solver.n_free)
        if guard(q):
            pairs.append((q, solver.position(q)))
    return pairs


SERVO = str(ROOT / "mjcf" / "servo_arm_6dof" / "scene.xml")


@pytest.mark.parametrize(
    ("model", "count"),
    [
        ("amiri_5dof", 80),
        (SERVO, 20),
        pytest.param("amiri_5dof", 200, marks=pytest.mark.slow),  # the whole set, in CI (.ci/run, step 3)
        pytest.param(SERVO, 50, marks=pytest.mark.slow),
    ],
)
def test_the_near_choice_is_the_same_solution_when_its_inputs_move_by_1e_12(model: str, count: int) -> None:
    solver = IkSolver(Robot.load(model, actuators="torque"))
    home = np.clip(np.zeros(solver.n_free), solver.lower, solver.upper)  # straight up: a singular pose
    rng = np.random.default_rng(1)
    moved = []
    for q, target in reachable_free_targets(solver, count, seed=0):
        guard = CollisionFree(solver.collisions)
        a = nearest(solver.dls, q, target, home, tol=1e-9, guard=guard)
        dq, dt, dn = (1e-12 * rng.standard_normal(size) for size in (q.size, 3, home.size))
        b = nearest(solver.dls, q + dq, target + dt, home + dn, tol=1e-9, guard=guard)
        assert np.linalg.norm(solver.position(a) - target) <= 1e-9 and guard(a)
        if np.linalg.norm(a - b) >= SAME_FAMILY:
            moved.append((target.tolist(), float(np.linalg.norm(a - home)), float(np.linalg.norm(b - home))))
    assert moved == []


def test_the_example_faces_the_target_with_numpys_solve_as_with_mujocos(monkeypatch: pytest.MonkeyPatch) -> None:
    args = ["ik", "--target", "0.15", "0.10", "0.30", "--json"]
    with_mujoco = json.loads(runner.invoke(app, args).output)
    monkeypatch.setattr(dls_module, "solve_damped", lambda A, e: np.linalg.solve(A, e))
    with_numpy = json.loads(runner.invoke(app, args).output)
    for answer in (with_mujoco, with_numpy):
        assert answer["verdict"] == "reached"
        assert math.degrees(answer["q"]["joint1"]) == pytest.approx(33.69, abs=0.01)  # facing the target
        assert answer["near_distance_rad"] == pytest.approx(2.494, abs=1e-3)
    a, b = (np.array([answer["q"][j] for j in sorted(answer["q"])]) for answer in (with_mujoco, with_numpy))
    assert np.linalg.norm(a - b) < SAME_FAMILY
