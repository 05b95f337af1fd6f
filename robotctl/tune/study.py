"""Optimiser studies: several methods, each tuned over repeated seeds at an equal rollout budget, compared.

``study = plan_study(spec, methods=["pso", "ga", "gso", "cmaes"], repeats=10)`` checks everything
before the first rollout (the methods, the repeats, the options, the tuning itself);
``run_study(study)`` tunes every (repeat, method) pair, repeat by repeat, on one backend, and
writes the study folder. Each run is an ordinary tuning (:func:`robotctl.tune.driver.run_plan`):
same objective, penalty rules, box, start gains injected in iteration 0, determinism.

**Seeds.** Repeat r (1-based) of every method uses seed ``derived_seeds(seed, repeats)[r - 1]``
(numpy ``SeedSequence(seed).generate_state``), ``seed`` being the spec's ``tune.seed`` (else its
``seed``) or the one given; every method sees the same seeds, and more repeats keep the seeds of
the first ones.

**Equal budget.** Every method gets the same population P and at most the same rollouts,
R = P x (I + 1), I the iterations budget (``tune.iterations`` / ``--iterations``, default 15): what
PSO and CMA-ES spend, which evaluate the whole population in every iteration. GA and GSO's GA
phase carry their elites over without rolling them out again, so each of them gets the largest
iterations budget whose planned rollouts do not exceed R
(:func:`robotctl.optim.options_within`): at 25 x 15, R = 400, GA 16 generations (393 rollouts),
GSO 7 GA + 8 PSO iterations (386; 16 iterations would be 409). The ``rollouts`` column of every
table says what each run spent. ``tune.options`` may not set the budget fields (iterations,
population, ga_iterations, pso_iterations); each method takes the other names it knows.

**Statistics** (:mod:`robotctl.stats`, the second paper's plus pairwise tests), over the finished
runs, for the final penalised fitness and the L2 index (deg) of the best candidate: per method the
runs, mean, median, min, max and variance (ddof 1); Kruskal-Wallis H and p across the methods;
per pair of methods Mann-Whitney U (two-sided), p, and p adjusted by Holm's step-down over the
pairs of that figure, with ``significant`` = adjusted p < 0.05 and ``p_a_lower`` the probability
that a run of the first method ends lower than one of the second.

**The study folder** (``experiments/<name>-study/<stamp>/`` or ``out``):

- ``runs.csv``: one row per finished run (:data:`RUN_COLUMNS`, then the tuned gains
  ``<gain>.<joint>``); rewritten after every run, so a killed study keeps the finished rows;
- ``stats.csv`` (:data:`STAT_COLUMNS`), ``pairwise.csv`` (:data:`PAIRWISE_COLUMNS`);
- ``convergence.csv`` (:data:`CONVERGENCE_COLUMNS`) and ``convergence.png``
  (:func:`robotctl.plots.study_convergence_figure`): per method and iteration, the median and
  quartiles over the runs of the best fitness so far, read in the objective's units (for ``l2``
  the L2 index in deg; a best that still saturates reads as the penalised fitness, about 1000
  deg), against the rollouts spent, and the share of runs whose best is feasible;
- ``summary.json``: the plan (methods, seeds, the budget per method and its rule), the statistics,
  what ran, the files;
- ``runs/<method>-<repeat>/``: each run's own tuning folder (``tuned.yaml``, ``history.csv``,
  ``convergence.png``, ``summary.json``) and ``spec.yaml``: the study's spec with this run's
  ``tune:`` section (method, seed, population, iterations), so ``robotctl tune
  runs/<method>-<repeat>/spec.yaml`` repeats the run exactly.

**Ctrl-C** (or ``stop()``) ends the run in progress after its current iteration; the finished
runs are kept and everything is written from them (the interrupted run's own folder is written
too, marked ``interrupted``, and left out of the tables); the result says ``interrupted``.

**Resume.** The study folder's ``plan.json`` (written before the first run) records the study's
fingerprint (:meth:`StudyPlan.fingerprint`: the spec and everything that decides a run's numbers).
``run_study(plan, resume=folder)`` checks it (:mod:`robotctl.resume`, as a sweep's folder is
checked), takes every run whose folder holds a finished tuning as it was written
(:func:`robotctl.tune.output.read_tune_dir`) and runs the others, the one cut short included: the
tables equal those of the study run without a break (but for the wall times).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from robotctl.analysis.design import designed_spec
from robotctl.build import load
from robotctl.errors import RobotctlError, SpecError, whole_number
from robotctl.execution import checked_workers
from robotctl.interrupts import SigintGuard
from robotctl.optim import OPTIMISERS, OptimOptions, options_within, split_options
from robotctl.results import EXPERIMENTS_DIR, jsonable, new_folder, versions, write_atomic, write_json
from robotctl.resume import ResumeError, check_fingerprint, read_manifest, write_manifest
from robotctl.seeds import derived_seeds
from robotctl.spec import Spec, TuneSpec, spec_from_dict
from robotctl.stats import describe, kruskal_wallis, pairwise_mann_whitney
from robotctl.tune.driver import DEFAULT_SPEC, TunePlan, budget, open_rollouts, plan, run_plan
from robotctl.tune.objectives import READINGS
from robotctl.tune.output import read_tune_dir
from robotctl.tune.result import TuneResult

if TYPE_CHECKING:
    import pandas as pd

DEFAULT_REPEATS = 10
"""Runs per method of a study that does not say (the second paper's 10 runs)."""

BUDGET_OPTIONS = ("iterations", "population", "ga_iterations", "pso_iterations")
"""Options a study sets itself (the equal budget); ``tune.options`` may not set them."""

METRICS = ("fitness", "l2_deg")
"""The figures the statistics compare: the best candidate's penalised fitness and its L2 index (deg)."""

RUN_COLUMNS = (
    "method",
    "repeat",
    "seed",
    "fitness",
    "objective",
    "l2_deg",
    "saturated_fraction",
    "feasible",
    "status",
    "rollouts",
    "iterations",
    "start_fitness",
    "improved",
    "wall_time_s",
    "run_dir",
)
"""First columns of ``runs.csv`` (the tuned gains ``<gain>.<joint>`` follow). ``fitness`` .. ``status``
are the best candidate's (objective unpenalised, in its units; ``feasible``: it clips no torque and
did not diverge); ``rollouts`` those the run spent; ``run_dir`` relative to the study folder."""

STAT_COLUMNS = (
    "metric",
    "method",
    "runs",
    "mean",
    "median",
    "min",
    "max",
    "var",
    "feasible",
    "rollouts",
    "kruskal_h",
    "kruskal_p",
)
"""Columns of ``stats.csv``: per metric (:data:`METRICS`) and method; ``feasible`` counts the runs whose
best is feasible, ``rollouts`` is the most any of its runs spent; Kruskal-Wallis across the methods."""

PAIRWISE_COLUMNS = (
    "metric",
    "method_a",
    "method_b",
    "n_a",
    "n_b",
    "median_a",
    "median_b",
    "u",
    "p",
    "p_holm",
    "significant",
    "p_a_lower",
)
"""Columns of ``pairwise.csv`` (see :func:`robotctl.stats.pairwise_mann_whitney`; Holm over the pairs of a metric)."""

CONVERGENCE_COLUMNS = ("method", "iteration", "rollouts", "runs", "q25", "median", "q75", "feasible_share")
"""Columns of ``convergence.csv``: per method and iteration, quartiles over the runs of the best fitness so far
in the objective's reading (:data:`robotctl.tune.objectives.READINGS`), and the share of runs whose best is
feasible (0-1)."""

FILES = ("runs.csv", "stats.csv", "pairwise.csv", "convergence.csv", "convergence.png", "summary.json")


class StudyFolderError(ResumeError):
    """``folder`` cannot be continued as this study: ``reason`` says why (not a study folder, another study)."""


StudyProgress = Callable[[str, float, int], None]
"""``progress(what, done, total)``: ``what`` the run in progress ("gso 3/10, iteration 7"), ``done`` the runs
finished (fractional within a run, by iterations), ``total`` the runs planned."""


@dataclass(frozen=True)
class StudyPlan:
    """A checked study: nothing has been rolled out yet.

    Attributes:
        base: the tuning every run shares (spec, experiment, controller, problem, backend); each
            run replaces its method, options, seed and spec (:meth:`run_plan`).
        methods: the optimisers, in the order given.
        options: per method, its checked options at the equal budget.
        mappings: per method, the ``tune.options`` names it takes.
        repeats: runs per method.
        seed: the seed the run seeds derive from.
        seeds: (repeats,) the run seeds, the same for every method.
        population, iterations: P and the iterations budget I; every run spends at most
            :attr:`rollouts` = P (I + 1).
    """

    base: TunePlan
    methods: tuple[str, ...]
    options: Mapping[str, OptimOptions]
    mappings: Mapping[str, Mapping[str, Any]]
    repeats: int
    seed: int
    seeds: tuple[int, ...]
    population: int
    iterations: int

    @property
    def rollouts(self) -> int:
        """Rollouts a run may spend at most: population x (iterations + 1)."""
        return self.population * (self.iterations + 1)

    @property
    def runs(self) -> list[tuple[int, str]]:
        """Every (repeat index from 0, method), in the order they run: repeat by repeat, the methods in order."""
        return [(r, m) for r in range(self.repeats) for m in self.methods]

    @property
    def total(self) -> int:
        """Runs planned."""
        return self.repeats * len(self.methods)

    def run_name(self, repeat: int, method: str) -> str:
        """The folder name of a run under ``runs/``: ``<method>-<repeat from 1, zero-padded>``."""
        return f"{method}-{repeat + 1:0{len(str(self.repeats))}d}"

    def run_spec(self, repeat: int, method: str) -> Spec:
        """The study's spec with the ``tune:`` section of one run: method, seed, population, iterations, options."""
        data = self.base.spec.portable()
        section = dict(data.get("tune") or {})
        section.update(
            method=method,
            repeats=None,
            seed=self.seeds[repeat],
            population=self.population,
            iterations=self.options[method].total_iterations,
            options=dict(self.mappings[method]),
            controller=self.base.label,
        )
        data["tune"] = section
        return spec_from_dict(data, source=self.base.spec.source)

    def run_plan(self, repeat: int, method: str) -> TunePlan:
        """The tuning of one run: :attr:`base` with this run's spec, method, options and seed."""
        return dataclasses.replace(
            self.base,
            spec=self.run_spec(repeat, method),
            method=method,
            options=self.options[method],
            seed=self.seeds[repeat],
        )

    def fingerprint(self) -> str:
        """SHA-256 of what decides the study's numbers: the spec, the tuned controller, the methods with their
        checked options, the seeds, the population and the iterations budget (not the backend nor the workers,
        which change no number). A resumed study must have the one its folder recorded."""
        what = {
            "spec": self.base.spec.portable(),
            "controller": self.base.label,
            "methods": list(self.methods),
            "options": {m: o.as_dict() for m, o in self.options.items()},
            "seeds": list(self.seeds),
            "population": self.population,
            "iterations": self.iterations,
        }
        return hashlib.sha256(json.dumps(jsonable(what), sort_keys=True).encode()).hexdigest()

    def manifest(self) -> dict[str, Any]:
        """What the study folder's ``plan.json`` says: the fingerprint and the runs planned."""
        runs = [self.run_name(r, m) for r, m in self.runs]
        return {"fingerprint": self.fingerprint(), "name": self.base.spec.name, "study": True, "runs": runs}

    def budget_summary(self) -> dict[str, Any]:
        """The equal budget for summary.json: the rule, R, and per method its options and planned rollouts."""
        return {
            "rule": "same population; each method the largest iterations budget whose rollouts <= population x "
            "(iterations + 1)",
            "population": self.population,
            "iterations": self.iterations,
            "rollouts_max": self.rollouts,
            "per_method": {
                m: {"iterations": o.total_iterations, "rollouts": o.evaluations, "options": o.as_dict()}
                for m, o in self.options.items()
            },
        }


def wants_study(spec: Spec, *, methods: Sequence[str] | None, repeats: int | None) -> bool:
    """Whether ``robotctl tune`` (and :func:`robotctl.tune.command.tune`) runs a study rather than one tuning:
    several ``methods`` or ``repeats`` given, or, when neither says, the spec's ``tune:`` section asks for one."""
    if (methods is not None and len(methods) > 1) or repeats is not None:
        return True
    return methods is None and spec.tune is not None and spec.tune.is_study


def plan_study(
    spec: Spec | str | Path | None = None,
    *,
    methods: Sequence[str] | None = None,
    repeats: int | None = None,
    iterations: int | None = None,
    population: int | None = None,
    seed: int | None = None,
    backend: str = "local",
    controller: str | None = None,
) -> StudyPlan:
    """Resolve and check a study; arguments left None come from the spec's ``tune:`` section, then the defaults.

    Methods: ``tune.method`` (a list), else pso; repeats: ``tune.repeats``, else
    :data:`DEFAULT_REPEATS`. An unknown method is an UnknownNameError listing the optimisers; bad
    repeats, a repeated method or a budget field in ``tune.options`` a one-line SpecError.
    """
    spec = load(DEFAULT_SPEC if spec is None else spec)
    spec = designed_spec(spec)[0]  # gains: auto: every run starts from the designed gains, its box around them
    settings = spec.tune or TuneSpec()
    names = list(methods) if methods is not None else settings.methods
    for m in names:
        OPTIMISERS.get(m)  # UnknownNameError lists the optimisers
    if not names or len(set(names)) != len(names):
        raise SpecError(f"study methods: expected one or more distinct optimisers, got {names}")
    repeats = repeats if repeats is not None else (settings.repeats or DEFAULT_REPEATS)
    repeats = whole_number(repeats, what="study repeats", minimum=1)
    fixed = [k for k in BUDGET_OPTIONS if k in settings.options]
    if fixed:
        raise SpecError(
            f"{spec.where}: tune.options.{fixed[0]}: a study sets every method's budget from tune.population and "
            "tune.iterations (equal rollouts); remove it"
        )
    known = {m: OPTIMISERS.get(m).options.names() for m in names}
    parts = split_options(settings.options, known, context=f"{spec.where}: tune.options: option")
    base = plan(
        spec,
        method=names[0],
        iterations=iterations,
        population=population,
        seed=seed,
        backend=backend,
        controller=controller,
        options=parts[names[0]],
    )
    p, n = budget(settings, population=population, iterations=iterations)
    options = {m: options_within(m, parts[m], population=p, evaluations=p * (n + 1)) for m in names}
    return StudyPlan(
        base=base,
        methods=tuple(names),
        options=options,
        mappings=parts,
        repeats=int(repeats),
        seed=base.seed,
        seeds=tuple(derived_seeds(base.seed, int(repeats))),
        population=p,
        iterations=n,
    )


@dataclass
class StudyResult:
    """What a study produced; the tables are those written to ``study_dir``.

    Attributes:
        plan: the study's plan.
        runs, stats, pairwise, convergence: the tables of ``runs.csv``, ``stats.csv``, ``pairwise.csv``
            and ``convergence.csv``.
        results: the finished runs' :class:`~robotctl.tune.TuneResult`, in the order they ran.
        summary: what ``summary.json`` holds.
        study_dir: the study folder (None when not written).
        interrupted: Ctrl-C or ``stop()`` ended the study early.
        partial: the run cut short by the interrupt, if any (left out of the tables).
    """

    plan: StudyPlan
    runs: pd.DataFrame
    stats: pd.DataFrame
    pairwise: pd.DataFrame
    convergence: pd.DataFrame
    results: list[TuneResult]
    summary: dict[str, Any]
    study_dir: Path | None = None
    interrupted: bool = False
    partial: TuneResult | None = None


def study_dir(spec: Spec, out: str | Path | None = None, *, force: bool = False) -> Path:
    """``out`` (refused if it holds files, unless ``force``), or ``experiments/<name>-study/<stamp>/``."""
    return new_folder(EXPERIMENTS_DIR / f"{spec.name}-study", out, force=force)


def open_study_folder(sp: StudyPlan, *, out: str | Path | None, force: bool, resume: str | Path | None) -> Path:
    """The study folder: ``resume`` checked to be this study's (:class:`StudyFolderError` else), or a new one
    (``out``, else ``experiments/<name>-study/<stamp>/``) with its ``plan.json`` and ``spec.yaml`` written."""
    if resume is not None:
        if out is not None:
            raise SpecError("out and resume: give one (resume continues the folder it names)")
        folder = Path(resume)
        info = read_manifest(folder, what="study", error=StudyFolderError)
        changed = "the folder holds another study (the spec, the methods, the seeds or the budget changed since)"
        check_fingerprint(folder, info, sp.fingerprint(), changed=changed, error=StudyFolderError)
        return folder
    folder = study_dir(sp.base.spec, out, force=force)
    write_manifest(folder, sp.manifest())
    write_atomic(folder / "spec.yaml", lambda p: p.write_text(sp.base.spec.to_yaml()))
    return folder


def run_study(
    sp: StudyPlan,
    *,
    workers: int | None = None,
    address: str | None = None,
    out: str | Path | None = None,
    force: bool = False,
    resume: str | Path | None = None,
    write: bool = True,
    progress: StudyProgress | None = None,
    stop: Callable[[], bool] | None = None,
    handle_sigint: bool = True,
    on_interrupt: Callable[[], None] | None = None,
) -> StudyResult:
    """Run every (repeat, method) of ``sp`` on one backend and compute (and with ``write``, write) the tables.

    ``stop()`` returning True, or Ctrl-C (with ``handle_sigint``; ``on_interrupt()`` is told), ends
    the run in progress after its current iteration and the study with it; ``resume``: a study
    folder of this plan, whose finished runs are kept and the others run; see the module docstring.
    """
    workers_n = None if workers is None else checked_workers(workers)
    if resume is not None and not write:
        raise SpecError("resume: a resumed study writes into the folder it continues (write=True)")
    folder = open_study_folder(sp, out=out, force=force, resume=resume) if write else None
    guard = SigintGuard(second_interrupts=True, notify=on_interrupt, enabled=handle_sigint)
    started = _time.perf_counter()
    joint_names = sp.base.experiment.robot.joint_names
    kept: dict[tuple[int, str], TuneResult] = {}
    if resume is not None and folder is not None:
        for r, m in sp.runs:
            res = read_tune_dir(folder / "runs" / sp.run_name(r, m), sp.run_plan(r, m).spec, joint_names=joint_names)
            if res is not None:
                kept[r, m] = res
    pool = open_rollouts(sp.base, workers=workers_n, address=address, write=write, methods=sp.methods)
    done: list[tuple[int, TuneResult]] = []
    partial: TuneResult | None = None
    interrupted = False

    def stopped() -> bool:
        return guard.caught or bool(stop is not None and stop())

    try:
        with guard:
            for k, (r, m) in enumerate(sp.runs):
                if stopped():
                    interrupted = True
                    break
                what = f"{m} {r + 1}/{sp.repeats}"
                if (r, m) in kept:  # finished before the study was resumed: as it was written
                    done.append((r, kept[r, m]))
                    if progress is not None:
                        progress(f"{what} (kept)", k + 1, sp.total)
                    continue

                def iteration(rec: Any, i: int, n: int, what: str = what, k: int = k) -> None:
                    if progress is not None:
                        progress(f"{what}, iteration {rec.iteration}", k + i / n, sp.total)

                run_out = None if folder is None else folder / "runs" / sp.run_name(r, m)
                tp = sp.run_plan(r, m)
                try:
                    res = run_plan(tp, pool, guard, progress=iteration, stop=stop, write=write, out=run_out, force=True)
                except RobotctlError:
                    if stopped():  # interrupted before its first iteration finished: nothing to keep
                        interrupted = True
                        break
                    raise
                if run_out is not None:
                    write_atomic(run_out / "spec.yaml", lambda p, tp=tp: p.write_text(tp.spec.to_yaml()))
                if res.interrupted:
                    partial, interrupted = res, True
                    break
                done.append((r, res))
                if folder is not None:
                    _write_csv(folder / "runs.csv", runs_table(sp, done, folder))
                if progress is not None:
                    progress(what, k + 1, sp.total)
    except KeyboardInterrupt:  # a second Ctrl-C between runs
        interrupted = True
    finally:
        pool.close()
    return _finish(sp, done, partial, folder, pool.workers, interrupted, _time.perf_counter() - started)


def _finish(
    sp: StudyPlan,
    done: list[tuple[int, TuneResult]],
    partial: TuneResult | None,
    folder: Path | None,
    workers: int,
    interrupted: bool,
    wall_s: float,
) -> StudyResult:
    """The tables, the summary and (with ``folder``) the files, from the finished runs."""
    runs = runs_table(sp, done, folder)
    stats = stats_table(runs, sp.methods)
    pairwise = pairwise_table(runs, sp.methods)
    base = sp.base
    reading = READINGS[base.problem.objective]
    histories = {m: [res.history for _, res in done if res.method == m] for m in sp.methods}
    convergence = convergence_table(histories, objective=base.problem.objective)
    rollouts = int(runs["rollouts"].sum()) if len(runs) else 0
    summary: dict[str, Any] = {
        "name": base.spec.name,
        "versions": versions(),
        "spec_file": str(base.spec.source) if base.spec.source else None,
        "spec_sha256": base.spec.digest(),
        "robot": base.experiment.robot.name,
        "controller": base.label,
        "kind": base.problem.kind,
        "objective": base.problem.objective,
        "reading": {"name": reading.name, "unit": reading.unit, "root": reading.root},
        "penalty": base.problem.penalty,
        "methods": list(sp.methods),
        "repeats": sp.repeats,
        "seed": sp.seed,
        "seeds": list(sp.seeds),
        "seed_rule": "numpy SeedSequence(seed).generate_state(repeats): repeat r of every method uses seeds[r - 1]",
        "budget": sp.budget_summary(),
        "backend": base.backend,
        "workers": workers,
        "runs_planned": sp.total,
        "runs_done": len(done),
        "interrupted": interrupted,
        "interrupted_run": None
        if partial is None
        else {"method": partial.method, "seed": partial.summary["seed"], "run_dir": _relative(partial.run_dir, folder)},
        "rollouts": rollouts,
        "simulated_time_per_rollout_s": base.experiment.schedule.duration,
        "wall_time_s": wall_s,
        "rollouts_per_s": rollouts / wall_s if wall_s > 0 else None,
        "stats": _records(stats),
        "pairwise": _records(pairwise),
    }
    result = StudyResult(
        sp, runs, stats, pairwise, convergence, [res for _, res in done], summary, folder, interrupted, partial
    )
    if folder is not None:
        _write_files(result, reading)
    return result


def runs_table(sp: StudyPlan, done: Sequence[tuple[int, TuneResult]], folder: Path | None) -> pd.DataFrame:
    """The :data:`RUN_COLUMNS` table (and the tuned gains) of the finished runs, in the order they ran."""
    import pandas as pd

    rows = []
    for r, res in done:
        best, s = res.best, res.summary
        row: dict[str, Any] = {
            "method": res.method,
            "repeat": r + 1,
            "seed": s["seed"],
            "fitness": best["fitness"],
            "objective": best["objective"],
            "l2_deg": best["l2_deg"],
            "saturated_fraction": best["saturated_fraction"],
            "feasible": best["status"] == "ok" and best["saturated_fraction"] == 0,
            "status": best["status"],
            "rollouts": s["rollouts"],
            "iterations": s["iterations_run"],
            "start_fitness": res.start["fitness"],
            "improved": s["improved"],
            "wall_time_s": s["wall_time_s"],
            "run_dir": _relative(res.run_dir, folder),
        }
        for g, values in res.tuned_gains.items():
            row.update({f"{g}.{j}": v for j, v in zip(res.joint_names, values, strict=True)})
        rows.append(row)
    if not rows:
        return pd.DataFrame(columns=list(RUN_COLUMNS))
    return pd.DataFrame(rows)


def stats_table(runs: pd.DataFrame, methods: Sequence[str]) -> pd.DataFrame:
    """The :data:`STAT_COLUMNS` table of a runs table: per metric and method, Kruskal-Wallis across methods."""
    import pandas as pd

    rows = []
    for metric in METRICS:
        samples = [runs.loc[runs["method"] == m, metric].to_numpy(dtype=float) for m in methods]
        h, p = kruskal_wallis(samples) if len(methods) > 1 else (math.nan, math.nan)
        for m, values in zip(methods, samples, strict=True):
            sub = runs[runs["method"] == m]
            rows.append(
                {
                    "metric": metric,
                    "method": m,
                    **describe(values),
                    "feasible": int(sub["feasible"].astype(bool).sum()),
                    "rollouts": int(sub["rollouts"].max()) if len(sub) else 0,
                    "kruskal_h": h,
                    "kruskal_p": p,
                }
            )
    return pd.DataFrame(rows, columns=list(STAT_COLUMNS))


def pairwise_table(runs: pd.DataFrame, methods: Sequence[str]) -> pd.DataFrame:
    """The :data:`PAIRWISE_COLUMNS` table: Mann-Whitney U per pair of methods, Holm over the pairs of each metric."""
    import pandas as pd

    rows = []
    for metric in METRICS:
        samples = {m: runs.loc[runs["method"] == m, metric].to_numpy(dtype=float) for m in methods}
        for row in pairwise_mann_whitney(samples):
            a, b = row.pop("a"), row.pop("b")
            rows.append({"metric": metric, "method_a": a, "method_b": b, **row})
    return pd.DataFrame(rows, columns=list(PAIRWISE_COLUMNS))


def convergence_table(histories: Mapping[str, Sequence[pd.DataFrame]], *, objective: str = "l2") -> pd.DataFrame:
    """The :data:`CONVERGENCE_COLUMNS` table from each method's run histories (``history.csv`` frames).

    Per method and iteration: the quartiles (numpy's linear interpolation) over its runs of the
    best fitness so far read as the objective (:data:`~robotctl.tune.objectives.READINGS`), and
    the share of runs whose best is feasible. The runs of a method share their iterations (same
    options, complete runs); ``rollouts`` is the first run's count at that iteration.
    """
    import pandas as pd

    reading = READINGS[objective]
    frames = []
    for method, runs in histories.items():
        if not runs:
            continue
        n = min(len(h) for h in runs)
        best = reading.of(np.array([h["best"].to_numpy(dtype=float)[:n] for h in runs]))
        feasible = np.array([h["best_feasible"].to_numpy(dtype=bool)[:n] for h in runs])
        with np.errstate(invalid="ignore"):
            q25, median, q75 = np.quantile(best, [0.25, 0.5, 0.75], axis=0)
        frames.append(
            pd.DataFrame(
                {
                    "method": method,
                    "iteration": runs[0]["iteration"].to_numpy()[:n],
                    "rollouts": runs[0]["rollouts"].to_numpy()[:n],
                    "runs": len(runs),
                    "q25": q25,
                    "median": median,
                    "q75": q75,
                    "feasible_share": feasible.mean(axis=0),
                }
            )
        )
    if not frames:
        return pd.DataFrame(columns=list(CONVERGENCE_COLUMNS))
    return pd.concat(frames, ignore_index=True)[list(CONVERGENCE_COLUMNS)]


def _write_files(result: StudyResult, reading: Any) -> None:
    """runs.csv, stats.csv, pairwise.csv, convergence.csv and .png, summary.json (each atomically)."""
    from robotctl.plots import save_png, study_convergence_figure

    folder = result.study_dir
    assert folder is not None
    _write_csv(folder / "runs.csv", result.runs)
    _write_csv(folder / "stats.csv", result.stats)
    _write_csv(folder / "pairwise.csv", result.pairwise)
    _write_csv(folder / "convergence.csv", result.convergence)
    files = ["runs.csv", "stats.csv", "pairwise.csv", "convergence.csv"]
    if len(result.convergence):
        s = result.summary
        title = (
            f"{s['name']}: {', '.join(s['methods'])} on {s['controller']}, objective {s['objective']}\n"
            f"{result.plan.repeats} seeds each, <= {result.plan.rollouts} rollouts per run"
        )
        save_png(study_convergence_figure(result.convergence, reading=reading, title=title), folder / "convergence.png")
        files.append("convergence.png")
    result.summary = {**result.summary, "study_dir": str(folder), "files": [*files, "summary.json"]}
    write_json(folder / "summary.json", result.summary)


def _write_csv(path: Path, frame: pd.DataFrame) -> None:
    write_atomic(path, lambda p: frame.to_csv(p, index=False))


def _relative(path: Path | None, folder: Path | None) -> str | None:
    """``path`` relative to ``folder`` when it lies inside it, else as it is (None stays None)."""
    if path is None:
        return None
    if folder is not None:
        try:
            return str(Path(path).relative_to(folder))
        except ValueError:
            pass
    return str(path)


def _records(frame: pd.DataFrame) -> list[dict[str, Any]]:
    """A table as JSON-ready records (NaN as None, numpy values as Python ones)."""
    return frame.astype(object).where(frame.notna(), None).to_dict(orient="records")
