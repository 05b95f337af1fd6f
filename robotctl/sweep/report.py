"""``report.md`` of a sweep: what ran, how fast, what each controller did, and which is best where.

Sections: the name and description; the command and the run's facts (given by the caller); the
findings (:func:`findings`), written from the summary's numbers; the all-samples table per
controller; each controller's best and worst sample (:func:`extremes`: lowest L2; a run that did not
end ``ok``, else the highest L2); one compact table per varied parameter
(values or bins as rows, the controllers' mean L2 [95 % CI] and success rate side by side, as in
the first paper's tables); the figures; the files. Every number comes from
:func:`robotctl.sweep.summary.summary_table` and the rows; the text names no controller of its own.

"Clearly" in the findings: the leader's 95 % interval lies entirely on its better side of every
other controller's (bootstrap intervals of the mean L2, Wilson intervals of the success rate).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from robotctl.analysis.verdicts import SUCCESS
from robotctl.report import REPORT_FILE, fmt, markdown_table
from robotctl.sweep.parameters import Parameter
from robotctl.sweep.summary import (
    ALL,
    FEW_VALUES,
    SUMMARY_FILE,
    controllers_of,
    final_rows,
    unit_of,
)

PARQUET_FILE = "sweep.parquet"

STAT_COLUMNS = ("mean", "ci_low", "ci_high", "n", "success_rate", "success_ci_low", "success_ci_high")
"""The summary's columns the per-parameter tables and the findings read."""


FEW_MARK = "*"
"""What follows an interval from fewer than :data:`~robotctl.sweep.summary.FEW_VALUES` values (escaped in
``report.md``)."""

FEW_NOTE = f"{FEW_MARK} an interval from fewer than {FEW_VALUES} values: rough, it says little about the mean"


def with_ci(value: float, low: float, high: float, *, digits: int = 4, n: float | None = None) -> str:
    """``value [low, high]`` to ``digits`` significant figures, marked :data:`FEW_MARK` when it is from ``n`` <
    :data:`~robotctl.sweep.summary.FEW_VALUES` values; the value alone without an interval, a dash when there is
    no value."""
    text = fmt(float(value), digits)
    if np.isnan(low) or np.isnan(high):
        return text
    return f"{text} [{fmt(float(low), digits)}, {fmt(float(high), digits)}]{few(n)}"


def few(n: float | None) -> str:
    """:data:`FEW_MARK` (escaped for markdown) when an interval is from ``n`` <
    :data:`~robotctl.sweep.summary.FEW_VALUES` values, else ``""``."""
    return "\\" + FEW_MARK if n is not None and n == n and n < FEW_VALUES else ""


def percent(rate: float, low: float = np.nan, high: float = np.nan) -> str:
    """A rate (0-1) as a whole percentage, with its interval when given."""
    if np.isnan(rate):
        return "–"
    text = f"{100 * rate:.0f}"
    return text if np.isnan(low) else f"{text} [{100 * low:.0f}, {100 * high:.0f}]"


def l2_rows(summary: pd.DataFrame, parameter: str, column: str) -> pd.DataFrame:
    """The summary's ``l2_deg`` rows of one parameter column (``parameter == "all"`` for all samples)."""
    keep = (summary["parameter"] == parameter) & (summary["column"] == column) & (summary["metric"] == "l2_deg")
    return summary[keep]


def wide(rows: pd.DataFrame, controllers: Sequence[str]) -> pd.DataFrame:
    """``rows`` of one parameter column as levels x (statistic, controller), controllers in the given order."""
    table = rows.pivot(index="level", columns="controller", values=list(STAT_COLUMNS))
    return table.reindex(columns=pd.MultiIndex.from_product([STAT_COLUMNS, controllers]))


