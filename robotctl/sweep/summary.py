"""``summary.csv`` of a sweep: what each controller did, over all samples and per value of each varied parameter.

Input: the sweep's rows (``sweep.parquet``), one per sample, controller and segment. A sample's run
is its ``segment == "mean"`` row when the task has several segments, else its only row
(:func:`final_rows`).

**Groups**, per controller (in the order the rows name them):

- ``all``: every sample;
- a grid parameter (``values``, ``linspace``): one group per listed value, the other parameters
  pooled; a per-joint value is one group per listed vector (its columns taken together);
- a random parameter (``uniform``, ``normal``): :data:`N_BINS` bins at the quantiles of the drawn
  values (quintiles; one value per sample, so every bin holds about as many samples), each column
  of a per-joint parameter on its own. Bins are ``[low, high)``, the last one ``[low, high]``.
  Edges that coincide (tied draws) are merged, so fewer distinct draws give fewer bins; a bin no
  draw fell in has no row.

**Columns** (:data:`COLUMNS`), one row per controller, group and metric (:data:`METRICS`); a script
selects with the first six, e.g. ``controller == "asinh" and parameter == "robot.payload.mass" and
metric == "l2_deg"``:

- ``controller``: its label; ``parameter``: the spec key, or ``all``; ``column``: the rows' column
  the group is defined on (a grid parameter's key; a random parameter's key or ``key.<joint>``;
  empty for ``all``); ``kind``: ``all``, ``grid`` or ``random``;
- ``level``: the group's rank within its controller, parameter and column (0, 1, ...: listed values
  in ascending order, bins from the lowest); ``label``: the value as text (``0.25``, ``(1, 2, 3)``,
  ``nominal``), the bin as ``[0.1, 0.2)``, or ``all samples``;
- ``value``: the listed value (a number), or the mean draw in the bin; NaN for text and vectors and
  for ``all``; ``low``, ``high``: the bin's edges (random parameters only, else NaN); in the
  parameter's unit (:func:`unit_of`);
- ``metric``: ``l2_deg`` (the L2 index, eq. 19, deg) or ``final_error_deg`` (||q~|| at the end, deg);
- ``runs``: the group's runs; ``n``: those with a finite value of the metric, over which ``mean``,
  ``median``, ``ci_low`` and ``ci_high`` (95 % interval of the mean) are taken, in the metric's unit;
  ``missing`` = ``runs - n`` (a diverged run has no L2);
- ``success_rate``: the fraction of the group's runs (all of them) whose verdict is ``settled`` (on a
  moving reference ``tracking``: :data:`robotctl.analysis.verdicts.SUCCESS`), with ``success_ci_low``,
  ``success_ci_high`` (95 %); the same on both metrics' rows of a group;
- ``verdict_<v>`` for each verdict of :data:`robotctl.analysis.verdicts.SEVERITY`: the fraction of
  the group's runs with that verdict (``verdict_settled`` plus ``verdict_tracking`` is ``success_rate``;
  they sum to 1).

**Intervals.** Mean: the bias-corrected and accelerated (BCa) bootstrap of
:func:`scipy.stats.bootstrap`, :data:`N_RESAMPLES` resamples. Each interval draws from its own
generator, seeded by the sweep's seed and a CRC-32 of its controller, parameter, column, label and
metric: the same rows and seed give the same bytes, and adding a controller or a parameter changes
no other interval. Fewer than two finite values: NaN (nothing to resample); all values equal:
``[mean, mean]`` (every resample has that mean; BCa's acceleration is undefined there). Success
rate: the Wilson score interval (``scipy.stats.binomtest(...).proportion_ci(method="wilson")``),
exact and never empty at 0 or 1, where a bootstrap of all-settled runs would claim ``[1, 1]``. An
interval of the mean from fewer than :data:`FEW_VALUES` values is marked ``*`` where it is shown.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from robotctl.analysis.verdicts import SEVERITY, SUCCESS
from robotctl.errors import RobotctlError
from robotctl.seeds import generator
from robotctl.sweep.parameters import Parameter

SUMMARY_FILE = "summary.csv"

METRICS = ("l2_deg", "final_error_deg")
"""The metrics summarised, deg."""

CONFIDENCE = 0.95
"""Level of every interval."""

N_RESAMPLES = 2000
"""Bootstrap resamples per interval (about 1 ms for 20 values, 10 ms for 420): each bound's standard deviation
over seeds is about 2 % of the interval's width (normal and log-normal data, 20 to 420 values); scipy's
default of 9999 takes five times as long."""

FEW_VALUES = 10
"""An interval of the mean from fewer finite values than this is marked wherever it is shown (the table of
``robotctl sweep``, ``report.md``): a bootstrap of so few values says little about the mean."""

N_BINS = 5
"""Bins of a random parameter: quintiles of its draws."""

ALL = "all"
"""``parameter`` and ``kind`` of the rows over every sample."""

COLUMNS = (
    "controller",
    "parameter",
    "column",
    "kind",
    "level",
    "label",
    "value",
    "low",
    "high",
    "metric",
    "runs",
    "n",
    "missing",
    "mean",
    "median",
    "ci_low",
    "ci_high",
    "success_rate",
    "success_ci_low",
    "success_ci_high",
    *(f"verdict_{v}" for v in SEVERITY),
)
"""The columns of :func:`summary_table`, in order (see the module docstring)."""

UNITS = {
    "mass": "kg",
    "inertia": "kg m^2",
    "noise_std": "rad",
    "delay_ticks": "ticks",
    "damping": "Nm s/rad",
    "frictionloss": "Nm",
    "physics_dt": "s",
    "control_dt": "s",
    "encoder_counts": "counts/turn",
}
"""Units of a parameter by the last part of its key (see :func:`unit_of`)."""

FACTOR = "factor"
"""The unit of a scale factor (dimensionless)."""


def unit_of(parameter: Parameter) -> str:
    """The unit of a parameter's values: ``factor`` for a scale (``scale: true`` or ``robot.scale.*``), else
    by the key's last part (:data:`UNITS`), else ``""``."""
    parts = parameter.key.split(".")
    if parameter.scale or "scale" in parts:
        return FACTOR
    return UNITS.get(parts[-1], "")


