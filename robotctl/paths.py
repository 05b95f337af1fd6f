"""Cartesian paths of the end effector: geometry, timing law, orientation; pose, velocity, acceleration at any time.

A traversal (:class:`PathMotion`) moves along a :class:`Line` or a :class:`Circle` (the legs of a
waypoint path are lines) from rest to rest: the arc length travelled is a timing law s(t) over
``[start, start + duration]`` (:class:`Trapezoidal`: accelerate at ``accel`` to ``speed``, cruise,
decelerate, the speed profile a trapezoid, or a triangle when the path is too short to reach
``speed``; :class:`Quintic`: s = L (10 u^3 - 15 u^4 + 6 u^5), u = (t - start) / duration, at rest
with zero acceleration at both ends). Before ``start`` and after ``start + duration`` the pose is
held. The position is p(s); its velocity p'(s) s_dot and acceleration p''(s) s_dot^2 + p'(s) s_ddot
are exact (m, m/s, m/s^2, world frame).

The orientation is either free (None: the path constrains the position only) or a unit quaternion
(w, x, y, z) that turns at a constant rate about one axis from ``orientation[0]`` to
``orientation[1]`` as the fraction s / L of the way done (a held orientation is both the same):
angular velocity ``axis * angle * s_dot / L`` and acceleration ``axis * angle * s_ddot / L`` (rad/s,
rad/s^2, world frame).

:func:`sample` evaluates a sequence of traversals on a time grid into one :class:`CartesianReference`
(what the IK conversion follows, the task-space laws are handed and the metrics compare with).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from robotctl import rotations
from robotctl.errors import RobotctlError


class Geometry(Protocol):
    """A curve parametrised by arc length s in [0, length] (m): position, first and second derivative in s."""

    @property
    def length(self) -> float: ...

    def point(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(p, dp/ds, d^2p/ds^2)`` at arc lengths ``s`` (m, ``(k,)``), each ``(k, 3)`` (m, 1, 1/m)."""
        ...

    def distance(self, points: np.ndarray) -> np.ndarray:
        """The distance of each of ``points`` (m, ``(k, 3)``) from the curve, m, ``(k,)``."""
        ...


