"""``tune(spec, method=...)``: one controller's gains by an optimiser of :mod:`robotctl.optim`.

The driver checks everything before the first rollout (:func:`plan`), hands the optimiser a
batched fitness (:class:`Search`: every iteration's candidates are one call to the backend), keeps
the best candidate and the history, and writes the run folder (:mod:`robotctl.tune.output`).

The starting gains are injected into the initial population, so the best fitness never ends worse
than theirs (unless they lie outside the box and were clipped: the summary says so, and they are
then evaluated once more as given). A rollout counts once per candidate evaluated (PSO 25 x 15:
25 for the initial swarm + 15 x 25 = 400). Ctrl-C (or ``stop()``) ends the run after the current
iteration, a second Ctrl-C at once; what was found is still written.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robotctl.analysis.design import designed_spec
from robotctl.build import Experiment, build, load
from robotctl.errors import RobotctlError, SpecError, UnknownNameError
from robotctl.execution import BACKENDS, checked_workers, open_backend
from robotctl.interrupts import SigintGuard
from robotctl.logs import Status
from robotctl.optim import (
    OPTIMISERS,
    IterationRecord,
    OptimOptions,
    OptimResult,
    UnknownOptionError,
    optimiser_options,
    run_optimiser,
)
from robotctl.prefetch import prefetch
from robotctl.resources import CONFIGS_DIR
from robotctl.results import prepare_folder, versions
from robotctl.spec import Spec, TuneSpec
from robotctl.tune.output import tuned_spec_of, write_tune_dir
from robotctl.tune.problem import CandidateRollouts, Scores, TuneProblem, make_problem
from robotctl.tune.result import TuneResult

DEFAULT_SPEC = CONFIGS_DIR / "asinh.yaml"
"""What ``robotctl tune`` tunes when no spec is given: the first paper's asinh experiment."""

DEFAULT_POPULATION = 25
DEFAULT_ITERATIONS = 15
"""The first paper's PSO budget (25 particles, 15 iterations), the default for every method."""

Progress = Callable[[IterationRecord, int, int], None]
"""``progress(record, done_iterations, total_iterations)`` after every iteration (0 included)."""


@dataclass(frozen=True)
class TunePlan:
    """A tuning, checked and ready: nothing has been rolled out yet."""

    spec: Spec
    experiment: Experiment
    label: str
    problem: TuneProblem
    method: str
    options: OptimOptions
    seed: int
    backend: str

    @property
    def outside(self) -> bool:
        """Whether the starting gains lie outside the search box (they are clipped when injected)."""
        x0 = self.problem.x_start()
        return bool(np.any(x0 < self.problem.lower) | np.any(x0 > self.problem.upper))


def budget(settings: TuneSpec, *, population: int | None = None, iterations: int | None = None) -> tuple[int, int]:
    """(population, iterations budget) of a tuning: the arguments, else the spec's ``tune:`` section, else 25 x 15."""
    return (
        population if population is not None else (settings.population or DEFAULT_POPULATION),
        iterations if iterations is not None else (settings.iterations or DEFAULT_ITERATIONS),
    )


def plan(
    spec: Spec | str | Path | None = None,
    *,
    method: str | None = None,
    iterations: int | None = None,
    population: int | None = None,
    seed: int | None = None,
    backend: str = "local",
    controller: str | None = None,
    options: Mapping[str, Any] | None = None,
) -> TunePlan:
    """Resolve and check a tuning: arguments left None come from the spec's ``tune:`` section, then the defaults.

    ``options`` (None: the spec's ``tune.options``) are the method's own options. A spec whose
    ``tune.method`` names several methods is a study (:mod:`robotctl.tune.study`): here it needs
    ``method``.
    """
    spec = load(DEFAULT_SPEC if spec is None else spec)
    spec = designed_spec(spec)[0]  # gains: auto: the tuning starts from the designed gains, its box around them
    settings = spec.tune or TuneSpec()
    if method is None:
        if len(settings.methods) > 1:
            raise SpecError(
                f"{spec.where}: tune.method: names {len(settings.methods)} methods ({', '.join(settings.methods)}), "
                "a study; one tuning takes one (method=...)"
            )
        method = settings.methods[0]
    BACKENDS.get(backend)  # UnknownNameError lists the backends
    exp = build(spec)
    label = controller or settings.controller or spec.controllers[0].name
    if label not in exp.controllers:
        raise UnknownNameError("controller", label, list(exp.controllers))
    problem = make_problem(spec, exp, label, settings)
    population, iterations = budget(settings, population=population, iterations=iterations)
    try:
        checked = optimiser_options(
            method,
            settings.options if options is None else options,
            population=population,
            iterations=iterations,
        )
    except UnknownOptionError as exc:
        raise exc.within(f"{spec.where}: tune.options: option") from None
    seed = seed if seed is not None else exp.seeds.tune
    return TunePlan(spec, exp, label, problem, method, checked, seed, backend)


class _Stop(Exception):
    """Raised inside the fitness when a rollout was interrupted (a second Ctrl-C)."""


