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
from rich.console import Group, RenderableType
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
    error_code,
    fail,
    parse_names,
    print_json,
    print_resume,
    print_whole,
    progress_bar,
    reserved_out,
    table,
    warning_line,
    worded,
)
from robotctl.errors import RobotctlError, SpecError


class Method(StrEnum):
    """The optimisers ``--method`` offers: :data:`robotctl.optim.OPTIMISERS` by name (a test keeps them equal)."""

    PSO = "pso"
    GA = "ga"
    GSO = "gso"
    CMAES = "cmaes"


SHORT_JOINT_NAME = 9
"""A joint name longer than this is a column ``j1``, ``j2``, ... of the gains table, named under it."""


def comparison_table(result, *, title: str, wide: bool = False) -> RenderableType:  # noqa: ANN001 - a TuneResult
    """Starting vs tuned under the same objective: fitness, objective, L2, saturation, status; then their gains,
    one row per gain and candidate, one column per joint (``wide``: one table, a column per gain); the tuning's
    warnings (:attr:`~robotctl.tune.TuneResult.warnings`) under it."""
    objective = result.summary["objective"]
    candidates = (("start", result.start), ("tuned", result.best))
    if wide:
        gain_names = list(result.best["gains"])
        columns = [Column("gains", justify="left")]
        columns += [Column(f"{g} ({', '.join(result.joint_names)})") for g in gain_names]
        columns += [Column(h) for h in ("fitness", f"objective ({objective})", "L2 (deg)", "saturated")]
        columns += [Column("status", justify="left")]
        rows = [
            [name, *(", ".join(f"{v:.4g}" for v in c["gains"][g]) for g in gain_names), *_scores(c, 6)]
            for name, c in candidates
        ]
        return table(columns, rows, title=title, wide=True, notes=_warnings(result))
    columns = [
        Column("gains", justify="left"),
        Column("fitness", "the objective plus the penalty for saturating"),
        Column("objective", f"{objective}, without the penalty"),
        Column("L2", "deg"),
        Column("sat", "share of joint-ticks clipped"),
        Column("status", justify="left"),
    ]
    scores = table(columns, [[name, *_scores(c, 4)] for name, c in candidates], title=title)
    long = any(len(j) > SHORT_JOINT_NAME for j in result.joint_names)
    joints = [f"j{i + 1}" if long else j for i, j in enumerate(result.joint_names)]
    legend = ", ".join(f"{s} = {j}" for s, j in zip(joints, result.joint_names, strict=True)) if long else ""
    gain_columns = [Column("gain", justify="left"), Column("", justify="left")]
    gain_columns += [Column(j, legend if i == 0 else "", legend_name="joints") for i, j in enumerate(joints)]
    gain_rows = [
        [g, name, *(f"{v:.4g}" for v in c["gains"][g])] for g in result.best["gains"] for name, c in candidates
    ]
    return Group(scores, table(gain_columns, gain_rows, notes=_warnings(result)))


def _scores(c: dict, digits: int) -> list[str]:
    """A candidate's fitness, objective, L2 (to ``digits`` significant digits) and saturated fraction, status."""
    sat = c["saturated_fraction"]
    return [cell(c["fitness"], digits), cell(c["objective"], digits), cell(c["l2_deg"], digits),
            "nan" if sat != sat else f"{100 * sat:.2f} %", c["status"]]  # fmt: skip


