"""Box-bounded, batched, seeded minimisers: PSO, GA, GSO (GA then PSO) in numpy, CMA-ES through ``cma``.

Using an optimiser (tuning, IK, anything else)
----------------------------------------------

Each optimiser is registered by name in :data:`OPTIMISERS` as an :class:`Optimiser` record:
``.name``, ``.options`` (its frozen options dataclass: :class:`PsoOptions`, :class:`GaOptions`,
:class:`GsoOptions`, :class:`CmaesOptions`; every field with its default, unit and check), ``.run(objective, lower,
upper, options, *, seed, initial=None, callback=None, tol=None) -> OptimResult`` and
``.function`` (the keyword form below). Two steps, untyped settings to a result::

    options = optimiser_options("gso", {"crossover": 0.8}, population=25, iterations=15)
    # GsoOptions(population=25, ga_iterations=7, pso_iterations=8, crossover=0.8, ...)
    options.total_iterations          # 15: GA + PSO iterations, for a progress bar
    options.evaluations               # 25 + 7 * 23 + 8 * 25 = 386 candidates (rollouts), iteration 0 included
    result = run_optimiser("gso", objective, lower, upper, options, seed=0, initial=x0[None], callback=cb)
    options.as_dict()                 # the fields, for a summary

:func:`optimiser_options` (``Options.from_mapping``) is the one place the settings are checked:
an unknown name is an :class:`UnknownOptionError` (a :class:`~robotctl.errors.SpecError`)
naming the option and the method and listing the known names (``exc.within("tune.options:
option")`` rewords its start for the caller's context); a bad value is a RobotctlError naming the option.
``iterations`` is the *budget* every method takes: ga generations, pso iterations, cmaes generations, and for gso
``ga_iterations = iterations // 2``, ``pso_iterations = iterations - iterations // 2``; a field
given explicitly in the mapping (``ga_iterations``, ``population``, ...) wins over the budget and
the ``population`` argument. Defaults other than the dataclass's: ``defaults=`` of
``from_mapping`` (IK starts from the second paper's set 3).

The keyword forms ``pso(objective, lower, upper, *, population=25, iterations=15, seed=0, ...)``,
``ga(...)``, ``gso(...)``, ``cmaes(...)`` (and :func:`get_optimiser`, which returns them) build the options from
their keywords and call ``run``: same checks, same numbers.

See :mod:`robotctl.optim.base` for the shared contract (objective shape, iteration numbering,
callback, tolerance, history).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from robotctl.errors import RobotctlError
from robotctl.lazy_exports import lazy_exports
from robotctl.optim.options import MethodOptions, OptimOptions, UnknownOptionError, split_options

_EXPORTS = {
    "base": ("OPTIMISERS", "IterationRecord", "Optimiser", "OptimResult"),
    "cmaes": ("CmaesOptions", "cmaes"),
    "ga": ("GaOptions", "ga"),
    "gso": ("GsoOptions", "gso"),
    "pso": ("PsoOptions", "pso"),
}
"""Submodule -> the public names it defines (imported on first use: a caller loads only the optimisers it
uses, and one that only needs the options classes' base, no registry)."""

__all__ = [
    "OPTIMISERS",
    "CmaesOptions",
    "GaOptions",
    "GsoOptions",
    "IterationRecord",
    "MethodOptions",
    "OptimOptions",
    "OptimResult",
    "Optimiser",
    "PsoOptions",
    "UnknownOptionError",
    "cmaes",
    "ga",
    "get_optimiser",
    "gso",
    "optimiser_options",
    "options_within",
    "pso",
    "run_optimiser",
    "split_options",
]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)


def get_optimiser(name: str) -> Callable[..., OptimResult]:
    """The keyword form of the optimiser ``name`` (e.g. :func:`pso`); UnknownNameError listing the known names."""
    from robotctl.optim.base import OPTIMISERS

    return OPTIMISERS.get(name).function


def optimiser_options(
    method: str,
    mapping: Mapping[str, Any] | None = None,
    *,
    population: int | None = None,
    iterations: int | None = None,
) -> OptimOptions:
    """The checked options of ``method``: its defaults, then ``population``, the ``iterations`` budget, ``mapping``.

    See the module docstring for the budget rule and the errors (``Options.from_mapping``).
    """
    from robotctl.optim.base import OPTIMISERS

    return OPTIMISERS.get(method).options.from_mapping(mapping, population=population, iterations=iterations)


def options_within(
    method: str, mapping: Mapping[str, Any] | None = None, *, population: int, evaluations: int
) -> OptimOptions:
    """``method``'s options at ``population`` with the largest ``iterations`` budget that evaluates <= ``evaluations``.

    How methods get an equal budget of objective evaluations (rollouts): PSO and CMA-ES evaluate
    the whole population every iteration, GA and GSO's GA phase keep their elites without
    evaluating them again, so at the same population they fit more iterations into the same
    evaluations. ``mapping`` is applied as in :func:`optimiser_options` (it must not set the
    iteration fields itself). RobotctlError when not even iteration 0 (``population``) fits.
    """
    n = 0
    best = optimiser_options(method, mapping, population=population, iterations=0)
    if best.evaluations > evaluations:
        raise RobotctlError(
            f"optimiser budget: {method} evaluates {best.evaluations} candidates before its first iteration, "
            f"more than the {evaluations} given"
        )
    while True:
        grown = optimiser_options(method, mapping, population=population, iterations=n + 1)
        if grown.evaluations > evaluations or grown.evaluations == best.evaluations:
            return best
        best, n = grown, n + 1


def run_optimiser(
    method: str,
    objective: Objective,
    lower: object,
    upper: object,
    options: OptimOptions,
    *,
    seed: int,
    initial: object = None,
    callback: Callback | None = None,
    tol: float | None = None,
) -> OptimResult:
    """Minimise ``objective`` over [lower, upper] by ``method`` with ``options`` (:meth:`Optimiser.run`)."""
    from robotctl.optim.base import OPTIMISERS

    return OPTIMISERS.get(method).run(
        objective, lower, upper, options, seed=seed, initial=initial, callback=callback, tol=tol
    )


if TYPE_CHECKING:
    from robotctl.optim.base import OPTIMISERS, Callback, IterationRecord, Objective, Optimiser, OptimResult
    from robotctl.optim.cmaes import CmaesOptions, cmaes
    from robotctl.optim.ga import GaOptions, ga
    from robotctl.optim.gso import GsoOptions, gso
    from robotctl.optim.pso import PsoOptions, pso
