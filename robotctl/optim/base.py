"""Shared machinery of the optimisers: box, seeded start, driver loop, history, results.

Every optimiser in :mod:`robotctl.optim` minimises a *batched* objective over a box::

    objective(X) -> F     X: (population, dim) float, F: (population,) float, lower is better

``F`` may hold ``inf`` for an infeasible candidate; ``nan`` is read as ``inf``. The objective
receives a read-only array; every row of it lies inside ``[lower, upper]``.

A method is a sequence of *phases* (PSO is one swarm phase, GA one genetic phase, GSO a genetic
phase followed by a swarm phase). A phase is a small stateful object with four methods
(:class:`Phase`): ``begin`` takes the evaluated population handed over by the driver (the initial
population, or the previous phase's final one), ``ask`` proposes the next rows to evaluate,
``tell`` takes their fitness, ``population`` hands the current population on. :func:`minimise`
owns everything else, once: bounds, the random generator, the initial population with injected
rows, evaluation counting, best-so-far tracking, the history, the callback and the tolerance.
An optimiser is registered in :data:`OPTIMISERS` as an :class:`Optimiser`: its options type
(:mod:`robotctl.optim.options`), its phases, and :meth:`Optimiser.run`, which is this driver.

Iteration numbering: iteration 0 is the evaluation of the initial population; each later
iteration is one ``ask``/evaluate/``tell`` round of the current phase. ``callback(record)`` is
called after every iteration, 0 included; a truthy return stops the run after that iteration
(``stopped_early=True``). With ``tol`` set, the run stops as soon as the best fitness is
``<= tol`` (``converged=True``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from robotctl.errors import RobotctlError
from robotctl.optim.checks import check_float, check_int
from robotctl.optim.options import OptimOptions
from robotctl.registry import Registry
from robotctl.seeds import generator

Objective = Callable[[np.ndarray], np.ndarray]
"""Batched objective: (population, dim) float -> (population,) float, lower is better."""

Callback = Callable[["IterationRecord"], "bool | None"]
"""Called after every iteration; returning True stops the run after that iteration."""


@dataclass(slots=True)
class IterationRecord:
    """What one iteration left behind.

    Attributes:
        iteration: 0 for the initial population, then 1, 2, ... across all phases.
        best: best fitness found so far (over every evaluation up to this iteration).
        mean: mean of the finite fitnesses of this iteration's population (nan if none is finite).
        worst: largest finite fitness of this iteration's population (nan if none is finite).
        best_x: (dim,) the point of ``best``; read-only, shared between records until it changes.
        phase: ``"pso"`` or ``"ga"``: the phase that ran this iteration.
    """

    iteration: int
    best: float
    mean: float
    worst: float
    best_x: np.ndarray
    phase: str

    def as_dict(self) -> dict[str, int | float | str]:
        """Flat row: iteration, phase, best, mean, worst, x0 .. x{dim-1} (for a pandas table)."""
        row: dict[str, int | float | str] = {
            "iteration": self.iteration,
            "phase": self.phase,
            "best": self.best,
            "mean": self.mean,
            "worst": self.worst,
        }
        for j, value in enumerate(self.best_x.tolist()):
            row[f"x{j}"] = value
        return row


@dataclass(slots=True)
class OptimResult:
    """Outcome of one minimisation.

    Attributes:
        x: (dim,) best point ever evaluated (inside the box).
        fun: its fitness.
        history: one :class:`IterationRecord` per iteration, iteration 0 first.
        nfev: number of candidate rows evaluated (not objective calls).
        iterations: iterations run after iteration 0 (``len(history) - 1``).
        stopped_early: the callback asked to stop.
        converged: ``tol`` was given and ``fun <= tol``.
        method: registry name of the method (``"pso"``, ``"ga"``, ``"gso"``).
    """

    x: np.ndarray
    fun: float
    history: list[IterationRecord]
    nfev: int
    iterations: int
    stopped_early: bool
    converged: bool
    method: str


_sum = np.add.reduce  # ndarray.sum without its Python wrapper (per-iteration hot path)


@dataclass(frozen=True, slots=True)
class Box:
    """Validated search box; ``lower``, ``upper`` and ``width`` are read-only (dim,) float arrays."""

    lower: np.ndarray
    upper: np.ndarray
    width: np.ndarray

    @classmethod
    def from_bounds(cls, lower: object, upper: object) -> Box:
        """Check the bounds (1-D, same length, finite, lower < upper) or raise RobotctlError."""
        try:
            lo = np.array(lower, dtype=float)
            hi = np.array(upper, dtype=float)
        except (TypeError, ValueError) as exc:
            raise RobotctlError(f"optimiser bounds: expected numeric arrays, found {exc}") from None
        if lo.ndim != 1 or hi.ndim != 1 or lo.size == 0 or lo.shape != hi.shape:
            raise RobotctlError(
                "optimiser bounds: expected lower and upper as 1-D arrays of one equal, non-zero "
                f"length, found shapes {lo.shape} and {hi.shape}"
            )
        if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
            raise RobotctlError(
                f"optimiser bounds: expected finite values, found lower={lo.tolist()}, upper={hi.tolist()}"
            )
        bad = np.flatnonzero(~(lo < hi))
        if bad.size:
            j = int(bad[0])
            raise RobotctlError(
                "optimiser bounds: expected lower < upper in every dimension, found "
                f"lower[{j}]={lo[j]!r} >= upper[{j}]={hi[j]!r}"
            )
        width = hi - lo
        for a in (lo, hi, width):
            a.flags.writeable = False
        return cls(lo, hi, width)

    @property
    def dim(self) -> int:
        return int(self.lower.size)

    def clip(self, X: np.ndarray) -> np.ndarray:
        """Clip X (..., dim) into the box, in place; returns X."""
        np.minimum(X, self.upper, out=X)
        np.maximum(X, self.lower, out=X)
        return X

    def rows(self, n: int) -> RowBounds:
        """The bounds repeated over ``n`` rows, for a phase that clips (n, dim) arrays every iteration."""
        return RowBounds(np.tile(self.lower, (n, 1)), np.tile(self.upper, (n, 1)))

    def uniform(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """(n, dim) points uniform in the box."""
        return self.clip(self.lower + self.width * rng.random((n, self.dim)))


@dataclass(frozen=True, slots=True)
class RowBounds:
    """A box's bounds as (n, dim) arrays: clipping n rows against them skips numpy's broadcasting (the same numbers)."""

    lower: np.ndarray
    upper: np.ndarray

    def clip(self, X: np.ndarray) -> np.ndarray:
        """Clip X (n, dim) into the box, in place; returns X."""
        np.minimum(X, self.upper, out=X)
        np.maximum(X, self.lower, out=X)
        return X


class Phase(Protocol):
    """One stage of a method; see the module docstring. ``iterations`` rounds are run."""

    name: str
    iterations: int

    def begin(self, rng: np.random.Generator, X: np.ndarray, F: np.ndarray) -> None:
        """Take over the evaluated population X (n, dim), F (n,)."""

    def ask(self, rng: np.random.Generator) -> np.ndarray:
        """Rows (m, dim) to evaluate next, all inside the box."""

    def tell(self, X: np.ndarray, F: np.ndarray) -> np.ndarray:
        """Their fitness (m,); returns the fitness (n,) of the current population (statistics), an array
        the phase does not change afterwards (the driver may read it after the run)."""

    def population(self) -> tuple[np.ndarray, np.ndarray]:
        """The current population and its fitness, to hand over to the next phase."""


def make_rng(seed: object) -> np.random.Generator:
    """The one generator of a run: the plain stream of an int seed >= 0 (:func:`robotctl.seeds.generator`)."""
    return generator(check_int("seed", seed, 0))


def initial_population(box: Box, rng: np.random.Generator, population: int, initial: object = None) -> np.ndarray:
    """(population, dim) uniform in the box; the first k rows replaced by ``initial`` (k, dim), clipped."""
    X = box.uniform(rng, population)
    if initial is None:
        return X
    try:
        R = np.array(initial, dtype=float)
    except (TypeError, ValueError) as exc:
        raise RobotctlError(f"optimiser initial rows: expected a numeric array, found {exc}") from None
    if R.ndim == 1:
        R = R[None, :]
    if R.ndim != 2 or R.shape[1] != box.dim:
        raise RobotctlError(f"optimiser initial rows: expected shape (k, {box.dim}), found {R.shape}")
    if R.shape[0] > population:
        raise RobotctlError(
            f"optimiser initial rows: expected at most population={population} rows, found {R.shape[0]}"
        )
    if not np.isfinite(R).all():
        raise RobotctlError("optimiser initial rows: expected finite values, found nan or inf")
    X[: R.shape[0]] = box.clip(R)
    return X


PENDING_RECORDS = 1024
"""Iterations whose records :func:`minimise` completes together when no callback needs each one as it comes."""


def population_statistics(Fpops: np.ndarray) -> tuple[list[float], list[float]]:
    """(means, worsts) of the finite fitnesses of each row of ``Fpops`` (k, n); nan for a row with none finite."""
    totals = _sum(Fpops, axis=1)
    means = totals / Fpops.shape[1]
    worsts = Fpops.max(axis=1)
    for j in np.flatnonzero(~np.isfinite(totals)).tolist():
        finite = Fpops[j][np.isfinite(Fpops[j])]
        means[j], worsts[j] = (finite.mean(), finite.max()) if finite.size else (math.nan, math.nan)
    return means.tolist(), worsts.tolist()


def minimise(
    objective: Objective,
    box: Box,
    phases: Sequence[Phase],
    *,
    method: str,
    population: int,
    rng: np.random.Generator,
    initial: object = None,
    callback: Callback | None = None,
    tol: float | None = None,
) -> OptimResult:
    """Run ``phases`` in order from a seeded initial population; see the module docstring.

    Without a callback the history's statistics are computed for :data:`PENDING_RECORDS` iterations
    at a time, their populations stacked (the same numbers as record by record).
    """
    tol_f = None if tol is None else check_float("tol", tol, -math.inf)
    X = initial_population(box, rng, population, initial)
    history: list[IterationRecord] = []
    pending: list[tuple[int, float, np.ndarray, str]] = []  # (iteration, best, best_x, phase) awaiting statistics
    fitness: list[np.ndarray] = []  # each pending iteration's population fitness (phases hand out fresh arrays)
    nfev = 0
    best = math.inf
    best_x = X[0].copy()
    best_x.flags.writeable = False
    stopped = converged = False
    inf = math.inf

    def evaluate(rows: np.ndarray) -> np.ndarray:
        view = rows.view()
        view.flags.writeable = False
        F = np.asarray(objective(view), dtype=float)
        if F.shape != (rows.shape[0],):
            if F.size != rows.shape[0]:
                raise RobotctlError(
                    f"optimiser objective: expected fitness of shape ({rows.shape[0]},), found {F.shape}"
                )
            F = F.reshape(rows.shape[0])
        if math.isnan(F[F.argmin()]):  # argmin finds a nan first, if there is one
            F = np.where(np.isnan(F), inf, F)
        return F

    def record(iteration: int, rows: np.ndarray, F: np.ndarray, Fpop: np.ndarray, phase: str) -> bool:
        nonlocal best, best_x, stopped, converged, nfev
        nfev += rows.shape[0]
        i = F.argmin()
        if F[i] < best:
            best = float(F[i])
            best_x = rows[i].copy()
            best_x.flags.writeable = False
        pending.append((iteration, best, best_x, phase))
        fitness.append(Fpop)
        if callback is not None or len(pending) == PENDING_RECORDS:
            flush()
        if callback is not None and callback(history[-1]):
            stopped = True
        if tol_f is not None and best <= tol_f:
            converged = True
        return stopped or converged

    def flush() -> None:
        """The pending iterations' records, statistics computed together (rows of one length stacked)."""
        same = len({F.shape[0] for F in fitness}) == 1
        groups = [np.stack(fitness)] if same else [F[None] for F in fitness]
        means, worsts = [], []
        for group in groups:
            m, w = population_statistics(group)
            means += m
            worsts += w
        for (iteration, b, bx, phase), mean, worst in zip(pending, means, worsts, strict=True):
            history.append(IterationRecord(iteration, b, mean, worst, bx, phase))
        pending.clear()
        fitness.clear()

    F = evaluate(X)
    done = record(0, X, F, F, phases[0].name)
    iteration = 0
    for phase in phases:
        if done:
            break
        phase.begin(rng, X, F)
        name = phase.name
        for _ in range(phase.iterations):
            rows = phase.ask(rng)
            Frows = evaluate(rows)
            Fpop = phase.tell(rows, Frows)
            iteration += 1
            if record(iteration, rows, Frows, Fpop, name):
                done = True
                break
        X, F = phase.population()
    if pending:
        flush()

    return OptimResult(
        x=np.array(best_x),
        fun=best,
        history=history,
        nfev=nfev,
        iterations=iteration,
        stopped_early=stopped,
        converged=converged,
        method=method,
    )


