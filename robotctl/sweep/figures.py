"""Figures of a sweep, from its rows and :mod:`robotctl.sweep.summary` (PNG, :func:`robotctl.plots.save_png`).

- ``l2_box.png`` (:func:`box_figure`): the L2 index of every run per controller, as box plots
  (median, quartiles, whiskers at 1.5 IQR, outliers as dots); runs without an L2 (diverged) are
  counted in the tick label;
- ``vary_<key>.png`` per varied parameter (:func:`parameter_figure`): top, the L2 index against
  the parameter's value, mean (solid, dots) with its 95 % bootstrap band and median (dashed);
  bottom, the success rate (% settled) with its 95 % Wilson band; one line per controller, one
  column of panels per joint of a per-joint random parameter. A grid parameter is drawn at its
  listed values, a random one at the mean draw of each quintile bin; text and vector values at
  equal steps, labelled;
- ``heatmap_l2.png`` (:func:`heatmap_figure`), only when the sweep has exactly two grid parameters:
  the mean L2 index at each pair of their values (random parameters pooled), one panel per
  controller on one colour scale, each cell annotated when there are at most
  :data:`ANNOTATE_CELLS`.

Nothing hidden: lines that coincide (every controller at 100 % settled) are nested by width as in
:mod:`robotctl.plots` (:func:`robotctl.plots.layers`, :func:`robotctl.plots.line_style`), bands are
translucent and under the lines, legends sit outside the axes. Figures are built on
:class:`matplotlib.figure.Figure` (Agg canvas), never pyplot.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from robotctl.plots import DPI, controller_color, layers, line_style, safe_name, save_png
from robotctl.sweep.parameters import Parameter
from robotctl.sweep.summary import controllers_of, final_rows, grid_grouping, summary_table, unit_of

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

BOX_FILE = "l2_box.png"
HEATMAP_FILE = "heatmap_l2.png"

ANNOTATE_CELLS = 64
"""A heat map with at most this many cells per panel has each cell's value written in it."""

BAND_ALPHA = 0.18
"""Opacity of a confidence band."""

PANEL_IN = (4.6, 2.6)
"""Width and height of one panel of a parameter figure, inches."""

MIN_WIDTH_IN = 7.0
"""Least width of a parameter figure (room for its title and legend), inches."""

HEAT_PANEL_IN = 3.8
"""Width of one panel of the heat map, inches."""

L2_LABEL = "L2 index (deg)"
SUCCESS_LABEL = "settled (%)"


def parameter_file(parameter: Parameter) -> str:
    """The file name of a parameter's figure."""
    return f"vary_{safe_name(parameter.key)}.png"


def axis_label(parameter: Parameter, column: str) -> str:
    """``column (unit)``, or the column alone when the unit is unknown."""
    unit = unit_of(parameter)
    return f"{column} ({unit})" if unit else column


def box_figure(runs: pd.DataFrame) -> Figure:
    """Box plots of the L2 index of ``runs`` (one per sample and controller), one box per controller."""
    from matplotlib.figure import Figure

    labels = controllers_of(runs)
    fig = Figure(figsize=(max(4.0, 1.6 * len(labels) + 1.5), 4.5), dpi=DPI, layout="constrained")
    ax = fig.subplots()
    data, ticks = [], []
    for label in labels:
        values = runs.loc[runs["controller"] == label, "l2_deg"].to_numpy(dtype=float)
        finite = values[np.isfinite(values)]
        data.append(finite)
        missing = len(values) - len(finite)
        ticks.append(f"{label}\nn = {len(finite)}" + (f", {missing} without L2" if missing else ""))
    boxes = ax.boxplot(data, tick_labels=ticks, patch_artist=True, medianprops={"color": "k"})
    for i, box in enumerate(boxes["boxes"]):
        box.set_facecolor(controller_color(i))
    ax.set_ylabel(L2_LABEL)
    ax.set_title(f"L2 index over all {runs['sample'].nunique()} samples (smaller is better)")
    ax.grid(True, axis="y", alpha=0.3)
    return fig