class Search:
    """The optimiser's fitness and callback: rolls out, keeps the best, the start and the history."""

    def __init__(
        self,
        tp: TunePlan,
        backend: CandidateRollouts,
        guard: SigintGuard,
        *,
        progress: Progress | None,
        stop: Callable[[], bool] | None,
    ) -> None:
        self.tp, self.backend, self.guard, self.progress, self.stop = tp, backend, guard, progress, stop
        self.records: list[IterationRecord] = []
        self.rows: list[dict[str, Any]] = []
        self.rollouts, self.rollout_s = 0, 0.0
        self.best: dict[str, Any] | None = None
        self.best_x: np.ndarray | None = None
        self.best_feasible = False
        self.batch: Scores | None = None  # the candidates of the iteration in progress
        self.start: dict[str, Any] | None = None
        self.started = _time.perf_counter()

    def evaluate(self, X: np.ndarray) -> Scores:
        """Scores of the candidates ``X`` (B, dim) from the backend, timed."""
        t0 = _time.perf_counter()
        try:
            scores = self.backend(np.asarray(X, dtype=float))
        except RobotctlError:
            if self.guard.caught:  # Ctrl-C reached the Ray workers too: stop, keep what was finished
                raise _Stop from None
            raise
        self.rollout_s += _time.perf_counter() - t0
        if np.any(scores.status == Status.INTERRUPTED):
            raise _Stop
        return scores

    def fitness(self, X: np.ndarray) -> np.ndarray:
        """The batched objective handed to the optimiser: (B, dim) -> (B,)."""
        scores = self.batch = self.evaluate(X)
        self.rollouts += X.shape[0]
        if self.start is None and not self.tp.outside:
            self.start = scores.row(0)  # the injected starting gains are row 0 of iteration 0
        i = int(np.argmin(scores.fitness))
        if self.best is None or scores.fitness[i] < self.best["fitness"]:
            self.best, self.best_x = scores.row(i), np.array(X[i], dtype=float)
            self.best_feasible = bool(scores.feasible[i])
        return scores.fitness

    def callback(self, rec: IterationRecord) -> bool:
        """One history row per iteration (columns: :mod:`robotctl.tune.output`); True: stop (Ctrl-C, ``stop()``)."""
        assert self.batch is not None and self.best is not None  # the optimiser evaluates before it records
        self.records.append(rec)
        row = {k: v for k, v in rec.as_dict().items() if not k.startswith("x")}
        row["rollouts"] = self.rollouts
        row["elapsed_s"] = _time.perf_counter() - self.started
        for g, values in self.tp.problem.gain_lists(rec.best_x).items():
            for name, v in zip(self.tp.experiment.robot.joint_names, values, strict=True):
                row[f"{g}.{name}"] = v
        row["best_objective"] = self.best["objective"]
        row["best_l2_deg"] = self.best["l2_deg"]
        row["best_feasible"] = self.best_feasible
        row["feasible_fraction"] = float(self.batch.feasible.mean())
        self.rows.append(row)
        if self.progress is not None:
            self.progress(rec, len(self.records), self.tp.options.total_iterations + 1)
        return self.guard.caught or bool(self.stop and self.stop())


def tune(
    spec: Spec | str | Path | None = None,
    *,
    method: str | None = None,
    iterations: int | None = None,
    population: int | None = None,
    seed: int | None = None,
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    controller: str | None = None,
    out: str | Path | None = None,
    force: bool = False,
    write: bool = True,
    progress: Progress | None = None,
    stop: Callable[[], bool] | None = None,
    handle_sigint: bool = True,
    on_interrupt: Callable[[], None] | None = None,
) -> TuneResult:
    """Tune one controller of ``spec`` (a Spec, a YAML path, or None for :data:`DEFAULT_SPEC`).

    Arguments left ``None`` come from the spec's ``tune:`` section, then the defaults (method pso,
    25 candidates, 15 iterations, the spec's seed). ``stop()`` returning True, or Ctrl-C (with
    ``handle_sigint``; ``on_interrupt()`` is told), ends the run after the current iteration; the
    result is then marked ``interrupted`` and still written (``write``; to ``out`` if given, which
    is checked before the first rollout: a folder that already holds files is refused unless ``force``).
    """
    workers_n = None if workers is None else checked_workers(workers)
    tp = plan(
        spec,
        method=method,
        iterations=iterations,
        population=population,
        seed=seed,
        backend=backend,
        controller=controller,
    )
    if write and out is not None:
        prepare_folder(out, force=force)
    guard = SigintGuard(second_interrupts=True, notify=on_interrupt, enabled=handle_sigint)
    pool = open_rollouts(tp, workers=workers_n, address=address, write=write)
    try:
        return run_plan(tp, pool, guard, progress=progress, stop=stop, write=write, out=out, force=force)
    finally:
        pool.close()


