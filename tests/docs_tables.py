"""The docs' tables of numbers, made by the program: named generators, the markers that place them, ``--update``.

A table of the program's numbers in ``README.md`` or ``docs/**/*.md`` is marked by an HTML comment
line directly above its header row; the table is the contiguous lines starting with ``|`` after it::

    <!-- table: compare_setpoint -->
    | figure (deg) | pd: paper | pd: this model | ...
    |---|---|---|...

Each NAME is a generator here: a function that runs the shipped command through robotctl's Python
API (or the command line in process, typer's ``CliRunner``) and returns the table's lines (header,
separator, rows). The papers' numbers come from :mod:`robotctl.paper`, never from here.
``tests/test_docs_tables.py`` checks that every marked table is its generator's output, so a page
that disagrees with the program fails the suite. A change that moves numbers on purpose rewrites
the tables in the pages::

    python -m tests.docs_tables --update                  # every table
    python -m tests.docs_tables --update ik_statistics    # only the named ones

Numbers: the program's to 4 significant figures, as robotctl's own tables print them
(:func:`robotctl.cli.cell`; exponents written ``1.2e-15``), the papers' as they print them. Wall-clock
figures (time per solve, a study's duration) are never in a table: they measure the machine.

Tables that read the same run name the same ``source``; the run is made once per process and its
tables are checked together. A source is slow when its run takes more than a few seconds
(``@pytest.mark.slow``; CI runs them in a step of their own).
"""

from __future__ import annotations

import argparse
import difflib
import re
import sys
import tempfile
from collections.abc import Callable, Collection, Iterable, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .conftest import CONFIGS, PAGES, ROOT

MARKER = re.compile(r"^<!-- table: (?P<name>[\w-]+) -->$")

REACHED_M = 1e-9
"""A residual at or below this reaches its target (``robotctl ik``'s default ``--tol``), m."""
WRONG_BASIN_M = 1e-3
"""A residual above this is a solve that ended in another basin, not one short of converging, m."""
PAYLOAD_ROWS_KG = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5)
"""The payloads of the payload study shown in its table (every fifth of its 21)."""


# --- the generators ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Generator:
    """A named table: ``make()`` runs ``source``'s command and returns the table's lines."""

    name: str
    make: Callable[[], list[str]]
    source: str
    slow: bool


GENERATORS: dict[str, Generator] = {}


def generator(name: str, *, source: str, slow: bool = False) -> Callable[[Callable[[], list[str]]], Callable]:
    """Register the decorated function as the generator of the table ``name``."""

    def register(make: Callable[[], list[str]]) -> Callable[[], list[str]]:
        if name in GENERATORS:
            raise ValueError(f"table {name!r} is registered twice")
        GENERATORS[name] = Generator(name, make, source, slow)
        return make

    return register


def sources() -> dict[str, list[Generator]]:
    """The generators grouped by the run they read, in registration order."""
    out: dict[str, list[Generator]] = {}
    for g in GENERATORS.values():
        out.setdefault(g.source, []).append(g)
    return out


# --- formatting ----------------------------------------------------------------------------------------------


def num(value: Any) -> str:
    """A number of the program's: 4 significant figures, whole numbers as integers (robotctl's table cell)."""
    from robotctl.cli.app import cell

    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(int(value))
    return _exponent(cell(float(value), 4))


def printed(value: float) -> str:
    """A paper's number as it prints it."""
    return _exponent(f"{value:g}")


def level(value: float) -> str:
    """A grid value of a sweep in scientific notation: ``3e-5``, ``1e-3``, ``0``."""
    return "0" if value == 0 else np.format_float_scientific(float(value), trim="-", exp_digits=1)


def pct(fraction: float) -> str:
    """A share (0-1) as a percentage of 4 significant figures."""
    return f"{num(100 * float(fraction))} %"


def _exponent(text: str) -> str:
    """``1.2e-05`` -> ``1.2e-5``, ``3e+20`` -> ``3e20``."""
    return re.sub(r"e([+-])0*(\d)", lambda m: f"e{'-' if m[1] == '-' else ''}{m[2]}", text)


def bold(text: str, on: bool) -> str:
    return f"**{text}**" if on else text


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    """The lines of a markdown table; a ``|`` within a cell is escaped."""

    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(str(c).replace("|", r"\|") for c in cells) + " |"

    return [line(header), "|" + "---|" * len(header), *(line(r) for r in rows)]


