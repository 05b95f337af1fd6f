"""``robotctl ik``: joint angles for a Cartesian target, or IK statistics over runs (Tables 3 and 4).

One target (``--target X Y Z``, one method): prints the angles, the end-effector position, the
residual and the time; exit 0 if the residual is below ``--tol``, 1 if not (the best attempt is
printed either way, with the reachability verdict).

Statistics (``--targets FILE``, or several methods, or ``--runs``): every method solves every
target ``--runs`` times with seeds derived from ``--seed`` (numpy SeedSequence, the same seeds
for every method); per target and method: mean, max and variance of the residual and the mean
wall time, plus the Kruskal-Wallis H and p across methods (scipy.stats.kruskal). Exit 0.
Ctrl-C keeps the solves finished so far: their table is printed and written (``--out``), and the
exit code is 130.

The solving and the statistics are :mod:`robotctl.ik`'s; this module parses the flags
(:mod:`robotctl.cli.ik_options`), calls the library and prints, and words errors in flags.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import RenderableType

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
    console,
    err_console,
    fail,
    prepare_out,
    print_whole,
    progress_bar,
    table,
    worded,
)
from robotctl.cli.ik_options import (
    end_effector_choice,
    fixed_joints,
    parse_methods,
    parse_near,
    parse_options,
    parse_orientation,
)
from robotctl.errors import RobotctlError, SpecError
from robotctl.ik import DEFAULT_NEAR

if TYPE_CHECKING:
    import numpy as np
    import pandas as pd

    from robotctl.end_effector import EndEffectorChoice
    from robotctl.ik import IkResult, IkSolver, IkStatistics, IkStatisticsResult

EXIT_NOT_REACHED = 1

DEFAULT_RUNS = 10
"""Solves per target and method in statistics mode unless ``--runs`` says otherwise."""


@app.command()
def ik(
    target: Annotated[
        tuple[float, float, float] | None,
        typer.Option("--target", metavar="X Y Z", help="target point x y z, m, world frame"),
    ] = None,
    targets: Annotated[
        Path | None,
        typer.Option("--targets", help="YAML file of named targets (statistics over --runs)", dir_okay=False),
    ] = None,
    robot: Annotated[
        str | None,
        typer.Option(
            "--robot",
            metavar="NAME|FILE",
            help="built-in robot or MJCF path (default: the targets file's robot, else amiri_5dof)",
        ),
    ] = None,
    site: Annotated[
        str | None,
        typer.Option(
            "--site",
            metavar="SITE",
            help="end-effector site (default: end_effector, else attachment_site, else the last body of the "
            "controlled chain)",
        ),
    ] = None,
    body: Annotated[
        str | None,
        typer.Option("--body", metavar="BODY", help="end-effector body instead of a site (its origin, or --offset)"),
    ] = None,
    offset: Annotated[
        tuple[float, float, float] | None,
        typer.Option(
            "--offset", metavar="X Y Z", help="with --body: the end effector's point x y z, m, in the body's frame"
        ),
    ] = None,
    orientation: Annotated[
        str | None,
        typer.Option(
            "--orientation",
            metavar="W,X,Y,Z|R,P,Y",
            help="the site's goal orientation too: a quaternion w,x,y,z or roll,pitch,yaw (rad, extrinsic X-Y-Z), "
            "world frame (methods dls and auto)",
        ),
    ] = None,
    near: Annotated[
        str,
        typer.Option(
            "--near",
            metavar="POSE",
            help="prefer the solution nearest this pose: a keyframe name, joint angles q1,q2,... (rad), or none "
            "(default: the home keyframe, else zero)",
        ),
    ] = DEFAULT_NEAR,
    method: Annotated[
        str,
        typer.Option(
            "--method",
            "-m",
            metavar="METHOD[,...]",
            help="gso, ga, pso, cmaes, dls or auto; a comma list (ga,pso,gso) compares them",
        ),
    ] = "gso",
    refine: Annotated[bool, typer.Option("--refine", help="finish with damped least-squares steps")] = False,
    seed: Annotated[int, typer.Option("--seed", help="seed (statistics: seeds of all runs derive from it)")] = 0,
    tol: Annotated[
        float, typer.Option("--tol", help="residual, m, to stop at and count as reached (0: run the whole budget)")
    ] = 1e-9,
    fix: Annotated[
        list[str] | None,
        typer.Option(
            "--fix",
            metavar="JOINT=VALUE",
            help="hold a joint: joint=value (repeatable); 'none' frees the default (amiri_5dof: joint5=1.57)",
        ),
    ] = None,
    attempts: Annotated[
        int | None,
        typer.Option(
            "--attempts",
            help="runs per solve when a run ends above tol (default 3; statistics: 1, the paper's protocol)",
            min=1,
        ),
    ] = None,
    runs: Annotated[
        int | None, typer.Option("--runs", help="solves per target and method (statistics; default 10)", min=1)
    ] = None,
    option: Annotated[
        list[str] | None,
        typer.Option(
            "--option",
            "-O",
            metavar="KEY=VALUE",
            help=(
                "method option key=value (repeatable), e.g. -O iterations=100, the budget of every method: "
                "ga generations, pso iterations, gso half GA and half PSO (ga_iterations = iterations // 2, "
                "pso_iterations the rest), dls steps over all restarts"
            ),
        ),
    ] = None,
    workers: Annotated[
        int,
        typer.Option(
            "--workers",
            help="statistics: solves at once (default 1, so that each solve's time is its own; local: processes)",
            min=1,
        ),
    ] = 1,
    backend: Annotated[
        Backend, typer.Option("--backend", help="statistics: where the solves run: this computer, or a Ray cluster")
    ] = Backend.LOCAL,
    address: Annotated[str | None, ADDRESS] = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="statistics CSV (runs go to `<stem>.runs.csv`); statistics mode only"),
    ] = None,
    force: Annotated[bool, FORCE] = False,
    as_json: Annotated[bool, JSON] = False,
    wide: Annotated[bool, WIDE] = False,
    quiet: Annotated[bool, QUIET] = False,
) -> None:
    """Inverse kinematics: joint angles that put the end-effector on a target (eq. 17 minimised).

    One target (--target X Y Z, one method) prints the angles, the end-effector position, the
    residual and the time; the exit code is 0 if the residual is below --tol, else 1. With
    --targets FILE, several methods or --runs, every method solves every target --runs times
    (seeds derived from --seed) and the statistics per target and method are printed, with the
    Kruskal-Wallis H and p across methods; --out (checked before anything is solved) writes them
    as CSV. With -q a single solve prints only its angles (rad, one line), and statistics only the
    files written.
    """
    from robotctl.ik import DEFAULT_ATTEMPTS, solve_ik
    from robotctl.ik.near import NearError

    n_runs = DEFAULT_RUNS if runs is None else runs
    try:
        if (target is None) == (targets is None):
            raise SpecError("give exactly one of --target X Y Z or --targets FILE")
        if not (tol >= 0 and math.isfinite(tol)):
            raise SpecError(f"--tol: expected a finite number >= 0, got {tol}")
        methods = parse_methods(method)
        options = parse_options(option or [])
        points, robot_name = _targets(target, targets, robot)
        single = targets is None and runs is None and len(methods) == 1
        if single and (workers != 1 or backend != Backend.LOCAL or address is not None):
            raise SpecError("--workers, --backend, --address: the statistics' solves run there; one solve runs here")
        if orientation is not None and not single:
            raise SpecError("--orientation: for one --target only (statistics are position targets)")
        if out is not None and single:
            raise SpecError("--out: a single solve writes no table; give --runs or several methods for statistics")
        solver = _solver(robot_name, fix or [], end_effector_choice(site, body, offset))
        if single:
            result = solve_ik(
                solver.robot,
                points["target"],
                method=methods[0],
                seed=seed,
                tol=tol,
                refine=refine,
                attempts=DEFAULT_ATTEMPTS if attempts is None else attempts,
                fixed=solver.fixed,
                options=options,
                near=parse_near(near),
                orientation=None if orientation is None else parse_orientation(orientation),
            )
            study = None
        else:
            once = 1 if attempts is None else attempts  # statistics: one run per solve, the paper's protocol
            study = _study(
                points, methods, runs=n_runs, seed=seed, tol=tol, refine=refine, attempts=once, options=options
            )
            if out is not None:  # everything else checked: a refusal above leaves no folder for it
                prepare_out(out, force=force, file=True)
                prepare_out(runs_file(out), force=force, file=True)
    except NearError as exc:
        fail(f"--near {near!r}: {exc.problem}")
        return
    except RobotctlError as exc:
        fail(worded(exc))
        return
    if study is None:
        _report_one(result, solver.robot.name, as_json=as_json, quiet=quiet)
        return
    try:
        stats = _run_statistics(study, solver, quiet=as_json or quiet, backend=backend.value, workers=workers,
                                address=address)  # fmt: skip
    except RobotctlError as exc:
        fail(worded(exc))
    _report_statistics(
        stats, robot_name=solver.robot.name, seed=seed, tol=tol, refine=refine, out=out, as_json=as_json, quiet=quiet,
        wide=wide,
    )  # fmt: skip


def runs_file(out: Path) -> Path:
    """Where the per-run table goes beside the statistics CSV ``out``: ``<stem>.runs.csv``."""
    return out.with_name(out.stem + ".runs.csv")


def _targets(
    target: tuple[float, float, float] | None, targets: Path | None, robot: str | None
) -> tuple[dict[str, np.ndarray], str]:
    """The points of ``--target`` or ``--targets``, and the robot: ``--robot``, else the file's, else amiri_5dof."""
    from robotctl.ik import load_targets, parse_targets, targets_robot

    if targets is not None:
        return load_targets(targets), ((targets_robot(targets) or "amiri_5dof") if robot is None else robot)
    point = list(target or ())
    if not all(math.isfinite(v) for v in point):
        raise SpecError(f"--target {' '.join(f'{v:g}' for v in point)}: expected three finite numbers (x y z, m)")
    return parse_targets({"target": point}, where="--target"), robot or "amiri_5dof"


