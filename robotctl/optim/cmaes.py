"""CMA-ES (covariance matrix adaptation evolution strategy) through the ``cma`` library.

CMA-ES is the standard baseline for continuous black-box minimisation: each generation samples
``population`` candidates from a multivariate normal N(m, sigma^2 C), and the best half (weighted)
moves the mean m, adapts the step size sigma (cumulative step-size adaptation) and the covariance
C (rank-one and rank-mu updates; with ``active`` also the negative update of the worst). The
algorithm is Hansen's, from ``cma.CMAEvolutionStrategy`` (``ask`` / ``tell``); robotctl adds only
the contract of :mod:`robotctl.optim.base`.

How it sits in that contract:

- iteration 0 is the driver's initial population (uniform in the box, the injected rows first),
  as for every method; the strategy's initial mean is the best of it (so an injected starting
  point that beats the random ones is where the search starts) and its initial step size is
  ``sigma0`` times the box width, per dimension;
- the search runs in the unit cube: x = lower + (upper - lower) u, u in [0, 1]^dim, so one sigma0
  is the same fraction of every dimension's range;
- the box: ``cma``'s ``BoundTransform`` (its default boundary handler). The strategy samples an
  unbounded genotype and maps it into [0, 1]^dim by a smooth piecewise linear / quadratic
  transformation, the identity in the interior; the candidates ``ask`` returns are therefore in
  the box, and they are exactly the rows evaluated and told back. (``BoundPenalty`` instead
  returns candidates outside the box, which would have to be repaired before they are evaluated,
  so that the strategy learns from points other than the ones it proposed.) The rows are clipped
  once more after the affine map, against rounding only. An optimum on a wall is approached
  smoothly, to about 1e-12 of the width, rather than clipped onto it;
- randomness: every normal draw comes from the run's one ``np.random.Generator`` (``cma``'s
  ``randn`` option; its ``seed`` option is NaN, so numpy's global random state is never seeded
  or read): the same seed gives the same candidates;
- the budget: exactly ``iterations`` generations of ``population`` candidates, nfev =
  population * (iterations + 1); ``cma``'s own termination criteria (tolfun, tolx, stagnation)
  are not consulted, so every method spends the budget it was given (``tol`` and the callback
  still stop a run early, as for the others).

``cma`` is imported when a run starts (importing it costs about a second: it loads matplotlib).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from robotctl.optim.base import (
    Box,
    Callback,
    Objective,
    Optimiser,
    OptimResult,
    Phase,
    register_optimiser,
)
from robotctl.optim.checks import check_bool, check_float
from robotctl.optim.options import WholePopulationOptions


class EvolutionPhase:
    """One ``cma.CMAEvolutionStrategy`` over the unit cube of a box (see the module docstring).

    Args:
        box: search box.
        iterations: generations to run (each evaluates ``population`` candidates).
        population: candidates per generation (cma's ``popsize``, lambda); >= 2.
        sigma0: initial step size as a fraction of the box width (the same in every dimension).
        active: active CMA (the negative covariance update of the worst candidates).
    """

    def __init__(
        self, box: Box, *, iterations: int, population: int, sigma0: float, active: bool, name: str = "cmaes"
    ) -> None:
        self.box = box
        self.iterations = iterations
        self.population_size = population
        self.sigma0 = sigma0
        self.active = active
        self.name = name
        self._es: Any = None
        self._asked: list[np.ndarray] = []
        self.X = np.empty((0, box.dim))
        self.F = np.empty(0)

    def begin(self, rng: np.random.Generator, X: np.ndarray, F: np.ndarray) -> None:
        import cma

        self.X, self.F = np.array(X, dtype=float), np.array(F, dtype=float)
        box = self.box
        mean = (self.X[int(np.argmin(self.F))] - box.lower) / box.width

        def randn(*shape: int) -> np.ndarray:
            return rng.standard_normal(shape)

        options = {
            "bounds": [0.0, 1.0],
            "BoundaryHandler": cma.BoundTransform,
            "popsize": self.population_size,
            "CMA_active": self.active,
            "randn": randn,
            "seed": math.nan,  # never touch numpy's global random state
            "maxiter": math.inf,  # the driver counts the iterations
            "verbose": -9,
            "verb_disp": 0,
            "verb_log": 0,  # no outcmaes/ folder
        }
        self._es = cma.CMAEvolutionStrategy(np.clip(mean, 0.0, 1.0), self.sigma0, options)

    def ask(self, rng: np.random.Generator) -> np.ndarray:
        self._asked = self._es.ask()
        U = np.array(self._asked, dtype=float)
        box = self.box
        return box.clip(box.lower + box.width * U)

    def tell(self, X: np.ndarray, F: np.ndarray) -> np.ndarray:
        self._es.tell(self._asked, F.tolist())  # inf (infeasible) ranks last
        self.X, self.F = np.array(X, dtype=float), np.array(F, dtype=float)
        return self.F

    def population(self) -> tuple[np.ndarray, np.ndarray]:
        return self.X.copy(), self.F.copy()


@dataclass(frozen=True, kw_only=True)
class CmaesOptions(WholePopulationOptions):
    """Options of CMA-ES (``cma`` library); defaults: the first paper's tuning budget, 25 x 15.

    ``population`` is lambda, the candidates per generation (cma's own default would be
    4 + 3 ln dim), ``iterations`` the generations after the initial population, the budget
    itself; nfev = population * (iterations + 1) unless the run stops early.
    """

    method: ClassVar[str] = "cmaes"

    sigma0: float = 0.25
    """Initial step size as a fraction of the box width (upper - lower), in (0, 1]; cma advises 1/4 of the range."""
    active: bool = True
    """Active CMA: the covariance is also pushed away from the worst candidates (cma's default)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self._set(
            sigma0=check_float("sigma0", self.sigma0, 0.0, 1.0, open_low=True),
            active=check_bool("active", self.active),
        )


def cmaes_phases(box: Box, options: CmaesOptions) -> list[Phase]:
    """The one evolution-strategy phase of :func:`cmaes`."""
    return [
        EvolutionPhase(
            box,
            iterations=options.iterations,
            population=options.population,
            sigma0=options.sigma0,
            active=options.active,
        )
    ]


def cmaes(
    objective: Objective,
    lower: object,
    upper: object,
    *,
    population: int = 25,
    iterations: int = 15,
    seed: int = 0,
    sigma0: float = 0.25,
    active: bool = True,
    initial: object = None,
    callback: Callback | None = None,
    tol: float | None = None,
) -> OptimResult:
    """Minimise ``objective`` over the box [lower, upper] by CMA-ES (the ``cma`` library).

    The keyword form of ``CMAES.run(objective, lower, upper, CmaesOptions(...), seed=...)``: the
    options are those of :class:`CmaesOptions` (units and defaults there), the other arguments
    those of :meth:`robotctl.optim.base.Optimiser.run`. The strategy starts at the best of the
    initial population with step size sigma0 * (upper - lower); candidates are mapped into the box
    by cma's BoundTransform; see the module docstring.
    """
    return CMAES.call(locals())  # every parameter, forwarded: the options and run's arguments


CMAES = register_optimiser(Optimiser("cmaes", CmaesOptions, cmaes_phases, cmaes, imports=("cma",)))
"""CMA-ES in the registry."""
