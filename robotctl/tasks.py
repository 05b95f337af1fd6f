"""Reference schedules: what the joints should do over time.

A task becomes a :class:`Schedule`: the initial position, and a list of segments, each holding a
constant set-point for a while. The reference at control tick ``k`` (time ``k * control_dt``) is
the set-point of the segment that contains that time. Metrics are computed per segment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Segment:
    """A constant set-point ``q_d`` (rad, shape ``(n,)``) held from ``start`` to ``end`` (s)."""

    start: float
    end: float
    q_d: np.ndarray

    @property
    def duration(self) -> float:
        """Length of the segment, s."""
        return self.end - self.start


@dataclass(frozen=True)
class Schedule:
    """Initial joint positions ``q0`` (rad, ``(n,)``) and the segments that follow, back to back."""

    q0: np.ndarray
    segments: tuple[Segment, ...]

    @property
    def duration(self) -> float:
        """Total time, s."""
        return self.segments[-1].end

    def n_ticks(self, control_dt: float) -> int:
        """Number of control ticks in the schedule (the last sample, at ``duration``, not counted)."""
        return round(self.duration / control_dt)

    def reference(self, control_dt: float) -> np.ndarray:
        """Set-point at every sample time ``k * control_dt``, k = 0..n_ticks, shape ``(K + 1, n)``."""
        k = np.arange(self.n_ticks(control_dt) + 1)
        return self.q_d_matrix()[self.segment_index(k * control_dt)]

    def q_d_matrix(self) -> np.ndarray:
        """Set-points of all segments, shape ``(S, n)``."""
        return np.stack([s.q_d for s in self.segments])

    def segment_index(self, t: np.ndarray) -> np.ndarray:
        """Index of the segment holding each time in ``t`` (s); the end time belongs to the last."""
        ends = np.array([s.end for s in self.segments])
        return np.minimum(np.searchsorted(ends, t + 1e-12, side="right"), len(self.segments) - 1)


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
