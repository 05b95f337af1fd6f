"""``robotctl.sweep(spec)``: plan, run every unit where it fits, write the sweep folder.

The folder (``experiments/<name>-sweep/<stamp>/`` or ``out``) holds ``spec.yaml``, ``plan.json``,
``sweep.parquet/`` (one file per finished unit, :mod:`robotctl.sweep.store`) and, once every unit
has run, ``rows.csv`` (the whole table), ``summary.csv``, the figures, ``summary.json``,
``report.md`` and ``recordings/<controller>-best/`` and ``-worst/`` (the sample with the lowest and the highest L2
index of each controller, run again alone by :func:`robotctl.run`: its ``run.rrd`` and a
``metrics.csv`` that equals its row of the sweep).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from robotctl.build import Arm
from robotctl.errors import SpecError
from robotctl.execution import WorkLost, checked_workers, open_backend
from robotctl.results import EXPERIMENTS_DIR, prepare_folder, write_atomic, write_json
from robotctl.spec import Spec, spec_from_dict
from robotctl.sweep import store
from robotctl.sweep.execute import parameter_columns, run_unit
from robotctl.sweep.plan import SweepPlan, check_resumable, plan_sweep, with_sweep_settings

if TYPE_CHECKING:
    import pandas as pd

Progress = Callable[[int, int], None]
"""``progress(samples_done, samples_total)``, after every finished unit."""

RECORDINGS = "recordings"

RAY_RETRIES = 2
"""Times Ray runs a unit again whose worker process or node died."""


class UnitsLost(WorkLost):
    """Some units of the sweep in ``folder`` could not run (a worker died, a task failed); the finished ones are
    kept there, so resuming the folder runs the rest."""

    def __init__(self, lost: WorkLost, folder: Path) -> None:
        self.folder = folder
        super().__init__(lost.reason, lost=lost.lost)
        count = "" if lost.lost is None else f"; {lost.lost} units did not finish"
        self.args = (f"{lost.reason}{count}; the finished units are kept in {folder}",)


@dataclass
class SweepResult:
    """What a sweep did: its folder, its rows (every finished unit), and whether it was cut short."""

    plan: SweepPlan
    folder: Path
    rows: pd.DataFrame
    interrupted: bool
    facts: dict[str, Any] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)
    summary: pd.DataFrame | None = None
    """``summary.csv``'s table, once the outputs are written."""


def sweep(
    spec: Spec | SweepPlan | str | Path,
    *,
    vary: Mapping[str, Any] | None = None,
    count: int | None = None,
    seed: int | None = None,
    out: str | Path | None = None,
    force: bool = False,
    resume: str | Path | None = None,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    outputs: bool = True,
    progress: Progress | None = None,
    command: str | None = None,
) -> SweepResult:
    """Run the sweep of ``spec`` (a Spec, a YAML path or a built-in experiment's name with a ``sweep:`` section, or
    its plan): what ``robotctl sweep`` does, with its options and defaults; see the module docstring.

    ``vary``, ``count``, ``seed``: as ``--vary``, ``--count``, ``--seed``
    (:func:`~robotctl.sweep.plan.with_sweep_settings`; not with a plan).
    ``resume``: a sweep folder of the same spec; only its missing units run. Ctrl-C keeps the
    finished units on disk: the result is marked interrupted and the summary is not written until
    a resumed run completes (Ctrl-C while the outputs are written: the same). A lost worker
    raises :class:`UnitsLost` naming the folder to resume. The units run on the execution layer
    (:mod:`robotctl.execution`: ``backend``, ``workers``, ``address``). ``command``: how the report
    says the sweep was started (default: this call).
    """
    if isinstance(spec, SweepPlan):
        if vary or count is not None or seed is not None:
            raise SpecError("vary, count, seed: give them with the spec, not with its plan")
        plan, spec = spec, spec.spec
    else:
        spec = with_sweep_settings(spec, vary=vary, count=count, seed=seed)
        plan = plan_sweep(spec)
    first = Arm.of(plan.sample_spec(0))  # the joints' names (the columns) and the task's length
    folder, done = _folder(plan, first.nominal.joint_names, out=out, force=force, resume=resume)
    todo = [u for u in plan.units if u.index not in done]
    finished = already = sum(len(u.samples) for u in plan.units if u.index in done)
    if progress is not None:
        progress(finished, plan.size)
    started, interrupted, ran_now = time.perf_counter(), False, 0
    try:
        with _backend(plan, todo, backend=backend, workers=workers, address=address) as pool:
            for unit, rows in pool.as_completed(run_unit, todo):
                store.write_unit(folder, unit.index, rows)
                finished += len(unit.samples)
                ran_now += 1
                if progress is not None:
                    progress(finished, plan.size)
    except KeyboardInterrupt:
        interrupted = True
    except WorkLost as exc:
        raise UnitsLost(exc, folder) from None
    wall = time.perf_counter() - started
    rows = store.read_rows(folder)
    runs = (finished - already) * len(spec.controllers)
    facts = {
        "samples": plan.size,
        "controllers": len(spec.controllers),
        "runs": plan.size * len(spec.controllers),
        "units": len(plan.units),
        "units_run_now": ran_now,
        "simulated_time_per_run_s": float(first.schedule(plan.sample_spec(0)).duration),
        "wall_time_s": wall,
        "runs_per_s": runs / wall if wall > 0 else float("nan"),
        "backend": backend,
        "workers": workers,
    }
    result = SweepResult(plan, folder, rows, interrupted, facts)
    if not interrupted and outputs:
        try:
            result.files = write_outputs(result, command=command)
        except KeyboardInterrupt:  # the rows are all on disk: a resume writes the outputs
            result.interrupted = True
    return result