# --- reading runs --------------------------------------------------------------------------------------------


@cache
def _run(config: str) -> Any:
    """``robotctl run configs/<config>.yaml``, in memory."""
    import robotctl

    return robotctl.run(CONFIGS / f"{config}.yaml", write=False)


def _headline(metrics: pd.DataFrame) -> dict[str, pd.Series]:
    """Per controller label, the row ``robotctl run`` shows: a multi-segment task's ``mean`` row, else its only one."""
    out = {}
    for label, rows in metrics.groupby("controller", sort=False):
        mean = rows[rows["segment"].astype(str) == "mean"]
        out[str(label)] = (mean if len(mean) else rows).iloc[0]
    return out


def _joints(metrics: pd.DataFrame) -> list[str]:
    """The controlled joints' names, as the per-joint metric columns name them."""
    return [c.split(".", 1)[1] for c in metrics.columns if c.startswith("saturated_fraction.")]


def _controllers(result: Any) -> list[tuple[str, str]]:
    """(label, kind) of each controller of a run's spec, in the spec's order."""
    return [(c.name, c.kind) for c in result.spec.controllers]


def _paper_number(experiment: Any, kind: str, *, column: str | None = None, steady: bool = False) -> Any:
    """The number ``experiment`` reports for ``kind``: the one read from ``column``, or its steady-state norm."""
    for n in experiment.for_kind(kind):
        if n.joint is None and (n.column == column if not steady else n.at_s is not None):
            return n
    raise LookupError(f"{experiment.key}: no number for {kind} ({column or 'steady state'})")


def _saturated(row: pd.Series, joints: Sequence[str]) -> str:
    """Saturated joint-ticks and the joints that clipped: ``8 (elbow)``, ``78 (all joints)``, ``0``."""
    ticks = int(row["saturated_ticks"])
    clipped = [j for j in joints if row[f"saturated_fraction.{j}"] > 0]
    if not clipped:
        return str(ticks)
    return f"{ticks} ({'all joints' if len(clipped) == len(joints) else ', '.join(clipped)})"


# --- first paper ---------------------------------------------------------------------------------------------


def _beside_paper_header(first: str, controllers: Sequence[tuple[str, str]]) -> list[str]:
    return [first, *(f"{label}: {who}" for label, _ in controllers for who in ("paper", "this model"))]


@generator("compare_setpoint", source="compare_setpoint")
def compare_setpoint() -> list[str]:
    """``robotctl run configs/compare_setpoint.yaml`` beside the first paper's sections 6.2-6.5."""
    from robotctl import paper

    result = _run("compare_setpoint")
    rows, joints, controllers = _headline(result.metrics), _joints(result.metrics), _controllers(result)
    end = float(next(iter(rows.values()))["t_end"])
    ticks = round(end / result.spec.sim.control_dt)
    table: list[list[str]] = [
        ["L2 index (deg)"],
        ["||q~|| at the paper's steady-state time (deg)"],
        [f"||q~|| at the end, {end:g} s (deg)"],
        [f"saturated joint-ticks (of {len(joints)} x {ticks})"],
        ["ticks with an atanh argument clipped"],
        ["Lyapunov function V, start / end (J)"],
        ["ticks in which V rose"],
    ]
    for label, kind in controllers:
        row = rows[label]
        l2 = _paper_number(paper.FIXED_SETPOINT, kind, column="l2_deg")
        steady = _paper_number(paper.FIXED_SETPOINT, kind, steady=True)
        table[0] += [printed(l2.value), num(row["l2_deg"])]
        table[1] += [f"{printed(steady.value)} ({steady.at_s:g} s)", f"{num(row[steady.column])} ({steady.at_s:g} s)"]
        table[2] += ["-", num(row["final_error_deg"])]
        table[3] += [printed(paper.SATURATED_TICKS), _saturated(row, joints)]
        table[4] += ["-", num(row["atanh_clipped_ticks"])]
        table[5] += ["-", f"{num(row['lyapunov_start_j'])} / {num(row['lyapunov_end_j'])}"]
        table[6] += ["-", pct(row["lyapunov_increase_fraction"])]
    return markdown_table(_beside_paper_header("figure", controllers), table)