def all_samples_table(summary: pd.DataFrame, controllers: Sequence[str]) -> str:
    """Per controller over every sample: runs, L2 and final error (mean [CI], median), success and verdicts (%)."""
    rows = summary[summary["parameter"] == ALL].set_index(["controller", "metric"])
    verdicts = [c for c in summary.columns if c.startswith("verdict_") and c.removeprefix("verdict_") not in SUCCESS]
    verdicts = [c for c in verdicts if (summary[c] > 0).any()]
    headers = ["controller", "runs", "no L2", "L2 mean [95 % CI] (deg)", "L2 median (deg)"]
    headers += ["final error mean [95 % CI] (deg)", "settled (%) [95 % CI]"]
    headers += [f"{c.removeprefix('verdict_').replace('_', ' ')} (%)" for c in verdicts]
    body = []
    for label in controllers:
        l2, final = rows.loc[(label, "l2_deg")], rows.loc[(label, "final_error_deg")]
        cells = [label, l2["runs"], l2["missing"], with_ci(l2["mean"], l2["ci_low"], l2["ci_high"], n=l2["n"])]
        cells += [l2["median"], with_ci(final["mean"], final["ci_low"], final["ci_high"], n=final["n"])]
        cells += [percent(l2["success_rate"], l2["success_ci_low"], l2["success_ci_high"])]
        body.append(cells + [percent(l2[c]) for c in verdicts])
    return markdown_table(body, headers)


def extremes(runs: pd.DataFrame, label: str) -> tuple[int, int] | None:
    """The row indices of ``label``'s best run (lowest L2) and worst (the first that did not end ``ok``, else the
    highest L2); None when no run has an L2."""
    mine = runs[runs["controller"] == label]
    if not np.isfinite(mine["l2_deg"].to_numpy(dtype=float)).any():
        return None
    failed = mine.index[mine["status"] != "ok"]
    return mine["l2_deg"].idxmin(), failed[0] if len(failed) else mine["l2_deg"].idxmax()


def extremes_table(runs: pd.DataFrame, parameters: Sequence[Parameter]) -> str:
    """Each controller's best and worst sample (:func:`extremes`), with their verdicts and parameter values."""
    columns = [c for p in parameters for c in p.columns]
    body = []
    for label in controllers_of(runs):
        pair = extremes(runs, label)
        if pair is None:
            continue
        for which, index in zip(("best", "worst"), pair, strict=True):
            row = runs.loc[index]
            body.append([label, which, row["sample"], row["l2_deg"], row["verdict"], *(row[c] for c in columns)])
    headers = ["controller", "", "sample", "L2 (deg)", "verdict", *columns]
    return markdown_table(body, headers, align="ll" + "r" * 2 + "l" + "r" * len(columns))


def parameter_table(summary: pd.DataFrame, parameter: Parameter, column: str, controllers: Sequence[str]) -> str:
    """One row per value (or bin) of ``column``: each controller's mean L2 [95 % CI], then each one's success %."""
    rows = l2_rows(summary, parameter.key, column)
    labels = rows.drop_duplicates("level").set_index("level")["label"]
    table = wide(rows, controllers)
    unit = unit_of(parameter)
    headers = [column + (f" ({unit})" if unit else "")]
    headers += [f"{c} L2 (deg)" for c in controllers] + [f"{c} settled (%)" for c in controllers]
    body = []
    for level, r in table.iterrows():
        cells = [labels[level]]
        cells += [with_ci(r[("mean", c)], r[("ci_low", c)], r[("ci_high", c)], digits=3, n=r[("n", c)])
                  for c in controllers]  # fmt: skip
        body.append(cells + [percent(r[("success_rate", c)]) for c in controllers])
    return markdown_table(body, headers)


@dataclass(frozen=True)
class Stretch:
    """Consecutive levels of a parameter column with the same leading controller(s)."""

    leaders: tuple[str, ...]
    """The best controller, or several tied; empty when no controller has a value."""
    first: int
    """Position of its first level in the column's levels."""
    last: int
    """Position of its last level."""
    clear: int
    """How many of its levels the leader wins clearly (see the module docstring)."""
    low: float
    """The least of the leading value over the stretch (NaN without leaders)."""
    high: float
    """The greatest of the leading value over the stretch."""


