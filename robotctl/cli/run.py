"""``robotctl run SPEC``: run an experiment spec and print its metrics."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.progress import TextColumn
from rich.table import Table

from robotctl.cli import EXIT_INTERRUPTED, app, cell, console, err_console, fail, progress_bar
from robotctl.errors import RobotctlError

if TYPE_CHECKING:
    import pandas as pd

HEADLINE = {
    "controller": "controller",
    "l2_deg": "L2 (deg)",
    "final_error_deg": "final (deg)",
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
}


def metrics_table(frame: pd.DataFrame, *, title: str) -> Table:
    """The headline metrics as a rich table (the ``mean`` rows only, for multi-segment runs)."""
    if (frame["segment"] == "mean").any():
        frame = frame[frame["segment"] == "mean"]
    cols = ["controller", "l2_deg", "final_error_deg"]
    cols += [c for c in frame.columns if c.startswith("error_at_")]
    cols += ["saturated_ticks", "atanh_clipped_ticks", "status", "verdict"]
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


@app.command()
def run(
    spec: Annotated[Path, typer.Argument(help="YAML experiment spec", dir_okay=False)],
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="run folder (default experiments/<name>/<stamp>/)")
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress bar, no table")] = False,
    no_rerun: Annotated[bool, typer.Option("--no-rerun", help="do not write run.rrd (the rerun recording)")] = False,
    spawn: Annotated[
        bool, typer.Option("--spawn", help="open the rerun viewer and stream the run to it as it goes")
    ] = False,
) -> None:
    """Run an experiment spec: every controller on the same task; write metrics and time series.

    Before running, prints one line with the conditions of `robotctl check` that fail (not with --quiet).
    """
    from robotctl.build import build
    from robotctl.runner import run as run_spec
    from robotctl.spec import load_spec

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
        experiment = build(loaded)
        if not quiet:
            from robotctl.analysis.check import check_experiment

            err_console.print(
                check_experiment(experiment).summary_line(), highlight=False, markup=False, soft_wrap=True
            )
        with progress_bar(TextColumn("{task.percentage:>3.0f}%"), quiet=quiet) as bar:
            tasks: dict[str, int] = {}

            def progress(label: str, done: int, total: int) -> None:
                if label not in tasks:
                    tasks[label] = bar.add_task(label, total=total)
                bar.update(tasks[label], completed=done)

            result = run_spec(experiment, out=out, progress=progress, spawn=spawn)
    except RobotctlError as exc:
        fail(str(exc))
        return
    except KeyboardInterrupt:  # outside the simulation (loading, writing): files written so far stay
        fail("interrupted while loading or writing; the run folder may be incomplete", EXIT_INTERRUPTED)
        return
    if not quiet:
        console.print(metrics_table(result.metrics, title=f"{loaded.name}: {loaded.description}".rstrip(": ")))
    console.print(f"run folder: {result.run_dir}")
    for label, message in result.summary["messages"].items():
        err_console.print(f"[yellow]{label}:[/] {message}")
    if result.interrupted_by_user:
        err_console.print("[yellow]interrupted:[/] what had finished was written; the rest did not run")
    if result.interrupted:
        raise typer.Exit(EXIT_INTERRUPTED)