PhaseBuilder = Callable[[Box, Any], list[Phase]]
"""``phases(box, options) -> [Phase, ...]``: a method's phases for one run, from checked options."""


@dataclass(frozen=True)
class Optimiser:
    """A registered optimiser: its name, its options type, how it builds its phases, its keyword form.

    Attributes:
        name: registry name (``"pso"``, ``"ga"``, ``"gso"``).
        options: the frozen dataclass of its options (a :class:`~robotctl.optim.options.OptimOptions`).
        phases: ``phases(box, options)``, the method's phases for one run.
        function: the keyword form, ``function(objective, lower, upper, *, <options>, seed, initial,
            callback, tol)``, e.g. :func:`robotctl.optim.pso.pso`.
        imports: modules a run imports when it starts (``("cma",)`` for cmaes), so that a caller
            waiting on something else (the tuning driver, while workers roll out) can load them first.
    """

    name: str
    options: type[OptimOptions]
    phases: PhaseBuilder
    function: Callable[..., OptimResult]
    imports: tuple[str, ...] = ()

    def run(
        self,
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
        """Minimise ``objective`` over the box [lower, upper] with ``options``; see the module docstring.

        Args:
            objective: batched, (population, dim) -> (population,), lower is better, inf = infeasible.
            lower, upper: (dim,) finite bounds, lower < upper (the units of the objective's inputs).
            options: an instance of :attr:`options` (checked when it was built).
            seed: seed (int >= 0) of the one generator every draw comes from (:func:`make_rng`).
            initial: optional (k, dim) rows (k <= population) placed in the initial population, clipped.
            callback: called with each :class:`IterationRecord`; returning True stops after it.
            tol: stop as soon as the best fitness is <= tol (``converged=True``).
        """
        if not isinstance(options, self.options):
            raise RobotctlError(
                f"optimiser {self.name}: expected {self.options.__name__}, found {type(options).__name__}"
            )
        box = Box.from_bounds(lower, upper)
        return minimise(
            objective,
            box,
            self.phases(box, options),
            method=self.name,
            population=options.population,
            rng=make_rng(seed),
            initial=initial,
            callback=callback,
            tol=tol,
        )

    def call(self, arguments: Mapping[str, Any]) -> OptimResult:
        """Run the keyword form with its ``arguments`` (its ``locals()``, taken first thing).

        The option fields build :attr:`options`; ``objective``, ``lower``, ``upper``, ``seed``,
        ``initial``, ``callback``, ``tol`` go to :meth:`run`. The keyword form's parameters are
        exactly these (a test checks it), so no option can be dropped on the way.
        """
        names = {f.name for f in dataclasses.fields(self.options)}
        options = self.options(**{k: v for k, v in arguments.items() if k in names})
        return self.run(
            arguments["objective"],
            arguments["lower"],
            arguments["upper"],
            options,
            seed=arguments["seed"],
            initial=arguments["initial"],
            callback=arguments["callback"],
            tol=arguments["tol"],
        )


OPTIMISERS: Registry[Optimiser] = Registry(
    "optimiser", modules={name: f"robotctl.optim.{name}" for name in ("cmaes", "ga", "pso", "gso")}
)
"""Every optimiser by name, as an :class:`Optimiser` record (options type, run, keyword form); an
optimiser's module is imported when its name is first looked up."""


def register_optimiser(optimiser: Optimiser) -> Optimiser:
    """Put ``optimiser`` in :data:`OPTIMISERS` under its name (names are unique); returns it."""
    if optimiser.options.method != optimiser.name:
        raise ValueError(f"optimiser {optimiser.name!r}: its options say method {optimiser.options.method!r}")
    return OPTIMISERS.register(optimiser.name)(optimiser)