def leaders_at(value: pd.Series, low: pd.Series, high: pd.Series, *, lowest: bool) -> tuple[tuple[str, ...], list[str]]:
    """The controllers with the best ``value`` (per controller; lowest or highest), and the other controllers whose
    interval [``low``, ``high``] meets the single leader's (all the others when tied)."""
    values = value.dropna()
    if values.empty:
        return (), []
    top = values.min() if lowest else values.max()
    lead = tuple(values.index[values == top])
    others = [c for c in values.index if c not in lead]
    if len(lead) > 1:
        return lead, others
    (best,) = lead
    meets = (low[others] <= high[best]) if lowest else (high[others] >= low[best])
    return lead, [c for c in others if meets[c] or np.isnan(low[c])]


def stretches(table: pd.DataFrame, stat: str, low: str, high: str, *, lowest: bool) -> list[Stretch]:
    """The leaders of a :func:`wide` table level by level on ``stat`` (interval ``low``, ``high``), joined into
    stretches of consecutive levels."""
    per_level = []
    for _, r in table.iterrows():
        leaders, meets = leaders_at(r[stat], r[low], r[high], lowest=lowest)
        best = r[stat][list(leaders)].iloc[0] if leaders else np.nan
        per_level.append((leaders, len(leaders) == 1 and not meets, best))
    out, start = [], 0
    for leaders, group in itertools.groupby(per_level, key=lambda x: x[0]):
        group = list(group)
        best = [b for *_, b in group]
        clear = sum(c for _, c, _ in group)
        out.append(Stretch(leaders, start, start + len(group) - 1, clear, min(best), max(best)))
        start += len(group)
    return out


