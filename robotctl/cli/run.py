"""``robotctl run SPEC``: run an experiment spec and print its metrics."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import RenderableType

from robotctl.cli.app import (
    EXIT_INTERRUPTED,
    FORCE,
    JSON,
    QUIET,
    WIDE,
    Column,
    app,
    cell,
    console,
    err_console,
    error_code,
    fail,
    outcome_code,
    print_json,
    print_whole,
    progress_bar,
    reserved_out,
    table,
    worded,
)
from robotctl.errors import RobotctlError

if TYPE_CHECKING:
    import pandas as pd

    from robotctl.runner import RunResult
    from robotctl.spec import Spec

HEADLINE: dict[str, tuple[str, str, str]] = {
    "controller": ("controller", "controller", ""),
    "l2_deg": ("L2 (deg)", "L2", "L2 index (eq. 19), deg"),
    "final_error_deg": ("final (deg)", "final", "||q~|| at the end, deg"),
    "cartesian_error_m": ("Cartesian (m)", "cart", "end effector to target at the end, m"),
    "max_cartesian_error_m": ("max Cartesian (m)", "max cart", "the largest over the segments, m"),
    "rms_tracking_error_deg": ("RMS tracking (deg)", "RMS track", "RMS of ||q_ref - q||, deg"),
    "max_tracking_error_deg": ("max tracking (deg)", "max track", "largest ||q_ref - q||, deg"),
    "rms_path_error_m": ("RMS path (m)", "RMS path", "RMS distance of the end effector from its path, m"),
    "rms_position_error_m": ("RMS position (m)", "RMS pos", "RMS distance of the end effector from its path point, m"),
    "rms_orientation_error_rad": ("RMS orientation (rad)", "RMS ori", "RMS angle from the path's orientation, rad"),
    "time_lag_s": ("lag (s)", "lag", "the time lag that best explains the traced path, s"),
    "saturated_ticks": ("saturated", "sat", "joint-ticks with the torque clipped to its limit"),
    "atanh_clipped_ticks": ("atanh clip", "clip", "joint-ticks with atanh's argument clipped"),
    "status": ("status", "status", ""),
    "verdict": ("verdict", "verdict", ""),
}
"""Each headline column: its header with ``--wide``, its short header, and what the short one means."""

TEXT_COLUMNS = ("controller", "status", "verdict")

VERDICT_STYLE = {
    "settled": "green",
    "tracking": "green",
    "not_settled": "yellow",
    "lost": "yellow",
    "oscillating": "yellow",
    "saturated": "red",
    "chattering": "red",
    "interrupted": "yellow",
    "diverged": "bold red",
    "failed": "bold red",
}


def headline_rows(frame: pd.DataFrame) -> pd.DataFrame:
    """The rows the table shows: each controller's ``mean`` row for multi-segment runs, else every row."""
    return frame[frame["segment"] == "mean"] if (frame["segment"] == "mean").any() else frame


def metrics_table(frame: pd.DataFrame, *, title: str, clipping: bool = True, wide: bool = False) -> RenderableType:
    """The headline metrics as a table (the ``mean`` rows only, for multi-segment runs).

    Joint-space errors, the end-effector's distance from its Cartesian targets (``ik_waypoints``),
    the tracking errors of a moving reference (``trajectory``, transitions), the end effector's errors from
    a Cartesian path (``cartesian``: position, orientation, time lag), saturated ticks, atanh's clipped
    ticks (only with ``clipping``: some controller clips) and the verdict (which says when a run diverged
    or was interrupted); ``wide``: long headers, and the status too.
    """
    frame = headline_rows(frame)
    times = [c for c in frame.columns if c.startswith("error_at_")]
    cols = ["controller", "l2_deg", "final_error_deg", *times]
    cols += ["cartesian_error_m", "max_cartesian_error_m"]
    cols += ["rms_tracking_error_deg", "max_tracking_error_deg", "rms_path_error_m"]
    cols += ["rms_position_error_m", "rms_orientation_error_rad", "time_lag_s"]
    cols += ["saturated_ticks"]
    cols += ["atanh_clipped_ticks"] if clipping else []
    cols += ["status", "verdict"]
    cols = [c for c in cols if c in frame.columns]
    at = {c: c.removeprefix("error_at_").removesuffix("_deg") for c in times}  # error_at_<t>s_deg: ||q~|| at t
    columns = []
    for c in cols:
        long, short, legend = HEADLINE.get(c) or (f"{at[c]} (deg)", at[c], "")
        name = ""
        if times and c == times[0]:
            name, legend = ", ".join(at.values()), "||q~|| at those times into a segment, deg"
        header = long if wide else short
        justify = "left" if c in TEXT_COLUMNS else "right"
        columns.append(Column(header, "" if wide else legend, justify, wide=c == "status", legend_name=name))
    rows = []
    for _, row in frame.iterrows():
        cells = [cell(row[c]) for c in cols]
        if "verdict" in cols:
            v = str(row["verdict"])
            cells[cols.index("verdict")] = f"[{VERDICT_STYLE.get(v, 'white')}]{v}[/]"
        rows.append(cells)
    return table(columns, rows, title=title, wide=wide)