@generator("random_setpoints", source="random_setpoints", slow=True)
def random_setpoints() -> list[str]:
    """``robotctl run configs/random_setpoints.yaml`` beside the first paper's section 6.5."""
    from robotctl import paper

    result = _run("random_setpoints")
    rows, controllers = _headline(result.metrics), _controllers(result)
    count = int((result.metrics["segment"].astype(str) != "mean").sum() / len(controllers))
    table = [["final error norm"], ["L2 index"]]
    for label, kind in controllers:
        for line, column in zip(table, ("final_error_deg", "l2_deg"), strict=True):
            line += [
                printed(_paper_number(paper.RANDOM_SETPOINTS, kind, column=column).value),
                num(rows[label][column]),
            ]
    return markdown_table(_beside_paper_header(f"mean over the {count} set-points (deg)", controllers), table)


@cache
def _tune(config: str, method: str, seed: int | None = None) -> Any:
    """``robotctl tune configs/<config>.yaml --method METHOD [--seed SEED]``, in memory."""
    import robotctl.tune

    return robotctl.tune.tune(CONFIGS / f"{config}.yaml", method=method, seed=seed, write=False)


@generator("pso_tuning", source="tune_asinh_pso", slow=True)
def pso_tuning() -> list[str]:
    """``robotctl tune configs/asinh.yaml --method pso``: the starting (Table 2) and the tuned gains."""
    from robotctl import paper

    result = _tune("asinh", "pso")
    table2 = paper.TABLE2_GAINS.get(result.summary["kind"])
    names = list(result.best["gains"])
    header = ["gains", *(f"{g} ({', '.join(result.joint_names)})" for g in names), "L2 (deg)", "saturated joint-ticks"]
    table = []
    for label, c in (("start", result.start), ("tuned on this model", result.best)):
        if label == "start" and table2 is not None and _same_gains(c["gains"], table2):
            label = "Table 2 (start)"
        gains = [", ".join(num(v) for v in c["gains"][g]) for g in names]
        table.append([label, *gains, num(c["l2_deg"]), pct(c["saturated_fraction"])])
    return markdown_table(header, table)


def _same_gains(gains: dict[str, Sequence[float]], table: dict[str, Sequence[float]]) -> bool:
    return set(gains) == set(table) and all(np.allclose(gains[g], table[g], rtol=1e-9) for g in table)


@cache
def _study(config: str) -> Any:
    """``robotctl tune configs/<config>.yaml``, the optimiser study its ``tune:`` section describes, in memory."""
    import robotctl.tune

    return robotctl.tune.run_study(robotctl.tune.plan_study(CONFIGS / f"{config}.yaml"), write=False)


def _l2_rows(frame: pd.DataFrame) -> pd.DataFrame:
    return frame[frame["metric"] == "l2_deg"]


@generator("optimisers", source="study_optimisers_asinh", slow=True)
def optimisers() -> list[str]:
    """The optimiser study's statistics of the L2 index (deg) of each run's best gains, per method."""
    stats = _l2_rows(_study("optimisers_asinh").stats)
    header = ["method", "runs", "feasible", "rollouts per run", "mean", "median", "min", "max", "variance (deg^2)"]
    header += ["Kruskal-Wallis H", "p"]
    table = []
    for i, (_, s) in enumerate(stats.iterrows()):
        line = [str(s["method"]), num(int(s["runs"])), num(int(s["feasible"])), num(int(s["rollouts"]))]
        line += [num(s[k]) for k in ("mean", "median", "min", "max", "var")]
        line += [num(s["kruskal_h"]), num(s["kruskal_p"])] if i == 0 else ["", ""]
        table.append(line)
    return markdown_table(header, table)


@generator("optimisers_pairwise", source="study_optimisers_asinh", slow=True)
def optimisers_pairwise() -> list[str]:
    """The optimiser study's pairwise Mann-Whitney U tests of the L2 index, Holm-adjusted."""
    pairs = _l2_rows(_study("optimisers_asinh").pairwise)
    header = ["a", "b", "median a", "median b", "U", "p", "p (Holm)", "adjusted p < 0.05", "P(a < b)"]
    table = [
        [str(p["method_a"]), str(p["method_b"]), num(p["median_a"]), num(p["median_b"]), num(p["u"])]
        + [num(p["p"]), num(p["p_holm"]), num(bool(p["significant"])), num(p["p_a_lower"])]
        for _, p in pairs.iterrows()
    ]
    return markdown_table(header, table)