def _solver(robot_name: str, fix: list[str], end_effector: EndEffectorChoice | None) -> IkSolver:
    """The solver of ``robot_name``'s end effector (servos count as joints: IK needs no torque) with ``--fix`` held."""
    from robotctl.end_effector import NoFrameError
    from robotctl.ik import IkSolver
    from robotctl.robot import Robot

    try:
        arm = Robot.load(robot_name, actuators="kinematic", end_effector=end_effector)
    except NoFrameError as exc:
        raise SpecError(f"--{exc.kind}: {exc}") from None
    return IkSolver(arm, fixed=fixed_joints(fix, arm.ik_held_joints))


def _study(points: dict[str, np.ndarray], methods: list[str], **settings: Any) -> IkStatistics:
    """The checked statistics plan; an option none of the methods takes is worded as ``--option``."""
    from robotctl.ik import IkStatistics
    from robotctl.optim import UnknownOptionError

    try:
        return IkStatistics(points, methods, **settings)
    except UnknownOptionError as exc:
        raise exc.within("--option") from None


def _report_one(result: IkResult, robot_name: str, *, as_json: bool, quiet: bool) -> None:
    """Print one solve (JSON, the angles alone with ``quiet``, or a table); exit 1 when the target was not reached."""
    if as_json:
        import json

        print(json.dumps({"robot": robot_name, **result.as_dict()}))
    elif quiet:
        print(" ".join(repr(float(v)) for v in result.q))
    else:
        _print_result(result, robot_name)
    if not result.reached:
        raise typer.Exit(EXIT_NOT_REACHED)


