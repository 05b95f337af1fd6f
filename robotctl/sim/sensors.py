"""What the controller sees: incremental-encoder positions and backward-difference velocity."""

from __future__ import annotations

import numpy as np


class Encoders:
    """Quantise joint positions to whole encoder counts (nearest count), per joint.

    ``counts`` is counts per revolution, shape ``(n,)``; ``None`` means exact measurement.
    The resolution of joint i is ``2 pi / counts[i]`` rad.
    """

    def __init__(self, counts: np.ndarray | None) -> None:
        self.counts = None if counts is None else np.asarray(counts, dtype=float)
        if self.counts is None:
            self.resolution = None
            self._per_rad = None
        else:
            self.resolution = 2.0 * np.pi / self.counts
            self._per_rad = self.counts / (2.0 * np.pi)

    def measure(self, q: np.ndarray) -> np.ndarray:
        """Measured position (rad) for true position ``q`` (rad), shape ``(n,)`` or ``(B, n)``."""
        if self._per_rad is None:
            return np.array(q, dtype=float)
        counts = q * self._per_rad
        np.rint(counts, out=counts)
        counts *= self.resolution
        return counts