def _positions(table: pd.DataFrame) -> tuple[np.ndarray, list[str] | None]:
    """The x of each level of one controller's rows ``table``: its value, or its level (with the labels as ticks)
    when some value is not a number."""
    values = table["value"].to_numpy(dtype=float)
    if np.isfinite(values).all():
        return values, None
    return table["level"].to_numpy(dtype=float), list(table["label"])


def _lines(ax: Axes, xs: Sequence[np.ndarray], ys: Sequence[np.ndarray], *, ls: str, marker: str | None) -> None:
    """One line per controller on ``ax``, nested by width (:func:`robotctl.plots.line_style`)."""
    order = layers([y[:, None] for y in ys])
    for i, (x, y, layer) in enumerate(zip(xs, ys, order, strict=True)):
        style = line_style(layer, len(ys), 0)
        ax.plot(x, y, ls=ls, marker=marker, ms=2.0 + 1.5 * style["lw"], color=controller_color(i), **style)


def _bands(ax: Axes, xs: Sequence[np.ndarray], bands: Sequence[tuple[np.ndarray, np.ndarray]]) -> None:
    """One translucent band per controller on ``ax``, under every line."""
    for i, (x, (low, high)) in enumerate(zip(xs, bands, strict=True)):
        ax.fill_between(x, low, high, color=controller_color(i), alpha=BAND_ALPHA, lw=0, zorder=1)


def _column_panels(l2_ax: Axes, success_ax: Axes, tables: Sequence[pd.DataFrame]) -> None:
    """Draw one column of a parameter figure from each controller's ``l2_deg`` rows ``tables`` (sorted by level)."""
    xs, ticks = zip(*(_positions(t) for t in tables), strict=True)

    def col(name: str, scale: float = 1.0) -> list[np.ndarray]:
        return [t[name].to_numpy(dtype=float) * scale for t in tables]

    _bands(l2_ax, xs, list(zip(col("ci_low"), col("ci_high"), strict=True)))
    _lines(l2_ax, xs, col("mean"), ls="-", marker="o")
    _lines(l2_ax, xs, col("median"), ls="--", marker=None)
    _bands(success_ax, xs, list(zip(col("success_ci_low", 100), col("success_ci_high", 100), strict=True)))
    _lines(success_ax, xs, col("success_rate", 100), ls="-", marker="o")
    success_ax.set_ylim(-4, 104)
    if ticks[0] is not None:
        success_ax.set_xticks(xs[0], ticks[0], rotation=30, ha="right")
    for ax in (l2_ax, success_ax):
        ax.grid(True, alpha=0.3)


