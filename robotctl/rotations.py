"""Unit quaternions as numpy arrays: MuJoCo's convention (w, x, y, z), world frame, batched over leading axes.

Every function takes arrays of shape ``(..., 4)`` (quaternions) or ``(..., 3)`` (vectors) and works
elementwise over the leading axes, so a single pose, a path of K samples and a batch ``(B, ...)`` of
rollouts use the same code and the same floating-point operations per row. ``q`` and ``-q`` are the
same rotation; :func:`rotation_vector` and :func:`angle_between` take the shorter way round.

- :func:`multiply`, :func:`conjugate`: the Hamilton product and the inverse of a unit quaternion;
- :func:`rotation_vector`: the log map, axis times angle (rad, angle in [0, pi]);
- :func:`from_rotation_vector`: its inverse (the exponential map);
- :func:`orientation_error`: the world-frame rotation vector that turns ``actual`` into ``goal``
  (what a task-space law feeds back, and what the IK drives to zero);
- :func:`angle_between`: the angle of that rotation, rad;
- :func:`slerp`: the rotation a fraction of the way from one orientation to another;
- :func:`rotate`: a vector turned by a rotation.
"""

from __future__ import annotations

import numpy as np


def normalised(q: np.ndarray) -> np.ndarray:
    """``q`` scaled to unit norm, ``(..., 4)``."""
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def conjugate(q: np.ndarray) -> np.ndarray:
    """(w, -x, -y, -z): the inverse rotation of a unit quaternion, ``(..., 4)``."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., :1], -q[..., 1:]], axis=-1)


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The Hamilton product ``a b`` (rotation ``b`` first, then ``a``), ``(..., 4)``; broadcasts."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    aw, ax, ay, az = (a[..., i] for i in range(4))
    bw, bx, by, bz = (b[..., i] for i in range(4))
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def rotation_vector(q: np.ndarray) -> np.ndarray:
    """The rotation of unit quaternion ``q`` as axis times angle, rad, ``(..., 3)``; the angle is in [0, pi]."""
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., :1] < 0, -q, q)  # the shorter way round
    sin_half = np.linalg.norm(q[..., 1:], axis=-1)
    angle = 2.0 * np.arctan2(sin_half, q[..., 0])
    # angle / sin(angle / 2) -> 2 as the angle -> 0 (its series, exact to rounding below 1e-8)
    scale = np.where(sin_half > 1e-8, angle / np.where(sin_half > 1e-8, sin_half, 1.0), 2.0)
    return q[..., 1:] * scale[..., None]


def from_rotation_vector(v: np.ndarray) -> np.ndarray:
    """The unit quaternion of a rotation vector ``v`` (axis times angle, rad, ``(..., 3)``), ``(..., 4)``."""
    v = np.asarray(v, dtype=float)
    angle = np.linalg.norm(v, axis=-1)
    half = 0.5 * angle
    # sin(angle / 2) / angle -> 1/2 as the angle -> 0
    scale = np.where(angle > 1e-8, np.sin(half) / np.where(angle > 1e-8, angle, 1.0), 0.5)
    return np.concatenate([np.cos(half)[..., None], v * scale[..., None]], axis=-1)


def orientation_error(goal: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """The world-frame rotation vector (rad, ``(..., 3)``) that turns orientation ``actual`` into ``goal``.

    log(goal actual^-1): for a small error it is the angular displacement a task-space law feeds back
    (a world angular velocity integrated over one unit of time would close it).
    """
    return rotation_vector(multiply(goal, conjugate(actual)))


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The angle (rad, in [0, pi]) of the rotation between orientations ``a`` and ``b``, ``(...)``: 2 atan2(|v|, |w|)
    of (w, v) = a b^-1, accurate at small angles too (where arccos of the dot product loses half the digits)."""
    turn = multiply(a, conjugate(b))
    return 2.0 * np.arctan2(np.linalg.norm(turn[..., 1:], axis=-1), np.abs(turn[..., 0]))


def slerp(a: np.ndarray, b: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The orientation a fraction ``u`` (``(k,)``, 0 -> ``a``, 1 -> ``b``) of the way from ``a`` to ``b``, ``(k, 4)``.

    a exp(u log(a^-1 b)): a rotation at a constant rate about one axis, the shorter way round.
    """
    step = rotation_vector(multiply(conjugate(a), b))  # (3,) in a's frame
    return multiply(a, from_rotation_vector(np.outer(np.asarray(u, dtype=float), step)))


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vector ``v`` (``(..., 3)``) rotated by unit quaternion ``q`` (``(..., 4)``); broadcasts."""
    v = np.asarray(v, dtype=float)
    pure = np.concatenate([np.zeros(v.shape[:-1] + (1,)), v], axis=-1)
    return multiply(multiply(q, pure), conjugate(q))[..., 1:]
