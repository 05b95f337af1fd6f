"""Typed options of every IK method: the optimisers' own, damped least squares', and IK's defaults (set 3).

The optimisers' options are those of :mod:`robotctl.optim` (:class:`~robotctl.optim.GsoOptions`,
:class:`~robotctl.optim.GaOptions`, :class:`~robotctl.optim.PsoOptions`,
:class:`~robotctl.optim.CmaesOptions`); damped least squares has :class:`DlsOptions`. Every method
starts from :data:`SET3`, the second paper's set 3 (Table 3; cmaes, which the paper does not run,
gets PSO's population and budget), and takes ``iterations`` as its budget: ga generations, pso
iterations, cmaes generations, gso half GA and half PSO (``ga_iterations = iterations // 2``,
``pso_iterations`` the rest; either given too wins), dls damped least-squares steps over all its
restarts together.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from robotctl.errors import SpecError, UnknownNameError, whole_number
from robotctl.optim.options import MethodOptions, UnknownOptionError

if TYPE_CHECKING:
    from robotctl.optim import PsoOptions

IK_OPTION = "IK option"
"""How an IK option error starts ("IK option 'x' is not an option of gso; known: ...")."""


@dataclass(frozen=True, kw_only=True)
class DlsOptions(MethodOptions):
    """Options of the ``dls`` method: damped least squares from the box centre, then seeded random restarts.

    The budget ``iterations`` is :attr:`iterations` itself.
    """

    method: ClassVar[str] = "dls"
    context: ClassVar[str] = IK_OPTION

    restarts: int = 20
    """Descents from random points after the first one (from the box centre); >= 0."""
    steps: int = 60
    """Damped least-squares steps of one descent at most; >= 1."""
    damping: float = 1e-4
    """Initial Levenberg-Marquardt damping mu, m^2 (added to J J^T), adapted per step; finite, > 0."""
    iterations: int | None = None
    """Steps of all descents together at most (None: restarts + 1 descents of ``steps``); >= 0."""
    creep: int | None = None
    """Give a descent up when its residual (above 0.1 mm) has not halved in this many steps; None: never; >= 1."""

    def __post_init__(self) -> None:
        self._set(restarts=self._int("restarts", self.restarts, 0), steps=self._int("steps", self.steps, 1))
        if self.creep is not None:
            self._set(creep=self._int("creep", self.creep, 1))
        if self.iterations is not None:
            self._set(iterations=self._int("iterations", self.iterations, 0))
        damping = self.damping
        if (
            isinstance(damping, bool)
            or not isinstance(damping, int | float | np.integer | np.floating)
            or not (math.isfinite(damping) and damping > 0)
        ):
            raise SpecError(f"IK option damping of {self.method}: expected a finite number > 0, got {damping!r}")
        self._set(damping=float(damping))

    def _int(self, key: str, value: Any, minimum: int) -> int:
        return whole_number(value, what=f"IK option {key} of {self.method}", minimum=minimum)

    @property
    def total_iterations(self) -> int:
        """Steps at most: :attr:`iterations`, else every descent's :attr:`steps`."""
        return (self.restarts + 1) * self.steps if self.iterations is None else self.iterations


@dataclass(frozen=True, kw_only=True)
class AutoOptions(DlsOptions):
    """Options of the ``auto`` method: the ``dls`` method first; when none of its descents reaches the
    target without collision, the closest descent goes on (up to 300 steps, slow near a joint limit),
    then, for a goal orientation, descents from up to 100 uniform random starts (as its restarts), then a
    short PSO swarm (constricted, :class:`~robotctl.optim.PsoOptions`) over the box, its best finished by
    a damped least-squares descent.

    The budget ``iterations`` is the dls part's, as for ``dls``.
    """

    method: ClassVar[str] = "auto"

    swarm_population: int = 20
    """Particles of the fallback swarm; >= 2."""
    swarm_iterations: int = 60
    """Iterations of the fallback swarm; >= 0."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self._set(
            swarm_population=self._int("swarm_population", self.swarm_population, 2),
            swarm_iterations=self._int("swarm_iterations", self.swarm_iterations, 0),
        )

    def swarm(self) -> PsoOptions:
        """The fallback swarm's options."""
        from robotctl.optim import PsoOptions

        return PsoOptions(population=self.swarm_population, iterations=self.swarm_iterations)


