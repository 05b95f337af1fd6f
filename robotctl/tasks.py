"""Reference schedules: what the joints should do over time.

A task becomes a :class:`Schedule`: the initial position, and a list of segments back to back.
The reference at control tick ``k`` (time ``k * control_dt``) is given by the segment that
contains that time. Metrics are computed per segment.

A segment holds a constant set-point ``q_d``, or follows a :class:`Motion` (``motion``: a
sinusoid or a minimum-jerk move of the ``trajectory`` task) over the whole segment. A set-point
segment may begin with a ``transition``: for its first ``transition`` seconds the reference moves
from the previous segment's set-point (``q0`` for the first segment) to its own along a
minimum-jerk curve, q_prev + (q_d - q_prev) (10 s^3 - 15 s^4 + 6 s^5), s = (t - start) / transition,
then holds ``q_d``. Every motion has analytic derivatives: :meth:`Schedule.reference_rates` gives
the reference's velocity and acceleration at every tick (None when the reference only holds, whose
derivatives are zero between steps). The simulation loop reads the precomputed arrays either way,
so a time-varying reference costs nothing there.

A ``cartesian`` task's segments also carry the end effector's path (``Segment.path``, a
:class:`~robotctl.paths.PathMotion`: :meth:`Schedule.cartesian_reference` samples it), and follow its
conversion to joint space (a :class:`SampledMotion` known at the control ticks, with the IK's
residuals and reached samples: :attr:`Schedule.conversion`, made by :mod:`robotctl.ik.path`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from robotctl.paths import CartesianReference, PathMotion, sample
from robotctl.seeds import generator


class Motion(Protocol):
    """A smooth reference over a time interval: position, velocity and acceleration at absolute times.

    ``at(t)`` for times ``t`` (s, ``(k,)``) returns ``(q, qdot, qddot)``, each ``(k, n)``, in rad,
    rad/s and rad/s^2. A motion is a frozen dataclass of numbers (picklable: tuning ships it to
    worker processes).
    """

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class MinimumJerk:
    """From ``q_start`` to ``q_end`` (rad, ``(n,)``) over ``[start, start + duration]`` (s), at rest at both ends.

    q = q_start + (q_end - q_start) m(s), s = (t - start) / duration, m(s) = 10 s^3 - 15 s^4 + 6 s^5;
    qdot = (q_end - q_start) m'(s) / duration, qddot = (q_end - q_start) m''(s) / duration^2; s is
    clipped to [0, 1] (at rest before and after).
    """

    q_start: np.ndarray
    q_end: np.ndarray
    start: float
    duration: float

    def position(self, t: np.ndarray) -> np.ndarray:
        """q at times ``t`` (s, ``(k,)``), rad, ``(k, n)``."""
        s = (np.asarray(t, float) - self.start) / self.duration
        return self.q_start + np.outer(minimum_jerk(s), self.q_end - self.q_start)

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = np.clip((np.asarray(t, float) - self.start) / self.duration, 0.0, 1.0)
        step = self.q_end - self.q_start
        velocity = 30.0 * s**2 * (1.0 - s) ** 2 / self.duration
        acceleration = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / self.duration**2
        return self.position(t), np.outer(velocity, step), np.outer(acceleration, step)


@dataclass(frozen=True)
class Sinusoid:
    """Per joint ``q = amplitude sin(2 pi frequency t + phase) + offset`` (rad, Hz, rad; each ``(n,)``)."""

    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray
    offset: np.ndarray

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = 2.0 * np.pi * self.frequency
        angle = np.outer(np.asarray(t, float), w) + self.phase
        sin, cos = np.sin(angle), np.cos(angle)
        return self.amplitude * sin + self.offset, self.amplitude * w * cos, -self.amplitude * w**2 * sin


@dataclass(frozen=True)
class SampledMotion:
    """A reference known at the control ticks ``k dt`` only (an IK conversion): ``q``, ``qdot``, ``qddot``, each
    ``(K + 1, n)`` (rad, rad/s, rad/s^2); :meth:`at` takes times on that grid."""

    dt: float
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        k = np.rint(np.asarray(t, float) / self.dt).astype(int)
        return self.q[k], self.qdot[k], self.qddot[k]


@dataclass(frozen=True)
class PathConversion:
    """A Cartesian path converted to joint space at the control rate, sample by sample (:mod:`robotctl.ik.path`).

    ``motion`` is the joint reference; ``residual_m`` (``(K + 1,)``) the end effector's distance from the
    path sample at the joint reference, ``residual_rad`` its orientation error (None: the orientation is
    free), ``reached`` whether the sample was reached within the tolerance without collision (where
    not, the reference holds the closest pose found).
    """

    motion: SampledMotion
    residual_m: np.ndarray
    residual_rad: np.ndarray | None
    reached: np.ndarray


@dataclass(frozen=True)
class Segment:
    """A set-point ``q_d`` (rad, shape ``(n,)``) held from ``start`` to ``end`` (s), or a motion followed.

    With ``transition > 0`` the reference first moves to ``q_d`` by minimum jerk over
    ``[start, start + transition)`` (see the module docstring). With a ``motion`` the reference is
    the motion over the whole segment, and ``q_d`` is where it ends. ``target`` is the Cartesian
    point (m, world) the set-point was solved for, if any; ``info`` holds extra figures that
    the metrics copy into the segment's row (e.g. the target's name and the IK residual). ``path`` is the
    end effector's Cartesian reference over the segment (a ``cartesian`` task), which ``motion``, its IK
    conversion, follows in joint space.
    """

    start: float
    end: float
    q_d: np.ndarray
    transition: float = 0.0
    target: np.ndarray | None = None
    info: Mapping[str, Any] = field(default_factory=dict)
    motion: Motion | None = None
    path: PathMotion | None = None

    @property
    def moving(self) -> bool:
        """Whether the reference moves within the segment (a motion, or a transition): a tracking segment."""
        return self.motion is not None or self.transition > 0

    def reference_of(self, q_ref: np.ndarray) -> np.ndarray:
        """What the segment's errors are measured against, given the reference at its samples (rad):
        the reference itself when the segment follows a motion, else the set-point ``q_d``."""
        return q_ref if self.motion is not None else self.q_d

    @property
    def duration(self) -> float:
        """Length of the segment, s."""
        return self.end - self.start

    def sample_rows(self, time: np.ndarray, *, start: float | None = None) -> np.ndarray:
        """Indices of the samples ``time`` (s) with ``start <= t <= end`` (``start`` defaults to the segment's)."""
        begin = self.start if start is None else start
        return np.flatnonzero((time >= begin - 1e-9) & (time <= self.end + 1e-9))


@dataclass(frozen=True)
class Schedule:
    """Initial joint positions ``q0`` (rad, ``(n,)``) and the segments that follow, back to back."""

    q0: np.ndarray
    segments: tuple[Segment, ...]
    warnings: tuple[str, ...] = ()  # problems found while building it (e.g. skipped targets)
    skipped: tuple[str, ...] = ()  # names of targets left out (unreachable)
    conversion: PathConversion | None = None  # a cartesian task's joint reference, as converted by IK

    @property
    def duration(self) -> float:
        """Total time, s."""
        return self.segments[-1].end

    def n_ticks(self, control_dt: float) -> int:
        """Number of control ticks in the schedule (the last sample, at ``duration``, not counted)."""
        return round(self.duration / control_dt)

    def reference(self, control_dt: float) -> np.ndarray:
        """Reference position at every sample time ``k * control_dt``, k = 0..n_ticks, shape ``(K + 1, n)``, rad."""
        t = self.sample_times(control_dt)
        ref = self.q_d_matrix()[self.segment_index(t)]
        for rows, motion in self._motions(t):
            ref[rows] = motion.at(t[rows])[0]
        return ref

    def reference_rates(self, control_dt: float) -> tuple[np.ndarray, np.ndarray] | None:
        """The reference's velocity (rad/s) and acceleration (rad/s^2) at every sample time, each ``(K + 1, n)``.

        None when no segment moves (set-points held: the derivatives are zero between the steps,
        and a step has none).
        """
        if not any(seg.moving for seg in self.segments):
            return None
        t = self.sample_times(control_dt)
        velocity, acceleration = np.zeros((t.size, self.q0.size)), np.zeros((t.size, self.q0.size))
        for rows, motion in self._motions(t):
            _, velocity[rows], acceleration[rows] = motion.at(t[rows])
        return velocity, acceleration

    def cartesian_reference(self, control_dt: float) -> CartesianReference | None:
        """The end effector's reference at every sample time (:class:`~robotctl.paths.CartesianReference`,
        ``K + 1`` rows), or None when the task is not Cartesian."""
        return self.cartesian_at(self.sample_times(control_dt))

    def cartesian_at(self, t: np.ndarray) -> CartesianReference | None:
        """The end effector's reference at times ``t`` (s), or None when the task is not Cartesian."""
        if any(seg.path is None for seg in self.segments):
            return None
        paths = [seg.path for seg in self.segments if seg.path is not None]
        return sample(paths, [seg.end for seg in self.segments], t)

    def sample_times(self, control_dt: float) -> np.ndarray:
        """``k * control_dt`` for k = 0..n_ticks, s."""
        return np.arange(self.n_ticks(control_dt) + 1) * control_dt

    def _motions(self, t: np.ndarray) -> list[tuple[np.ndarray, Motion]]:
        """The sample rows (of times ``t``) each moving part of the reference covers, and its motion."""
        index = self.segment_index(t)
        out: list[tuple[np.ndarray, Motion]] = []
        previous = self.q0
        for i, seg in enumerate(self.segments):
            if seg.motion is not None:
                out.append((np.flatnonzero(index == i), seg.motion))
            elif seg.transition > 0:
                rows = np.flatnonzero((index == i) & (t < seg.start + seg.transition - 1e-12))
                out.append((rows, MinimumJerk(previous, seg.q_d, seg.start, seg.transition)))
            previous = seg.q_d
        return out

    def q_d_matrix(self) -> np.ndarray:
        """Set-points of all segments, shape ``(S, n)``."""
        return np.stack([s.q_d for s in self.segments])

    def segment_index(self, t: np.ndarray) -> np.ndarray:
        """Index of the segment holding each time in ``t`` (s); the end time belongs to the last."""
        ends = np.array([s.end for s in self.segments])
        return np.minimum(np.searchsorted(ends, t + 1e-12, side="right"), len(self.segments) - 1)


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk blend 10 s^3 - 15 s^4 + 6 s^5 for s in [0, 1] (0 -> 0, 1 -> 1, zero velocity and
    acceleration at both ends)."""
    s = np.clip(np.asarray(s, float), 0.0, 1.0)
    return np.clip(s**3 * (10.0 + s * (-15.0 + 6.0 * s)), 0.0, 1.0)  # no rounding overshoot


def waypoints(
    q0: np.ndarray,
    points: np.ndarray,
    *,
    hold: float,
    transition: float = 0.0,
    targets: Sequence[np.ndarray | None] | None = None,
    infos: Sequence[Mapping[str, Any]] | None = None,
    warnings: Sequence[str] = (),
    skipped: Sequence[str] = (),
) -> Schedule:
    """Joint set-points ``points`` (rad, ``(S, n)``) in order, each reached over ``transition`` s
    (minimum jerk; 0 = a step) and then held ``hold`` s."""
    points = np.atleast_2d(np.asarray(points, float))
    span = float(transition) + float(hold)
    segments = tuple(
        Segment(
            i * span,
            (i + 1) * span,
            points[i],
            transition=float(transition),
            target=None if targets is None or targets[i] is None else np.asarray(targets[i], float),
            info=dict(infos[i]) if infos is not None else {},
        )
        for i in range(points.shape[0])
    )
    return Schedule(np.asarray(q0, float), segments, tuple(warnings), tuple(skipped))


def setpoint(q0: np.ndarray, q_d: np.ndarray, duration: float) -> Schedule:
    """Move from ``q0`` to ``q_d`` (rad) and hold it for ``duration`` seconds (first paper, 6.2-6.4)."""
    return Schedule(np.asarray(q0, float), (Segment(0.0, float(duration), np.asarray(q_d, float)),))


def random_setpoints(
    q0: np.ndarray,
    *,
    count: int,
    hold: float,
    low: np.ndarray,
    high: np.ndarray,
    seed: int,
) -> Schedule:
    """``count`` set-points ``q_d = low + (high - low) * U(0, 1)`` per joint, each held ``hold`` s.

    The first paper's random experiment is ``low = 0``, ``high = pi/4``, 20 set-points of 5 s
    (section 6.5). The draw uses the seed's plain stream (:func:`robotctl.seeds.generator`) and nothing else.
    """
    low, high = np.asarray(low, float), np.asarray(high, float)
    u = generator(seed).uniform(size=(count, low.size))
    points = low + (high - low) * u
    segments = tuple(Segment(i * hold, (i + 1) * hold, points[i]) for i in range(count))
    return Schedule(np.asarray(q0, float), segments)


def sine_trajectory(q0: np.ndarray, motion: Sinusoid, duration: float) -> Schedule:
    """Follow the sinusoid ``motion`` for ``duration`` s, starting the arm at ``q0`` (rad): one segment."""
    end = motion.at(np.array([float(duration)]))[0][0]
    return Schedule(np.asarray(q0, float), (Segment(0.0, float(duration), end, motion=motion),))


def minimum_jerk_trajectory(q0: np.ndarray, times: np.ndarray, points: np.ndarray) -> Schedule:
    """Minimum-jerk moves through the joint waypoints ``points`` (rad, ``(P, n)``) at ``times`` (s, ``(P,)``).

    ``times`` rise strictly from 0; segment ``i`` is the move from waypoint ``i`` to ``i + 1`` (at
    rest at each waypoint). The arm starts at ``q0``, the reference at ``points[0]``.
    """
    times, points = np.asarray(times, float), np.atleast_2d(np.asarray(points, float))
    segments = tuple(
        Segment(a, b, points[i + 1], motion=MinimumJerk(points[i], points[i + 1], a, b - a))
        for i, (a, b) in enumerate(zip(times[:-1].tolist(), times[1:].tolist(), strict=True))
    )
    return Schedule(np.asarray(q0, float), segments)