def _warnings(result) -> list[Text]:  # noqa: ANN001 - a TuneResult
    return [warning_line(w) for w in result.warnings]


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
    workers: Annotated[int | None, typer.Option(help="parallel workers (default: every core)", min=1)] = None,
    backend: Annotated[
        Backend, typer.Option(help="where rollouts run: the local computer's cores, or a Ray cluster")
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
    resume: Annotated[
        Path | None,
        typer.Option(
            metavar="DIR",
            help="a study folder of the same spec and options: keep its finished runs, run the others, then the "
            "statistics",
        ),
    ] = None,
    as_json: Annotated[bool, JSON] = False,
    wide: Annotated[bool, WIDE] = False,
    quiet: Annotated[bool, QUIET] = False,
) -> None:
    """Tune one controller's gains by PSO / GA / GSO / CMA-ES without saturating the actuators; write tuned.yaml.

    Several methods (--method pso,ga,gso,cmaes) or --repeats make a study: every method tuned
    --repeats times with the same derived seeds at an equal rollout budget, then the statistics
    (mean, median, max, variance, Kruskal-Wallis; pairwise Mann-Whitney with Holm), a convergence
    figure and every run's folder in one study folder. The run folder is checked before the
    first rollout: one that already holds files is refused unless --force. --json prints the
    starting and tuned candidates (gains, fitness, objective, L2, saturated fraction, status), the
    summary and the files as JSON on stdout (a study: its summary, runs and tables). A study
    interrupted by Ctrl-C (exit 130) keeps its finished runs; --resume DIR runs the rest.
    """
    from robotctl.build import load
    from robotctl.tune import DEFAULT_SPEC
    from robotctl.tune.study import wants_study

    quiet = quiet or as_json
    try:
        loaded = load(spec if spec is not None else DEFAULT_SPEC)
        methods = None if method is None else parse_names(method, option="--method", kind="optimiser", known=Method)
        study = wants_study(loaded, methods=methods, repeats=repeats)
        if resume is not None and out is not None:
            raise SpecError("--out and --resume: give one (--resume continues the folder it names)")
        if resume is not None and not study:
            raise SpecError("--resume: only a study resumes (several methods or --repeats); one tuning runs again")
        common = dict(
            iterations=iterations, population=population, seed=seed, backend=backend.value, controller=controller
        )
        run = dict(workers=workers, address=address, out=out, force=force)
        with reserved_out(out, force=force):  # a tuning that fails before writing leaves no folder
            if study:
                decides = dict(method=method, repeats=repeats, iterations=iterations, population=population,
                               seed=seed, controller=controller, backend=backend.value, workers=workers,
                               address=address)  # fmt: skip
                command = command_line("tune", str(spec if spec is not None else DEFAULT_SPEC), decides)
                _study(loaded, methods=methods, repeats=repeats, plan_args=common, run_args={**run, "resume": resume},
                       quiet=quiet, as_json=as_json, wide=wide, command=command)  # fmt: skip
            else:
                _single(loaded, method=None if methods is None else methods[0], args={**common, **run}, quiet=quiet,
                        as_json=as_json, wide=wide)  # fmt: skip
    except RobotctlError as exc:
        fail(worded(exc), error_code(exc))


def _on_interrupt() -> None:
    err_console.print("[yellow]Ctrl-C: stopping after this iteration (again to abort at once)[/]")


def _single(loaded, *, method: str | None, args: dict, quiet: bool, as_json: bool, wide: bool) -> None:  # noqa: ANN001
    """One tuning: the progress bar over its iterations, the comparison table, the files; exit 130 if interrupted."""
    from rich.progress import MofNCompleteColumn, TextColumn, TimeElapsedColumn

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
                "warnings": result.warnings,
            }
        )
        if result.interrupted:
            raise typer.Exit(EXIT_INTERRUPTED)
        return
    if quiet:
        for w in result.warnings:  # the table's notes otherwise
            err_console.print(warning_line(w), soft_wrap=True)
    else:
        title = f"{loaded.name}: {result.method} on {result.controller}, objective {s['objective']}"
        console.print(comparison_table(result, title=title, wide=wide))
        console.print(
            f"{s['rollouts']} rollouts of {s['simulated_time_per_rollout_s']:g} s in {s['wall_time_s']:.1f} s "
            f"({s['rollouts_per_s']:.1f} rollouts/s, {s['backend']}, {s['workers']} workers)"
        )
    if s["start_outside_box"]:
        err_console.print("[yellow]warning:[/] the starting gains lie outside the search box (clipped when injected)")
    print_whole(f"tuned spec: {result.run_dir / 'tuned.yaml'}")
    print_whole(f"run folder: {result.run_dir}")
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
    wide: bool,
    command: list[str],
) -> None:
    """A study: checked first, a progress bar over all runs, the statistics tables; exit 130 if interrupted."""
    from robotctl.tune import study as studies

    sp = studies.plan_study(loaded, methods=methods, repeats=repeats, **plan_args)
    from rich.progress import MofNCompleteColumn, TimeElapsedColumn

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
            console.print(study_table(result.stats, title=_study_title(result), wide=wide))
            console.print(pairwise_table(result.pairwise, title="pairwise Mann-Whitney U, Holm-adjusted p", wide=wide))
            console.print(
                f"{s['runs_done']} runs, {s['rollouts']} rollouts of {s['simulated_time_per_rollout_s']:g} s in "
                f"{s['wall_time_s']:.1f} s ({s['backend']}, {s['workers']} workers)"
            )
        if result.interrupted and result.study_dir is not None:
            what = f"interrupted after {s['runs_done']} of {s['runs_planned']} runs (the finished ones kept)"
            print_resume(what, command, result.study_dir)
        print_whole(f"study folder: {result.study_dir}")
    if result.interrupted:
        raise typer.Exit(EXIT_INTERRUPTED)


