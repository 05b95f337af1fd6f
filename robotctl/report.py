"""``report.md``: one page per run folder, readable on GitHub or in any Markdown viewer.

It holds the spec in brief, the status, the metrics (headline table and per-joint table; per
set-point rows folded away for multi-segment tasks), the run against the first paper's reported
numbers with the ratio when the run is one of its experiments (see :mod:`robotctl.paper`), the
figures (linked, relative to the run folder) and the list of files.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from robotctl import paper
from robotctl.build import section_seeds
from robotctl.spec import RandomSetpointsTask, SetpointTask, Spec, TrajectoryTask

if TYPE_CHECKING:
    from robotctl.analysis.check import CheckReport

REPORT_FILE = "report.md"

HEADLINE = {
    "controller": "controller",
    "l2_deg": "L2 (deg)",
    "final_error_deg": "final ||q~|| (deg)",
    "saturated_ticks": "saturated ticks",
    "atanh_clipped_ticks": "atanh clipped ticks",
    "lyapunov_increase_fraction": "V rose (% ticks)",
    "status": "status",
    "verdict": "verdict",
}
PER_JOINT = {
    "overshoot_pct": "overshoot (%)",
    "rise_time_s": "rise (s)",
    "settling_time_s": "settling (s)",
    "peak_torque_nm": "peak torque (Nm)",
    "final_error_deg": "final error (deg)",
    "saturated_fraction": "saturated (%)",
}


def fmt(value: Any, digits: int = 4) -> str:
    """A table cell: floats to ``digits`` significant figures, NaN as an en dash."""
    if isinstance(value, float | np.floating):
        if math.isnan(value):
            return "–"
        return f"{value:.{digits}g}"
    if isinstance(value, np.integer):
        return str(int(value))
    return str(value).replace("|", "\\|")


def markdown_table(rows: Iterable[Sequence[Any]], headers: Sequence[str], *, align: str | None = None) -> str:
    """A GitHub-flavoured Markdown table; ``align`` is one letter per column (``l`` or ``r``)."""
    align = align or "l" + "r" * (len(headers) - 1)
    rule = ["---:" if a == "r" else ":---" for a in align]
    lines = ["| " + " | ".join(fmt(h) for h in headers) + " |", "| " + " | ".join(rule) + " |"]
    for row in rows:
        lines.append("| " + " | ".join(fmt(v) for v in row) + " |")
    return "\n".join(lines)


def _vec(values: Sequence[float] | str, unit: str = "") -> str:
    """``(a, b, c) unit``; one value (broadcast to every joint) as ``a unit``; a keyframe by its name."""
    if isinstance(values, str):
        return f"keyframe {values!r}"
    unit = f" {unit}" if unit else ""
    if len(values) == 1:
        return f"{values[0]:.6g}{unit}"
    return "(" + ", ".join(f"{v:.6g}" for v in values) + ")" + unit


def _task(spec: Spec) -> str:
    task = spec.task
    if isinstance(task, SetpointTask):
        if task.q_d is None:
            q_d, every = f"q0 + {_vec(task.q_d_offset, 'rad')}", ""
        else:
            q_d, every = _vec(task.q_d, "rad"), " (every joint)" if len(task.q_d) == 1 else ""
        return f"fixed set-point q_d = {q_d}{every} from q0 = {_vec(task.q0, 'rad')}, T = {task.duration:g} s"
    if isinstance(task, RandomSetpointsTask):
        seed = section_seeds(spec).task
        return (
            f"{task.count} random set-points, each held {task.hold:g} s ({task.count * task.hold:g} s), drawn "
            f"uniformly in [{_vec(task.low)}, {_vec(task.high)}] rad (seed {seed}), from q0 = {_vec(task.q0, 'rad')}"
        )
    if isinstance(task, TrajectoryTask):
        start = "from the reference's start" if task.q0 is None else f"from q0 = {_vec(task.q0, 'rad')}"
        if task.sine is not None:
            sine = task.sine
            return (
                f"track per-joint sinusoids, amplitude {_vec(sine.amplitude, 'rad')}, frequency "
                f"{_vec(sine.frequency, 'Hz')}, phase {_vec(sine.phase, 'rad')}, offset {_vec(sine.offset, 'rad')}, "
                f"T = {task.duration:g} s, {start}"
            )
        times = task.waypoints.times
        return f"track minimum-jerk moves through {len(times)} joint waypoints over {times[-1]:g} s, {start}"
    fields = task.model_dump(mode="json", exclude={"kind"})  # any other task kind: its fields, briefly
    brief = ", ".join(f"{k} = {v}" for k, v in fields.items() if not isinstance(v, dict | list) or len(str(v)) < 60)
    return f"{task.kind}: {brief}"


def spec_table(
    spec: Spec,
    summary: dict[str, Any],
    *,
    joint_names: Sequence[str] | None = None,
    torque_limits: Sequence[float] | None = None,
) -> str:
    """The spec in brief, as a two-column table."""
    robot = f"`{spec.robot.model}`"
    if joint_names is not None:
        robot += f", {len(joint_names)} joints ({', '.join(joint_names)})"
    if torque_limits is not None:
        robot += f", torque limits {_vec(list(torque_limits), 'Nm')}"
    if spec.robot.damping is not None:
        robot += f", damping {_vec(spec.robot.damping, 'Nm s/rad')}"
    if spec.robot.frictionloss is not None:
        robot += f", static friction {_vec(spec.robot.frictionloss, 'Nm')}"
    rows = [
        ("robot", robot),
        ("task", _task(spec)),
        (
            "timing",
            f"physics {spec.sim.physics_dt * 1e3:g} ms, control {spec.sim.control_dt * 1e3:g} ms "
            f"({spec.sim.substeps} substeps, zero-order hold)",
        ),
        ("encoders", str(spec.sensors.encoder_counts)),
    ]
    for c in spec.controllers:
        gains = "; ".join(f"{k} = {_vec(v)}" for k, v in c.gains.items())
        gc = (
            ""
            if c.gravity_compensation is None
            else f", gravity compensation {'on' if c.gravity_compensation else 'off'}"
        )
        rows.append((f"controller `{c.name}`", f"{c.kind}: {gains}{gc}"))
    if spec.metrics.error_times:
        rows.append(("error norm at", ", ".join(f"{t:g} s" for t in spec.metrics.error_times)))
    rows.append(("seed", str(spec.seed)))
    source = f" from `{summary['spec_file']}`" if summary.get("spec_file") else ""
    rows.append(("spec", f"[spec.yaml](spec.yaml){source}, sha256 `{str(summary.get('spec_sha256', ''))[:12]}`"))
    return markdown_table(rows, ["", ""], align="ll")


def _headline_columns(frame: pd.DataFrame) -> list[str]:
    cols = ["controller", "l2_deg", "final_error_deg"]
    cols += [c for c in frame.columns if c.startswith("error_at_")]
    cols += ["saturated_ticks", "atanh_clipped_ticks", "lyapunov_increase_fraction", "status", "verdict"]
    return [c for c in cols if c in frame.columns]


def _header(col: str) -> str:
    if col in HEADLINE:
        return HEADLINE[col]
    at = col.removeprefix("error_at_").removesuffix("_deg").removesuffix("s")
    return f"||q~({at} s)|| (deg)"


def metrics_tables(metrics: pd.DataFrame, joint_names: Sequence[str]) -> str:
    """Headline table, per-joint table and (for multi-segment tasks) the folded per-set-point table."""
    multi = (metrics["segment"] == "mean").any()
    head = metrics[metrics["segment"] == "mean"] if multi else metrics
    cols = _headline_columns(head)
    out = []
    if multi:
        first = metrics[(metrics["segment"] != "mean") & (metrics["controller"] == head["controller"].iloc[0])]
        out.append(f"Means over the {len(first)} set-points (tick counts summed):\n")
    table = head[cols].copy()
    if "lyapunov_increase_fraction" in table:
        table["lyapunov_increase_fraction"] *= 100.0
    texts = sum(c in ("status", "verdict") for c in cols)
    out.append(
        markdown_table(
            table.itertuples(index=False),
            [_header(c) for c in cols],
            align="l" + "r" * (len(cols) - 1 - texts) + "l" * texts,
        )
    )
    rows = []
    for _, r in head.iterrows():
        for j in joint_names:
            cells: list[Any] = [r["controller"], j]
            for key in PER_JOINT:
                value = r.get(f"{key}.{j}", float("nan"))
                cells.append(value * 100 if key == "saturated_fraction" else value)
            rows.append(cells)
    out.append("\nPer joint" + (" (means over set-points)" if multi else "") + ":\n")
    out.append(markdown_table(rows, ["controller", "joint", *PER_JOINT.values()], align="ll" + "r" * len(PER_JOINT)))
    if any(r[2] != r[2] for r in rows):  # a NaN overshoot
        out.append(
            "\nA dash in overshoot, rise and settling: the joint's step is no larger than the settling band "
            "(a joint that stays where it is has no step response)."
        )
    if multi:
        seg = metrics[metrics["segment"] != "mean"]
        seg_cols = ["controller", "segment", "t_start", "l2_deg", "final_error_deg", "saturated_ticks", "status"]
        seg_cols = [c for c in seg_cols if c in seg.columns]
        heads = {"segment": "set-point", "t_start": "start (s)"}
        out.append("\n<details><summary>Every set-point</summary>\n")
        out.append(
            markdown_table(
                seg[seg_cols].itertuples(index=False),
                [heads.get(c) or _header(c) for c in seg_cols],
                align="ll" + "r" * (len(seg_cols) - 3) + "l",
            )
        )
        out.append("\n</details>")
    return "\n".join(out)


def paper_section(
    spec: Spec,
    metrics: pd.DataFrame,
    *,
    timeseries: pd.DataFrame | None,
    joint_names: Sequence[str],
) -> str | None:
    """The side-by-side table against the paper, or None when this run is not one of its experiments."""
    table = paper.comparison(spec, metrics, timeseries=timeseries, joint_names=joint_names)
    if table is None:
        return None
    experiment = paper.recognise(spec)
    if experiment is None:  # comparison() returned a table, so this does not happen
        return None
    lines = [
        "## Against the paper",
        "",
        f"This run is the first paper's **{experiment.title}** (Reyes-Cortes & Al-Hadithi 2020), recognised by "
        "its robot and task (`robotctl/paper.py`); each controller is compared with the paper's controller of "
        "the same kind. Ratio = this run / paper.",
        "",
        markdown_table(
            (
                (r.controller, r.quantity, f"{r.paper:g}", r.run, r.ratio, r.source, r.note)
                for r in table.itertuples(index=False)
            ),
            ["controller", "quantity", "paper", "this run", "ratio", "section", "note"],
            align="llrrrll",
        ),
    ]
    return "\n".join(lines)


def check_section(report: CheckReport) -> str:
    """What ``robotctl check`` predicted of each controller and why, and the massless L2 figures."""
    lines = ["## Before running: `robotctl check`", ""]
    lines.append(f"{report.summary_line().removeprefix('check: ').split('; `robotctl check')[0]}.")
    for p in report.predictions.values():
        lines += [f"- {p.controller}: {reason}" for reason in p.reasons]
    failed = report.failed
    if failed:
        lines += ["", "Conditions of the prediction that fail:", ""]
        lines += [f"- {c.text}" for c in failed]
    if report.massless:
        rows = [(b.controller, b.l2_deg, "" if b.paper_l2_deg is None else b.paper_l2_deg) for b in report.massless]
        title = "Massless L2 figure (each joint alone, massless and frictionless; not a bound for a coupled arm):"
        lines += ["", title, ""]
        lines.append(markdown_table(rows, ["controller", "massless L2 (deg)", "paper (deg)"], align="lrr"))
    return "\n".join(lines)


def render_report(
    *,
    spec: Spec,
    metrics: pd.DataFrame,
    summary: dict[str, Any],
    figures: Sequence[str | Path] = (),
    timeseries: pd.DataFrame | None = None,
    joint_names: Sequence[str] | None = None,
    torque_limits: Sequence[float] | None = None,
    files: Sequence[str] = (),
    check: CheckReport | None = None,
) -> str:
    """The report as Markdown text (figure and file paths are written relative to the run folder)."""
    if joint_names is None:
        joint_names = sorted({c.split(".", 1)[1] for c in metrics.columns if c.startswith("peak_torque_nm.")})
    parts = [f"# {spec.name}", ""]
    if spec.description:
        parts += [spec.description, ""]
    parts += ["## Spec", "", spec_table(spec, summary, joint_names=joint_names, torque_limits=torque_limits), ""]
    statuses = summary.get("status", {})
    wall = summary.get("wall_time_s")
    status = ", ".join(f"`{k}` {v}" for k, v in statuses.items())
    parts += ["## Results", ""]
    n = len(statuses) or len(spec.controllers)
    line = f"Simulated {summary.get('simulated_time_s', float('nan')):g} s for each of {n} controller(s)"
    if wall is not None:
        line += f" in {wall:.2f} s wall"
    parts += [f"{line}; status: {status}." if status else f"{line}.", ""]
    for label, message in summary.get("messages", {}).items():
        parts += [f"- `{label}`: {message}"]
    if summary.get("messages"):
        parts.append("")
    parts += [metrics_tables(metrics, joint_names), ""]
    if check is not None:
        parts += [check_section(check), ""]
    section = paper_section(spec, metrics, timeseries=timeseries, joint_names=joint_names)
    if section is not None:
        parts += [section, ""]
    if figures:
        parts += ["## Figures", ""]
        for fig in figures:
            name = Path(fig).name
            parts += [f"![{Path(name).stem}]({name})", ""]
    if files:
        parts += ["## Files", ""]
        for f in files:
            parts.append(f"- [{f}]({f})" + (" — open with `robotctl view <this folder>`" if f.endswith(".rrd") else ""))
        parts.append("")
    return "\n".join(parts)


def write_report(
    run_dir: str | Path,
    *,
    spec: Spec,
    metrics: pd.DataFrame,
    summary: dict[str, Any],
    figures: Sequence[str | Path] = (),
    timeseries: pd.DataFrame | None = None,
    joint_names: Sequence[str] | None = None,
    torque_limits: Sequence[float] | None = None,
    check: CheckReport | None = None,
) -> Path:
    """Write ``report.md`` into ``run_dir`` (listing the files already there); returns its path."""
    run_dir = Path(run_dir)
    known = ("spec.yaml", "metrics.csv", "timeseries.parquet", "summary.json", "run.rrd")
    files = [f for f in known if (run_dir / f).exists()]
    text = render_report(
        spec=spec,
        metrics=metrics,
        summary=summary,
        figures=figures,
        timeseries=timeseries,
        joint_names=joint_names,
        torque_limits=torque_limits,
        files=files,
        check=check,
    )
    from robotctl.results import write_atomic

    return write_atomic(run_dir / REPORT_FILE, lambda p: p.write_text(text))
