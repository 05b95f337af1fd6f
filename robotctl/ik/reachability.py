"""Reachability: the closest reachable point to a target, and the verdict of a solve.

- ``unreachable``: the target is farther from the reach centre than the reach (the arm's link
  lengths summed, :func:`robotctl.kinematics.reach_sphere`) by more than ``tol``; said at once,
  with the closest point a quick multi-start search (:data:`UNREACHABLE_RESTARTS`) finds.
- ``reached``: the method's best residual is <= ``tol``.
- ``not_converged``: above ``tol``, but a multi-start bounded damped least-squares search
  (:data:`DIAGNOSE_RESTARTS`, from the method's answer, the box centre and seeded random points)
  gets within ``tol``: the method, not the arm, fell short. Also the verdict of any result above
  ``tol`` when the search is skipped (``diagnose=False``).
- ``limits``: inside the reach sphere, and the search does no better than ``tol`` either: the
  joint limits (or the held joints) forbid the target; the closest point found is reported
  (a numerical search, not a proof).
"""

from __future__ import annotations

import math
import time
from typing import Any, Protocol

import numpy as np

from robotctl.errors import RobotctlError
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
"""Random starts of the search that tells ``limits`` from ``not_converged``."""


def closest_point(
    dls: DampedLeastSquares,
    target: np.ndarray,
    *,
    rng: np.random.Generator,
    restarts: int,
    start: np.ndarray | None,
    tol: float = 0.0,
    accept: CollisionFree | None = None,
) -> tuple[np.ndarray, float]:
    """Closest reachable point: bounded damped least squares from several starts, best of all.

    Starts: ``start`` (if given), the box centre, then ``restarts`` random points (drawn first,
    in that order); 300 steps each at most. Stops as soon as a start gets within ``tol`` (m) of
    the target at a pose ``accept`` accepts: with ``accept``, a start that ends in collision is a
    failed start, whether it reached the target or not (the answer is collision-free unless every
    start ended in collision). Returns (q_free (m,), its distance to the target in m).
    """
    best_q, best_r = None, math.inf
    starts = [start] if start is not None else []
    starts.append(dls.centre())
    starts += [dls.random_start(rng) for _ in range(restarts)]
    for q0 in starts:
        q, r, _ = dls.descend(q0, target, steps=300, tol=tol, mu=1e-4, stall=12)
        if accept is not None and not (accept(q) if r <= tol else accept.free(q)):
            continue
        if best_q is None or r < best_r:
            best_q, best_r = q, r
        if best_r <= tol:
            break
    if best_q is None and accept is not None:  # every start reached the target in collision
        best_q, best_r = q, r
    if best_q is None:  # there is always the centre start; kept as a planned error, not an assert
        raise RobotctlError("closest-point search: no start point")
    return best_q, best_r


def beyond_reach(solver: Reach, distance: float, tol: float) -> bool:
    """True when a target ``distance`` m from the reach centre lies beyond the reach by more than ``tol`` m."""
    return distance - solver.reach > tol


def _location(solver: Reach, target: np.ndarray, distance: float) -> str:
    return f"{format_point(target)} is {distance:.6g} m from the reach centre {format_point(solver.centre)}"


