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
"""

from __future__ import annotations

import contextlib
import json
import math
import warnings
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import pandas as pd
import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from robotctl.cli import EXIT_INTERRUPTED, app, console, err_console, fail
from robotctl.errors import RobotctlError, SpecError

EXIT_NOT_REACHED = 1

STAT_COLUMNS = (
    "target",
    "method",
    "runs",
    "mean_residual_m",
    "max_residual_m",
    "var_residual_m2",
    "mean_time_s",
    "reached",
    "kruskal_h",
    "kruskal_p",
)
"""Columns of the statistics table (and of the ``--out`` CSV), in order."""


def _parse_options(items: list[str]) -> dict[str, Any]:
    from robotctl.spec import parse_number

    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise SpecError(f"--option {item!r}: expected key=value, e.g. iterations=100")
        text = value.strip()
        try:
            out[key.strip()] = int(text) if text.lstrip("-").isdigit() else parse_number(text)
        except ValueError as exc:
            raise SpecError(f"--option {item!r}: {exc}") from None
    return out


def _fixed(items: list[str], robot_name: str) -> dict[str, float] | None:
    """--fix values merged onto the robot's default; ``--fix none`` clears the default."""
    from robotctl.ik import DEFAULT_FIXED, parse_fix

    if not items:
        return None
    base: dict[str, float] = dict(DEFAULT_FIXED.get(robot_name, {}))
    rest = []
    for item in items:
        if item.strip().lower() == "none":
            base = {}
        else:
            rest.append(item)
    base.update(parse_fix(rest))
    return base


@app.command()
def ik(
    target: Annotated[
        tuple[float, float, float] | None,
        typer.Option("--target", help="target point x y z, m, world frame"),
    ] = None,
    targets: Annotated[
        Path | None,
        typer.Option("--targets", help="YAML file of named targets (statistics over --runs)", dir_okay=False),
    ] = None,
    robot: Annotated[
        str | None,
        typer.Option(
            "--robot", help="built-in robot or MJCF path (default: the targets file's robot, else amiri_5dof)"
        ),
    ] = None,
    method: Annotated[
        str, typer.Option("--method", "-m", help="gso, ga, pso or dls; a comma list (ga,pso,gso) compares them")
    ] = "gso",
    refine: Annotated[bool, typer.Option("--refine", help="finish with damped least-squares steps")] = False,
    seed: Annotated[int, typer.Option("--seed", help="seed (statistics: seeds of all runs derive from it)")] = 0,
    tol: Annotated[
        float, typer.Option("--tol", help="residual, m, to stop at and count as reached (0: run the whole budget)")
    ] = 1e-9,
    fix: Annotated[
        list[str] | None,
        typer.Option(
            "--fix", help="hold a joint: joint=value (repeatable); 'none' frees the default (amiri_5dof: joint5=1.57)"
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
            help=(
                "method option key=value (repeatable), e.g. -O iterations=100, the budget of every method: "
                "ga generations, pso iterations, gso half GA and half PSO (ga_iterations = iterations // 2, "
                "pso_iterations the rest), dls steps over all restarts"
            ),
        ),
    ] = None,
    out: Annotated[Path | None, typer.Option("--out", "-o", help="statistics CSV (runs go to <stem>.runs.csv)")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="machine-readable output")] = False,
) -> None:
    """Inverse kinematics: joint angles that put the end-effector on a target (eq. 17 minimised)."""
    from robotctl.ik import DEFAULT_ATTEMPTS, IkSolver, load_targets, parse_methods, parse_targets
    from robotctl.robot import Robot

    try:
        if (target is None) == (targets is None):
            raise SpecError("give exactly one of --target X Y Z or --targets FILE")
        if not (tol >= 0 and math.isfinite(tol)):
            raise SpecError(f"--tol: expected a finite number >= 0, got {tol}")
        methods = parse_methods(method)
        options = _parse_options(option or [])
        if targets is not None:
            points = load_targets(targets)
            file_robot = (_read_robot(targets) or "amiri_5dof") if robot is None else robot
            robot_name = file_robot
        else:
            points = parse_targets({"target": list(target)}, where="--target")  # type: ignore[arg-type]
            robot_name = robot or "amiri_5dof"
        arm = Robot.load(robot_name)
        solver = IkSolver(arm, fixed=_fixed(fix or [], arm.name))
        stats_mode = targets is not None or runs is not None or len(methods) > 1
        if not stats_mode:
            result = solver.solve(
                points["target"],
                method=methods[0],
                seed=seed,
                tol=tol,
                refine=refine,
                attempts=DEFAULT_ATTEMPTS if attempts is None else attempts,
                options=options,
            )
        else:
            stats, raw, interrupted = _statistics(
                solver,
                points,
                methods=methods,
                runs=10 if runs is None else runs,
                seed=seed,
                tol=tol,
                refine=refine,
                attempts=1 if attempts is None else attempts,
                options=options,
                quiet=as_json,
            )
    except RobotctlError as exc:
        fail(str(exc))
        return
    if not stats_mode:
        if as_json:
            print(json.dumps({"robot": arm.name, **result.as_dict()}))
        else:
            _print_result(result, arm.name)
        if not result.reached:
            raise typer.Exit(EXIT_NOT_REACHED)
        return
    total = len(points) * len(methods) * (10 if runs is None else runs)
    if stats is not None:
        if out is not None:
            out.parent.mkdir(parents=True, exist_ok=True)
            stats.to_csv(out, index=False)
            raw.to_csv(out.with_name(out.stem + ".runs.csv"), index=False)
        if as_json:
            records = stats.astype(object).where(stats.notna(), None).to_dict(orient="records")
            print(json.dumps(records))  # full precision (DataFrame.to_json rounds to 10 digits)
        else:
            n_runs = int(raw["run"].max()) + 1
            how = (
                f"interrupted after {len(raw)} of {total} solves"
                if interrupted
                else f"{n_runs} runs per target and method"
            )
            title = f"IK on {arm.name}: {how}, seed {seed}, tol {tol:g} m{', refined' if refine else ''}"
            console.print(_stats_table(stats, title=title))
            if out is not None:
                console.print(f"statistics: {out}  runs: {out.with_name(out.stem + '.runs.csv')}")
    if interrupted:
        done = 0 if raw is None else len(raw)
        err_console.print(f"[yellow]interrupted after {done} of {total} solves[/]", highlight=False)
        raise typer.Exit(EXIT_INTERRUPTED)


