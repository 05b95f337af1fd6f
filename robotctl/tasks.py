"""Reference schedules: what the joints should do over time.

A task becomes a :class:`Schedule`: the initial position, and a list of segments, each holding a
constant set-point for a while. The reference at control tick ``k`` (time ``k * control_dt``) is
the set-point of the segment that contains that time. Metrics are computed per segment.

A segment may begin with a ``transition``: for its first ``transition`` seconds the reference
moves from the previous segment's set-point (``q0`` for the first segment) to its own along a
minimum-jerk curve, q_prev + (q_d - q_prev) (10 s^3 - 15 s^4 + 6 s^5), s = (t - start) / transition,
then holds ``q_d``. The simulation loop reads the precomputed reference array either way, so a
time-varying reference costs nothing there.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Segment:
    """A set-point ``q_d`` (rad, shape ``(n,)``) held from ``start`` to ``end`` (s).

    With ``transition > 0`` the reference first moves to ``q_d`` by minimum jerk over
    ``[start, start + transition)`` (see the module docstring). ``target`` is the Cartesian
    point (m, world) the set-point was solved for, if any; ``info`` holds extra figures that
    the metrics copy into the segment's row (e.g. the target's name and the IK residual).
    """

    start: float
    end: float
    q_d: np.ndarray
    transition: float = 0.0
    target: np.ndarray | None = None
    info: Mapping[str, Any] = field(default_factory=dict)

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

    @property
    def duration(self) -> float:
        """Total time, s."""
        return self.segments[-1].end

    def n_ticks(self, control_dt: float) -> int:
        """Number of control ticks in the schedule (the last sample, at ``duration``, not counted)."""
        return round(self.duration / control_dt)

    def reference(self, control_dt: float) -> np.ndarray:
        """Set-point at every sample time ``k * control_dt``, k = 0..n_ticks, shape ``(K + 1, n)``."""
        t = np.arange(self.n_ticks(control_dt) + 1) * control_dt
        index = self.segment_index(t)
        ref = self.q_d_matrix()[index]
        previous = self.q0
        for i, seg in enumerate(self.segments):
            if seg.transition > 0:
                rows = np.flatnonzero((index == i) & (t < seg.start + seg.transition - 1e-12))
                s = (t[rows] - seg.start) / seg.transition
                ref[rows] = previous + np.outer(minimum_jerk(s), seg.q_d - previous)
            previous = seg.q_d
        return ref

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
    (section 6.5). The draw uses ``numpy.random.default_rng(seed)`` and nothing else.
    """
    low, high = np.asarray(low, float), np.asarray(high, float)
    u = np.random.default_rng(seed).uniform(size=(count, low.size))
    points = low + (high - low) * u
    segments = tuple(Segment(i * hold, (i + 1) * hold, points[i]) for i in range(count))
    return Schedule(np.asarray(q0, float), segments)
