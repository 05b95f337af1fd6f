"""The preferred pose of a solve (``near=``, ``robotctl ik --near``): among the solutions, one near it.

An arm with more joints than the target has coordinates reaches most targets in many poses; the
optimisers land on any of them (for a target in front of the 5-DOF arm, sometimes with the base
turned round and the arm folded over the top). :func:`nearest` picks, among collision-free poses
that reach the target, one near a given pose (the ``home`` keyframe by default, the previous
waypoint in an ``ik_waypoints`` task).

The search looks among the solution families it finds: descents from the preferred pose, and
from :data:`NEAR_RESTARTS` seeded restart points spread over the box (each the nearest to the
target of 32 random points), find solutions in several families (the base turned one way or the
other, the elbow up or down); each is slid along its family towards the preferred pose (steps in
the null space of the site Jacobian: for a redundant arm, and for position targets on any arm with
more than three joints, a solution is a point of a continuum), and the nearest wins.

The choice must not hang on the last bits of a linear solve. The preferred pose is often a
singular one (the home pose of an arm standing straight up): there the distance to a target has a
saddle, and a descent started exactly on it bends the arm whichever way rounding points. So the
descents start at the preferred pose or, where its site Jacobian has lost a direction, at fixed
nudges of it, both ways along each joint (:data:`NEAR_NUDGE`); of the slid solutions whose
distances agree within :data:`~robotctl.ik.choice.SAME_DISTANCE` the first found wins (the order of
the starts is fixed, the method's own answer comes last). Guaranteed: the answer reaches the
target within ``tol``, is collision-free, and is the nearest of the candidates found this way; not
guaranteed: the nearest solution of all (a family no start leads to is not seen).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from robotctl.errors import SpecError
from robotctl.ik import DEFAULT_NEAR
from robotctl.ik.choice import first_nearest, norm
from robotctl.ik.collision import CollisionFree
from robotctl.ik.dls import DampedLeastSquares
from robotctl.ik.options import SET3
from robotctl.seeds import generator

if TYPE_CHECKING:
    from robotctl.robot import Robot

NEAR_DAMPING = (1e-2, 1e-4)
"""Initial damping (m^2) of the descents from each start (a stretched arm needs the larger one)."""

NEAR_RESTARTS = 16
"""Descents from restart points (:meth:`DampedLeastSquares.restart_start`), after those from the preferred pose."""

NEAR_NUDGE = 0.05
"""rad (m for a slide): the offset of the starts from a singular preferred pose, each way along each joint."""

SINGULAR_RTOL = 1e-6
"""A direction of the site Jacobian whose singular value is below this fraction of the largest is lost
(a descent's bend along it would be decided by rounding, or by a perturbation of 1e-12)."""

NEAR_STEPS = 50
"""Null-space steps towards the preferred pose at most, per candidate."""

SLIDE_HALVINGS = 6
"""A slide's steps turned down (farther, off the target, colliding) at most, each halving the next step."""

SLIDE_RESOLUTION = 1e-10
"""rad: a null-space step shorter than this ends the slide (the candidate is where its family comes nearest)."""

COARSE_RESOLUTION, COARSE_MARGIN = 1e-3, 1e-2
"""rad: every candidate is first slid to this resolution; only those within the margin of the nearest,
and not within the margin of one kept before them, are slid on to :data:`SLIDE_RESOLUTION`."""

RANK_RTOL = 1e-8
"""Singular values of the site Jacobian below this fraction of the largest count as zero (the null space's)."""


def nearest(
    dls: DampedLeastSquares,
    q: np.ndarray,
    target: np.ndarray,
    near: np.ndarray,
    *,
    tol: float,
    guard: CollisionFree,
    seed: int = 0,
) -> np.ndarray:
    """Among collision-free solutions within ``tol`` of ``target``, one near the preferred pose ``near`` (m,).

    Candidates: damped least-squares descents (damping :data:`NEAR_DAMPING`) from ``near`` or
    from its nudges (:func:`starts`), descents from :data:`NEAR_RESTARTS` restart points (drawn
    from ``seed``), then ``q`` (m,, a solution already); each is slid towards ``near`` along its
    family (:func:`slide`, coarse first: :data:`COARSE_RESOLUTION`). The nearest wins; of
    candidates within :data:`~robotctl.ik.choice.SAME_DISTANCE` of the nearest distance, the first.
    Distances are Euclidean over the free joints, rad.
    """
    found = []
    steps = SET3["dls"].steps
    for start in starts(dls, near):
        for mu in NEAR_DAMPING:
            q2, r2, _ = dls.descend(start, target, steps=steps, tol=tol, mu=mu)
            if r2 <= tol and guard.free(q2):
                found.append(q2)
    rng = generator(seed)
    for _ in range(NEAR_RESTARTS):
        q2, r2, _ = dls.descend(dls.restart_start(rng, target), target, steps=steps, tol=tol, mu=NEAR_DAMPING[-1])
        if r2 <= tol and guard.free(q2):
            found.append(q2)
    found.append(q)
    coarse: list[np.ndarray] = []
    for k, c in enumerate(found):  # a candidate beside an earlier one, or beside where one slid to, slides there too
        if all(norm(c - e) > COARSE_RESOLUTION for e in found[:k]) and all(norm(c - e) > COARSE_MARGIN for e in coarse):
            slid = slide(dls, c, target, near, tol=tol, guard=guard, resolution=COARSE_RESOLUTION, joins=coarse)
            if slid is not None:
                coarse.append(slid)
    distances = [norm(c - near) for c in coarse]
    kept: list[np.ndarray] = []
    for c, d in zip(coarse, distances, strict=True):
        if d <= min(distances) + COARSE_MARGIN and all(norm(c - k) > COARSE_MARGIN for k in kept):
            kept.append(c)
    fine = [slide(dls, c, target, near, tol=tol, guard=guard, resolution=SLIDE_RESOLUTION) for c in kept]
    return first_nearest(fine, near)


def starts(dls: DampedLeastSquares, near: np.ndarray) -> list[np.ndarray]:
    """The descents' starts, (m,) each, in a fixed order: ``near`` itself where its site Jacobian has
    every direction; where it has lost one (:data:`SINGULAR_RTOL`), ``near`` -+ :data:`NEAR_NUDGE`
    along each joint in turn (clipped into the box) instead, not ``near``, whose descent rounding
    would steer. (Along the joints, not along the lost directions: when several are lost, the
    singular vectors spanning them are themselves decided by rounding.)"""
    dls.site(near)
    s = np.linalg.svd(dls.jacobian(), compute_uv=False)
    if s.size and s[-1] >= SINGULAR_RTOL * s[0]:
        return [near]
    out = []
    for j in range(near.size):
        for sign in (-1.0, 1.0):
            nudged = near.copy()
            nudged[j] += sign * NEAR_NUDGE
            out.append(np.minimum(np.maximum(nudged, dls.lower), dls.upper))
    return out


def slide(
    dls: DampedLeastSquares,
    q: np.ndarray,
    target: np.ndarray,
    near: np.ndarray,
    *,
    tol: float,
    guard: CollisionFree,
    resolution: float,
    joins: Sequence[np.ndarray] = (),
) -> np.ndarray | None:
    """The solution ``q`` (m,) slid along its family towards ``near``: steps in the null space of the
    site Jacobian (joints at a limit that the step would push out of the box held), each put back on
    the target by a short descent and kept only while it comes no farther (1e-12 rad), stays within
    ``tol`` and collision-free; a step turned down is halved (:data:`SLIDE_HALVINGS` times at most),
    one kept lets the next grow back. Until a step is shorter than ``resolution`` (rad;
    :data:`NEAR_STEPS` at most). None when the slide comes within :data:`COARSE_MARGIN` of one of
    ``joins`` (candidates slid before it): it has joined that one's family."""
    best, best_d = q, norm(q - near)
    scale, halvings = 1.0, 0
    for _ in range(NEAR_STEPS):
        if any(norm(best - j) <= COARSE_MARGIN for j in joins):
            return None
        dls.site(best)
        step = null_step(dls.jacobian(), near - best, best, dls.lower, dls.upper)
        if norm(step) < resolution:
            break
        # back on the target to rounding (tol 0), so that where the slide ends does not depend on tol
        q2, r2, _ = dls.descend(best + scale * step, target, steps=10, tol=0.0, mu=1e-6, stall=2)
        d2 = norm(q2 - near)
        if r2 <= tol and d2 <= best_d + 1e-12 and guard.free(q2):
            best, best_d, scale = q2, d2, min(1.0, 2.0 * scale)
            continue
        halvings += 1
        if halvings > SLIDE_HALVINGS:
            break
        scale *= 0.5
    return best


def null_step(J: np.ndarray, pull: np.ndarray, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(m,) the part of ``pull`` that keeps the site where it is (the null space of ``J``, (k, m)), with the
    joints at a limit of the box that it would push outward held (solved again without them)."""
    free = np.ones(q.size, dtype=bool)
    while True:
        step = np.zeros_like(q)
        step[free] = pull[free] - row_space_part(J[:, free], pull[free])
        pushing = free & (((q <= lower) & (step < 0)) | ((q >= upper) & (step > 0)))
        if not pushing.any():
            return step
        free &= ~pushing
        if not free.any():
            return np.zeros_like(q)


def row_space_part(J: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The projection of ``v`` (m,) onto the row space of ``J`` (k, m): the joint motion that moves the
    site. Directions with a singular value below :data:`RANK_RTOL` of the largest count as null."""
    _, s, vt = np.linalg.svd(J, full_matrices=False)
    rows = vt[s > RANK_RTOL * s[0]] if s.size and s[0] > 0 else vt[:0]
    return rows.T @ (rows @ v)


class NearError(SpecError):
    """The preferred pose cannot be had: ``problem`` says why (an unknown keyframe, angles of the wrong count)."""

    def __init__(self, problem: str) -> None:
        self.problem = problem
        super().__init__(f"near: {problem}")


def preferred_pose(near: str | Sequence[float] | np.ndarray | None, robot: Robot) -> np.ndarray | None:
    """The pose ``near`` names for ``robot``, rad ``(n,)``: a keyframe's name (:data:`DEFAULT_NEAR` is the
    ``home`` keyframe, else zero), one angle per controlled joint, or None / ``"none"``: no preference (None).

    A keyframe the model lacks, or angles of the wrong count, is a :class:`NearError`.
    """
    from robotctl.errors import RobotctlError

    if near is None or (isinstance(near, str) and near.strip().lower() == "none"):
        return None
    if isinstance(near, str):
        name = near.strip()
        if name == DEFAULT_NEAR and DEFAULT_NEAR not in robot.keyframe_names:
            return np.zeros(robot.n_joints)
        try:
            return robot.keyframe(name)
        except RobotctlError as exc:
            raise NearError(str(exc)) from None
    pose = np.asarray(near, dtype=float).reshape(-1)
    if pose.size != robot.n_joints:
        raise NearError(f"expected {robot.n_joints} angles (rad: {', '.join(robot.joint_names)}), got {pose.size}")
    if not np.isfinite(pose).all():
        raise NearError(f"expected finite angles (rad), got {pose.tolist()}")
    return pose
