"""What the controller sees of the joints: incremental-encoder positions (numpy only).

A sensor model turns true joint positions into measured ones: :meth:`Encoders.measure`. The
engine applies the same operations inside its tick on preallocated buffers, with the constants of
:meth:`Encoders.quantum`, and rebuilds the measurements of a finished run from its true positions
with :meth:`Encoders.measure` (bit-identical). The velocity estimate is not the sensor's job: the
engine takes the backward difference of successive measurements
(:func:`robotctl.trajectory.backward_difference`).
"""

from __future__ import annotations

import numpy as np


class Encoders:
    """Quantise joint positions to whole encoder counts (nearest count), per joint.

    ``counts`` is counts per revolution, shape ``(n,)`` (or ``(B, n)``: one row per rollout);
    ``None`` means exact measurement. The resolution of joint i is ``2 pi / counts[i]`` rad.
    """

    def __init__(self, counts: np.ndarray | None) -> None:
        self.counts = None if counts is None else np.asarray(counts, dtype=float)
        if self.counts is None:
            self.resolution = None
            self._per_rad = None
        else:
            self.resolution = 2.0 * np.pi / self.counts
            self._per_rad = self.counts / (2.0 * np.pi)

    def rollout(self, i: int) -> Encoders:
        """The encoders of rollout ``i`` (themselves, unless the counts have a row per rollout)."""
        if self.counts is None or self.counts.ndim == 1:
            return self
        return Encoders(self.counts[i])

    def measure(self, q: np.ndarray) -> np.ndarray:
        """Measured position (rad) for true position ``q`` (rad), any shape ending in ``n``; a new array.

        ``rint(q * counts / 2 pi) * (2 pi / counts)``: the engine's tick applies these very
        operations (on preallocated buffers, see :meth:`quantum`), so the values are bit-identical.
        """
        if self._per_rad is None:
            return np.array(q, dtype=float)
        counts = q * self._per_rad
        np.rint(counts, out=counts)
        counts *= self.resolution
        return counts

    def quantum(self, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray] | None:
        """(counts per rad, rad per count) broadcast to ``shape`` and contiguous; None for exact measurement.

        Operands of one shape keep numpy's per-call cost at its minimum (broadcasting a ``(n,)``
        vector against ``(B, n)`` costs more than the arithmetic), which is what the engine's tick
        needs.
        """
        if self._per_rad is None:
            return None
        return (
            np.ascontiguousarray(np.broadcast_to(self._per_rad, shape)),
            np.ascontiguousarray(np.broadcast_to(self.resolution, shape)),
        )
