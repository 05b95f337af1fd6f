"""What became of a controller on a segment, read over the segment's final window: one word beside the status.

The window is the last ``window`` fraction of the segment, at least ``window_min_s`` seconds (all
of a shorter segment). Each rule reads only the window, so a verdict does not depend on how long the
run went on before it; the figures each rule used go into the metrics (:class:`WindowFigures`).
A segment gets the first verdict that applies; a run the worst of its segments (:data:`SEVERITY`).

- ``failed``, ``diverged``, ``interrupted``: the engine's status (a user law's fault, a divergence, Ctrl-C).
- ``chattering``: some joint's applied torque flips on more than ``chatter_share`` of the window's
  ticks: a flip is a tick where the torque's step reverses direction, both steps larger than
  ``chatter_step`` of the joint's limit, or where clipping starts or stops.
- ``saturated``: more than ``saturated_fraction`` of the window's joint-ticks are clipped.
- a moving reference (it moves within the window; a periodic one's window holds at least one of its
  periods): ``tracking`` when every joint's error stays within its tracking band over the window,
  else ``lost``; a joint's tracking band is ``tracking_fraction`` of the range its reference covers
  over the segment, and never below the settling band;
- ``oscillating`` (a set-point): some joint's error leaves the band and swings over the window at
  ``oscillation_min_hz`` or more: the error's turning points (peaks and troughs it retreats from by
  more than half the band), three at least (a full period), half a period apart on average;
- a set-point (the reference holds over the window): ``settled`` when every joint's error stays
  within the band over the whole window (so its settling time lies before the window), else
  ``not_settled``.

A segment of a ``cartesian`` task (the end effector follows a path) is judged in task space
(:func:`task_space_verdict`), since its joints need not follow the joint path the IK made of it (an
operational-space law on a redundant arm takes its own): ``chattering`` and ``saturated`` as above;
else, while the path moves in the window, ``tracking`` when the end effector's position error stays
within ``tracking_fraction`` of the path's extent (never below ``band_m``), ``lost`` otherwise; while it
holds still, ``settled`` within ``band_m`` (m), ``not_settled`` otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SEVERITY = (
    "settled", "tracking", "not_settled", "lost", "oscillating", "saturated", "chattering", "interrupted", "diverged",
    "failed",
)  # fmt: skip
"""Verdicts from the mildest to the worst."""

SUCCESS = frozenset({"settled", "tracking"})
"""The verdicts that mean the controller did its job."""


ENDED = ("failed", "diverged", "interrupted")
"""The engine's statuses that are a segment's verdict as they are (a user law's fault, a divergence, Ctrl-C)."""


@dataclass(frozen=True)
class VerdictRules:
    """The thresholds of the rules (the spec's ``metrics:``); angles in rad, shares in [0, 1]."""

    band: float
    window: float = 0.1
    window_min_s: float = 0.5
    oscillation_min_hz: float = 1.0
    chatter_share: float = 0.25
    chatter_step: float = 0.1
    saturated_fraction: float = 0.1
    tracking_fraction: float = 0.1
    band_m: float = 0.002

    def window_rows(self, t: np.ndarray, *, period: float = 0.0) -> np.ndarray:
        """The samples of a segment's window, given its times ``t`` (s from the segment's start, ``(K,)``): the
        last ``window`` of it, at least ``window_min_s`` and at least ``period`` s (a periodic reference's)."""
        span = t[-1] - t[0]
        length = min(span, max(self.window * span, self.window_min_s, period))
        return np.flatnonzero(t >= t[-1] - length - 1e-9)


@dataclass(frozen=True)
class WindowFigures:
    """What the rules read over one window, per joint ``(n,)`` unless said otherwise.

    ``max_error`` (rad): the largest |error|; ``limit`` (rad): the band it is held to (the settling
    band, or the tracking band of a moving reference); ``swing_hz``: how often the error swings about
    its mean; ``chatter``: the share of ticks whose torque flips; ``saturated``: the share of the
    window's joint-ticks clipped (one number); ``moving``: whether the reference moves in the window.
    """

    start: float
    length: float
    max_error: np.ndarray
    limit: np.ndarray
    swing_hz: np.ndarray
    chatter: np.ndarray
    saturated: float
    moving: bool


def turning_points(x: np.ndarray, hysteresis: float) -> list[int]:
    """The samples where ``x`` (``(K,)``) turns: each peak or trough it then retreats from by more than ``hysteresis``.

    A zig-zag: the running extreme in the current direction is kept until ``x`` comes back from it by more
    than ``hysteresis``; then it is a turning point and the direction reverses.
    """
    out: list[int] = []
    direction, extreme = 0, 0  # +1 rising, -1 falling, 0 not yet moved; the sample of the running extreme
    x = x.tolist()  # Python floats: the same double arithmetic, without a numpy scalar per access
    for k in range(1, len(x)):
        if direction == 0:
            if abs(x[k] - x[0]) > hysteresis:
                direction, extreme = (1 if x[k] > x[0] else -1), k
            continue
        if (x[k] - x[extreme]) * direction > 0:
            extreme = k
        elif (x[extreme] - x[k]) * direction > hysteresis:
            out.append(extreme)
            direction, extreme = -direction, k
    return out


def swing_rate(error: np.ndarray, t: np.ndarray, hysteresis: float) -> np.ndarray:
    """Per joint, how often the error (``(K, n)`` rad, times ``(K,)`` s) swings, Hz.

    From its turning points (:func:`turning_points`, retreating by more than ``hysteresis``): with three or
    more (a full period), ``(turns - 1) / (2 (t_last - t_first))``, half a period between turns, which does
    not depend on how long the window is; with fewer, 0.
    """
    out = np.zeros(error.shape[1])
    for j in range(error.shape[1]):
        turns = turning_points(error[:, j], hysteresis)
        if len(turns) >= 3:
            out[j] = (len(turns) - 1) / (2.0 * (t[turns[-1]] - t[turns[0]]))
    return out


def flip_share(torque: np.ndarray, clipped: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Per joint, the share of ticks whose torque flips (``torque`` ``(K, n)`` Nm applied, ``clipped`` ``(K, n)``).

    A flip at tick k: the steps into and out of it reverse direction, both above ``step`` (Nm,
    ``(n,)``), or clipping starts or stops there. The share is over the ``K - 2`` ticks that have a
    step on both sides (0 with fewer).
    """
    if torque.shape[0] < 3:
        return np.zeros(torque.shape[1])
    delta = np.diff(torque, axis=0)
    large = np.abs(delta) > step
    reverses = (np.sign(delta[1:]) * np.sign(delta[:-1]) < 0) & large[1:] & large[:-1]
    toggles = clipped[1:-1] != clipped[:-2]
    return (reverses | toggles).mean(axis=0)


def window_figures(
    t: np.ndarray,
    error: np.ndarray,
    reference: np.ndarray,
    applied: np.ndarray,
    clipped: np.ndarray,
    limits: np.ndarray,
    rules: VerdictRules,
    *,
    period: float = 0.0,
) -> WindowFigures:
    """The window figures of one segment.

    ``t`` (``(K,)`` s from the segment's start), ``error`` and ``reference`` (``(K, n)`` rad: the error
    against what the segment holds or follows, and the reference as the segment defines it),
    ``applied`` (``(A, n)`` Nm, the torques applied from the segment's start, A = K or K - 1: the
    closing sample's is never applied), ``clipped`` (``(A, n)`` bool), ``limits`` (``(n,)`` Nm);
    ``period`` (s) the reference's period, if it repeats: the window holds at least one.
    """
    rows = rules.window_rows(t, period=period)
    ticks = rows[rows < applied.shape[0]]
    window_ref = reference[rows]
    moving = bool(np.any(np.ptp(window_ref, axis=0) > 0.0))
    limit = np.full(error.shape[1], rules.band)
    if moving:
        limit = np.maximum(rules.band, rules.tracking_fraction * np.ptp(reference, axis=0))
    return WindowFigures(
        start=float(t[rows[0]]),
        length=float(t[-1] - t[rows[0]]),
        max_error=np.abs(error[rows]).max(axis=0),
        limit=limit,
        swing_hz=swing_rate(error[rows], t[rows], rules.band / 2.0),
        chatter=flip_share(applied[ticks], clipped[ticks], rules.chatter_step * limits),
        saturated=float(clipped[ticks].mean()) if ticks.size else 0.0,
        moving=moving,
    )


def segment_verdict(status: str, figures: WindowFigures | None, rules: VerdictRules) -> str:
    """The verdict of one segment from its engine status and its window figures (None: too few samples)."""
    if status in ENDED:
        return status
    if figures is None:
        return "not_settled"
    if np.any(figures.chatter > rules.chatter_share):
        return "chattering"
    if figures.saturated > rules.saturated_fraction:
        return "saturated"
    outside = figures.max_error > figures.limit
    if figures.moving:
        return "lost" if np.any(outside) else "tracking"
    if np.any(outside & (figures.swing_hz >= rules.oscillation_min_hz)):
        return "oscillating"
    return "not_settled" if np.any(outside) else "settled"


@dataclass(frozen=True)
class TaskSpaceWindow:
    """What the task-space rule read over one window: the end effector's largest position error (m), the
    band it is held to (m), and whether its path moves in the window."""

    max_error: float
    limit: float
    moving: bool


def task_space_window(
    t: np.ndarray, error: np.ndarray, path: np.ndarray, rules: VerdictRules, *, period: float = 0.0
) -> TaskSpaceWindow:
    """The window of a segment of a path: ``t`` (``(K,)`` s from its start), ``error`` (``(K,)`` m, the end
    effector's distance from where the path puts it) and ``path`` (``(K, 3)`` m, the path's positions)."""
    rows = rules.window_rows(t, period=period)
    moving = bool(np.ptp(path[rows], axis=0).max() > 0.0)
    extent = float(np.ptp(path, axis=0).max())
    limit = max(rules.band_m, rules.tracking_fraction * extent) if moving else rules.band_m
    return TaskSpaceWindow(max_error=float(error[rows].max()), limit=limit, moving=moving)


def task_space_verdict(verdict: str, window: TaskSpaceWindow) -> str:
    """A cartesian segment's verdict: the joint-space ``verdict``'s diverged, interrupted, chattering or saturated
    stand; otherwise tracking / lost (the path moving) or settled / not_settled (holding) by ``window``."""
    if verdict in (*ENDED, "chattering", "saturated"):
        return verdict
    inside = window.max_error <= window.limit
    if window.moving:
        return "tracking" if inside else "lost"
    return "settled" if inside else "not_settled"


def worst(verdicts: list[str]) -> str:
    """The most severe of ``verdicts``."""
    return max(verdicts, key=SEVERITY.index)