class MethodDefaults(Mapping[str, MethodOptions]):
    """A read-only mapping of IK method -> its default options, each built on first lookup from its
    factory (so that a run loads only its own method's optimiser module)."""

    def __init__(self, factories: Mapping[str, Callable[[], MethodOptions]]) -> None:
        self._factories = dict(factories)
        self._built: dict[str, MethodOptions] = {}

    def __getitem__(self, method: str) -> MethodOptions:
        if method not in self._built:
            self._built[method] = self._factories[method]()
        return self._built[method]

    def __iter__(self) -> Iterator[str]:
        return iter(self._factories)

    def __len__(self) -> int:
        return len(self._factories)


def _optimiser_defaults(options: str, **values: float) -> Callable[[], MethodOptions]:
    """A factory of :mod:`robotctl.optim`'s options class named ``options`` with ``values`` (the optimiser's module
    imported when it is called)."""

    def build() -> MethodOptions:
        import robotctl.optim

        return getattr(robotctl.optim, options)(**values)

    return build


SET3: Mapping[str, MethodOptions] = MethodDefaults(
    {
        "gso": _optimiser_defaults(
            "GsoOptions", population=40, ga_iterations=300, pso_iterations=300, crossover=0.7, mutation=0.3
        ),
        "ga": _optimiser_defaults("GaOptions", population=40, iterations=400, crossover=0.7, mutation=0.3),
        "pso": _optimiser_defaults("PsoOptions", population=40, iterations=400),
        "cmaes": _optimiser_defaults("CmaesOptions", population=40, iterations=400),  # not in the paper: pso's budget
        "dls": lambda: DlsOptions(restarts=20, steps=60, damping=1e-4),
        "auto": lambda: AutoOptions(
            restarts=20, steps=60, damping=1e-4, creep=8, swarm_population=20, swarm_iterations=60
        ),
    }
)
"""Default options per IK method: the second paper's set 3 (Table 3) for the optimisers (cmaes: pso's 40 x 400);
dls and auto (not the paper's) their own. Each is built on first lookup."""

METHODS = tuple(SET3)
"""IK methods: gso, ga, pso, cmaes, dls, auto."""


def check_method(method: str) -> str:
    """``method`` if it is an IK method, else UnknownNameError listing :data:`METHODS`."""
    if method not in METHODS:
        raise UnknownNameError("IK method", method, list(METHODS))
    return method


def method_options(method: str) -> set[str]:
    """Names of the options ``method`` takes (``options=`` of :meth:`IkSolver.solve`), ``iterations`` included."""
    return set(type(SET3[check_method(method)]).names())


def resolve_options(method: str, options: Mapping[str, Any] | MethodOptions | None) -> MethodOptions:
    """The checked options of one run of ``method``: its :data:`SET3` defaults with ``options`` on top.

    ``options`` is a mapping (names as :func:`method_options`, ``iterations`` the budget, see the
    module docstring) or already an options object of ``method``'s type, used as it is. A name
    the method does not take is an :class:`~robotctl.optim.UnknownOptionError` ("IK option ... is
    not an option of gso; known: ..."), a bad value a one-line error naming the option.
    """
    defaults = SET3[check_method(method)]
    if isinstance(options, MethodOptions):
        if type(options) is not type(defaults):
            raise SpecError(f"IK options of {method}: expected {type(defaults).__name__}, got {type(options).__name__}")
        return options
    try:
        return type(defaults).from_mapping(options, defaults=defaults)
    except UnknownOptionError as exc:
        raise exc.within(IK_OPTION) from None
