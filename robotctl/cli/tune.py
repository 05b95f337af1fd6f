"""``robotctl tune [SPEC]``: gains by PSO / GA / GSO / CMA-ES under torque limits -> a tuned spec, or a study.

One method (and no ``--repeats``): one tuning, a comparison table, the run folder. Several methods
or ``--repeats``: an optimiser study (:mod:`robotctl.tune.study`), its statistics tables and its
folder. The tuning and the study are the library's; this module parses, calls and prints.
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.progress import MofNCompleteColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from robotctl.cli.app import (
    ADDRESS,
    EXIT_INTERRUPTED,
    FORCE,
    JSON,
    QUIET,
    Backend,
    app,
    cell,
    console,
    err_console,
    error_code,
    fail,
    parse_names,
    print_json,
    progress_bar,
    reserved_out,
    worded,
)
from robotctl.errors import RobotctlError


class Method(StrEnum):
    """The optimisers ``--method`` offers: :data:`robotctl.optim.OPTIMISERS` by name (a test keeps them equal)."""

    PSO = "pso"
    GA = "ga"
    GSO = "gso"
    CMAES = "cmaes"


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


METHOD_METAVAR = f"<{'|'.join(Method)}>[,...]"
"""How ``--help`` shows ``--method``: the optimisers, and that a comma list is taken."""


@app.command()
def tune(
    spec: Annotated[
        Path | None,
        typer.Argument(help="YAML experiment spec (default: configs/asinh.yaml, the first paper's asinh run)"),
    ] = None,
    method: Annotated[
        str | None,
        typer.Option(
            "--method",
            "-m",
            metavar=METHOD_METAVAR,
            help="optimiser (default: the spec's tune.method, else pso); a comma list (pso,ga,gso,cmaes) is a study",
        ),
    ] = None,
    repeats: Annotated[
        int | None,
        typer.Option(
            help="a study: runs per method, seeds derived from --seed (default: the spec's tune.repeats, else 10)",
            min=1,
        ),
    ] = None,
    iterations: Annotated[
        int | None,
        typer.Option(help="iterations after the initial population (default 15; gso: half GA, half PSO)", min=1),
    ] = None,
    population: Annotated[int | None, typer.Option(help="candidates per iteration (default 25)", min=2)] = None,
    seed: Annotated[int | None, typer.Option(help="optimiser seed; a study's run seeds derive from it")] = None,
    workers: Annotated[int | None, typer.Option(help="parallel workers (default: every core)")] = None,
    backend: Annotated[
        Backend, typer.Option(help="where rollouts run: this machine's cores, or a Ray cluster")
    ] = Backend.LOCAL,
    address: Annotated[str | None, ADDRESS] = None,
    controller: Annotated[
        str | None, typer.Option("--controller", "-c", help="label of the controller to tune (default: the first)")
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            "-o",
            help="run folder (default `experiments/<name>-tune-<method>/<stamp>/`; a study: `<name>-study/<stamp>/`)",
        ),
    ] = None,
    force: Annotated[bool, FORCE] = False,
    as_json: Annotated[bool, JSON] = False,
    quiet: Annotated[bool, QUIET] = False,
) -> None:
    """Tune one controller's gains by PSO / GA / GSO / CMA-ES without saturating the actuators; write tuned.yaml.

    Several methods (--method pso,ga,gso,cmaes) or --repeats make a study: every method tuned
    --repeats times with the same derived seeds at an equal rollout budget, then the statistics
    (mean, median, max, variance, Kruskal-Wallis; pairwise Mann-Whitney with Holm), a convergence
    figure and every run's folder in one study folder. The run folder is checked before the
    first rollout: one that already holds files is refused unless --force. --json prints the
    starting and tuned candidates (gains, fitness, objective, L2, saturated fraction, status), the
    summary and the files as JSON on stdout (a study: its summary, runs and tables).
    """
    from robotctl.spec import TuneSpec, load_spec
    from robotctl.tune import DEFAULT_SPEC

    quiet = quiet or as_json
    try:
        loaded = load_spec(spec if spec is not None else DEFAULT_SPEC)
        methods = None if method is None else parse_names(method, option="--method", kind="optimiser", known=Method)
        settings = loaded.tune or TuneSpec()
        study = (methods is not None and len(methods) > 1) or repeats is not None
        study = study or (methods is None and settings.is_study)
        common = dict(
            iterations=iterations, population=population, seed=seed, backend=backend.value, controller=controller
        )
        run = dict(workers=workers, address=address, out=out, force=force)
        with reserved_out(out, force=force):  # a tuning that fails before writing leaves no folder
            if study:
                _study(loaded, methods=methods, repeats=repeats, plan_args=common, run_args=run, quiet=quiet,
                       as_json=as_json)  # fmt: skip
            else:
                _single(loaded, method=None if methods is None else methods[0], args={**common, **run},
                        quiet=quiet, as_json=as_json)  # fmt: skip
    except RobotctlError as exc:
        fail(worded(exc), error_code(exc))


def _on_interrupt() -> None:
    err_console.print("[yellow]Ctrl-C: stopping after this iteration (again to abort at once)[/]")


def _single(loaded, *, method: str | None, args: dict, quiet: bool, as_json: bool) -> None:  # noqa: ANN001 - a Spec
    """One tuning: the progress bar over its iterations, the comparison table, the files; exit 130 if interrupted."""
    from robotctl.tune import tune as tune_spec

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

        result = tune_spec(loaded, method=method, progress=progress, on_interrupt=_on_interrupt, **args)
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


def _study(
    loaded,  # noqa: ANN001 - a Spec
    *,
    methods: list[str] | None,
    repeats: int | None,
    plan_args: dict,
    run_args: dict,
    quiet: bool,
    as_json: bool,
) -> None:
    """A study: checked first, a progress bar over all runs, the statistics tables; exit 130 if interrupted."""
    from robotctl.tune import study as studies

    sp = studies.plan_study(loaded, methods=methods, repeats=repeats, **plan_args)
    columns = (MofNCompleteColumn(), TimeElapsedColumn())
    with progress_bar(*columns, quiet=quiet) as bar:
        task = bar.add_task(f"{sp.total} runs", total=sp.total)

        def progress(what: str, done: float, total: int) -> None:
            bar.update(task, completed=done, description=what)

        result = studies.run_study(sp, progress=progress, on_interrupt=_on_interrupt, **run_args)
    s = result.summary
    if as_json:
        print_json(
            {
                "summary": s,
                "runs": result.runs.astype(object).where(result.runs.notna(), None).to_dict(orient="records"),
                "study_dir": result.study_dir,
                "interrupted": result.interrupted,
            }
        )
    else:
        if not quiet and len(result.runs):
            console.print(study_table(result.stats, title=_study_title(result)))
            console.print(pairwise_table(result.pairwise, title="pairwise Mann-Whitney U, Holm-adjusted p"))
            console.print(
                f"{s['runs_done']} runs, {s['rollouts']} rollouts of {s['simulated_time_per_rollout_s']:g} s in "
                f"{s['wall_time_s']:.1f} s ({s['backend']}, {s['workers']} workers)"
            )
        if result.interrupted:
            err_console.print(
                f"[yellow]interrupted after {s['runs_done']} of {s['runs_planned']} runs[/]", highlight=False
            )
        console.print(f"study folder: {result.study_dir}")
    if result.interrupted:
        raise typer.Exit(EXIT_INTERRUPTED)


def _study_title(result) -> str:  # noqa: ANN001 - a StudyResult
    s, sp = result.summary, result.plan
    budget = ", ".join(f"{m} {o.evaluations}" for m, o in sp.options.items())
    return (
        f"{s['name']}: {s['controller']}, objective {s['objective']}, {sp.repeats} seeds per method; "
        f"rollouts per run {budget} (<= {sp.population} x ({sp.iterations} + 1))"
    )


STUDY_HEADERS = {
    "metric": "figure",
    "method": "method",
    "runs": "runs",
    "mean": "mean",
    "median": "median",
    "min": "min",
    "max": "max",
    "var": "variance",
    "feasible": "feasible",
    "rollouts": "rollouts",
    "kruskal_h": "H",
    "kruskal_p": "p",
}
"""Headers of the study's statistics table (columns of :data:`robotctl.tune.study.STAT_COLUMNS`)."""


