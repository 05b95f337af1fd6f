"""``robotctl run SPEC``: run an experiment spec and print its metrics."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.progress import TextColumn
from rich.table import Table

from robotctl.cli.app import (
    EXIT_INTERRUPTED,
    FORCE,
    JSON,
    QUIET,
    app,
    cell,
    console,
    err_console,
    fail,
    outcome_code,
    print_json,
    progress_bar,
    reserved_out,
    worded,
)
from robotctl.errors import RobotctlError

if TYPE_CHECKING:
    import pandas as pd

    from robotctl.runner import RunResult
    from robotctl.spec import Spec

HEADLINE = {
    "controller": "controller",
    "l2_deg": "L2 (deg)",
    "final_error_deg": "final (deg)",
    "cartesian_error_m": "Cartesian (m)",
    "max_cartesian_error_m": "max Cartesian (m)",
    "rms_tracking_error_deg": "RMS tracking (deg)",
    "max_tracking_error_deg": "max tracking (deg)",
    "rms_path_error_m": "RMS path (m)",
    "saturated_ticks": "saturated",
    "atanh_clipped_ticks": "atanh clip",
    "status": "status",
    "verdict": "verdict",
}

VERDICT_STYLE = {
    "settled": "green",
    "not_settled": "yellow",
    "oscillating": "yellow",
    "saturated": "red",
    "interrupted": "yellow",
    "diverged": "bold red",
    "failed": "bold red",
}


def headline_rows(frame: pd.DataFrame) -> pd.DataFrame:
    """The rows the table shows: each controller's ``mean`` row for multi-segment runs, else every row."""
    return frame[frame["segment"] == "mean"] if (frame["segment"] == "mean").any() else frame


def metrics_table(frame: pd.DataFrame, *, title: str, clipping: bool = True) -> Table:
    """The headline metrics as a rich table (the ``mean`` rows only, for multi-segment runs).

    Joint-space errors, the end-effector's distance from its Cartesian targets (``ik_waypoints``),
    the tracking errors of a moving reference (``trajectory``, transitions), saturated ticks, atanh's
    clipped ticks (only with ``clipping``: some controller clips), status and verdict.
    """
    frame = headline_rows(frame)
    cols = ["controller", "l2_deg", "final_error_deg"]
    cols += [c for c in frame.columns if c.startswith("error_at_")]
    cols += ["cartesian_error_m", "max_cartesian_error_m"]
    cols += ["rms_tracking_error_deg", "max_tracking_error_deg", "rms_path_error_m"]
    cols += ["saturated_ticks"]
    cols += ["atanh_clipped_ticks"] if clipping else []
    cols += ["status", "verdict"]
    cols = [c for c in cols if c in frame.columns]
    table = Table(title=title)
    for c in cols:
        header = HEADLINE.get(c) or c.removeprefix("error_at_").removesuffix("_deg") + " (deg)"
        table.add_column(header, justify="left" if c in ("controller", "status", "verdict") else "right")
    for _, row in frame.iterrows():
        cells = [cell(row[c]) for c in cols]
        if "verdict" in cols:
            v = str(row["verdict"])
            cells[cols.index("verdict")] = f"[{VERDICT_STYLE.get(v, 'white')}]{v}[/]"
        table.add_row(*cells)
    return table


def _run(spec: Spec, *, out: Path | None, force: bool, spawn: bool, quiet: bool) -> RunResult:
    """Build ``spec``, print its check line (unless ``quiet``), run it under a progress bar."""
    from robotctl.build import build
    from robotctl.runner import run as run_spec

    experiment = build(spec)
    if not quiet:
        from robotctl.analysis.check import check_experiment

        err_console.print(check_experiment(experiment).summary_line(), highlight=False, markup=False, soft_wrap=True)
    with progress_bar(TextColumn("{task.percentage:>3.0f}%"), quiet=quiet) as bar:
        tasks: dict[str, int] = {}

        def progress(label: str, done: int, total: int) -> None:
            if label not in tasks:
                tasks[label] = bar.add_task(label, total=total)
            bar.update(tasks[label], completed=done)

        return run_spec(experiment, out=out, progress=progress, spawn=spawn, force=force)


@app.command()
def run(
    spec: Annotated[
        Path,
        typer.Argument(help="YAML experiment spec, or a built-in experiment's name (`robotctl list`)", dir_okay=False),
    ],
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", help="run folder (default: the spec's outputs.dir, else experiments/<name>/<stamp>/)"
        ),
    ] = None,
    force: Annotated[bool, FORCE] = False,
    as_json: Annotated[bool, JSON] = False,
    quiet: Annotated[bool, QUIET] = False,
    no_rerun: Annotated[bool, typer.Option("--no-rerun", help="do not write run.rrd (the rerun recording)")] = False,
    spawn: Annotated[
        bool, typer.Option("--spawn", help="open the rerun viewer and stream the run to it as it goes")
    ] = False,
) -> None:
    """Run an experiment spec: every controller on the same task; write metrics and time series.

    Before running, prints one line with the conditions of `robotctl check` that fail (not with --quiet
    or --json). The run folder is checked before anything runs: one that already holds files is
    refused unless --force. Exit code 0 when every controller's run finished (whatever its verdict), 1
    when one failed (its law raised or returned what cannot be applied) or every one diverged, 2 for
    bad input, 130 when interrupted. --json prints the table's rows (every metric column), the statuses and
    verdicts and the run folder as JSON on stdout.
    """
    from robotctl.results import run_dir_of
    from robotctl.spec import load_spec

    quiet = quiet or as_json
    try:
        if spawn:
            from robotctl.recording import NoDisplayError, require_display

            try:
                require_display()  # fail before anything runs
            except NoDisplayError as exc:
                fail(f"--spawn: {exc}: run without it and replay the run folder with `robotctl view --web RUN_FOLDER`")
        loaded = load_spec(spec)
        if no_rerun:
            loaded.outputs.rerun = False
        option = "--out" if out is not None else f"{loaded.where}: outputs.dir"
        with reserved_out(run_dir_of(loaded, out), force=force, option=option):
            result = _run(loaded, out=out, force=force, spawn=spawn, quiet=quiet)
    except RobotctlError as exc:
        fail(worded(exc))
        return
    except KeyboardInterrupt:  # outside the simulation (loading, writing): files written so far stay
        fail("interrupted while loading or writing; the run folder may be incomplete", EXIT_INTERRUPTED)
        return
    if as_json:
        print_json(
            {
                "name": loaded.name,
                "run_dir": result.run_dir,
                "status": result.summary["status"],
                "verdict": result.summary["verdict"],
                "messages": result.summary["messages"],
                "interrupted": result.interrupted,
                "metrics": headline_rows(result.metrics).to_dict(orient="records"),
            }
        )
    elif not quiet:
        clipping = any(c.clips for c in result.experiment.controllers.values())
        title = f"{loaded.name}: {loaded.description}".rstrip(": ")
        console.print(metrics_table(result.metrics, title=title, clipping=clipping))
    if not as_json:
        console.print(f"run folder: {result.run_dir}")
    for label, message in result.summary["messages"].items():
        err_console.print(f"[yellow]{label}:[/] {message}")
    if result.interrupted_by_user:
        err_console.print("[yellow]interrupted:[/] what had finished was written; the rest did not run")
    if result.interrupted:
        raise typer.Exit(EXIT_INTERRUPTED)
    code = outcome_code(result.statuses.values())
    if code:
        raise typer.Exit(code)