@generator("tracking_sine", source="tracking_sine")
def tracking_sine() -> list[str]:
    """``robotctl run configs/tracking_sine.yaml``: tracking errors and torques per controller."""
    result = _run("tracking_sine")
    rows, joints = _headline(result.metrics), _joints(result.metrics)
    lowest = min(float(r["rms_tracking_error_deg"]) for r in rows.values())
    each = " / ".join(joints)
    header = ["controller", "RMS tracking error (deg)", "largest (deg)", "RMS / the lowest RMS"]
    header += [f"RMS {each} (deg)", f"peak torque {each} (Nm)", "saturated ticks", "verdict"]
    table = []
    for label, r in rows.items():
        line = [label, num(r["rms_tracking_error_deg"]), num(r["max_tracking_error_deg"])]
        line += [num(float(r["rms_tracking_error_deg"]) / lowest)]
        line += [" / ".join(num(r[f"rms_tracking_error_deg.{j}"]) for j in joints)]
        line += [" / ".join(num(r[f"peak_torque_nm.{j}"]) for j in joints), num(int(r["saturated_ticks"]))]
        table.append([*line, str(r["verdict"])])
    return markdown_table(header, table)


# --- second paper --------------------------------------------------------------------------------------------


@generator("pid_arm5", source="pid_arm5")
def pid_arm5() -> list[str]:
    """``robotctl run configs/pid_arm5.yaml``: Table 6's GSO PID on the 5-DOF arm's set-point."""
    result = _run("pid_arm5")
    rows, joints = _headline(result.metrics), _joints(result.metrics)
    header = ["controller", "L2 (deg)", "final error (deg)", "saturated joint-ticks"]
    header += [f"saturated share {' / '.join(joints)}", "verdict"]
    table = []
    for label, r in rows.items():
        fractions = [float(r[f"saturated_fraction.{j}"]) for j in joints]  # of the same ticks each
        ticks = f"{int(r['saturated_ticks'])} ({pct(np.mean(fractions))})"
        shares = " / ".join(num(100 * f) for f in fractions) + " %"
        table.append([label, num(r["l2_deg"]), num(r["final_error_deg"]), ticks, shares, str(r["verdict"])])
    return markdown_table(header, table)


@generator("pid_arm5_gso", source="tune_pid_arm5_gso", slow=True)
def pid_arm5_gso() -> list[str]:
    """``robotctl tune configs/pid_arm5.yaml --method gso --seed 3``: Table 6's gains and the tuned ones."""
    result = _tune("pid_arm5", "gso", 3)
    header = ["PID gains", "L2 (deg)", "saturated joint-ticks"]
    table = [
        ["Table 6, GSO column (start)", num(result.start["l2_deg"]), pct(result.start["saturated_fraction"])],
        [
            f"tuned: {result.method}, seed {result.summary['seed']}, {result.summary['rollouts']} rollouts",
            num(result.best["l2_deg"]),
            pct(result.best["saturated_fraction"]),
        ],
    ]
    return markdown_table(header, table)


@generator("ik_targets", source="ik_targets")
def ik_targets() -> list[str]:
    """``robotctl run configs/ik_targets.yaml`` beside the second paper's Table 7."""
    from robotctl import paper

    result = _run("ik_targets")
    rows = _headline(result.metrics)
    header = ["controller", "end-effector error at the end of each hold (m), mean / max"]
    header += ["mean abs. joint error (rad), joints 1-4", "mean L2 (deg)", "saturated joint-ticks", "worst verdict"]
    table = [
        [f"Table 7 (paper, {method.upper()}-tuned PID)", "-", ", ".join(printed(v) for v in errors), "-", "-", "-"]
        for method, errors in paper.TABLE7_MEAN_ABS_ERROR_RAD.items()
    ]
    for label, r in rows.items():
        joints = [c for c in r.index if c.startswith("mean_abs_error_rad.")][:4]
        line = [label, f"{num(r['cartesian_error_m'])} / {num(r['max_cartesian_error_m'])}"]
        line += [", ".join(num(r[c]) for c in joints), num(r["l2_deg"]), num(int(r["saturated_ticks"]))]
        table.append([*line, str(r["verdict"])])
    return markdown_table(header, table)


IK_STATISTICS = "ik --targets configs/table5_targets.yaml --runs 10 --method ga,pso,gso --tol 0"
"""The command of the IK statistics tables (the second paper's protocol, set 3)."""