def _print_result(result: IkResult, robot_name: str) -> None:
    """The angles table, the end-effector position, residual and time, and the verdict's message."""
    t = result.target
    ee = "" if result.end_effector is None else f", end effector {result.end_effector.describe()}"
    console.print(
        f"target ({t[0]:.6g}, {t[1]:.6g}, {t[2]:.6g}) m on {robot_name}{ee}: {result.method}"
        f"{' + refine' if result.refined else ''}, seed {result.seed}",
        highlight=False,
    )
    columns = (
        Column("joint", justify="left"),
        Column("angle (rad)"),
        Column("angle (deg)"),
        Column("", justify="left"),
    )
    rows = [
        [name, f"{value:.9f}", f"{math.degrees(value):.6f}", "fixed" if name in result.fixed else ""]
        for name, value in zip(result.joint_names, result.q, strict=True)
    ]
    console.print(table(columns, rows))
    p = result.position
    if result.orientation_error is not None:
        console.print(f"orientation error {result.orientation_error:.3g} rad", highlight=False)
    if result.near_distance is not None:
        console.print(f"joint-space distance from the --near pose: {result.near_distance:.4g} rad", highlight=False)
    console.print(
        f"end-effector ({p[0]:.9f}, {p[1]:.9f}, {p[2]:.9f}) m, residual {result.residual:.3g} m, "
        f"time {1e3 * result.time_s:.2f} ms ({result.nfev} evaluations, {result.attempts} run"
        f"{'s' if result.attempts != 1 else ''})",
        highlight=False,
    )
    style = "green" if result.reached else "yellow"
    console.print(f"[{style}]{result.message}[/]", highlight=False, soft_wrap=True)


