"""The preferred pose of a solve (``near=``, ``robotctl ik --near``): among the solutions, one near it.

An arm with more joints than the target has coordinates reaches most targets in many poses; the
optimisers land on any of them (for a target in front of the 5-DOF arm, sometimes with the base
turned round and the arm folded over the top). :func:`nearest` picks, among collision-free poses
that reach the target, one near a given pose (the ``home`` keyframe by default, the previous
waypoint in an ``ik_waypoints`` task).
"""

from __future__ import annotations

import numpy as np

from robotctl.ik.collision import CollisionFree
from robotctl.ik.dls import DampedLeastSquares
from robotctl.ik.options import SET3

NEAR_DAMPING = (1e-2, 1e-4)
"""Initial damping (m^2) of the descents from the preferred pose (a stretched arm needs the larger one)."""

NEAR_STEPS = 20
"""Null-space steps towards the preferred pose at most."""


def nearest(
    dls: DampedLeastSquares,
    q: np.ndarray,
    target: np.ndarray,
    near: np.ndarray,
    *,
    tol: float,
    guard: CollisionFree,
) -> np.ndarray:
    """Among collision-free solutions within ``tol`` of ``target``, one near the preferred pose ``near`` (m,).

    Candidates: ``q`` (m,, a solution already) and damped least-squares descents from ``near``
    (damping :data:`NEAR_DAMPING`, the first of which often lands on the neighbourhood's own
    solution, so that a target in front of the arm is answered with the arm in front of it, not
    folded over its base). The nearest is then slid along the solutions towards ``near``: steps in
    the null space of the site Jacobian, each put back on the target by a descent and kept only
    while it is closer, within ``tol`` and free (:data:`NEAR_STEPS` at most). Distances are
    Euclidean over the free joints, rad.
    """
    best, best_d = q, float(np.linalg.norm(q - near))
    for mu in NEAR_DAMPING:
        q2, r2, _ = dls.descend(near, target, steps=SET3["dls"].steps, tol=tol, mu=mu)
        d2 = float(np.linalg.norm(q2 - near))
        if r2 <= tol and d2 < best_d and guard(q2):
            best, best_d = q2, d2
    for _ in range(NEAR_STEPS):
        dls.site(best)
        J = dls.jacobian()
        pull = near - best
        step = pull - np.linalg.pinv(J) @ (J @ pull)  # the part of the pull that keeps the site where it is
        q2, r2, _ = dls.descend(best + 0.5 * step, target, steps=10, tol=tol, mu=1e-6)
        d2 = float(np.linalg.norm(q2 - near))
        if not (r2 <= tol and d2 < best_d - 1e-9 and guard(q2)):
            break
        best, best_d = q2, d2
    return best
