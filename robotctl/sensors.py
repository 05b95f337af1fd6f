"""What the controller sees of the joints: incremental-encoder positions, plus optional noise (numpy only).

A sensor model turns true joint positions into measured ones: :meth:`Encoders.measure`, the
encoder reading (whole counts) plus, if asked for, Gaussian noise drawn in advance from a seed
(:meth:`Encoders.draw_noise`). The engine applies the same operations inside its tick on
preallocated buffers, with the constants of :meth:`Encoders.quantum` and the drawn noise, and
rebuilds the measurements of a finished run from its true positions with :meth:`Encoders.measure`
(bit-identical). The velocity estimate is not the sensor's job: the engine takes the backward
difference of successive measurements (:func:`robotctl.logs.backward_difference`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robotctl.seeds import NOISE, generator


class Encoders:
    """Quantise joint positions to whole encoder counts (nearest count), per joint; then add noise.

    ``counts`` is counts per revolution, shape ``(n,)`` (or ``(B, n)``: one row per rollout);
    ``None`` means exact measurement. The resolution of joint i is ``2 pi / counts[i]`` rad.
    ``noise_std`` (rad, ``(n,)`` or ``(B, n)``; None or all zero: none) is the standard deviation
    of Gaussian noise added to each reading; ``noise_seed`` (one int, or one per rollout) seeds it:
    every rollout draws its own stream from its own seed, so its noise does not depend on the
    rollouts beside it, and rollouts with the same seed (the controllers of a comparison) see the
    same noise.
    """

    def __init__(
        self,
        counts: np.ndarray | None,
        *,
        noise_std: np.ndarray | None = None,
        noise_seed: int | Sequence[int] = 0,
    ) -> None:
        self.counts = None if counts is None else np.asarray(counts, dtype=float)
        if self.counts is None:
            self.resolution = None
            self._per_rad = None
        else:
            self.resolution = 2.0 * np.pi / self.counts
            self._per_rad = self.counts / (2.0 * np.pi)
        std = None if noise_std is None else np.asarray(noise_std, dtype=float)
        self.noise_std = None if std is None or not std.any() else std
        self.noise_seed = noise_seed

    @classmethod
    def stacked(cls, each: Sequence[Encoders], joints: int) -> Encoders:
        """One sensor model for B rollouts of ``joints`` joints: rollout ``b`` with ``each[b]``'s counts, noise and
        noise seed, as rows."""
        counts = None if each[0].counts is None else np.stack([e.counts for e in each])
        noise = [np.zeros(joints) if e.noise_std is None else e.noise_std for e in each]
        return cls(counts, noise_std=np.stack(noise), noise_seed=[int(e.noise_seed) for e in each])

    def rollout(self, i: int) -> Encoders:
        """The sensors of rollout ``i`` (themselves, unless something has a row per rollout)."""
        rows = self.counts is not None and self.counts.ndim == 2
        noise_rows = self.noise_std is not None and (self.noise_std.ndim == 2 or not isinstance(self.noise_seed, int))
        if not (rows or noise_rows):
            return self
        counts = self.counts[i] if rows else self.counts
        std = self.noise_std
        if std is not None and std.ndim == 2:
            std = std[i]
        seed = self.noise_seed if isinstance(self.noise_seed, int) else self.noise_seed[i]
        return Encoders(counts, noise_std=std, noise_seed=seed)

    def draw_noise(self, rows: int, size: int) -> np.ndarray | None:
        """The noise of a run of ``rows`` samples and ``size`` rollouts, ``(rows, size, n)`` rad; None without noise.

        Rollout ``b`` draws ``standard_normal((rows, n))`` from its seed's noise stream
        (:func:`robotctl.seeds.generator` with :data:`robotctl.seeds.NOISE`),
        times its standard deviations.
        """
        if self.noise_std is None:
            return None
        seeds = [self.noise_seed] * size if isinstance(self.noise_seed, int) else list(self.noise_seed)
        std = np.broadcast_to(self.noise_std, (size, self.noise_std.shape[-1]))
        draws = [generator(int(s), NOISE).standard_normal((rows, std.shape[1])) for s in seeds]
        return np.ascontiguousarray(np.stack(draws, axis=1) * std)

    def measure(self, q: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
        """Measured position (rad) for true position ``q`` (rad), any shape ending in ``n``; a new array.

        ``rint(q * counts / 2 pi) * (2 pi / counts)``, plus ``noise`` (as drawn by
        :meth:`draw_noise`, same shape as ``q``) when given: the engine's tick applies these very
        operations (on preallocated buffers, see :meth:`quantum`), so the values are bit-identical.
        """
        if self._per_rad is None:
            measured = np.array(q, dtype=float)
        else:
            measured = q * self._per_rad
            np.rint(measured, out=measured)
            measured *= self.resolution
        if noise is not None:
            measured += noise
        return measured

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