def _run(spec: Spec, *, out: Path | None, force: bool, spawn: bool, quiet: bool, rerun: bool | None) -> RunResult:
    """Build ``spec``, print its check line (unless ``quiet``), run it under a progress bar."""
    from robotctl.analysis.design import build_designed
    from robotctl.runner import run as run_spec

    experiment = build_designed(spec)
    check = None
    if not quiet:
        from robotctl.analysis.check import check_experiment
        from robotctl.analysis.design import summary_line

        for design in experiment.designs.values():
            err_console.print(summary_line(design), highlight=False, markup=False, soft_wrap=True)
        check = check_experiment(experiment)  # the report's too: made once
        err_console.print(check.summary_line(), highlight=False, markup=False, soft_wrap=True)
    from rich.progress import TextColumn

    with progress_bar(TextColumn("{task.percentage:>3.0f}%"), quiet=quiet) as bar:
        tasks: dict[str, int] = {}

        def progress(label: str, done: int, total: int) -> None:
            if label not in tasks:
                tasks[label] = bar.add_task(label, total=total)
            bar.update(tasks[label], completed=done)

        return run_spec(experiment, out=out, progress=progress, spawn=spawn, force=force, rerun=rerun, check=check)


@app.command()
def run(
    spec: Annotated[
        Path,
        typer.Argument(help="YAML experiment spec, or a built-in experiment's name (`robotctl list`)", dir_okay=False),
    ],
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", help="run folder (default: the spec's outputs.dir, else `experiments/<name>/<stamp>/`)"
        ),
    ] = None,
    force: Annotated[bool, FORCE] = False,
    as_json: Annotated[bool, JSON] = False,
    wide: Annotated[bool, WIDE] = False,
    quiet: Annotated[bool, QUIET] = False,
    no_rerun: Annotated[bool, typer.Option("--no-rerun", help="do not write run.rrd (the rerun recording)")] = False,
    spawn: Annotated[
        bool, typer.Option("--spawn", help="open the rerun viewer and stream the run to it as it goes")
    ] = False,
) -> None:
    """Run an experiment spec: every controller on the same task; write metrics and time series.

    Before running, prints one line with what `robotctl check` predicts of each controller (not with --quiet
    or --json); the report's section on it is the same check, made once. A law that raises where the check
    evaluates it stops the run before it starts (exit code 1), with --quiet too when the spec writes a report.
    The run folder is checked before anything runs: one that already holds files is
    refused unless --force. Exit code 0 when every controller's run finished (whatever its verdict), 1
    when one failed (its law raised or returned what cannot be applied) or every one diverged, 2 for
    bad input, 130 when interrupted. --json prints the table's rows (every metric column), the statuses and
    verdicts and the run folder as JSON on stdout.
    """
    from robotctl.build import load
    from robotctl.results import run_dir_of

    quiet = quiet or as_json
    try:
        if spawn:
            from robotctl.recording import NoDisplayError, require_display

            try:
                require_display()  # fail before anything runs
            except NoDisplayError as exc:
                fail(f"--spawn: {exc}: run without it and replay the run folder with `robotctl view --web RUN_FOLDER`")
        loaded = load(spec)
        option = "--out" if out is not None else f"{loaded.where}: outputs.dir"
        with reserved_out(run_dir_of(loaded, out), force=force, option=option):
            result = _run(loaded, out=out, force=force, spawn=spawn, quiet=quiet, rerun=False if no_rerun else None)
    except RobotctlError as exc:
        fail(worded(exc), error_code(exc))  # 1 for a law that raised where the check evaluated it, else 2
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
        console.print(metrics_table(result.metrics, title=title, clipping=clipping, wide=wide))
    if not as_json:
        print_whole(f"run folder: {result.run_dir}")
    for label, message in result.summary["messages"].items():
        err_console.print(f"[yellow]{label}:[/] {message}")
    if result.interrupted_by_user:
        err_console.print("[yellow]interrupted:[/] what had finished was written; the rest did not run")
    if result.interrupted:
        raise typer.Exit(EXIT_INTERRUPTED)
    code = outcome_code(result.statuses.values())
    if code:
        raise typer.Exit(code)
