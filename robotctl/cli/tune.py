"""``robotctl tune [SPEC]``: gains by PSO / GA / GSO under torque limits -> a tuned spec."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.progress import MofNCompleteColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from robotctl.cli import EXIT_INTERRUPTED, app, cell, console, err_console, fail, progress_bar
from robotctl.errors import RobotctlError


def comparison_table(result, *, title: str) -> Table:  # noqa: ANN001 - a robotctl.tune.TuneResult
    """Starting vs tuned gains under the same objective: gains, fitness, L2, saturation, status."""
    table = Table(title=title)
    table.add_column("gains")
    gain_names = list(result.best["gains"])
    for g in gain_names:
        table.add_column(f"{g} ({', '.join(result.joint_names)})", justify="right")
    for header in ("fitness", f"objective ({result.summary['objective']})", "L2 (deg)", "saturated", "status"):
        table.add_column(header, justify="left" if header == "status" else "right")
    for name, c in (("start", result.start), ("tuned", result.best)):
        cells = [name]
        cells += [", ".join(f"{v:.4g}" for v in c["gains"][g]) for g in gain_names]
        cells += [cell(c["fitness"], 6), cell(c["objective"], 6), cell(c["l2_deg"], 6)]
        sat = c["saturated_fraction"]
        cells += ["nan" if sat != sat else f"{100 * sat:.2f} %", c["status"]]
        table.add_row(*cells)
    return table


@app.command()
def tune(
    spec: Annotated[
        Path | None,
        typer.Argument(help="YAML experiment spec (default: configs/asinh.yaml, the first paper's asinh run)"),
    ] = None,
    method: Annotated[str | None, typer.Option("--method", "-m", help="optimiser: pso, ga or gso")] = None,
    iterations: Annotated[
        int | None,
        typer.Option(help="iterations after the initial population (default 15; gso: half GA, half PSO)", min=1),
    ] = None,
    population: Annotated[int | None, typer.Option(help="candidates per iteration (default 25)", min=2)] = None,
    seed: Annotated[int | None, typer.Option(help="optimiser seed (default: the spec's)")] = None,
    workers: Annotated[int | None, typer.Option(help="parallel workers (default: every core)")] = None,
    backend: Annotated[str, typer.Option(help="where rollouts run: local or ray")] = "local",
    address: Annotated[str | None, typer.Option(help="Ray cluster address (backend ray; default: a local Ray)")] = None,
    controller: Annotated[
        str | None, typer.Option("--controller", "-c", help="label of the controller to tune (default: the first)")
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="run folder (default experiments/<name>-tune-<method>/<stamp>/)")
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress bar, no table")] = False,
) -> None:
    """Tune one controller's gains by PSO / GA / GSO without saturating the actuators; write tuned.yaml."""
    from robotctl.spec import load_spec
    from robotctl.tune import DEFAULT_SPEC
    from robotctl.tune import tune as tune_spec

    try:
        loaded = load_spec(spec if spec is not None else DEFAULT_SPEC)
        columns = (MofNCompleteColumn(), TextColumn("best {task.fields[best]}"), TimeElapsedColumn())
        with progress_bar(*columns, quiet=quiet) as bar:
            task: list[int] = []

            def progress(rec, done: int, total: int) -> None:  # noqa: ANN001 - an IterationRecord
                if not task:
                    task.append(bar.add_task(f"tuning ({rec.phase})", total=total, best="-"))
                bar.update(
                    task[0],
                    completed=done,
                    best=f"{rec.best:.6g}",
                    description=f"iteration {rec.iteration} ({rec.phase})",
                )

            def on_interrupt() -> None:
                err_console.print("[yellow]Ctrl-C: stopping after this iteration (again to abort at once)[/]")

            result = tune_spec(
                loaded,
                method=method,
                iterations=iterations,
                population=population,
                seed=seed,
                workers=workers,
                backend=backend,
                address=address,
                controller=controller,
                out=out,
                progress=progress,
                on_interrupt=on_interrupt,
            )
    except RobotctlError as exc:
        fail(str(exc))
        return
    s = result.summary
    if not quiet:
        title = f"{loaded.name}: {result.method} on {result.controller}, objective {s['objective']}"
        console.print(comparison_table(result, title=title))
        console.print(
            f"{s['rollouts']} rollouts of {s['simulated_time_per_rollout_s']:g} s in {s['wall_time_s']:.1f} s "
            f"({s['rollouts_per_s']:.1f} rollouts/s, {s['backend']}, {s['workers']} workers)"
        )
    if s["start_outside_box"]:
        err_console.print("[yellow]warning:[/] the starting gains lie outside the search box (clipped when injected)")
    console.print(f"tuned spec: {result.run_dir / 'tuned.yaml'}")
    console.print(f"run folder: {result.run_dir}")
    if result.interrupted:
        raise typer.Exit(EXIT_INTERRUPTED)