@cache
def _ik_statistics() -> tuple[pd.DataFrame, pd.DataFrame]:
    """``robotctl IK_STATISTICS --out FILE``, in process: the statistics table and the table of every solve."""
    import shlex

    from typer.testing import CliRunner

    from robotctl.cli import app

    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "stats.csv"
        args = [*shlex.split(IK_STATISTICS.replace("configs/", f"{CONFIGS}/")), "--out", str(out), "--quiet"]
        result = CliRunner().invoke(app, args)
        if result.exit_code != 0:
            raise RuntimeError(f"robotctl {IK_STATISTICS} exited {result.exit_code}:\n{result.output}")
        return pd.read_csv(out), pd.read_csv(out.with_name("stats.runs.csv"))


@generator("ik_statistics", source="ik_statistics", slow=True)
def ik_statistics() -> list[str]:
    """``robotctl IK_STATISTICS``: residuals over all targets beside Table 3 (set 3, one target, ten runs)."""
    from robotctl import paper

    stats, runs = _ik_statistics()
    every = stats[stats["target"] == "all"].set_index("method")
    methods = list(every.index)
    solves = int(every["runs"].iloc[0])
    theirs_n = len(next(iter(paper.IK_TABLE3.values())).residuals)
    header = [f"residual (m); paper: {theirs_n} runs, here: {solves} solves"]
    header += [f"{m}: {who}" for m in methods for who in ("paper", "here")]
    table: list[list[str]] = [
        ["mean"],
        ["max"],
        ["variance (m^2)"],
        ["median"],
        [f"runs at or below {printed(REACHED_M)} m"],
        [f"runs above {printed(WRONG_BASIN_M)} m (another basin)"],
    ]
    for m in methods:
        theirs, ours = paper.IK_TABLE3[m], every.loc[m]
        residuals = runs.loc[runs["method"] == m, "residual_m"].to_numpy()
        printed_runs = np.array(theirs.residuals)
        table[0] += [printed(theirs.mean), num(ours["mean_residual_m"])]
        table[1] += [printed(theirs.max), num(ours["max_residual_m"])]
        table[2] += [printed(theirs.variance), num(ours["var_residual_m2"])]
        table[3] += [num(float(np.median(printed_runs))), num(float(np.median(residuals)))]
        table[4] += [pct(np.mean(printed_runs <= REACHED_M)), pct(np.mean(residuals <= REACHED_M))]
        table[5] += [pct(np.mean(printed_runs > WRONG_BASIN_M)), pct(np.mean(residuals > WRONG_BASIN_M))]
    return markdown_table(header, table)


@generator("ik_kruskal", source="ik_statistics", slow=True)
def ik_kruskal() -> list[str]:
    """Kruskal-Wallis H across the methods here, beside the H the paper gives across each method's parameter sets."""
    from robotctl import paper

    stats, _ = _ik_statistics()
    every = stats[stats["target"] == "all"]
    solves = int(every["runs"].sum())
    methods = ", ".join(every["method"])
    table = [
        [f"here: {methods} over all {solves} solves", num(every["kruskal_h"].iloc[0]), num(every["kruskal_p"].iloc[0])]
    ]
    table += [[f"paper, Table 3: {m}'s three parameter sets", printed(r.h), "-"] for m, r in paper.IK_TABLE3.items()]
    return markdown_table(["Kruskal-Wallis", "H", "p"], table)


# --- sweeps --------------------------------------------------------------------------------------------------


@cache
def _sweep(config: str) -> Any:
    """``robotctl sweep configs/<config>.yaml`` into a temporary folder (its summary needs the outputs written)."""
    import robotctl.sweep

    with tempfile.TemporaryDirectory() as folder:
        return robotctl.sweep.sweep(CONFIGS / f"{config}.yaml", out=Path(folder) / "sweep")


def _summary(summary: pd.DataFrame, parameter: str, metric: str) -> pd.DataFrame:
    return summary[(summary["parameter"] == parameter) & (summary["metric"] == metric)]


def _at(frame: pd.DataFrame, controller: str, value: float | None = None) -> pd.Series:
    rows = frame[frame["controller"] == controller]
    if value is not None:
        rows = rows[np.isclose(rows["value"].astype(float), value, rtol=1e-9, atol=1e-15)]
    if len(rows) != 1:
        raise LookupError(f"{controller} at {value}: {len(rows)} summary rows")
    return rows.iloc[0]