def unreachable(solver: Reach, target: np.ndarray, base: dict[str, Any], *, seed: int) -> IkResult:
    """The result for a target beyond the reach: the closest point found, no run of the method.

    ``base`` holds the fields every result of this solve shares (target, method, seed, tol,
    distance, ...); ``time_s`` is the search's.
    """
    t0 = time.perf_counter()
    q, r = closest_point(solver.dls, target, rng=generator(seed), restarts=UNREACHABLE_RESTARTS, start=None)
    elapsed = time.perf_counter() - t0
    p = solver.position(q)
    message = (
        f"unreachable: {_location(solver, target, base['distance'])}, beyond the arm's reach of "
        f"{solver.reach:.6g} m; closest point found {format_point(p)}, {r:.3g} m away"
    )
    return IkResult(
        **base,
        q=solver.full(q),
        position=p,
        residual=r,
        time_s=elapsed,
        nfev=0,
        iterations=0,
        attempts=0,
        verdict=UNREACHABLE,
        message=message,
        closest=p,
        closest_distance=r,
    )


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
) -> IkResult:
    """The verdict of a solve whose best answer is ``q_free`` (m,); ``common`` holds the result's fields.

    ``label`` names the method in messages (``"gso + refine"``). ``collided``: the answer reaches
    the target, but in collision (every run's did). ``guard`` is the solve's collision check
    (its ``hit``: a colliding pose some search reached the target with). Above ``tol`` (or in
    collision) and with ``diagnose``, the closest-point search from ``q_free``, restarting on
    collision, tells ``not_converged`` (a collision-free pose reaches it) from ``in_collision``
    (only colliding poses found reach it) and ``limits``; if it finds a closer point than the
    method, that point is the result.
    """
    r = common["residual"]
    if r <= tol and not collided:
        how = " (after the method's runs ended above tol, by damped least squares from random starts)"
        message = f"reached: residual {r:.3g} m <= tol {tol:.3g} m{how if common['rescued'] else ''}"
        return IkResult(**common, verdict=REACHED, message=message)
    if not diagnose:
        if collided:
            return _in_collision(solver, guard, q_free, common, closest=None)
        message = f"not reached: {label} residual {r:.3g} m > tol {tol:.3g} m"
        return IkResult(**common, verdict=NOT_CONVERGED, message=message)
    rng = generator(seed)
    qc, rc = closest_point(solver.dls, target, rng=rng, restarts=DIAGNOSE_RESTARTS, start=q_free, tol=tol, accept=guard)
    free = guard.free(qc)
    if rc <= tol and free:
        message = (
            f"not reached: {label} stopped at residual {r:.3g} m > tol {tol:.3g} m, but the target is "
            f"reachable (a damped least-squares search gets to {rc:.3g} m without collision)"
        )
        if collided:
            message = f"not reached: every run of {label} reached the target in collision, but a collision-free "
            message += f"pose reaches it (a damped least-squares search gets to {rc:.3g} m)"
        return IkResult(**common, verdict=NOT_CONVERGED, message=message)
    if collided or guard.hit is not None:
        hit = q_free if collided else guard.hit
        return _in_collision(solver, guard, hit, common, closest=(solver.position(qc), rc) if free else None)
    if rc < r:  # the search found a closer point than the method: that is the best attempt
        pc = solver.position(qc)
        common = {**common, "q": solver.full(qc), "position": pc, "residual": solver.residual(qc, target)}
    pc, rc = common["position"], common["residual"]
    held = f" with {', '.join(f'{k} = {v:g}' for k, v in solver.fixed.items())} held" if solver.fixed else ""
    message = (
        f"not reachable within the joint limits{held}: {_location(solver, target, common['distance'])}, "
        f"inside the reach of {solver.reach:.6g} m, but the closest reachable point found is "
        f"{format_point(pc)}, {rc:.3g} m away"
    )
    return IkResult(**common, verdict=LIMITS, message=message, closest=pc, closest_distance=rc)


def _in_collision(
    solver: Reach,
    guard: CollisionFree,
    hit: np.ndarray,
    common: dict[str, Any],
    *,
    closest: tuple[np.ndarray, float] | None,
) -> IkResult:
    """The ``in_collision`` result: the colliding pose ``hit`` (m,) that reaches the target, its geom pairs named.

    ``closest``: the closest collision-free point found and its distance (m), when a search ran.
    """
    contacts = guard.collisions.contacts(hit)
    position = solver.position(hit)
    where = ""
    if closest is not None:
        where = f"; the closest collision-free point found is {format_point(closest[0])}, {closest[1]:.3g} m away"
    message = f"in collision: every pose found that reaches the target collides: {describe_contacts(contacts)}{where}"
    common = {
        **common,
        "q": solver.full(hit),
        "position": position,
        "residual": solver.residual(hit, common["target"]),
    }
    return IkResult(
        **common,
        verdict=IN_COLLISION,
        message=message,
        collisions=[c.describe() for c in contacts],
        closest=None if closest is None else closest[0],
        closest_distance=None if closest is None else closest[1],
    )