def _read_robot(path: Path) -> str | None:
    from robotctl.spec import read_yaml

    data = read_yaml(path, what="targets")
    name = data.get("robot") if isinstance(data, dict) else None
    return str(name) if name else None


def _print_result(result: Any, robot_name: str) -> None:
    t = result.target
    console.print(
        f"target ({t[0]:.6g}, {t[1]:.6g}, {t[2]:.6g}) m on {robot_name}: {result.method}"
        f"{' + refine' if result.refined else ''}, seed {result.seed}",
        highlight=False,
    )
    table = Table(show_header=True, header_style="bold")
    table.add_column("joint")
    table.add_column("angle (rad)", justify="right")
    table.add_column("angle (deg)", justify="right")
    table.add_column("")
    for name, value in zip(result.joint_names, result.q, strict=True):
        table.add_row(name, f"{value:.9f}", f"{np.degrees(value):.6f}", "fixed" if name in result.fixed else "")
    console.print(table)
    p = result.position
    console.print(
        f"end-effector ({p[0]:.9f}, {p[1]:.9f}, {p[2]:.9f}) m, residual {result.residual:.3g} m, "
        f"time {1e3 * result.time_s:.2f} ms ({result.nfev} evaluations, {result.attempts} run"
        f"{'s' if result.attempts != 1 else ''})",
        highlight=False,
    )
    style = "green" if result.reached else "yellow"
    console.print(f"[{style}]{result.message}[/]", highlight=False, soft_wrap=True)