def _study_title(result) -> str:  # noqa: ANN001 - a StudyResult
    s, sp = result.summary, result.plan
    budget = ", ".join(f"{m} {o.evaluations}" for m, o in sp.options.items())
    return (
        f"{s['name']}: {s['controller']}, objective {s['objective']}, {sp.repeats} seeds per method; "
        f"rollouts per run {budget} (<= {sp.population} x ({sp.iterations} + 1))"
    )


STUDY_COLUMNS = {
    "metric": Column("figure", justify="left"),
    "method": Column("method", justify="left"),
    "runs": Column("runs"),
    "mean": Column("mean"),
    "median": Column("median"),
    "min": Column("min", wide=True),
    "max": Column("max"),
    "var": Column("variance", wide=True),
    "feasible": Column("feas", "runs whose best clips no torque and ran to the end"),
    "rollouts": Column("rollouts", wide=True),
    "kruskal_h": Column("H", "Kruskal-Wallis across the methods", wide=True),
    "kruskal_p": Column("p", "Kruskal-Wallis p across the methods"),
}
"""The study's statistics table, by column of :data:`robotctl.tune.study.STAT_COLUMNS`."""


def study_table(stats, *, title: str, wide: bool = False) -> RenderableType:  # noqa: ANN001 - a pandas DataFrame
    """The statistics per figure and method: the figure's name and Kruskal-Wallis H, p on its first row only."""
    return _grouped_table(stats, STUDY_COLUMNS, group="metric", once=("kruskal_h", "kruskal_p"), title=title,
                          wide=wide)  # fmt: skip


PAIRWISE_COLUMNS = {
    "metric": Column("figure", justify="left"),
    "method_a": Column("a", justify="left"),
    "method_b": Column("b", justify="left"),
    "median_a": Column("median a"),
    "median_b": Column("median b"),
    "u": Column("U", "Mann-Whitney U", wide=True),
    "p": Column("p", wide=True),
    "p_holm": Column("p (Holm)", "Mann-Whitney p, Holm-adjusted over the pairs"),
    "significant": Column("< 0.05", wide=True),
    "p_a_lower": Column("P(a < b)", "chance a run of a ends lower than one of b"),
}
"""The pairwise table, by column of :data:`robotctl.tune.study.PAIRWISE_COLUMNS`."""


def pairwise_table(pairs, *, title: str, wide: bool = False) -> RenderableType:  # noqa: ANN001 - a pandas DataFrame
    """Mann-Whitney U per pair of methods and figure, p and Holm-adjusted p."""
    return _grouped_table(pairs, PAIRWISE_COLUMNS, group="metric", once=(), title=title, wide=wide)


def _grouped_table(frame, columns: dict[str, Column], *, group: str, once: tuple[str, ...], title: str,  # noqa: ANN001
                   wide: bool) -> RenderableType:  # fmt: skip
    """A table of ``frame``'s ``columns``; ``group`` and the ``once`` columns on a group's first row only."""
    import numpy as np

    rows = []
    previous = None
    for _, row in frame.iterrows():
        same = row[group] == previous
        previous = row[group]
        cells = []
        for col in columns:
            v = row[col]
            if same and (col == group or col in once):
                cells.append("")
            elif isinstance(v, bool | np.bool_):
                cells.append("yes" if v else "no")
            elif isinstance(v, float):
                cells.append(cell(v, 4))
            else:
                cells.append(str(v))
        rows.append(cells)
    return table(list(columns.values()), rows, title=title, wide=wide)
