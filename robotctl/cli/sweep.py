"""``robotctl sweep SPEC``: a study over many variations of one spec -> a sweep folder (:mod:`robotctl.sweep`).

What varies comes from the spec's ``sweep:`` section or from ``--vary KEY=VALUES`` options, which
replace it (the spec's ``count``, ``seed``, ``batch`` and ``record`` stay unless given here). The
sweep itself is the library's (:func:`robotctl.sweep.driver.sweep`); this module parses, calls and
prints.
"""

from __future__ import annotations

import shlex
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import RenderableType
from rich.markup import escape
from rich.text import Text

from robotctl.cli.app import (
    ADDRESS,
    EXIT_INTERRUPTED,
    FORCE,
    JSON,
    QUIET,
    WIDE,
    Backend,
    Column,
    app,
    cell,
    command_line,
    console,
    err_console,
    fail,
    outcome_code,
    prepare_out,
    print_json,
    print_resume,
    print_whole,
    progress_bar,
    table,
    warning_line,
    worded,
)
from robotctl.errors import RobotctlError, SpecError

if TYPE_CHECKING:
    import pandas as pd

    from robotctl.spec import Spec
    from robotctl.sweep.driver import SweepResult

VARY_HELP = (
    "a spec field and how it varies, replacing the spec's sweep.vary (repeat for several): "
    "a YAML list of values (`sensors.noise_std=[0, 1e-4, 1e-3]`) or a mapping "
    "(`robot.payload.mass='{linspace: [0, 0.5, 21]}'`, `'{uniform: [0.5, 1.5]}'`, `'{normal: [0, 0.1]}'`, "
    "with `scale: true` for factors)"
)


def rate_column() -> Any:
    """A progress bar's column of samples per second, as rich measures the task's speed (rich's progress module
    imported when a bar is shown)."""
    from rich.progress import ProgressColumn, Task

    class RateColumn(ProgressColumn):
        def render(self, task: Task) -> Text:
            speed = task.speed
            return Text("-- samples/s" if not speed else f"{speed:.1f} samples/s")

    return RateColumn()


def parse_vary(text: str) -> tuple[str, dict[str, Any]]:
    """``KEY=VALUES`` -> ``(key, vary mapping)``: a YAML list means ``values``; checked as ``sweep.vary`` entries are.

    A missing ``=``, bad YAML, a value that is not plain data (:mod:`robotctl.plain_yaml`) or of the
    wrong shape is a one-line :class:`SpecError` naming ``--vary`` and the key.
    """
    from pydantic import ValidationError

    from robotctl import plain_yaml
    from robotctl.spec import VarySpec, spec_error_from_validation

    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise SpecError(f"--vary {text!r}: expected KEY=VALUES, e.g. robot.payload.mass='{{linspace: [0, 0.5, 21]}}'")
    parsed = plain_yaml.parse(value, where=f"--vary {key}")
    if isinstance(parsed, list):
        parsed = {"values": parsed}
    if not isinstance(parsed, dict):
        raise SpecError(
            f"--vary {key}: expected a list of values or a mapping with one of values, linspace, uniform, "
            f"normal; got {value!r}"
        )
    try:
        VarySpec.model_validate(parsed)
    except ValidationError as exc:
        raise spec_error_from_validation(exc, f"--vary {key}") from None
    return key, parsed


