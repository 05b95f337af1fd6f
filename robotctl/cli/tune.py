"""``robotctl tune [SPEC]``: gains by PSO / GA / GSO / CMA-ES under torque limits -> a tuned spec."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.progress import MofNCompleteColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from robotctl.cli import (
    EXIT_INTERRUPTED,
    FORCE,
    JSON,
    QUIET,
    app,
    cell,
    console,
    err_console,
    fail,
    prepare_out,
    print_json,
    progress_bar,
)
from robotctl.errors import RobotctlError


class Method(StrEnum):
    """The optimisers ``--method`` offers: :data:`robotctl.optim.OPTIMIZERS` by name (a test keeps them equal)."""

    PSO = "pso"
    GA = "ga"
    GSO = "gso"
    CMAES = "cmaes"


class Backend(StrEnum):
    """Where rollouts run: :data:`robotctl.tune.BACKENDS` by name (a test keeps them equal)."""

    LOCAL = "local"
    RAY = "ray"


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
    method: Annotated[
        Method | None, typer.Option("--method", "-m", help="optimiser (default: the spec's tune.method, else pso)")
    ] = None,
    iterations: Annotated[
        int | None,
        typer.Option(help="iterations after the initial population (default 15; gso: half GA, half PSO)", min=1),
    ] = None,
    population: Annotated[int | None, typer.Option(help="candidates per iteration (default 25)", min=2)] = None,
    seed: Annotated[int | None, typer.Option(help="optimiser seed (default: the spec's)")] = None,
    workers: Annotated[int | None, typer.Option(help="parallel workers (default: every core)")] = None,
    backend: Annotated[
        Backend, typer.Option(help="where rollouts run: this machine's cores, or a Ray cluster")
    ] = Backend.LOCAL,
    address: Annotated[str | None, typer.Option(help="Ray cluster address (backend ray; default: a local Ray)")] = None,
    controller: Annotated[
        str | None, typer.Option("--controller", "-c", help="label of the controller to tune (default: the first)")
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="run folder (default experiments/<name>-tune-<method>/<stamp>/)")
    ] = None,
    force: Annotated[bool, FORCE] = False,
    as_json: Annotated[bool, JSON] = False,
    quiet: Annotated[bool, QUIET] = False,
) -> None:
    """Tune one controller's gains by PSO / GA / GSO / CMA-ES without saturating the actuators; write tuned.yaml.

    The run folder is checked before the first rollout: one that already holds files is refused
    unless --force. --json prints the starting and tuned candidates (gains, fitness, objective,
    L2, saturated fraction, status), the summary and the files as JSON on stdout.
    """
    from robotctl.spec import load_spec
    from robotctl.tune import DEFAULT_SPEC
    from robotctl.tune import tune as tune_spec

    quiet = quiet or as_json
    try:
        loaded = load_spec(spec if spec is not None else DEFAULT_SPEC)
        if out is not None:
            prepare_out(out, force=force)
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
                method=None if method is None else method.value,
                iterations=iterations,
                population=population,
                seed=seed,
                workers=workers,
                backend=backend.value,
                address=address,
                controller=controller,
                out=out,
                force=force,
                progress=progress,
                on_interrupt=on_interrupt,
            )
    except RobotctlError as exc:
        fail(str(exc))
        return
    s = result.summary
    if as_json:
        print_json(
            {
                "start": result.start,
                "tuned": result.best,
                "summary": s,
                "tuned_spec": result.run_dir / "tuned.yaml",
                "run_dir": result.run_dir,
                "interrupted": result.interrupted,
            }
        )
        if result.interrupted:
            raise typer.Exit(EXIT_INTERRUPTED)
        return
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