def _shares(rows: Sequence[pd.Series], column: str) -> str:
    return " / ".join(num(100 * float(r[column])) for r in rows) + " %"


@generator("payload", source="sweep_robustness_payload", slow=True)
def payload() -> list[str]:
    """``robotctl sweep configs/robustness_payload.yaml``: mean L2 and final error per payload, settled shares."""
    result = _sweep("robustness_payload")
    labels = [c.name for c in result.plan.spec.controllers]
    key = "robot.payload.mass"
    l2, final = _summary(result.summary, key, "l2_deg"), _summary(result.summary, key, "final_error_deg")
    draws = int(_at(l2, labels[0], PAYLOAD_ROWS_KG[0])["runs"])
    header = [f"payload (kg), {draws} draws each", *(f"{c} L2 (deg)" for c in labels)]
    header += [*(f"{c} final error (deg)" for c in labels), f"settled: {' / '.join(labels)}"]
    table = []
    for mass in PAYLOAD_ROWS_KG:
        means = [[float(_at(frame, c, mass)["mean"]) for c in labels] for frame in (l2, final)]
        line = [printed(mass)]
        for values in means:
            line += [bold(num(v), v == min(values)) for v in values]
        table.append([*line, _shares([_at(l2, c, mass) for c in labels], "success_rate")])
    overall = [_at(_summary(result.summary, "all", m), c) for m in ("l2_deg", "final_error_deg") for c in labels]
    best = [min(float(r["mean"]) for r in overall[:3]), min(float(r["mean"]) for r in overall[3:])]
    line = [f"all {int(overall[0]['runs'])} samples, 95 % interval"]
    for i, r in enumerate(overall):
        line += [
            bold(num(r["mean"]), float(r["mean"]) == best[i // len(labels)])
            + f" [{num(r['ci_low'])}, {num(r['ci_high'])}]"
        ]
    table.append([*line, _shares(overall[: len(labels)], "success_rate")])
    return markdown_table(header, table)


@generator("noise_delay", source="sweep_robustness_noise_delay", slow=True)
def noise_delay() -> list[str]:
    """``robotctl sweep configs/robustness_noise_delay.yaml``: mean L2 per noise level and delay, shares of verdicts."""
    result = _sweep("robustness_noise_delay")
    labels = [c.name for c in result.plan.spec.controllers]
    noise, delay = "sensors.noise_std", "sim.delay_ticks"
    rows = result.rows
    l2 = rows.groupby(["controller", noise, delay])["l2_deg"].mean()
    delays = sorted(rows[delay].unique())
    final = _summary(result.summary, noise, "final_error_deg")
    verdicts = _summary(result.summary, noise, "l2_deg")
    each = " / ".join(labels)
    ticks = " / ".join(str(int(d)) for d in delays)
    header = ["noise std (rad)", *(f"{c} L2 (deg), delay {ticks} ticks" for c in labels)]
    header += [f"final error (deg): {each}", f"settled: {each}", f"chattering: {each}", f"saturated: {each}"]
    table = []
    for std in sorted(rows[noise].unique()):
        means = {c: [float(l2[(c, std, d)]) for d in delays] for c in labels}
        best = min(labels, key=lambda c: sum(means[c]))
        line = [level(std)]
        line += [bold(" / ".join(num(v) for v in means[c]), c == best) for c in labels]
        line += [" / ".join(num(_at(final, c, std)["mean"]) for c in labels)]
        at = [_at(verdicts, c, std) for c in labels]
        line += [_shares(at, "success_rate"), _shares(at, "verdict_chattering"), _shares(at, "verdict_saturated")]
        table.append(line)
    return markdown_table(header, table)


# --- any arm -------------------------------------------------------------------------------------------------

IK_ARMS = ("servo_arm_6dof", "redundant_arm_7dof", "gripper_arm_6dof", "amiri_5dof")
"""The arms of the IK table: the test arms and the paper arm whose geoms collide."""


@generator("ik_any_arm", source="ik_any_arm", slow=True)
def ik_any_arm() -> list[str]:
    """One ``robotctl ik`` solve (gso, the home pose preferred) of 200 random reachable targets per arm (seed 0),
    50 beyond the reach (seed 1) and 50 below the floor (seed 2): verdicts, and which stage found each answer."""
    import collections

    from robotctl.ik import IkSolver
    from robotctl.ik.sampling import below_floor_targets as floor
    from robotctl.ik.sampling import beyond_reach_targets as far
    from robotctl.ik.sampling import reachable_targets
    from robotctl.robot import Robot
    from robotctl.seeds import generator as seeded

    header = [
        "arm (end effector)",
        "reachable: reached, collision-free",
        "by gso's first run / a later run / the search",
    ]
    header += ["beyond the reach: unreachable", "below the floor: in_collision / limits"]
    table = []
    for name in IK_ARMS:
        robot = Robot.load(name, actuators="kinematic")
        solver, home = IkSolver(robot), robot.keyframe("home")
        _, targets = reachable_targets(solver, 200, seeded(0))
        results = [solver.solve(t, seed=i, near=home) for i, t in enumerate(targets)]
        free = sum(r.reached and not r.contacts for r in results)
        stages = collections.Counter(
            "first" if r.found_by == "gso" else "later" if (r.found_by or "").startswith("gso, run") else "search"
            for r in results if r.reached
        )  # fmt: skip
        beyond = [solver.solve(t, seed=i, near=home).verdict for i, t in enumerate(far(solver, 50, seeded(1)))]
        below = [solver.solve(t, seed=i, near=home).verdict for i, t in enumerate(floor(solver, 50, seeded(2)))]
        table.append([
            f"{name} ({robot.end_effector.kind} {robot.end_effector.name})", f"{free} of 200",
            f"{stages['first']} / {stages['later']} / {stages['search']}", f"{beyond.count('unreachable')} of 50",
            f"{below.count('in_collision')} / {below.count('limits')}",
        ])  # fmt: skip
    return markdown_table(header, table)


GAINS_AUTO_LAWS = ("pd", "asinh", "atanh", "pid", "pd_plus", "computed_torque")


@generator("gains_auto", source="gains_auto", slow=True)
def gains_auto() -> list[str]:
    """Every built-in law with ``gains: auto`` on each test arm's step from home (tests.conftest.arm_spec, 3 s)."""
    import math

    import robotctl
    from robotctl.analysis.check import check_experiment
    from robotctl.spec import spec_from_dict

    from .conftest import arm_spec

    header = ["arm", "law", "bandwidths (Hz)", "verdict", "check predicted", "largest final error (deg)"]
    header += ["clips after 100 ms", "joints the design names (dry friction)"]
    table = []
    for name in ("servo_arm_6dof", "redundant_arm_7dof", "gripper_arm_6dof"):
        for law in GAINS_AUTO_LAWS:
            result = robotctl.run(spec_from_dict(arm_spec(name, law, duration=3.0)), write=False)
            traj, design = next(iter(result.trajectories.values())), result.experiment.designs[law]
            late = traj.time > 0.1
            clipping = (traj.tau_cmd[late] != traj.tau_applied[late]).any(axis=0)
            clips = [j for j, c in zip(result.experiment.robot.joint_names, clipping, strict=True) if c]
            hz = [j["bandwidth_hz"] for j in design["joints"]]
            named = [n.split(":")[0] for n in design["notes"] if "dry friction" in n]
            predicted = check_experiment(result.experiment).predictions[law].outcome
            table.append([
                name, law, f"{num(min(hz))} to {num(max(hz))}", str(result.metrics.iloc[0]["verdict"]), predicted,
                num(math.degrees(float(np.abs(traj.error[-1]).max()))), ", ".join(clips) or "none",
                ", ".join(named) or "none",
            ])  # fmt: skip
    return markdown_table(header, table)


# --- the pages -----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MarkedTable:
    """A marked table of a page: where it is, its generator's name and its lines as the page has them."""

    page: Path
    line: int  # 1-based line of the marker
    name: str
    lines: list[str]

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT) if self.page.is_relative_to(ROOT) else self.page}:{self.line}"

    @property
    def span(self) -> slice:
        """The table's lines in the page's list of lines (0-based)."""
        return slice(self.line, self.line + len(self.lines))