def _run_statistics(study: IkStatistics, solver: IkSolver, *, quiet: bool, **where: Any) -> IkStatisticsResult:
    """Run ``study`` (``where``: backend, workers, address) under a progress bar on stderr (none with ``quiet``)."""
    from rich.progress import MofNCompleteColumn

    with progress_bar(MofNCompleteColumn(), quiet=quiet) as bar:
        task = bar.add_task("IK solves", total=study.total)
        return study.run(
            solver, progress=lambda what, done: bar.update(task, description=what, completed=done), **where
        )


def _report_statistics(
    stats: IkStatisticsResult,
    *,
    robot_name: str,
    seed: int,
    tol: float,
    refine: bool,
    out: Path | None,
    as_json: bool,
    quiet: bool,
    wide: bool = False,
) -> None:
    """Print and write (``--out``, each file atomically) the statistics; exit 130 if Ctrl-C cut them short."""
    from robotctl.results import write_atomic

    frame, raw = stats.table, stats.runs
    if frame is not None and raw is not None:
        if as_json:
            import json

            records = frame.astype(object).where(frame.notna(), None).to_dict(orient="records")
            print(json.dumps(records))  # full precision (DataFrame.to_json rounds to 10 digits)
        elif not quiet:
            how = (
                f"interrupted after {stats.done} of {stats.total} solves"
                if stats.interrupted
                else f"{int(raw['run'].max()) + 1} runs per target and method"
            )
            title = f"IK on {robot_name}: {how}, seed {seed}, tol {tol:g} m{', refined' if refine else ''}"
            console.print(_stats_table(frame, title=title, wide=wide))
        if out is not None:  # after printing: a late write failure loses nothing that was shown
            try:
                write_atomic(out, lambda p: frame.to_csv(p, index=False))
                write_atomic(runs_file(out), lambda p: raw.to_csv(p, index=False))
            except RobotctlError as exc:
                fail(f"--out: {exc}")
            if not as_json:
                print_whole(f"statistics: {out}  runs: {runs_file(out)}")
    if stats.interrupted:
        err_console.print(f"[yellow]interrupted after {stats.done} of {stats.total} solves[/]", highlight=False)
        raise typer.Exit(EXIT_INTERRUPTED)


STATS_COLUMNS = {
    "target": Column("target", justify="left"),
    "method": Column("method", justify="left"),
    "runs": Column("runs"),
    "mean_residual_m": Column("mean res", "mean residual, m"),
    "max_residual_m": Column("max res", "largest residual, m"),
    "var_residual_m2": Column("variance (m²)", wide=True),
    "mean_time_s": Column("time", "mean time per solve, s"),
    "reached": Column("reached"),
    "kruskal_h": Column("H", wide=True),
    "kruskal_p": Column("p", "Kruskal-Wallis p of the residuals across the methods"),
}
"""The statistics table, by column of :data:`robotctl.ik.STAT_COLUMNS`."""


def _stats_table(stats: pd.DataFrame, *, title: str, wide: bool = False) -> RenderableType:
    """The statistics as a table: a target's name and H, p on its first row only."""
    from robotctl.ik import STAT_COLUMNS

    rows = []
    previous = None
    for _, row in stats.iterrows():
        same = row["target"] == previous
        previous = row["target"]
        cells = []
        for col in STAT_COLUMNS:
            v = row[col]
            if col in ("kruskal_h", "kruskal_p") and same:
                cells.append("")
            elif col == "target":
                cells.append("" if same else str(v))
            elif isinstance(v, float):
                cells.append("nan" if v != v else f"{v:.3g}")
            else:
                cells.append(str(v))
        rows.append(cells)
    return table([STATS_COLUMNS[c] for c in STAT_COLUMNS], rows, title=title, wide=wide)