@app.command()
def sweep(
    spec: Annotated[
        str, typer.Argument(help="YAML experiment spec or built-in experiment name (robustness_payload, ...)")
    ],
    vary: Annotated[list[str] | None, typer.Option("--vary", "-V", metavar="KEY=VALUES", help=VARY_HELP)] = None,
    count: Annotated[
        int | None, typer.Option(help="random draws per grid point (default: the spec's sweep.count, else 1)", min=1)
    ] = None,
    seed: Annotated[
        int | None, typer.Option(help="seed of the random draws (default: the spec's sweep.seed, else its seed)", min=0)
    ] = None,
    backend: Annotated[
        Backend, typer.Option(help="where the batches run: the local computer's cores, or a Ray cluster")
    ] = Backend.LOCAL,
    workers: Annotated[
        int | None, typer.Option(help="worker processes (default: every core; ray: the cluster's CPUs)", min=1)
    ] = None,
    address: Annotated[str | None, ADDRESS] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="sweep folder (default `experiments/<name>-sweep/<stamp>/`)")
    ] = None,
    force: Annotated[bool, FORCE] = False,
    resume: Annotated[
        Path | None,
        typer.Option(help="a sweep folder of the same spec and options: run only its missing batches, then summarise"),
    ] = None,
    as_json: Annotated[bool, JSON] = False,
    wide: Annotated[bool, WIDE] = False,
    quiet: Annotated[bool, QUIET] = False,
) -> None:
    """Run every controller of SPEC over every variation its sweep names; write a sweep folder.

    The samples are every combination of the grid values (`values`, `linspace`), each with
    --count random draws (`uniform`, `normal`); samples that share a compiled model run as one
    batch of the engine, batches spread over --workers processes or a Ray cluster. Each finished
    batch is written at once (`sweep.parquet/`): Ctrl-C (exit 130) or a lost worker keeps them,
    and --resume DIR runs only what is missing. The same spec and seed give the same rows whatever
    the backend, the workers or the resumes. When all ran: `rows.csv`, `summary.csv` (mean, median,
    95 % bootstrap interval and success rate per controller and per value of each parameter),
    figures, `report.md`, and rerun recordings of each controller's best and worst sample.
    Everything is checked before the first batch runs.
    """
    from robotctl.sweep.plan import with_sweep_settings

    quiet = quiet or as_json
    given: dict[str, dict[str, Any]] = {}
    options = {"vary": vary or [], "count": count, "seed": seed, "backend": backend.value, "workers": workers,
               "address": address}  # fmt: skip
    command = command_line("sweep", spec, options)
    try:
        if out is not None and resume is not None:
            raise SpecError("--out and --resume: give one (--resume continues the folder it names)")
        given = dict(parse_vary(v) for v in vary or [])
        loaded = with_sweep_settings(spec, vary=given, count=count, seed=seed)
        plan = _plan(loaded, quiet=quiet)
        if out is not None:
            prepare_out(out, force=force)
        result = _run(plan, dict(out=out, force=force, resume=resume, backend=backend.value, workers=workers,
                      address=address, command=shlex.join(command)), quiet=quiet)  # fmt: skip
    except RobotctlError as exc:
        fail(sweep_words(exc, given, command=command))
    except KeyboardInterrupt:  # while planning or opening the folder: the units' own Ctrl-C is the driver's
        fail("interrupted before the first batch ran; nothing to resume", EXIT_INTERRUPTED)
    _report(result, command=command, as_json=as_json, quiet=quiet, wide=wide)


PLANNING_PROGRESS = 1000
"""Samples from which planning (checking every sample's spec, then resolving it against its robot) shows progress."""


def _plan(spec: Spec, *, quiet: bool):  # noqa: ANN202 - a SweepPlan
    """The sweep's plan, every sample checked (:func:`robotctl.sweep.plan.plan_sweep`), under a progress bar for a
    large one."""
    from rich.progress import MofNCompleteColumn, TimeElapsedColumn

    from robotctl.sweep.plan import plan_sweep

    with progress_bar(MofNCompleteColumn(), TimeElapsedColumn(), quiet=quiet) as bar:
        task: list[int] = []

        def progress(what: str, done: int, total: int) -> None:
            if total < PLANNING_PROGRESS:
                return
            description = f"planning: {'checking the specs' if what == 'samples' else 'resolving the models'}"
            if not task:
                task.append(bar.add_task(description, total=total))
            bar.update(task[0], completed=done, description=description)

        return plan_sweep(spec, progress=progress)


def sweep_words(exc: RobotctlError, given: dict[str, Any], *, command: list[str] | None = None) -> str:
    """A library error of the sweep in the command line's words: ``--vary`` for its keys, ``--resume`` for folders
    (with ``command``, the command line that starts the sweep over in that folder)."""
    from robotctl.sweep.driver import UnitsLost
    from robotctl.sweep.plan import NoSweepError, SweepFolderError, VaryError

    if isinstance(exc, VaryError) and exc.key in given:
        return f"{exc.where}: --vary {exc.key}: {exc.problem}"
    if isinstance(exc, NoSweepError):
        return f"{exc} (or --vary KEY=VALUES on the command line)"
    if isinstance(exc, SweepFolderError) and exc.damaged and command is not None:
        return f"{worded(exc)}; to start over there: {shlex.join([*command, '--out', str(exc.folder), '--force'])}"
    if isinstance(exc, UnitsLost):
        return f"{exc} (--resume it to run the rest)"
    return worded(exc)


def _run(plan, args: dict, *, quiet: bool) -> SweepResult:  # noqa: ANN001 - a SweepPlan
    """The sweep under a progress bar of samples done, rate, elapsed time and ETA; ``args``: the driver's."""
    from rich.progress import MofNCompleteColumn, TimeElapsedColumn

    from robotctl.sweep.driver import sweep as run_sweep

    columns = (MofNCompleteColumn(), rate_column(), TimeElapsedColumn())
    with progress_bar(*columns, quiet=quiet) as bar:
        task = bar.add_task(f"{plan.size} samples x {len(plan.spec.controllers)} controllers", total=plan.size)

        def progress(done: int, total: int) -> None:
            bar.update(task, completed=done)

        return run_sweep(plan, progress=progress, **args)


