"""Tests of robotctl.ik.dls (damped least squares on mj_jacSite) and robotctl.ik.reachability."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robotctl.ik import DlsOptions, IkSolver
from robotctl.ik.reachability import DIAGNOSE_RESTARTS, beyond_reach, closest_point
from robotctl.robot import Robot

from .conftest import TABLE5


@pytest.fixture(scope="module")
def solver() -> IkSolver:
    return IkSolver(Robot.load("amiri_5dof"))


def test_site_is_the_batched_forward_kinematics(solver: IkSolver) -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = solver.dls.random_start(rng)
        np.testing.assert_allclose(solver.dls.site(q), solver.position(q), atol=1e-15)


def test_jacobian_matches_finite_differences(solver: IkSolver) -> None:
    dls, rng, h = solver.dls, np.random.default_rng(1), 1e-6
    for _ in range(10):
        q = dls.random_start(rng)
        dls.site(q)
        J = dls.jacobian()
        assert J.shape == (3, solver.n_free)
        fd = np.column_stack([(dls.site(q + h * e) - dls.site(q - h * e)) / (2 * h) for e in np.eye(solver.n_free)])
        np.testing.assert_allclose(J, fd, atol=1e-8)


def test_a_step_never_pushes_a_joint_out_of_the_box(solver: IkSolver) -> None:
    dls = solver.dls
    q = dls.lower.copy()  # every joint at its lower limit
    target = solver.position(dls.centre())
    dls.site(q)
    dq = dls.step(dls.jacobian(), target - dls.site(q), q, 1e-4)
    assert (dq >= 0).all()  # a joint at its lower limit is frozen rather than pushed below it
    assert np.abs(dq).max() <= 1.0  # steps longer than 1 rad are scaled down


def test_descend_reaches_a_reachable_target_and_counts_its_steps(solver: IkSolver) -> None:
    dls = solver.dls
    target = solver.position(np.array([0.3, 0.8, -0.4, 0.5]))
    calls0 = dls.fk_calls
    q, r, taken = dls.descend(dls.centre(), target, steps=100, tol=1e-12, mu=1e-4)
    assert r <= 1e-12 and 0 < taken < 100
    assert ((q >= dls.lower) & (q <= dls.upper)).all()
    assert dls.fk_calls - calls0 >= taken + 1  # one evaluation per step and the start
    assert np.linalg.norm(solver.position(q) - target) == pytest.approx(r, abs=1e-15)
    _, _, none = dls.descend(dls.centre(), target, steps=0, tol=0.0, mu=1e-4)
    assert none == 0


def test_solve_keeps_to_the_step_budget(solver: IkSolver) -> None:
    rng = np.random.default_rng(0)
    for budget in (0, 5, 70):
        options = DlsOptions(restarts=3, iterations=budget)
        _, _, total = solver.dls.solve(np.array(TABLE5["A"]), rng=rng, tol=0.0, options=options)
        assert total <= budget
    q, r, _ = solver.dls.solve(np.array(TABLE5["G"]), rng=rng, tol=1e-9, options=DlsOptions())
    assert r <= 1e-9


def test_refine_polishes_to_rounding(solver: IkSolver) -> None:
    target = np.array(TABLE5["B"])
    rough = solver.solve(target, method="gso", tol=1e-4, attempts=1, options={"iterations": 60})
    q, r = solver.refine(rough.q[solver.free], target)
    assert r < min(rough.residual, 1e-12)


def test_the_closest_point_to_a_target_beyond_reach_is_the_stretched_arm(solver: IkSolver) -> None:
    target = np.array([2.0, 0.0, 0.3])
    distance = float(np.linalg.norm(target - solver.centre))
    assert beyond_reach(solver, distance, 1e-9) and not beyond_reach(solver, solver.reach, 1e-9)
    q, r = closest_point(solver.dls, target, rng=np.random.default_rng(0), restarts=4, start=None)
    np.testing.assert_allclose(solver.position(q), [0.52, 0.0, 0.3], atol=1e-6)
    assert r == pytest.approx(distance - solver.reach, abs=1e-6)


def test_the_closest_point_search_stops_at_tol(solver: IkSolver) -> None:
    target = np.array(TABLE5["C"])
    calls0 = solver.fk_calls
    q, r = closest_point(solver.dls, target, rng=np.random.default_rng(0), restarts=24, start=None, tol=1e-9)
    assert r <= 1e-9
    assert solver.fk_calls - calls0 < 300  # the first start that got there ended the search
    # behind the yaw axis, below the shoulder: the limits forbid it (see test_ik); the verdict's search
    # (DIAGNOSE_RESTARTS starts) finds the closest point, at the yaw limit
    behind = np.array([-0.2, 0.0, 0.1])
    _, r = closest_point(solver.dls, behind, rng=np.random.default_rng(0), restarts=DIAGNOSE_RESTARTS, start=None)
    assert r == pytest.approx(0.2 * math.sin(math.pi - 3.02), abs=1e-6)