def _backend(plan: SweepPlan, todo: list, *, backend: str, workers: int | None, address: str | None):  # noqa: ANN202
    """The execution backend the units run on, holding the plan: locally never more workers than units."""
    if backend == "local":
        workers = min(checked_workers(workers), max(1, len(todo)))
    return open_backend(backend, plan, workers=workers, address=address, retries=RAY_RETRIES)


def _folder(
    plan: SweepPlan, joints: tuple[str, ...], *, out: str | Path | None, force: bool, resume: str | Path | None
) -> tuple[Path, set[int]]:
    """The sweep folder and its finished units: a resumed one (checked to be this sweep's, every part file
    checked: :func:`~robotctl.sweep.store.checked_units`), or a new one with the plan written (into a folder
    that holds an older sweep, with ``force``: its part files go)."""
    if resume is not None:
        folder = Path(resume)
        check_resumable(plan, folder, store.read_plan(folder)["fingerprint"])
        return folder, store.checked_units(folder, plan)
    if out is None:
        stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
        out, i = EXPERIMENTS_DIR / f"{plan.spec.name}-sweep" / stamp, 1
        while Path(out).exists():
            i += 1
            out = EXPERIMENTS_DIR / f"{plan.spec.name}-sweep" / f"{stamp}-{i}"
    folder = prepare_folder(out, force=force)
    store.clear_parts(folder)
    write_atomic(folder / "spec.yaml", lambda p: p.write_text(plan.spec.to_yaml()))
    store.write_plan(folder, plan_info(plan, joints))
    return folder, set()


def plan_info(plan: SweepPlan, joints: tuple[str, ...]) -> dict[str, Any]:
    """What ``plan.json`` says: the fingerprint, the parameters and their columns (``joints``: the arm's), the sizes."""
    first = parameter_columns(plan, 0, joints)
    return {
        "fingerprint": plan.fingerprint(),
        "name": plan.spec.name,
        "samples": plan.size,
        "units": len(plan.units),
        "controllers": [c.name for c in plan.spec.controllers],
        "parameters": [
            {
                "key": p.key,
                "grid": p.grid,
                "scale": p.scale,
                "columns": [c for c in first if c == p.key or c.startswith(f"{p.key}.")],
            }
            for p in plan.parameters
        ],
    }


def write_outputs(result: SweepResult, *, command: str | None = None) -> list[Path]:
    """``rows.csv``, ``summary.csv``, the figures, ``summary.json``, ``report.md`` and the best / worst recordings.

    Sets ``result.summary``; ``command`` is how the report says the sweep was started.
    """
    from robotctl.sweep.figures import write_figures
    from robotctl.sweep.report import write_report
    from robotctl.sweep.summary import summary_table, write_summary

    folder, rows, plan = result.folder, result.rows, result.plan
    info = store.read_plan(folder)
    parameters = [p.with_columns(tuple(q["columns"])) for p, q in zip(plan.parameters, info["parameters"], strict=True)]
    seed = plan.seed
    files = [write_atomic(folder / "rows.csv", lambda p: rows.to_csv(p, index=False))]
    result.summary = summary = summary_table(rows, parameters, seed=seed)
    files.append(write_summary(folder, summary))
    figures = write_figures(folder, rows, parameters, seed=seed)
    files += figures
    if plan.spec.sweep is not None and plan.spec.sweep.record:
        files += record_extremes(result)
    write_json(folder / "summary.json", {**info, **result.facts})
    files.append(folder / "summary.json")
    report = write_report(
        folder,
        rows,
        parameters,
        name=plan.spec.name,
        description=plan.spec.description,
        command=command or f"robotctl.sweep.sweep({str(plan.spec.source or '<spec>')!r})",
        facts=result.facts,
        figures=figures,
        summary=summary,
    )
    return [*files, report]


def record_extremes(result: SweepResult) -> list[Path]:
    """Run each controller's best and worst sample (:func:`robotctl.sweep.report.extremes`) again alone, with its
    rerun recording; their folders."""
    from robotctl.runner import run
    from robotctl.sweep.report import extremes
    from robotctl.sweep.summary import controllers_of, final_rows

    runs = final_rows(result.rows)
    folders = []
    for label in controllers_of(runs):
        pair = extremes(runs, label)
        if pair is None:  # no run of this controller has an L2 index
            continue
        for which, row in zip(("best", "worst"), pair, strict=True):
            i = int(runs.loc[row, "sample"])
            data = result.plan.sample_data(i)
            data["controllers"] = [c for c in data["controllers"] if (c.get("label") or c["kind"]) == label]
            data["outputs"] = {"dir": None, "timeseries": False, "rerun": True, "figures": False, "report": False}
            data["description"] = f"{which} sample of {label} in the sweep: sample {i}"
            spec = spec_from_dict(data, source=result.plan.spec.source)
            target = result.folder / RECORDINGS / f"{label}-{which}"
            run(spec, out=target, force=True)
            folders.append(target)
    return folders