def _report(result: SweepResult, *, command: list[str], as_json: bool, quiet: bool, wide: bool) -> None:
    """The summary table (or JSON), the figures of the run, the folder; exit 130 if interrupted."""
    facts, folder = result.facts, result.folder
    overall = None if result.summary is None else _overall(result.summary)
    if as_json:
        print_json(
            {
                "folder": folder,
                "interrupted": result.interrupted,
                "facts": facts,
                "summary": None if overall is None else overall.to_dict(orient="records"),
                "files": result.files,
            }
        )
    else:
        if not quiet and overall is not None:
            title = f"{result.plan.spec.name}: {facts['samples']} samples"
            console.print(overall_table(overall, title=title, wide=wide))
        if not quiet:
            console.print(
                f"{facts['runs']} runs of {facts['simulated_time_per_run_s']:g} s; {facts['units_run_now']} of "
                f"{facts['units']} batches run now in {facts['wall_time_s']:.1f} s "
                f"({facts['runs_per_s']:.1f} runs/s, {facts['backend']})"
            )
        if result.interrupted:
            done = len(result.rows["sample"].unique()) if len(result.rows) else 0
            print_resume(f"interrupted: {done} of {facts['samples']} samples kept", command, folder)
        print_whole(f"sweep folder: {folder}")
    if result.interrupted:
        raise typer.Exit(EXIT_INTERRUPTED)
    statuses = _report_failures(result.rows)
    code = outcome_code(statuses)
    if code:
        raise typer.Exit(code)


def _report_failures(rows: pd.DataFrame) -> list[str]:
    """Every run's status (one per sample and controller); one stderr line per controller whose runs failed."""
    from robotctl.sweep.summary import final_rows

    if not len(rows):
        return []
    runs = final_rows(rows)
    failed = runs[runs["status"] == "failed"]
    for label, mine in failed.groupby("controller", sort=False):
        first = mine.iloc[0]
        total = int((runs["controller"] == label).sum())
        message = first.get("message", "")
        err_console.print(
            f"[yellow]{escape(str(label))}:[/] failed in {len(mine)} of {total} samples; sample "
            f"{int(first['sample'])}: {escape(str(message))}",
            highlight=False,
            soft_wrap=True,
        )
    return [str(s) for s in runs["status"]]


def _overall(summary: pd.DataFrame) -> pd.DataFrame:
    """The ``all samples`` rows of ``summary.csv``'s table for the L2 index, one per controller."""
    keep = (summary["parameter"] == "all") & (summary["metric"] == "l2_deg")
    columns = ["controller", "runs", "n", "mean", "ci_low", "ci_high", "median", "success_rate"]
    columns += ["success_ci_low", "success_ci_high"]
    return summary.loc[keep, columns].reset_index(drop=True)


def overall_table(overall: pd.DataFrame, *, title: str, wide: bool = False) -> RenderableType:
    """Per controller over all samples: runs, L2 mean with its 95 % interval, median, success rate with its
    interval; an interval of the mean from fewer than :data:`~robotctl.sweep.summary.FEW_VALUES` values marked."""
    from robotctl.sweep.report import FEW_MARK, FEW_NOTE
    from robotctl.sweep.summary import FEW_VALUES

    columns = [
        Column("controller", justify="left"),
        Column("runs"),
        Column("L2 mean", "the mean L2 index (deg) and its 95 % bootstrap interval"),
        Column("95 % CI"),
        Column("median", "the median L2 index, deg", wide=True),
        Column("settled", "the share of runs that settled and its 95 % Wilson interval"),
        Column("95 % CI"),
    ]
    rows, rough = [], False
    for _, row in overall.iterrows():
        few = int(row["n"]) < FEW_VALUES and row["ci_low"] == row["ci_low"]
        rough = rough or few
        rows.append(
            [
                str(row["controller"]),
                str(int(row["runs"])),
                cell(float(row["mean"])),
                f"[{cell(float(row['ci_low']))}, {cell(float(row['ci_high']))}]" + (FEW_MARK if few else ""),
                cell(float(row["median"])),
                f"{100 * row['success_rate']:.1f} %",
                f"[{100 * row['success_ci_low']:.1f}, {100 * row['success_ci_high']:.1f}] %",
            ]
        )
    notes = [warning_line(FEW_NOTE)] if rough else []
    return table(columns, [[escape(c) for c in r] for r in rows], title=title, wide=wide, notes=notes)
