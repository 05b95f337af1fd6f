"""Typed options of a method: one frozen dataclass per optimiser (and per IK method), built from a mapping.

A method's options are the fields of one frozen dataclass (:class:`MethodOptions` subclass), each
with its default and a docstring with its unit. An instance is always valid: the constructor
checks every value (:class:`~robotctl.errors.RobotctlError` naming the option) and normalises
it (integers to ``int``, numbers to ``float``, pairs to tuples of floats).

:meth:`MethodOptions.from_mapping` is the one way from untyped settings (a YAML section, CLI
``key=value`` pairs) to options: it rejects a name the method does not take
(:class:`UnknownOptionError`, which lists the ones it does) and applies the *iterations budget*:
``iterations`` is a name every method takes, the method's whole budget of iterations, turned
into its own fields by :meth:`MethodOptions.split_budget` (GSO: half GA, half PSO). A field given
explicitly wins over the budget.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Self

from robotctl.errors import RobotctlError, SpecError
from robotctl.optim.checks import MAX_COUNT, check_int

BUDGET = "iterations"
"""The option name every method takes: its whole iteration budget (see :meth:`MethodOptions.split_budget`)."""


class UnknownOptionError(SpecError):
    """An option name the method does not take (or none of several methods takes); the message lists the known ones.

    Attributes:
        option: the name given.
        method: the method (``str``: "... is not an option of gso") or the methods (``tuple``:
            "... is an option of none of ga, pso") it was given to.
        known: the names they do take, sorted.
        context: what the message starts with, before the quoted name: ``"optimiser option"``,
            ``"IK option"``, or a CLI flag such as ``"--option"``.
    """

    def __init__(
        self, option: str, method: str | tuple[str, ...], known: Iterable[str], *, context: str = "optimiser option"
    ) -> None:
        self.option = option
        self.method = method
        self.known = tuple(sorted(set(known)))
        self.context = context
        if isinstance(method, str):
            where = f"is not an option of {method}"
        else:
            where = f"is an option of none of {', '.join(method)}"
        super().__init__(f"{context} {option!r} {where}; known: {', '.join(self.known)}")

    def within(self, context: str) -> UnknownOptionError:
        """The same error, its message starting with ``context`` (e.g. ``"--option"``) instead."""
        return UnknownOptionError(self.option, self.method, self.known, context=context)

    def __reduce__(self) -> tuple[Any, ...]:  # picklable (worker processes), despite the keyword argument
        return (_unknown_option, (self.option, self.method, self.known, self.context))


def _unknown_option(
    option: str, method: str | tuple[str, ...], known: Iterable[str], context: str
) -> UnknownOptionError:
    return UnknownOptionError(option, method, known, context=context)


def split_options(
    options: Mapping[str, Any] | None, known: Mapping[str, Iterable[str]], *, context: str = "optimiser option"
) -> dict[str, dict[str, Any]]:
    """One options mapping shared by several methods -> per method, the part with the names it takes.

    ``known`` maps each method to the names it takes (``Options.names()``). A name that none of
    them takes is an :class:`UnknownOptionError` ("... is an option of none of ga, pso; known:
    ..."), its message starting with ``context``.
    """
    given = dict(options or {})
    names = {m: set(k) for m, k in known.items()}
    for key in given:
        if not any(key in n for n in names.values()):
            raise UnknownOptionError(key, tuple(names), set().union(*names.values()), context=context)
    return {m: {k: v for k, v in given.items() if k in n} for m, n in names.items()}


@dataclass(frozen=True, kw_only=True)
class MethodOptions:
    """Base of every method's options; subclasses declare the fields and check them in ``__post_init__``."""

    method: ClassVar[str] = ""
    """Registry name of the method these options belong to (used in messages)."""

    context: ClassVar[str] = "optimiser option"
    """What an unknown-option message starts with (see :class:`UnknownOptionError`)."""

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Every name :meth:`from_mapping` takes, sorted: the fields and ``iterations`` (the budget)."""
        return tuple(sorted({f.name for f in dataclasses.fields(cls)} | {BUDGET}))

    @classmethod
    def split_budget(cls, iterations: object) -> dict[str, Any]:
        """The fields an iterations budget sets; here ``iterations`` itself (GSO overrides this)."""
        return {BUDGET: iterations}

    @classmethod
    def from_mapping(
        cls,
        mapping: Mapping[str, Any] | None = None,
        *,
        population: int | None = None,
        iterations: int | None = None,
        defaults: Self | None = None,
    ) -> Self:
        """Options from ``defaults`` (None: the class's) with ``population``, the budget and ``mapping`` on top.

        ``iterations`` (argument, or the mapping's ``iterations`` key, which wins) is the method's
        whole budget, split into fields by :meth:`split_budget`; a field named in ``mapping``
        wins over both the budget and ``population``. A name the method does not take is an
        :class:`UnknownOptionError` listing the known ones; a bad value is a RobotctlError naming
        the option.
        """
        given = dict(mapping or {})
        known = cls.names()
        for key in given:
            if key not in known:
                raise UnknownOptionError(key, cls.method, known, context=cls.context)
        values: dict[str, Any] = {}
        if population is not None:
            if "population" not in known:
                raise UnknownOptionError("population", cls.method, known, context=cls.context)
            values["population"] = population
        budget = given.pop(BUDGET, iterations)
        if budget is not None:
            values.update(cls.split_budget(budget))
        values.update(given)
        base = cls() if defaults is None else defaults
        if type(base) is not cls:
            raise RobotctlError(
                f"{cls.__name__}.from_mapping: defaults must be {cls.__name__}, found {type(base).__name__}"
            )
        return dataclasses.replace(base, **values)

    @property
    def total_iterations(self) -> int:
        """Iterations the method runs at most, every phase together (progress bars)."""
        raise NotImplementedError(f"{type(self).__name__} does not say its total iterations")

    def as_dict(self) -> dict[str, Any]:
        """The fields as a plain dict, in declaration order (for summaries and YAML)."""
        return dataclasses.asdict(self)

    def _set(self, **values: Any) -> None:
        """Store checked, normalised values on the frozen instance (``__post_init__`` only)."""
        for name, value in values.items():
            object.__setattr__(self, name, value)


@dataclass(frozen=True, kw_only=True)
class OptimOptions(MethodOptions):
    """Options of a population-based optimiser of :mod:`robotctl.optim`: every one has a population."""

    population: int
    """Candidates evaluated per iteration (particles, individuals); >= 2."""

    def __post_init__(self) -> None:
        self._set(population=check_int("population", self.population, 2, maximum=MAX_COUNT))

    @property
    def evaluations(self) -> int:
        """Candidates a whole run evaluates (objective rows, rollouts when tuning), iteration 0 included.

        A run stopped early (callback, ``tol``) evaluates fewer; this is the budget it was given.
        """
        raise NotImplementedError(f"{type(self).__name__} does not say its evaluations")


@dataclass(frozen=True, kw_only=True)
class WholePopulationOptions(OptimOptions):
    """Options of a method that evaluates its whole population every iteration (PSO, CMA-ES).

    Its budget ``iterations`` is :attr:`iterations` itself; nfev = population * (iterations + 1)
    unless the run stops early. The defaults are the first paper's tuning budget, 25 x 15.
    """

    population: int = 25
    """Candidates per iteration (particles, samples); >= 2."""
    iterations: int = 15
    """Iterations after the initial population; >= 0."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self._set(iterations=check_int("iterations", self.iterations, 0, maximum=MAX_COUNT))

    @property
    def total_iterations(self) -> int:
        """Iterations: :attr:`iterations`."""
        return self.iterations

    @property
    def evaluations(self) -> int:
        """Candidates evaluated by a whole run: population * (iterations + 1)."""
        return self.population * (self.iterations + 1)