@dataclass(frozen=True)
class Line:
    """The segment from ``start`` to ``end`` (m, world, ``(3,)`` each)."""

    start: np.ndarray
    end: np.ndarray

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.end - self.start))

    def point(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = np.asarray(s, dtype=float)
        direction = (self.end - self.start) / self.length
        return self.start + np.outer(s, direction), np.tile(direction, (s.size, 1)), np.zeros((s.size, 3))

    def distance(self, points: np.ndarray) -> np.ndarray:
        s = np.clip((np.asarray(points, float) - self.start) @ ((self.end - self.start) / self.length), 0, self.length)
        return np.linalg.norm(points - self.point(s)[0], axis=1)


@dataclass(frozen=True)
class Circle:
    """The circle about ``centre`` (m, world) of ``radius`` (m) in the plane normal to ``normal``, counter-clockwise
    about it, starting ``phase`` rad from the plane's first axis (:func:`plane_axes`)."""

    centre: np.ndarray
    radius: float
    normal: np.ndarray
    phase: float = 0.0

    @property
    def length(self) -> float:
        return 2.0 * np.pi * self.radius

    def point(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        u, v = plane_axes(self.normal)
        theta = self.phase + np.asarray(s, dtype=float) / self.radius
        cos, sin = np.cos(theta)[:, None], np.sin(theta)[:, None]
        radial = cos * u + sin * v
        return self.centre + self.radius * radial, -sin * u + cos * v, -radial / self.radius

    def distance(self, points: np.ndarray) -> np.ndarray:
        n = np.asarray(self.normal, float) / np.linalg.norm(self.normal)
        offset = np.asarray(points, float) - self.centre
        height = offset @ n
        in_plane = np.linalg.norm(offset - np.outer(height, n), axis=1)
        return np.hypot(in_plane - self.radius, height)


def plane_axes(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit axes (u, v) of the plane normal to ``normal``, with u x v along it: u is world x projected onto
    the plane (world y when the normal is along x)."""
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    seed = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = seed - n * (seed @ n)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


class TimingLaw(Protocol):
    """Arc length over time for one traversal from rest to rest: ``length`` (m) in ``duration`` (s)."""

    @property
    def length(self) -> float: ...

    @property
    def duration(self) -> float: ...

    def at(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(s, s_dot, s_ddot)`` at times ``tau`` since the start (s, ``(k,)``; clipped to [0, duration])."""
        ...


@dataclass(frozen=True)
class Trapezoidal:
    """Accelerate at ``accel`` (m/s^2) to ``speed`` (m/s), cruise, decelerate at ``accel``: ``length`` m.

    When ``length < speed^2 / accel`` the cruise is never reached: the profile is a triangle with peak
    speed sqrt(length accel). Duration: length / speed + speed / accel (trapezoid), 2 sqrt(length / accel)
    (triangle).
    """

    length: float
    speed: float
    accel: float

    @property
    def peak(self) -> float:
        """The highest speed reached, m/s."""
        return min(self.speed, float(np.sqrt(self.length * self.accel)))

    @property
    def duration(self) -> float:
        v = self.peak
        return self.length / v + v / self.accel

    @classmethod
    def lasting(cls, length: float, duration: float, accel: float) -> Trapezoidal:
        """The trapezoid that covers ``length`` (m) in ``duration`` (s) at acceleration ``accel`` (m/s^2).

        Its cruise speed solves v^2 / a - v T + L = 0 (the smaller root); :class:`RobotctlError` when
        ``accel duration^2 < 4 length`` (too slow an acceleration to cover the length in that time).
        """
        disc = (accel * duration) ** 2 - 4.0 * accel * length
        if disc < 0:
            raise RobotctlError(
                f"a trapezoidal profile cannot cover {length:g} m in {duration:g} s at {accel:g} m/s^2: "
                f"it needs an acceleration of at least {4.0 * length / duration**2:.4g} m/s^2"
            )
        return cls(length, float(0.5 * (accel * duration - np.sqrt(disc))), accel)

    def at(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        v, a, T = self.peak, self.accel, self.duration
        t = np.clip(np.asarray(tau, dtype=float), 0.0, T)
        ramp = v / a
        rising, falling = t < ramp, t > T - ramp
        back = T - t
        s = np.where(rising, 0.5 * a * t**2, np.where(falling, self.length - 0.5 * a * back**2, v * (t - 0.5 * ramp)))
        s_dot = np.where(rising, a * t, np.where(falling, a * back, v))
        s_ddot = np.where(rising, a, np.where(falling, -a, 0.0))
        moving = (np.asarray(tau) > 0) & (np.asarray(tau) < T)
        return s, s_dot, np.where(moving, s_ddot, 0.0)


@dataclass(frozen=True)
class Quintic:
    """s = length (10 u^3 - 15 u^4 + 6 u^5), u = tau / duration: at rest with zero acceleration at both ends;
    peak speed 1.875 length / duration."""

    length: float
    duration: float

    PEAK_FACTOR = 1.875
    """The peak speed of the quintic, in units of length / duration (at u = 1/2)."""

    @classmethod
    def peaking(cls, length: float, speed: float) -> Quintic:
        """The quintic over ``length`` m whose peak speed is ``speed`` m/s."""
        return cls(length, cls.PEAK_FACTOR * length / speed)

    def at(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        T = self.duration
        u = np.clip(np.asarray(tau, dtype=float) / T, 0.0, 1.0)
        s = self.length * u**3 * (10.0 + u * (-15.0 + 6.0 * u))
        s_dot = self.length * 30.0 * u**2 * (1.0 - u) ** 2 / T
        s_ddot = self.length * 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / T**2
        return s, s_dot, s_ddot


@dataclass(frozen=True)
class CartesianReference:
    """The end effector's reference at K samples: ``position`` (m, ``(K, 3)``), ``quat`` (unit, w x y z,
    ``(K, 4)``, or None: the orientation is free), ``velocity`` and ``acceleration`` (``(K, 6)``: linear in
    m/s and m/s^2, then angular in rad/s and rad/s^2, world frame; the angular part is zero when free)."""

    position: np.ndarray
    quat: np.ndarray | None
    velocity: np.ndarray
    acceleration: np.ndarray

    @property
    def rows(self) -> int:
        """Task-space dimensions the reference constrains: 3 (position) or 6 (position and orientation)."""
        return 3 if self.quat is None else 6


@dataclass(frozen=True)
class PathMotion:
    """One traversal of ``geometry`` under ``timing`` from time ``start`` (s); orientation free (None) or turning
    from ``orientation[0]`` to ``orientation[1]`` (unit quaternions, w x y z) as the path is covered."""

    geometry: Geometry
    timing: TimingLaw
    start: float
    orientation: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def end(self) -> float:
        """When the traversal comes to rest, s."""
        return self.start + self.timing.duration

    def at(self, t: np.ndarray) -> CartesianReference:
        """The reference at absolute times ``t`` (s, ``(k,)``)."""
        s, s_dot, s_ddot = self.timing.at(np.asarray(t, dtype=float) - self.start)
        p, dp, ddp = self.geometry.point(s)
        velocity, acceleration = np.zeros((s.size, 6)), np.zeros((s.size, 6))
        velocity[:, :3] = dp * s_dot[:, None]
        acceleration[:, :3] = ddp * (s_dot**2)[:, None] + dp * s_ddot[:, None]
        if self.orientation is None:
            return CartesianReference(p, None, velocity, acceleration)
        first, last = self.orientation
        length = self.geometry.length
        quat = rotations.slerp(first, last, s / length)
        turn = rotations.rotate(first, rotations.rotation_vector(rotations.multiply(rotations.conjugate(first), last)))
        velocity[:, 3:] = np.outer(s_dot / length, turn)
        acceleration[:, 3:] = np.outer(s_ddot / length, turn)
        return CartesianReference(p, quat, velocity, acceleration)


def sample(motions: Sequence[PathMotion], ends: Sequence[float], t: np.ndarray) -> CartesianReference:
    """The traversals ``motions`` back to back, traversal ``i`` covering the times up to ``ends[i]`` (s), at times
    ``t`` (``(K,)``): one :class:`CartesianReference`. Every traversal's orientation is free, or none is."""
    free = {m.orientation is None for m in motions}
    if len(free) != 1:
        raise RobotctlError("a Cartesian path's traversals must all hold an orientation, or none")
    t = np.asarray(t, dtype=float)
    index = np.minimum(np.searchsorted(np.asarray(ends), t + 1e-12, side="right"), len(motions) - 1)
    position, velocity, acceleration = np.zeros((t.size, 3)), np.zeros((t.size, 6)), np.zeros((t.size, 6))
    quat = None if free == {True} else np.zeros((t.size, 4))
    for i, motion in enumerate(motions):
        rows = np.flatnonzero(index == i)
        ref = motion.at(t[rows])
        position[rows], velocity[rows], acceleration[rows] = ref.position, ref.velocity, ref.acceleration
        if quat is not None:
            quat[rows] = ref.quat
    return CartesianReference(position, quat, velocity, acceleration)
