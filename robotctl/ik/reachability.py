"""Reachability: the search that keeps what it finds, the closest reachable points, and the verdict of a solve.

- ``reached``: some stage of the solve (the method's runs, the rescue, the search below) found a
  collision-free pose within ``tol``; the answer is that pose.
- ``unreachable``: the target is farther from the reach centre than the reach (the arm's link
  lengths summed, :func:`robotctl.kinematics.reach_sphere`) by more than ``tol``; said at once,
  with the closest point a quick multi-start search (:data:`UNREACHABLE_RESTARTS`) finds.
- ``in_collision``: every pose found that reaches the target collides; the answer is the least
  penetrating of them, and the closest collision-free point found is given beside it
  (:func:`closest_free_point`).
- ``limits``: inside the reach sphere, and neither the method nor the search (:func:`search`)
  gets within ``tol``: the joint limits (or the held joints) forbid the target; the closest point
  found is the answer (a numerical search, not a proof).
- ``not_converged``: above ``tol`` when the search is skipped (``diagnose=False``: statistics runs,
  where the method's own figures count).

Every pose a result returns is collision-checked: its contacts (bodies, geoms, depths) are in the
result. Closest points are collision-free where any start found a free one. Where several
candidates are equally close (within :data:`CLOSE_MARGIN`, :data:`FREE_MARGIN`), the choice between
them does not hang on rounding (:mod:`robotctl.ik.choice`).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any, Protocol

import numpy as np

from robotctl.ik.choice import first_nearest
from robotctl.ik.collision import CollisionFree, describe_contacts
from robotctl.ik.dls import DampedLeastSquares
from robotctl.ik.result import IN_COLLISION, LIMITS, NOT_CONVERGED, REACHED, UNREACHABLE, IkResult, format_point
from robotctl.seeds import generator


class Reach(Protocol):
    """What the verdicts need of a solver (:class:`robotctl.ik.solver.IkSolver` is one)."""

    reach: float  # m, radius of the reach sphere
    centre: np.ndarray  # (3,) m, world frame
    fixed: dict[str, float]  # held joints, rad
    dls: DampedLeastSquares

    def position(self, q_free: np.ndarray) -> np.ndarray:
        """End-effector position (m) of free-joint vector(s)."""

    def full(self, q_free: np.ndarray) -> np.ndarray:
        """Every controlled joint, the held ones included."""

    def residual(self, q_free: np.ndarray, target: np.ndarray) -> float:
        """The residual of a free-joint vector (m; with a goal orientation, m and rad together)."""


UNREACHABLE_RESTARTS = 4
"""Random starts of the closest-point search for a target beyond the reach."""

DIAGNOSE_RESTARTS = 24
"""Random starts of the search that keeps what it finds (:func:`search`) after a method fell short."""

FREE_STARTS = 8
"""Random collision-free starts of the closest collision-free point's search (:func:`closest_free_point`)."""

FREE_DRAWS = 200
"""Random poses drawn at most to find :data:`FREE_STARTS` collision-free ones."""

CLOSE_MARGIN = 1e-6
"""m: closest points whose distances to the target differ by less are equally close (the choice between them
goes to the one nearest the preferred pose, :func:`robotctl.ik.choice.first_nearest`)."""

FREE_MARGIN = 1e-4
"""m: the same for closest collision-free points, which end where an obstacle stops a descent (to about 1e-5 m)."""

CLOSEST_STEPS, CLOSEST_STALL = 300, 12
"""Steps at most, and rejected steps in a row that end it, of each descent of a closest-point search."""