def names(labels: Sequence[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    return labels[0] if len(labels) == 1 else ", ".join(labels[:-1]) + f" and {labels[-1]}"


def where(rows: pd.DataFrame, stretch: Stretch, unit: str) -> str:
    """The values a stretch covers, in words: its range (numbers and bins) or its labels."""
    levels = rows.drop_duplicates("level").sort_values("level").iloc[stretch.first : stretch.last + 1]
    if len(levels) == rows["level"].nunique():
        return "everywhere"
    unit = f" {unit}" if unit and unit != "factor" else ""
    if levels["low"].notna().all():  # bins of a random parameter
        return f"from {fmt(levels['low'].iloc[0])} to {fmt(levels['high'].iloc[-1])}{unit}"
    values = levels["value"]
    if values.notna().all():
        a, b = fmt(values.iloc[0]), fmt(values.iloc[-1])
        return f"at {a}{unit}" if len(levels) == 1 else f"from {a} to {b}{unit}"
    return "at " + ", ".join(levels["label"])


def l2_range(low: float, high: float) -> str:
    """An L2 range in deg, 3 significant figures."""
    return f"{fmt(low, 3)} deg" if fmt(low, 3) == fmt(high, 3) else f"{fmt(low, 3)}-{fmt(high, 3)} deg"


def percent_range(low: float, high: float) -> str:
    """A range of rates (0-1) as percentages."""
    return f"{percent(low)} %" if percent(low) == percent(high) else f"{percent(low)}-{percent(high)} %"


def stretch_text(rows: pd.DataFrame, stretch: Stretch, unit: str, *, show: Callable[[float, float], str]) -> str:
    """One stretch in words: who leads, where, on how many levels (how many clearly), the leading values."""
    count = stretch.last - stretch.first + 1
    if not stretch.leaders:
        return f"no controller {where(rows, stretch, unit)} ({count} of {rows['level'].nunique()})"
    tied = len(stretch.leaders) > 1
    who = ("all" if len(stretch.leaders) == rows["controller"].nunique() else names(stretch.leaders)) + (
        " tied" if tied else ""
    )
    clearly = f", {stretch.clear} clearly" if stretch.clear else ""
    total = rows["level"].nunique()
    return f"{who} {where(rows, stretch, unit)} ({count} of {total}{clearly}; {show(stretch.low, stretch.high)})"


def overall_text(summary: pd.DataFrame, controllers: Sequence[str]) -> str:
    """The all-samples ranking in words: mean L2 (with the leader's interval) and success rate."""
    rows = l2_rows(summary, ALL, "").set_index("controller").reindex(controllers)
    by_l2 = rows.sort_values("mean", na_position="last", kind="stable")
    best = by_l2.iloc[0]
    interval = with_ci(best["mean"], best["ci_low"], best["ci_high"], n=best["n"])
    text = f"Over all samples, **{by_l2.index[0]}** has the lowest mean L2 index, {interval} deg"
    if len(controllers) > 1:
        rest = [f"{c} {fmt(r['mean'])}" for c, r in by_l2.iloc[1:].iterrows()]
        _, meets = leaders_at(rows["mean"], rows["ci_low"], rows["ci_high"], lowest=True)
        owners = [c + "'s" for c in meets]
        overlap = f"overlaps {names(owners)}" if meets else "is clear of every other's"
        text += f" (then {names(rest)} deg); its interval {overlap}"
    by_success = rows.sort_values("success_rate", ascending=False, kind="stable")
    rates = [f"{c} {percent(r['success_rate'])} %" for c, r in by_success.iterrows()]
    text += f". Settled: {names(rates)} of their runs."
    missing = [f"{c} in {int(r['missing'])}" for c, r in rows.iterrows() if r["missing"] > 0]
    if missing:
        text += f" No L2 (diverged or interrupted, left out of the means): {names(missing)} runs."
    return text


def column_text(summary: pd.DataFrame, parameter: Parameter, column: str, controllers: Sequence[str]) -> str:
    """Who is best where along one parameter column: lowest mean L2 and highest success rate, stretch by stretch."""
    rows = l2_rows(summary, parameter.key, column)
    table = wide(rows, controllers)
    unit = unit_of(parameter)
    l2 = stretches(table, "mean", "ci_low", "ci_high", lowest=True)
    success = stretches(table, "success_rate", "success_ci_low", "success_ci_high", lowest=False)
    what = "values" if parameter.grid else "quintile bins"
    l2_text = "; ".join(stretch_text(rows, s, unit, show=l2_range) for s in l2)
    success_text = "; ".join(stretch_text(rows, s, unit, show=percent_range) for s in success)
    return f"Against `{column}` ({what}), the lowest mean L2: {l2_text}. The highest success rate: {success_text}."


def findings(summary: pd.DataFrame, parameters: Sequence[Parameter], controllers: Sequence[str]) -> list[str]:
    """The paragraphs of the findings: overall, then per parameter column (only with several controllers)."""
    out = [overall_text(summary, controllers)]
    if len(controllers) > 1:
        out += [column_text(summary, p, c, controllers) for p in parameters for c in p.summary_columns]
    return out


def write_report(
    folder: Path,
    rows: pd.DataFrame,
    parameters: list[Parameter],
    *,
    name: str,
    description: str,
    command: str,
    facts: dict[str, Any],
    figures: list[Path],
    summary: pd.DataFrame,
) -> Path:
    """Write ``folder/report.md`` (figures and the sweep's files already there linked relative to ``folder``);
    returns its path."""
    from robotctl.results import write_atomic

    folder = Path(folder)
    runs = final_rows(rows)
    controllers = controllers_of(runs)
    parts = [f"# {name}", ""]
    if description:
        parts += [description, ""]
    parts += ["## Run", "", f"`{command}`", "", markdown_table(facts.items(), ["", ""], align="ll"), ""]
    parts += ["## Findings", "", *(f"{p}\n" for p in findings(summary, parameters, controllers))]
    parts += ["## All samples", "", all_samples_table(summary, controllers), ""]
    if (summary["n"] < FEW_VALUES).any():
        parts += ["\\" + FEW_NOTE + ".", ""]
    parts += ["Best and worst sample of each controller:", "", extremes_table(runs, parameters), ""]
    for p in parameters:
        how = "listed values, the other parameters pooled" if p.grid else "quintile bins of the draws"
        parts += [f"## {p.key} ({how})", ""]
        for column in p.summary_columns:
            parts += [parameter_table(summary, p, column, controllers), ""]
    if figures:
        parts += ["## Figures", "", *(f"![{Path(f).stem}]({Path(f).name})\n" for f in figures)]
    files = [f for f in (PARQUET_FILE, SUMMARY_FILE) if (folder / f).exists()]
    if files:
        parts += ["## Files", "", *(f"- [{f}]({f})" for f in files), ""]
    text = "\n".join(parts)
    return write_atomic(folder / REPORT_FILE, lambda p: p.write_text(text))