def _legend(fig: Figure, labels: Sequence[str], extra: Sequence[tuple[str, str]]) -> None:
    """A figure legend below the axes: one entry per controller, then ``(label, line style)`` keys in grey."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=controller_color(i), lw=2) for i in range(len(labels))]
    handles += [Line2D([], [], color="0.3", ls=ls, lw=1.2) for _, ls in extra]
    texts = [*labels, *(text for text, _ in extra)]
    fig.legend(handles, texts, loc="outside lower center", ncols=min(len(texts), 6), fontsize="small", frameon=False)


def parameter_figure(summary: pd.DataFrame, parameter: Parameter, *, controllers: Sequence[str]) -> Figure:
    """L2 index and success rate against one parameter: 2 rows of panels, one column per summary ``column``."""
    from matplotlib.figure import Figure

    mine = summary[(summary["parameter"] == parameter.key) & (summary["metric"] == "l2_deg")]
    columns = parameter.summary_columns
    width, height = PANEL_IN
    fig = Figure(figsize=(max(MIN_WIDTH_IN, width * len(columns)), 2 * height + 1.0), dpi=DPI, layout="constrained")
    axes = fig.subplots(2, len(columns), squeeze=False, sharex="col", sharey="row")
    for c, column in enumerate(columns):
        here = mine[mine["column"] == column]
        tables = [here[here["controller"] == label].sort_values("level") for label in controllers]
        _column_panels(axes[0, c], axes[1, c], tables)
        axes[1, c].set_xlabel(axis_label(parameter, column))
        if len(columns) > 1:
            axes[0, c].set_title(column.removeprefix(f"{parameter.key}."))
    axes[0, 0].set_ylabel(L2_LABEL)
    axes[1, 0].set_ylabel(SUCCESS_LABEL)
    how = "at each listed value, the other parameters pooled" if parameter.grid else "per quintile of the draws"
    fig.suptitle(f"{parameter.key}: L2 index and success rate {how}", fontsize="medium")
    _legend(fig, controllers, [("mean, 95 % CI band", "-"), ("median", "--")])
    return fig


def mean_l2_grid(runs: pd.DataFrame, first: Parameter, second: Parameter, controller: str) -> np.ndarray:
    """Mean finite L2 index (deg) of ``controller``'s runs at each pair of values, ``(k_first, k_second)``;
    NaN where no run has an L2."""
    a, b = grid_grouping(runs, first), grid_grouping(runs, second)
    frame = pd.DataFrame({"a": a.group, "b": b.group, "l2": runs["l2_deg"].to_numpy(dtype=float)})
    frame = frame[runs["controller"].to_numpy() == controller]
    table = frame.groupby(["a", "b"])["l2"].mean().unstack("b")
    return table.reindex(index=range(len(a.labels)), columns=range(len(b.labels))).to_numpy(dtype=float)


def heatmap_figure(runs: pd.DataFrame, first: Parameter, second: Parameter) -> Figure:
    """Mean L2 index per pair of values of two grid parameters (``first`` on y), one panel per controller."""
    from matplotlib import colormaps
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    labels = controllers_of(runs)
    grids = [mean_l2_grid(runs, first, second, label) for label in labels]
    finite = np.concatenate([g[np.isfinite(g)] for g in grids])
    norm = Normalize(*(finite.min(), finite.max()) if finite.size else (0.0, 1.0))
    cmap = colormaps["viridis"].with_extremes(bad="0.85")
    y_labels, x_labels = grid_grouping(runs, first).labels, grid_grouping(runs, second).labels
    fig = Figure(figsize=(HEAT_PANEL_IN * len(labels) + 1.2, 4.2), dpi=DPI, layout="constrained")
    axes = fig.subplots(1, len(labels), squeeze=False, sharey=True)[0]
    for ax, label, grid in zip(axes, labels, grids, strict=True):
        image = ax.imshow(grid, origin="lower", aspect="auto", cmap=cmap, norm=norm)
        ax.set_xticks(range(len(x_labels)), x_labels, rotation=90 if len(x_labels) > 8 else 0)
        ax.set_yticks(range(len(y_labels)), y_labels)
        ax.set_title(label)
        ax.set_xlabel(axis_label(second, second.key))
        if grid.size <= ANNOTATE_CELLS:
            _annotate(ax, grid, norm)
    axes[0].set_ylabel(axis_label(first, first.key))
    fig.colorbar(image, ax=list(axes), label=f"mean {L2_LABEL}")
    fig.suptitle(
        f"Mean L2 index per ({first.key}, {second.key}), the random parameters pooled; grey: no run with an L2",
        fontsize="medium",
    )
    return fig


def _annotate(ax: Axes, grid: np.ndarray, norm: Normalize) -> None:
    """Write each cell's value, dark on the light end of the colour map and light on the dark end."""
    for (i, j), value in np.ndenumerate(grid):
        text = "–" if np.isnan(value) else f"{value:.3g}"
        color = "k" if np.isnan(value) or norm(value) > 0.5 else "w"
        ax.text(j, i, text, ha="center", va="center", fontsize="x-small", color=color)


def write_figures(folder: Path, rows: pd.DataFrame, parameters: list[Parameter], *, seed: int) -> list[Path]:
    """Write the sweep's figures into ``folder``; returns their paths (box plots, one per parameter, heat map)."""
    folder = Path(folder)
    runs = final_rows(rows)
    summary = summary_table(rows, parameters, seed=seed)
    controllers = controllers_of(runs)
    written = [save_png(box_figure(runs), folder / BOX_FILE)]
    for p in parameters:
        written.append(save_png(parameter_figure(summary, p, controllers=controllers), folder / parameter_file(p)))
    grid = [p for p in parameters if p.grid]
    if len(grid) == 2:
        written.append(save_png(heatmap_figure(runs, *grid), folder / HEATMAP_FILE))
    return written