def _statistics(
    solver: Any,
    points: dict[str, np.ndarray],
    *,
    methods: list[str],
    runs: int,
    seed: int,
    tol: float,
    refine: bool,
    attempts: int,
    options: dict[str, Any],
    quiet: bool,
) -> tuple[pd.DataFrame | None, pd.DataFrame | None, bool]:
    """Solve every (target, run, method); return (statistics, raw runs, interrupted).

    Ctrl-C stops the solves: the statistics are those of the solves finished before it (both
    None if none had), and ``interrupted`` is True.
    """
    from robotctl.ik import method_options, resolve_options

    known = {m: method_options(m) for m in methods}
    for key in options:
        if not any(key in known[m] for m in methods):
            every = sorted(set().union(*known.values()))
            raise SpecError(f"--option {key!r} is an option of none of {', '.join(methods)}; known: {', '.join(every)}")
    per_method = {m: {k: v for k, v in options.items() if k in known[m]} for m in methods}
    for m in methods:  # bad values fail before the first solve, not halfway through
        resolve_options(m, per_method[m])
    children = np.random.SeedSequence(seed).spawn(len(points))
    rows: list[dict[str, Any]] = []
    interrupted = False
    total = len(points) * runs * len(methods)
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=err_console,
        disable=quiet,
        transient=True,
    ) as bar:
        task = bar.add_task("IK solves", total=total)
        try:
            for (name, point), child in zip(points.items(), children, strict=True):
                run_seeds = child.generate_state(runs)
                for r, run_seed in enumerate(run_seeds):
                    for m in methods:
                        bar.update(task, description=f"{name} run {r + 1}/{runs} {m}")
                        res = solver.solve(
                            point,
                            method=m,
                            seed=int(run_seed),
                            tol=tol,
                            refine=refine,
                            attempts=attempts,
                            options=per_method[m],
                            diagnose=False,
                        )
                        row = {
                            "target": name,
                            "x": point[0],
                            "y": point[1],
                            "z": point[2],
                            "method": m,
                            "run": r,
                            "seed": int(run_seed),
                            "residual_m": res.residual,
                            "time_s": res.time_s,
                            "reached": res.reached,
                            "verdict": res.verdict,
                            "attempts": res.attempts,
                            "nfev": res.nfev,
                        }
                        row.update({f"q.{j}": v for j, v in zip(res.joint_names, res.q.tolist(), strict=True)})
                        rows.append(row)
                        bar.advance(task)
        except KeyboardInterrupt:
            interrupted = True
    if not rows:
        return None, None, interrupted
    raw = pd.DataFrame(rows)
    return statistics_table(raw, methods=methods), raw, interrupted


def statistics_table(raw: pd.DataFrame, *, methods: list[str]) -> pd.DataFrame:
    """Per target and method (and over all targets): the columns of :data:`STAT_COLUMNS`.

    A method with no runs of a target (statistics cut short by Ctrl-C) gets ``runs`` 0 and nan.
    """
    from scipy.stats import kruskal

    out = []
    groups = [(name, raw[raw["target"] == name]) for name in raw["target"].unique()]
    if len(groups) > 1:
        groups.append(("all", raw))
    for name, frame in groups:
        samples = [frame.loc[frame["method"] == m, "residual_m"].to_numpy() for m in methods]
        h, p = math.nan, math.nan
        if len(methods) > 1 and all(len(v) for v in samples):  # a method without runs (Ctrl-C): no test
            with contextlib.suppress(ValueError), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # every residual identical: H, p are nan
                h, p = (float(v) for v in kruskal(*samples))
        for m, values in zip(methods, samples, strict=True):
            sub = frame[frame["method"] == m]
            out.append(
                {
                    "target": name,
                    "method": m,
                    "runs": len(values),
                    "mean_residual_m": float(values.mean()) if len(values) else math.nan,
                    "max_residual_m": float(values.max()) if len(values) else math.nan,
                    "var_residual_m2": float(values.var(ddof=1)) if len(values) > 1 else math.nan,
                    "mean_time_s": float(sub["time_s"].mean()) if len(values) else math.nan,
                    "reached": int(sub["reached"].sum()),
                    "kruskal_h": h,
                    "kruskal_p": p,
                }
            )
    return pd.DataFrame(out, columns=list(STAT_COLUMNS))


def _stats_table(stats: pd.DataFrame, *, title: str) -> Table:
    table = Table(title=title)
    headers = {
        "target": "target",
        "method": "method",
        "runs": "runs",
        "mean_residual_m": "mean residual (m)",
        "max_residual_m": "max residual (m)",
        "var_residual_m2": "variance (m²)",
        "mean_time_s": "mean time (s)",
        "reached": "reached",
        "kruskal_h": "H",
        "kruskal_p": "p",
    }
    for col in STAT_COLUMNS:
        table.add_column(headers[col], justify="left" if col in ("target", "method") else "right")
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
        table.add_row(*cells, end_section=False)
    return table