def study_table(stats, *, title: str) -> Table:  # noqa: ANN001 - a pandas DataFrame
    """The statistics per figure and method: the figure's name and Kruskal-Wallis H, p on its first row only."""
    return _grouped_table(stats, STUDY_HEADERS, group="metric", once=("kruskal_h", "kruskal_p"), title=title)


PAIRWISE_HEADERS = {
    "metric": "figure",
    "method_a": "a",
    "method_b": "b",
    "median_a": "median a",
    "median_b": "median b",
    "u": "U",
    "p": "p",
    "p_holm": "p (Holm)",
    "significant": "< 0.05",
    "p_a_lower": "P(a < b)",
}
"""Headers of the pairwise table (a subset of :data:`robotctl.tune.study.PAIRWISE_COLUMNS`)."""


def pairwise_table(pairs, *, title: str) -> Table:  # noqa: ANN001 - a pandas DataFrame
    """Mann-Whitney U per pair of methods and figure, p and Holm-adjusted p."""
    return _grouped_table(pairs, PAIRWISE_HEADERS, group="metric", once=(), title=title)


def _grouped_table(frame, headers: dict[str, str], *, group: str, once: tuple[str, ...], title: str) -> Table:  # noqa: ANN001
    """A rich table of ``frame``'s ``headers`` columns; ``group`` and the ``once`` columns on a group's first row."""
    import numpy as np

    table = Table(title=title)
    text = {group, "method", "method_a", "method_b"}
    for col, header in headers.items():
        table.add_column(header, justify="left" if col in text else "right")
    previous = None
    for _, row in frame.iterrows():
        same = row[group] == previous
        previous = row[group]
        cells = []
        for col in headers:
            v = row[col]
            if same and (col == group or col in once):
                cells.append("")
            elif isinstance(v, bool | np.bool_):
                cells.append("yes" if v else "no")
            elif isinstance(v, float):
                cells.append(cell(v, 4))
            else:
                cells.append(str(v))
        table.add_row(*cells, end_section=False)
    return table