def closest_point(
    dls: DampedLeastSquares,
    target: np.ndarray,
    *,
    rng: np.random.Generator,
    restarts: int,
    start: np.ndarray | None,
    tol: float = 0.0,
    accept: CollisionFree | None = None,
    near: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """Closest reachable point: bounded damped least squares from several starts, best of all.

    Starts: ``start`` (if given), the box centre, then ``restarts`` random points (drawn in that
    order); :data:`CLOSEST_STEPS` steps each at most. Stops as soon as a start gets within ``tol``
    (m) of the target at a pose ``accept`` accepts (:meth:`DampedLeastSquares.best_descent`); with
    ``accept``, collision-free endpoints come before colliding ones. Of endpoints within
    :data:`CLOSE_MARGIN` of the closest, the one nearest ``near`` (m,; None: the first found).
    Returns (q_free (m,), its distance to the target in m).
    """

    def starts() -> Iterator[np.ndarray]:
        if start is not None:
            yield start
        yield dls.centre()
        for _ in range(restarts):
            yield dls.random_start(rng)

    q, r, _ = dls.best_descent(
        target, starts(), tol=tol, steps=CLOSEST_STEPS, mu=1e-4, stall=CLOSEST_STALL, accept=accept,
        margin=CLOSE_MARGIN, near=near,
    )  # fmt: skip
    return q, r


def closest_free_point(
    dls: DampedLeastSquares,
    target: np.ndarray,
    guard: CollisionFree,
    *,
    rng: np.random.Generator,
    near: np.ndarray | None,
) -> tuple[np.ndarray, float] | None:
    """The closest collision-free point found: descents that never step into a collision.

    From :data:`FREE_STARTS` random collision-free poses (drawn from ``rng``, at most
    :data:`FREE_DRAWS` draws), each descent rejects a step to a colliding pose
    (``admissible``), so it ends where the target's side of the obstacle stops it. Of the ends
    within :data:`FREE_MARGIN` of the closest, the one nearest ``near`` (m,; None: the first).
    Returns (q_free, distance in m), or None when no free start was drawn.
    """
    free = []
    for _ in range(FREE_DRAWS):
        q = dls.random_start(rng)
        if guard.free(q):
            free.append(q)
            if len(free) == FREE_STARTS:
                break
    ends = []
    for q0 in free:
        q, r, _ = dls.descend(q0, target, steps=CLOSEST_STEPS, tol=0.0, mu=1e-4, stall=CLOSEST_STALL,
                              admissible=guard.free)  # fmt: skip
        ends.append((q, r))
    if not ends:
        return None
    closest = min(r for _, r in ends)
    q = first_nearest([q for q, r in ends if r <= closest + FREE_MARGIN], near)
    return q, float(np.linalg.norm(dls.site(q) - target))


def search(
    solver: Reach, target: np.ndarray, q_free: np.ndarray, *, seed: int, tol: float, guard: CollisionFree,
    near: np.ndarray | None,
) -> tuple[np.ndarray, float]:  # fmt: skip
    """The search that keeps what it finds, after a method ended above ``tol`` or in collision: the
    closest-point search from ``q_free`` (the method's best), the box centre and
    :data:`DIAGNOSE_RESTARTS` seeded random points, restarting on collision. Returns (q_free, residual m)."""
    return closest_point(
        solver.dls, target, rng=generator(seed), restarts=DIAGNOSE_RESTARTS, start=q_free, tol=tol, accept=guard,
        near=near,
    )  # fmt: skip


def beyond_reach(solver: Reach, distance: float, tol: float) -> bool:
    """True when a target ``distance`` m from the reach centre lies beyond the reach by more than ``tol`` m."""
    return distance - solver.reach > tol


def _location(solver: Reach, target: np.ndarray, distance: float) -> str:
    return f"{format_point(target)} is {distance:.6g} m from the reach centre {format_point(solver.centre)}"


def pose_fields(
    solver: Reach, guard: CollisionFree, q_free: np.ndarray, target: np.ndarray, near: np.ndarray | None
) -> dict[str, Any]:
    """A result's fields of the pose ``q_free`` (m,): every joint, the end effector's position, the residual,
    the contacts at the pose, its distance from the preferred pose ``near`` (rad, if any) and, with a goal
    orientation, the angle error (rad)."""
    fields = {
        "q": solver.full(q_free),
        "position": solver.position(q_free),
        "residual": solver.residual(q_free, target),
        "contacts": guard.collisions.contacts(q_free),
    }
    if near is not None:
        fields["near_distance"] = float(np.linalg.norm(q_free - near))
    goal = solver.dls.orientation
    if goal is not None:
        fields["orientation"] = goal.copy()
        fields["orientation_error"] = float(np.linalg.norm(solver.dls.error(q_free, target)[3:]))
    return fields


def _free_or_closest_free(
    solver: Reach, target: np.ndarray, q: np.ndarray, r: float, guard: CollisionFree, *, seed: int,
    near: np.ndarray | None,
) -> tuple[np.ndarray, float]:  # fmt: skip
    """``(q, r)`` when the pose is collision-free, else the closest collision-free point found (if any)."""
    if guard.free(q):
        return q, r
    found = closest_free_point(solver.dls, target, guard, rng=generator(seed), near=near)
    return (q, r) if found is None else found


def unreachable(
    solver: Reach, target: np.ndarray, base: dict[str, Any], *, seed: int, guard: CollisionFree,
    near: np.ndarray | None,
) -> IkResult:  # fmt: skip
    """The result for a target beyond the reach: the closest (collision-free) point found, no run of the method.

    ``base`` holds the fields every result of this solve shares (target, method, seed, tol,
    distance, ...); ``time_s`` is the search's.
    """
    t0 = time.perf_counter()
    q, r = closest_point(
        solver.dls, target, rng=generator(seed), restarts=UNREACHABLE_RESTARTS, start=None, accept=guard, near=near
    )
    q, r = _free_or_closest_free(solver, target, q, r, guard, seed=seed, near=near)
    elapsed = time.perf_counter() - t0
    pose = pose_fields(solver, guard, q, target, near)
    p = pose["position"]
    message = (
        f"unreachable: {_location(solver, target, base['distance'])}, beyond the arm's reach of "
        f"{solver.reach:.6g} m; closest point found {format_point(p)}, {r:.3g} m away{_collides(pose)}"
    )
    return IkResult(
        **base, **pose, time_s=elapsed, nfev=0, iterations=0, attempts=0, verdict=UNREACHABLE, message=message,
        closest=p, closest_distance=r,
    )  # fmt: skip


def _collides(pose: dict[str, Any]) -> str:
    """``; that pose collides: a - b (3 mm)`` for a returned pose with contacts, else nothing."""
    contacts = pose["contacts"]
    return f"; that pose collides: {describe_contacts(contacts)}" if contacts else ""


def judge(
    solver: Reach,
    target: np.ndarray,
    q_free: np.ndarray,
    common: dict[str, Any],
    *,
    tol: float,
    diagnose: bool,
    seed: int,
    label: str,
    guard: CollisionFree,
    collided: bool,
    searched: tuple[np.ndarray, float] | None,
    near: np.ndarray | None,
) -> IkResult:
    """The verdict of a solve whose answer is ``q_free`` (m,); ``common`` holds the result's fields.

    ``label`` names the method in messages (``"gso + refine"``). ``collided``: the answer reaches
    the target, but in collision. ``guard`` is the solve's collision check (its ``hit``: the least
    penetrating pose some stage reached the target with). ``searched``: what :func:`search` found
    (q_free, residual), when the solve ran it. ``near``: the preferred pose, for ties.
    """
    r = common["residual"]
    pose = pose_fields(solver, guard, q_free, target, near)
    if r <= tol and not collided:
        how = common.get("found_by")
        found = f" (found by {how})" if how and how != label else ""
        message = f"reached: residual {r:.3g} m <= tol {tol:.3g} m{found}"
        return IkResult(**{**common, **pose}, verdict=REACHED, message=message)
    if guard.hits:
        closest = None
        if diagnose:
            closest = closest_free_point(solver.dls, target, guard, rng=generator(seed), near=near)
        hit = pose_fields(solver, guard, guard.least_penetrating(near), target, near)
        return _in_collision(solver, guard, {**common, **hit}, closest=closest)
    if not diagnose or searched is None:
        message = f"not reached: {label} residual {r:.3g} m > tol {tol:.3g} m{_collides(pose)}"
        return IkResult(**{**common, **pose}, verdict=NOT_CONVERGED, message=message)
    qc, rc = searched
    if (not guard.free(qc), rc) < (not guard.free(q_free), r):  # the search found a closer point: it is the answer
        q_free, r = qc, rc
    q_free, r = _free_or_closest_free(solver, target, q_free, r, guard, seed=seed, near=near)
    pose = pose_fields(solver, guard, q_free, target, near)
    pc = pose["position"]
    held = f" with {', '.join(f'{k} = {v:g}' for k, v in solver.fixed.items())} held" if solver.fixed else ""
    message = (
        f"not reachable within the joint limits{held}: {_location(solver, target, common['distance'])}, "
        f"inside the reach of {solver.reach:.6g} m, but the closest reachable point found is "
        f"{format_point(pc)}, {pose['residual']:.3g} m away{_collides(pose)}"
    )
    return IkResult(
        **{**common, **pose}, verdict=LIMITS, message=message, closest=pc, closest_distance=pose["residual"]
    )


def _in_collision(
    solver: Reach, guard: CollisionFree, common: dict[str, Any], *, closest: tuple[np.ndarray, float] | None
) -> IkResult:
    """The ``in_collision`` result: ``common`` holds the least penetrating pose that reaches the target (its
    contacts named); ``closest``: the closest collision-free pose found and its distance (m), if searched."""
    where = ""
    if closest is not None:
        point = solver.position(closest[0])
        where = f"; the closest collision-free point found is {format_point(point)}, {closest[1]:.3g} m away"
    message = (
        "in collision: every pose found that reaches the target collides; the least penetrating: "
        f"{describe_contacts(common['contacts'])}{where}"
    )
    return IkResult(
        **common,
        verdict=IN_COLLISION,
        message=message,
        closest=None if closest is None else solver.position(closest[0]),
        closest_distance=None if closest is None else closest[1],
        closest_q=None if closest is None else solver.full(closest[0]),
    )
