"""Choices between candidate solutions that do not hang on the last bits of a computation.

Several stages of a solve end with candidates that are equally good up to rounding: solutions
equally near the preferred pose, closest points equally close to a target (for a target on the
axis of a base joint, a whole circle of them). The choice between them must not flip when an input
moves by 1e-12 or another linear solver is used: candidates are ordered by a rule with a margin
(:func:`first_nearest`), and of those within the margin the first found wins, the order of the
starts being fixed.
"""

from __future__ import annotations

import math

import numpy as np

SAME_DISTANCE = 1e-6
"""rad: candidates whose distances from the preferred pose differ by less are equally near (the first found wins)."""


def norm(v: np.ndarray) -> float:
    """The Euclidean length of ``v`` (m,), float64: ``np.linalg.norm(v)`` to the bit (its own ``sqrt(v.dot(v))``),
    without its Python wrapper (the near search takes thousands)."""
    return math.sqrt(v.dot(v))


def first_nearest(candidates: list[np.ndarray], near: np.ndarray | None) -> np.ndarray:
    """Of ``candidates`` (m,) each, in the order found, the one nearest ``near`` (joint space, rad); of those
    within :data:`SAME_DISTANCE` of the nearest, the first. None (no preferred pose): the first."""
    if near is None:
        return candidates[0]
    distances = [norm(c - near) for c in candidates]
    return next(c for c, d in zip(candidates, distances, strict=True) if d <= min(distances) + SAME_DISTANCE)
