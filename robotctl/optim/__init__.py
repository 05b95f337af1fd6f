"""Box-bounded, batched, seeded minimisers: PSO, GA and GSO (GA then PSO), pure numpy.

Each optimiser is ``method(objective, lower, upper, *, population, ..., seed, initial, callback,
tol) -> OptimResult``, registered by name in :data:`OPTIMIZERS`; see :mod:`robotctl.optim.base`
for the shared contract (objective shape, iteration numbering, callback, tolerance, history).
"""

from __future__ import annotations

from collections.abc import Callable

from robotctl.optim.base import OPTIMIZERS, IterationRecord, OptimResult
from robotctl.optim.ga import ga
from robotctl.optim.gso import gso
from robotctl.optim.pso import pso

__all__ = ["OPTIMIZERS", "IterationRecord", "OptimResult", "ga", "get_optimizer", "gso", "pso"]


def get_optimizer(name: str) -> Callable[..., OptimResult]:
    """The optimiser registered as ``name``; UnknownNameError (listing the known names) otherwise."""
    return OPTIMIZERS.get(name)