class MarkerError(ValueError):
    """A marker not directly above a table."""


def marked_tables(page: Path) -> list[MarkedTable]:
    """Every marked table of ``page``; a marker not directly above a ``|`` line is a :class:`MarkerError`."""
    lines = page.read_text().splitlines()
    tables = []
    for i, text in enumerate(lines):
        match = MARKER.match(text.strip())
        if not match:
            continue
        end = i + 1
        while end < len(lines) and lines[end].startswith("|"):
            end += 1
        if end == i + 1:
            raise MarkerError(f"{page}:{i + 1}: a table marker must sit directly above the table's header row")
        tables.append(MarkedTable(page, i + 1, match["name"], lines[i + 1 : end]))
    return tables


def all_marked_tables(pages: Iterable[Path] = PAGES) -> list[MarkedTable]:
    return [t for page in pages for t in marked_tables(page)]


def difference(marked: MarkedTable, expected: list[str]) -> str:
    """What differs between a page's table and its generator's, as a unified diff."""
    diff = difflib.unified_diff(
        marked.lines, expected, f"{marked.id} (the page)", f"{marked.name} (the program)", lineterm=""
    )
    return "\n".join(diff)


def rewrite(page: Path, tables: dict[str, list[str]]) -> list[str]:
    """Replace the marked tables of ``page`` named in ``tables`` by those lines; the names of the ones that changed."""
    text = page.read_text()
    lines = text.splitlines()
    changed = []
    for marked in reversed(marked_tables(page)):  # from the end, so earlier spans stay valid
        new = tables.get(marked.name)
        if new is not None and new != marked.lines:
            lines[marked.span] = new
            changed.append(marked.name)
    if changed:
        page.write_text("\n".join(lines) + ("\n" if text.endswith("\n") else ""))
    return changed[::-1]


