"""The one seed-stream scheme: how a seed becomes random numbers, and seeds for repeated runs (numpy only).

Every random choice of robotctl flows from a seed (the spec's, or a section's own:
:func:`robotctl.build.section_seeds`) through these three functions, and nothing else draws:

- :func:`generator`: numpy's ``default_rng(seed)``, or for a named stream ``default_rng([seed, key])``
  (key: the stream's number, or the CRC-32 of its text), so that the draws of one purpose (the
  sensor noise, a sweep's samples, one bootstrap interval) are not the stream of another's from the
  same seed, and adding a purpose changes no other's numbers. The task's set-points, the optimisers,
  IK and the check's gravity samples draw from the plain stream;
- :func:`derived_seeds`: ``count`` seeds from one by ``SeedSequence(seed).generate_state(count)``
  (repeats of a study, IK attempts and waypoints); the first ``k`` of ``count`` are those of ``k``,
  so adding runs keeps the seeds of the runs before;
- :func:`spawned_seeds`: ``count`` seeds per group from one by ``SeedSequence(seed).spawn(groups)``
  (IK statistics: each target its own runs' seeds, independent of the other targets).
"""

from __future__ import annotations

import zlib

import numpy as np

NOISE = 0x5E45
"""The stream of the sensor noise (:meth:`robotctl.sensors.Encoders.draw_noise`)."""

SWEEP = 0x5EE9
"""The stream of a sweep's random draws (:func:`robotctl.sweep.plan.plan_sweep`)."""


def generator(seed: int, stream: int | str | None = None) -> np.random.Generator:
    """The generator of ``seed``'s ``stream``: ``default_rng(seed)`` without one, else ``default_rng([seed, key])``,
    key the stream's number or the CRC-32 of its text (UTF-8)."""
    if stream is None:
        return np.random.default_rng(seed)
    key = zlib.crc32(stream.encode()) if isinstance(stream, str) else stream
    return np.random.default_rng([seed, key])


def derived_seeds(seed: int, count: int) -> list[int]:
    """``count`` independent seeds (ints in [0, 2^32)) from one: ``SeedSequence(seed).generate_state(count)``."""
    return [int(s) for s in np.random.SeedSequence(int(seed)).generate_state(count)]


def spawned_seeds(seed: int, groups: int, count: int) -> list[list[int]]:
    """``count`` seeds for each of ``groups``: group ``g``'s are
    ``SeedSequence(seed).spawn(groups)[g].generate_state(count)``."""
    return [[int(s) for s in child.generate_state(count)] for child in np.random.SeedSequence(seed).spawn(groups)]
