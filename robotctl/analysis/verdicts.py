"""What became of a controller on a segment: one word beside the engine's status.

In order of severity (a segment gets the first that applies, the run the worst of its segments):

- ``failed``, ``diverged``, ``interrupted``: the engine's status (a user law's fault, a divergence, Ctrl-C);
- ``saturated``: more than ``saturated_fraction`` of the segment's joint-ticks clipped;
- ``oscillating``: in the last ``oscillation_window`` of the segment some joint's error changed
  sign more than ``oscillation_sign_changes`` times (samples inside the settling band are skipped,
  so dithering within it does not count);
- ``not_settled``: some joint's error at the end of the segment is outside the settling band;
- ``settled``: every joint within the band at the end.

Thresholds are the spec's ``metrics:`` keys (defaults in :mod:`robotctl.spec`).
"""

from __future__ import annotations

import numpy as np

SEVERITY = ("settled", "not_settled", "oscillating", "saturated", "interrupted", "diverged", "failed")
"""Verdicts from the mildest to the worst."""


def sign_changes(error: np.ndarray, band: float) -> np.ndarray:
    """Sign changes of each joint's error (``(K, n)``, rad) among the samples outside +-``band``, ``(n,)``."""
    out = np.zeros(error.shape[1], dtype=int)
    for j in range(error.shape[1]):
        e = error[np.abs(error[:, j]) > band, j]
        out[j] = int(np.count_nonzero(np.signbit(e[1:]) != np.signbit(e[:-1])))
    return out


def segment_verdict(
    *,
    status: str,
    final_error: np.ndarray,
    band: float,
    saturated_fraction: float,
    saturation_limit: float,
    changes: np.ndarray,
    max_changes: int,
) -> str:
    """The verdict of one segment; errors in rad, the band in rad, fractions in [0, 1]."""
    if status in ("failed", "diverged", "interrupted"):
        return status
    if saturated_fraction > saturation_limit:
        return "saturated"
    if np.any(changes > max_changes):
        return "oscillating"
    if np.any(np.abs(final_error) > band):
        return "not_settled"
    return "settled"


def worst(verdicts: list[str]) -> str:
    """The most severe of ``verdicts``."""
    return max(verdicts, key=SEVERITY.index)