# --- task space ---------------------------------------------------------------------------------------------

TASK_SPACE_EXPERIMENTS = {
    "cartesian_circle": "6-DOF test arm, circle",
    "cartesian_line": "6-DOF test arm, line, orientation held",
    "cartesian_circle_arm5": "amiri_5dof, circle",
    "cartesian_line_arm5": "amiri_5dof, line, orientation held",
}


@generator("task_space", source="cartesian", slow=True)
def task_space() -> list[str]:
    """``robotctl run configs/cartesian_*.yaml``: the end effector's errors from its path, per arm and law."""
    header = ["experiment", "law", "RMS position (mm)", "max position (mm)", "RMS orientation (mrad)"]
    header += ["RMS path deviation (mm)", "time lag (ms)", "saturated ticks"]
    table = []
    for config, what in TASK_SPACE_EXPERIMENTS.items():
        for label, r in _headline(_run(config).metrics).items():
            orientation = r.get("rms_orientation_error_rad", float("nan"))
            line = [f"`{config}` ({what})", label, num(1e3 * r["rms_position_error_m"])]
            line += [
                num(1e3 * r["max_position_error_m"]),
                "-" if orientation != orientation else num(1e3 * orientation),
            ]
            line += [num(1e3 * r["rms_path_deviation_m"]), num(1e3 * r["time_lag_s"]), num(int(r["saturated_ticks"]))]
            table.append(line)
    return markdown_table(header, table)


def update(names: Collection[str] | None = None, *, pages: Iterable[Path] = PAGES) -> dict[Path, list[str]]:
    """Regenerate the tables ``names`` (default every marked one) in ``pages``; per page, the tables that changed."""
    pages = list(pages)
    used = {t.name for t in all_marked_tables(pages)}
    wanted = set(names or used)
    unknown = sorted(wanted - set(GENERATORS))
    if unknown:
        raise KeyError(f"unknown table {', '.join(unknown)}; known: {', '.join(GENERATORS)}")
    made = {name: GENERATORS[name].make() for name in GENERATORS if name in wanted}
    return {page: changed for page in pages if (changed := rewrite(page, made))}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.docs_tables", description=__doc__.split("\n\n")[0])
    parser.add_argument("--update", action="store_true", help="rewrite the marked tables in the pages from the program")
    parser.add_argument(
        "names", nargs="*", metavar="NAME", help=f"tables to regenerate (default: all): {', '.join(GENERATORS)}"
    )
    args = parser.parse_args(argv)
    if not args.update:
        for g in GENERATORS.values():
            where = ", ".join(t.id for t in all_marked_tables() if t.name == g.name) or "no page"
            print(f"{g.name:20} {'slow' if g.slow else 'fast'}  {g.source:30} {where}")
        return 0
    try:
        changed = update(args.names)
    except (KeyError, MarkerError) as exc:
        print(f"error: {exc.args[0]}", file=sys.stderr)
        return 2
    for page, names in changed.items():
        print(f"{page.relative_to(ROOT)}: {', '.join(names)}")
    if not changed:
        print("every table already is what the program gives")
    return 0


if __name__ == "__main__":
    sys.exit(main())