def open_rollouts(
    tp: TunePlan, *, workers: int | None, address: str | None, write: bool, methods: Sequence[str] = ()
) -> CandidateRollouts:
    """The backend of ``tp`` with its workers started; then the imports the runs will need, in the background.

    The imports of the optimisers ``tp.method`` and ``methods`` (:attr:`~robotctl.optim.Optimiser.imports`,
    e.g. ``cma``) and pandas (and with ``write`` matplotlib) load while the first iteration rolls out.
    """
    pool = CandidateRollouts(open_backend(tp.backend, tp.problem, workers=workers, address=address))
    imports = [i for m in dict.fromkeys((tp.method, *methods)) for i in OPTIMISERS.get(m).imports]
    figures = ("matplotlib.figure", "matplotlib.backends.backend_agg") if write else ()
    prefetch(*imports, "pandas", *figures)  # after the fork (see robotctl.prefetch)
    return pool


def run_plan(
    tp: TunePlan,
    pool: CandidateRollouts,
    guard: SigintGuard,
    *,
    progress: Progress | None = None,
    stop: Callable[[], bool] | None = None,
    write: bool = True,
    out: str | Path | None = None,
    force: bool = False,
) -> TuneResult:
    """Run the checked tuning ``tp`` on ``pool`` (left open) under ``guard``; see :func:`tune`.

    The rollouts of every iteration go to ``pool`` as one batch; Ctrl-C noted by ``guard`` or
    ``stop()`` ends the run after the current iteration (``interrupted``); ``write`` writes the run
    folder (``out``, else a stamped one).
    """
    search = Search(tp, pool, guard, progress=progress, stop=stop)
    optim: OptimResult | None = None
    interrupted = False
    with guard:
        if tp.outside:  # clipped when injected: evaluate the starting gains as given, once more
            try:
                search.start = search.evaluate(tp.problem.x_start()[None]).row(0)
            except (_Stop, KeyboardInterrupt):
                interrupted = True
        if not interrupted:
            try:
                optim = run_optimiser(
                    tp.method, search.fitness, tp.problem.lower, tp.problem.upper, tp.options,
                    seed=tp.seed, initial=tp.problem.x_start()[None], callback=search.callback,
                )  # fmt: skip
            except (_Stop, KeyboardInterrupt):
                interrupted = True
    if search.best is None or search.start is None:
        raise RobotctlError("tune: interrupted before the first iteration finished; nothing to write")
    interrupted = interrupted or guard.caught or bool(optim is not None and optim.stopped_early)
    result = _result(tp, search, pool, optim, interrupted)
    if write:
        result.run_dir = write_tune_dir(result, out, force=force)
    return result


def _result(
    tp: TunePlan, search: Search, pool: CandidateRollouts, optim: OptimResult | None, interrupted: bool
) -> TuneResult:
    import pandas as pd

    problem, joint_names = tp.problem, tp.experiment.robot.joint_names
    assert search.best is not None and search.start is not None and search.best_x is not None
    best_gains = problem.gain_lists(search.best_x)
    start = {**search.start, "gains": {g: v.tolist() for g, v in problem.start.items()}}
    best = {**search.best, "gains": best_gains}
    summary = {
        "name": tp.spec.name,
        "versions": versions(),
        "spec_file": str(tp.spec.source) if tp.spec.source else None,
        "spec_sha256": tp.spec.digest(),
        "robot": tp.experiment.robot.name,
        "controller": tp.label,
        "kind": problem.kind,
        "method": tp.method,
        "seed": tp.seed,
        "method_options": tp.options.as_dict(),
        "objective": problem.objective,
        "penalty": problem.penalty,
        "penalty_rule": "saturating rollout: J + penalty * (1 + saturated fraction); diverged: inf",
        "search_space": [
            {"gain": g, "joint": "all" if j is None else joint_names[j], "lower": float(lo), "upper": float(hi)}
            for (g, j), lo, hi in zip(problem.free, problem.lower, problem.upper, strict=True)
        ],
        "fixed_gains": {g: v.tolist() for g, v in problem.fixed.items()},
        "start_outside_box": tp.outside,
        "backend": tp.backend,
        "workers": pool.workers,
        "iterations_run": len(search.records) - 1,
        "rollouts": search.rollouts,
        "simulated_time_per_rollout_s": tp.experiment.schedule.duration,
        "wall_time_s": _time.perf_counter() - search.started,
        "rollout_wall_time_s": search.rollout_s,
        "rollouts_per_s": search.rollouts / search.rollout_s if search.rollout_s > 0 else None,
        "interrupted": interrupted,
        "start": start,
        "best": best,
        "improved": bool(best["fitness"] < start["fitness"]),
    }
    tuned = tuned_spec_of(tp.spec, tp.label, best_gains, method=tp.method, objective=problem.objective)
    return TuneResult(
        spec=tp.spec,
        tuned_spec=tuned,
        controller=tp.label,
        method=tp.method,
        joint_names=joint_names,
        start=start,
        best=best,
        history=pd.DataFrame(search.rows),
        records=search.records,
        summary=summary,
        optim=optim,
        interrupted=interrupted,
    )