@dataclass(frozen=True)
class Grouping:
    """How one parameter column splits a sweep's runs into groups."""

    parameter: str
    """The spec key, or :data:`ALL`."""
    column: str
    """The column the groups are defined on (see the module docstring)."""
    kind: str
    """``all``, ``grid`` or ``random``."""
    group: np.ndarray
    """``(R,)`` int: each run's group, 0 .. k-1."""
    labels: tuple[str, ...]
    """``(k,)``: each group's label."""
    values: np.ndarray
    """``(k,)`` float: each group's value (NaN if not a number), in the parameter's unit."""
    low: np.ndarray
    """``(k,)`` float: each bin's low edge (NaN unless random)."""
    high: np.ndarray
    """``(k,)`` float: each bin's high edge (NaN unless random)."""


def final_rows(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per sample and controller: the ``mean`` segment when there is one, else the only segment.

    Raises :class:`RobotctlError` when a sample and controller have several segments and no ``mean``.
    """
    is_mean = rows["segment"].astype(str) == "mean"
    has_mean = is_mean.groupby([rows["sample"], rows["controller"]]).transform("any")
    runs = rows[is_mean | ~has_mean]
    twice = runs.duplicated(["sample", "controller"])
    if twice.any():
        first = runs[twice].iloc[0]
        raise RobotctlError(
            f"sample {first['sample']}, controller {first['controller']!r}: several segments and no 'mean' row"
        )
    return runs.reset_index(drop=True)


def controllers_of(runs: pd.DataFrame) -> list[str]:
    """The controllers' labels in the order the rows first name them."""
    return list(dict.fromkeys(runs["controller"]))


def _nan(k: int) -> np.ndarray:
    return np.full(k, np.nan)


def _label(value: object) -> str:
    """A listed value as text: numbers to 6 significant figures, vectors in parentheses."""
    if isinstance(value, tuple):
        return "(" + ", ".join(_label(v) for v in value) + ")"
    if isinstance(value, numbers.Real):
        return f"{value:.6g}"
    return str(value)


def all_grouping(runs: pd.DataFrame) -> Grouping:
    """Every run in one group."""
    return Grouping(ALL, "", ALL, np.zeros(len(runs), dtype=int), ("all samples",), _nan(1), _nan(1), _nan(1))


def grid_grouping(runs: pd.DataFrame, parameter: Parameter) -> Grouping:
    """One group per listed value of a grid parameter (its columns together), in ascending order."""
    columns = list(parameter.columns)
    by = runs.groupby(columns, sort=True)
    group = by.ngroup().to_numpy()
    firsts = runs[columns].groupby(group).first()
    keys = [row[0] if len(columns) == 1 else tuple(row) for row in firsts.itertuples(index=False)]
    numeric = len(columns) == 1 and pd.api.types.is_numeric_dtype(runs[columns[0]])
    values = firsts[columns[0]].to_numpy(dtype=float) if numeric else _nan(len(keys))
    labels = tuple(_label(v) for v in keys)
    (column,) = parameter.summary_columns
    return Grouping(parameter.key, column, "grid", group, labels, values, _nan(len(keys)), _nan(len(keys)))


def quantile_edges(draws: np.ndarray, bins: int = N_BINS) -> np.ndarray:
    """Edges ``(b + 1,)`` of up to ``bins`` equal-count bins of ``draws`` ``(S,)``, coinciding edges merged.

    All draws equal: the single edge twice (one bin holding them all).
    """
    edges = np.unique(np.quantile(draws, np.linspace(0.0, 1.0, bins + 1)))
    return np.repeat(edges, 2) if len(edges) == 1 else edges


def bin_of(values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """The bin ``(R,)`` of each value: ``i`` for ``edges[i] <= v < edges[i+1]``, the last bin closed."""
    return np.clip(np.searchsorted(edges, values, side="right") - 1, 0, len(edges) - 2)


def random_grouping(runs: pd.DataFrame, parameter: Parameter, column: str) -> Grouping:
    """Quantile bins (:func:`quantile_edges`) of one column of a random parameter, over one draw per sample."""
    draws = runs.drop_duplicates("sample")[column].to_numpy(dtype=float)
    edges = quantile_edges(draws)
    k = len(edges) - 1
    means = pd.Series(draws).groupby(bin_of(draws, edges)).mean().reindex(range(k))
    labels = tuple(f"[{edges[i]:.4g}, {edges[i + 1]:.4g}" + ("]" if i == k - 1 else ")") for i in range(k))
    group = bin_of(runs[column].to_numpy(dtype=float), edges)
    return Grouping(parameter.key, column, "random", group, labels, means.to_numpy(dtype=float), edges[:-1], edges[1:])


def groupings_of(runs: pd.DataFrame, parameters: Sequence[Parameter]) -> list[Grouping]:
    """All samples first, then each parameter in the given order (a random one column by column)."""
    out = [all_grouping(runs)]
    for p in parameters:
        out += [grid_grouping(runs, p)] if p.grid else [random_grouping(runs, p, c) for c in p.summary_columns]
    return out


def stream(seed: int, *parts: str) -> np.random.Generator:
    """A generator of its own for one interval: seeded by ``seed`` and a CRC-32 of ``parts``."""
    return generator(seed, "\x1f".join(parts))


def mean_interval(values: np.ndarray, *, rng: np.random.Generator) -> tuple[float, float]:
    """The 95 % BCa bootstrap interval of the mean of ``values`` ``(n,)`` (finite); see the module docstring."""
    from scipy.stats import bootstrap

    if len(values) < 2:
        return np.nan, np.nan
    if values.min() == values.max():
        return float(values[0]), float(values[0])
    result = bootstrap(
        (values,), np.mean, n_resamples=N_RESAMPLES, vectorized=True, confidence_level=CONFIDENCE, method="BCa", rng=rng
    )
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def success_interval(successes: int, runs: int) -> tuple[float, float]:
    """The 95 % Wilson score interval of a success rate ``successes / runs``; NaN for no runs."""
    from scipy.stats import binomtest

    if runs == 0:
        return np.nan, np.nan
    ci = binomtest(successes, runs).proportion_ci(confidence_level=CONFIDENCE, method="wilson")
    return float(ci.low), float(ci.high)


def outcome(verdicts: pd.Series) -> dict[str, float]:
    """Success rate with its interval and the fraction of each verdict, over the runs ``verdicts``."""
    counts = verdicts.value_counts()
    runs = len(verdicts)
    settled = int(sum(counts.get(v, 0) for v in SUCCESS))
    low, high = success_interval(settled, runs)
    out = {"success_rate": settled / runs, "success_ci_low": low, "success_ci_high": high}
    return out | {f"verdict_{v}": counts.get(v, 0) / runs for v in SEVERITY}


def statistics(values: np.ndarray, *, rng: np.random.Generator) -> dict[str, float]:
    """``n``, ``missing``, ``mean``, ``median``, ``ci_low``, ``ci_high`` of ``values`` ``(R,)``, NaNs excluded."""
    finite = values[np.isfinite(values)]
    low, high = mean_interval(finite, rng=rng)
    mean, median = (float(finite.mean()), float(np.median(finite))) if len(finite) else (np.nan, np.nan)
    return {
        "n": len(finite),
        "missing": len(values) - len(finite),
        "mean": mean,
        "median": median,
        "ci_low": low,
        "ci_high": high,
    }


def group_records(group: pd.DataFrame, grouping: Grouping, level: int, *, controller: str, seed: int) -> list[dict]:
    """The rows of one controller's group ``level`` of ``grouping``: one per metric."""
    head = {
        "controller": controller,
        "parameter": grouping.parameter,
        "column": grouping.column,
        "kind": grouping.kind,
        "level": level,
        "label": grouping.labels[level],
        "value": grouping.values[level],
        "low": grouping.low[level],
        "high": grouping.high[level],
    }
    shared = outcome(group["verdict"])
    records = []
    for metric in METRICS:
        rng = stream(seed, controller, grouping.parameter, grouping.column, grouping.labels[level], metric)
        values = group[metric].to_numpy(dtype=float)
        records.append(head | {"metric": metric, "runs": len(group)} | statistics(values, rng=rng) | shared)
    return records


def summary_table(rows: pd.DataFrame, parameters: list[Parameter], *, seed: int) -> pd.DataFrame:
    """The summary of a sweep's ``rows`` (see the module docstring): controllers, groups, metrics as rows."""
    runs = final_rows(rows)
    groupings = groupings_of(runs, parameters)
    labels = runs["controller"].to_numpy()
    records = []
    for controller in controllers_of(runs):
        mine = labels == controller
        for grouping in groupings:
            for level in range(len(grouping.labels)):
                group = runs[mine & (grouping.group == level)]
                if len(group):
                    records += group_records(group, grouping, level, controller=controller, seed=seed)
    return pd.DataFrame.from_records(records, columns=list(COLUMNS))


def write_summary(folder: Path, table: pd.DataFrame) -> Path:
    """Write a :func:`summary_table` as ``folder/summary.csv`` (atomically); returns its path."""
    from robotctl.results import write_atomic

    return write_atomic(Path(folder) / SUMMARY_FILE, lambda p: table.to_csv(p, index=False))
