"""Figures of a run (matplotlib, Agg, PNG), laid out like the first paper's Figures 3-8.

Per controller ``<label>``:

- ``errors_<label>.png``: position error q~ = q_ref - q_true (deg) of every joint, one row per joint;
  the left column is the whole run, the middle one zooms on the first :data:`ZOOM_S` seconds, the
  right one on the first :data:`TRANSIENT_S` seconds (the first 20 ticks, one by one);
- ``torques_<label>.png``: applied torque (Nm) of every joint, same layout, with the actuator limits;
  the zooms draw it as steps, since each value is held until the next tick (zero-order hold);

for a comparison (more than one controller) ``compare_errors.png`` and ``compare_torques.png`` overlay
all controllers, and ``l2_index.png`` is a bar chart of the L2 index (eq. 19) per controller (mean
over set-points, with one dot per set-point, for multi-segment tasks; the paper's value as a
diamond when the run reproduces one of its experiments); a ``cartesian`` task adds ``task_space.png``,
the end effector's x, y, z against time beside its reference and its distance from it
(:func:`task_space_figure`).

**Nothing hidden in an overlay.** Traces share axes (one panel per controller would repeat the
per-controller figures and make comparing a matter of reading tick labels), and two rules keep
every one of them visible. (1) Draw order by :func:`ink`: the trace that covers most of a panel
goes to the bottom, so a chattering one (atanh's base torque swings between +37 and -60 Nm every
tick for the first 0.33 s of ``configs/compare_setpoint.yaml``, a solid band at full length) cannot
cover the smooth ones, which are drawn over it. (2) Nested widths (:func:`line_style`): each trace
is :data:`NEST_LW` points wider than the one above it, so traces that coincide (every law ends at
the same gravity torque) show as stripes of every colour instead of the last one drawn. Alpha is
not used: mixed colours would no longer say which controller is which. The torque limits are
dashed lines under every trace (:data:`LIMIT_ZORDER`), so a trace held at its limit is drawn on
top of the line; they are in the legend, with each joint's value on its axis label. The legend
sits in the header, where it covers no data.

The full-length panels are decimated to a min/max envelope of :data:`ENVELOPE_BUCKETS` buckets per
line (every peak kept, so the picture is the same as with every sample); zoom panels draw every
sample. Figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas, never pyplot, so
no global state and no GUI backend is involved. Every figure is :data:`WIDTH_IN` x ``height`` inches
at :data:`DPI` (see :func:`figure_size_px`). ``convergence.png`` of a tuning run is
:func:`convergence_figure`, that of an optimiser study :func:`study_convergence_figure`.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np
import pandas as pd

if TYPE_CHECKING:
    from matplotlib.figure import Figure


class Reading(Protocol):
    """How a convergence figure reads an objective's values (:data:`robotctl.tune.objectives.READINGS` are ones)."""

    name: str
    unit: str

    def of(self, values: np.ndarray) -> np.ndarray:
        """The values as read (same shape)."""


PALETTE = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
)
"""Controller colours, in spec order (matplotlib's tab10); the rerun recording uses the same."""

ZOOM_S = 1.5
"""Length of the zoomed (exact) view at the start of the run, s."""

TRANSIENT_S = 0.05
"""Length of the second zoom, on the first ticks (20 at 2.5 ms), s."""

WINDOWS_S = (None, ZOOM_S, TRANSIENT_S)
"""The columns of a per-joint figure: the whole run (None), then the exact windows from t = 0, s."""

WIDTH_RATIOS = (2.0, 1.0, 0.75)
"""Relative widths of the columns of :data:`WINDOWS_S`."""

BASE_LW = (0.8, 1.0, 1.0)
"""Width of the top line in each column of :data:`WINDOWS_S`, points."""

NEST_LW = 1.2
"""Extra width of each line below the top one, points (see :func:`line_style`)."""

LIMIT_ZORDER = 1.5
"""Z-order of the torque-limit lines: under every trace (z-order >= 2), above the grid."""

LIMIT_STYLE = {"color": "0.35", "lw": 0.8, "ls": (0, (4, 3)), "zorder": LIMIT_ZORDER}
"""How the +-limit lines are drawn."""

ENVELOPE_BUCKETS = 1500
"""Buckets of the min/max envelope of a full-length line (two points each)."""

DPI = 100
WIDTH_IN = 12.0
ROW_IN = 2.2
HEADER_IN = 0.8
BAR_SIZE_IN = (7.0, 4.5)
CONVERGENCE_SIZE_IN = (6.4, 5.0)
PNG_COMPRESSION = 3  # zlib level: 3 writes about twice as fast as the default 6, files ~10 % larger


def controller_color(i: int) -> str:
    """Hex colour of the ``i``-th controller."""
    return PALETTE[i % len(PALETTE)]


def controller_rgb(i: int) -> tuple[int, int, int]:
    """The ``i``-th controller's colour as 0-255 RGB."""
    h = controller_color(i).lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)


def figure_size_px(n_joints: int) -> tuple[int, int]:
    """Pixel size (width, height) of a per-joint figure with ``n_joints`` rows."""
    return round(WIDTH_IN * DPI), round((HEADER_IN + ROW_IN * n_joints) * DPI)


def safe_name(label: str) -> str:
    """A controller label as a file-name part."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", label).strip("_") or "controller"


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = ENVELOPE_BUCKETS) -> tuple[np.ndarray, np.ndarray]:
    """Decimate a line to the min and max of each of ``buckets`` equal runs of samples, in time order.

    The first and last samples are always kept; lines with at most ``2 * buckets`` samples are
    returned unchanged. NaNs are ignored (a run of NaNs only keeps one of them).
    """
    n = len(t)
    if n <= 2 * buckets:
        return t, y
    size = -(-n // buckets)
    rows = -(-n // size)
    padded = np.full(rows * size, np.nan)
    padded[:n] = y
    padded = padded.reshape(rows, size)
    nan = np.isnan(padded)
    lo = np.where(nan, np.inf, padded).argmin(axis=1)
    hi = np.where(nan, -np.inf, padded).argmax(axis=1)
    start = np.arange(rows) * size
    idx = np.concatenate([[0, n - 1], start + lo, start + hi])
    idx = np.unique(np.minimum(idx, n - 1))
    return t[idx], y[idx]


Series = tuple[np.ndarray, np.ndarray, str, str | None]
"""One line set of a per-joint figure: time ``(K,)``, values ``(K, n)``, colour, legend label."""


def ink(values: Sequence[np.ndarray]) -> np.ndarray:
    """How much of a panel each line set covers, ``(len(values),)``, dimensionless.

    Per line set ``(K, n)``: its total variation on each joint divided by that joint's span over all
    line sets, summed over the joints. A trace that crosses the panel at every tick (atanh's
    chattering) scores one per crossing (tens to hundreds), a monotone decay one. NaNs are ignored.
    """
    finite = [np.where(np.isfinite(y), y, np.nan) for y in values]
    tv = np.array([np.nansum(np.abs(np.diff(y, axis=0)), axis=0) for y in finite])  # (S, n)
    hi = np.fmax.reduce([np.fmax.reduce(y, axis=0) for y in finite])
    lo = np.fmin.reduce([np.fmin.reduce(y, axis=0) for y in finite])
    span = hi - lo
    return (tv / np.where(span > 0, span, 1.0)).sum(axis=1)


def layers(values: Sequence[np.ndarray]) -> list[int]:
    """Each line set's layer, 0 at the bottom: the most :func:`ink` lowest, ties in the given order."""
    score = ink(values)
    order = sorted(range(len(values)), key=lambda i: -score[i])
    return [order.index(i) for i in range(len(values))]


def line_style(layer: int, count: int, column: int) -> dict[str, float]:
    """Width (points) and z-order of the line in ``layer`` of ``count`` in ``column`` (0 = whole run).

    The top layer has the column's base width (:data:`BASE_LW`); each layer below it is
    :data:`NEST_LW` wider, so coincident traces show as nested stripes. Z-orders lie in [2, 3):
    above the limit lines (:data:`LIMIT_ZORDER`), below the legend.
    """
    return {"lw": BASE_LW[column] + NEST_LW * (count - 1 - layer), "zorder": 2.0 + layer / count}


def _span(lo: float, hi: float, *, zero: bool) -> tuple[float, float]:
    """Y limits for data in [lo, hi] (inf if none), 6 % margins; zero included if ``zero``."""
    a, b = (lo, hi) if np.isfinite(lo) else (-1.0, 1.0)
    if zero:
        a, b = min(a, 0.0), max(b, 0.0)
    pad = 0.06 * (b - a) or 1.0
    return a - pad, b + pad


class JointFigure:
    """A figure with one row per joint and one column per window of :data:`WINDOWS_S`.

    Building axes and their ticks is most of matplotlib's cost, so :func:`write_figures` builds one
    and redraws it for every figure of the run (:meth:`draw` replaces the lines, limits and titles).
    """

    def __init__(self, joint_names: Sequence[str]) -> None:
        from matplotlib.figure import Figure

        self.joint_names = list(joint_names)
        n = len(self.joint_names)
        height = HEADER_IN + ROW_IN * n
        self.fig = Figure(figsize=(WIDTH_IN, height), dpi=DPI)
        # a fixed layout (inches from the edges) instead of a layout engine: as good here, and far faster
        self.fig.subplots_adjust(
            left=0.9 / WIDTH_IN,
            right=1 - 0.2 / WIDTH_IN,
            bottom=0.55 / height,
            top=1 - 0.45 / height,
            wspace=0.16,
            hspace=0.56 / ROW_IN,
        )
        self.axes = self.fig.subplots(n, len(WINDOWS_S), squeeze=False, sharex="col", width_ratios=WIDTH_RATIOS)
        self.title = self.fig.text(0.9 / WIDTH_IN, 1 - 0.12 / height, "", va="top", fontsize="large")
        for ax in self.axes.flat:
            ax.grid(True, alpha=0.3)
            ax.axhline(0.0, color="0.4", lw=0.6, zorder=1.4)
        for ax, window in zip(self.axes[-1], WINDOWS_S, strict=True):
            ax.set_xlabel("time (s)" if window is None else f"time (s), first {_duration(window)}")
        self._artists: list = []

    def draw(
        self,
        series: Sequence[Series],
        *,
        title: str,
        unit: str,
        torque_limits: Sequence[float] | None = None,
        held: bool = False,
    ) -> Figure:
        """Draw ``series`` (whole run decimated by :func:`envelope`, windows exact) and return the figure.

        ``held``: the values are held until the next sample (applied torques), drawn as steps in the
        exact windows. ``torque_limits`` (Nm, per joint) draws +-limit lines under the traces.
        """
        for artist in self._artists:
            artist.remove()
        self._artists = []
        self.title.set_text(title)
        series = [s for s in series if len(s[0])]
        t_end = max((float(t[-1]) for t, *_ in series), default=1.0) or 1.0
        lo = np.full(self.axes.shape, np.inf)
        hi = np.full(self.axes.shape, -np.inf)
        for (t, y, color, label), layer in zip(series, layers([s[1] for s in series]), strict=True):
            ends = [len(t) if w is None else int(np.searchsorted(t, w, side="right")) for w in WINDOWS_S]
            for j in range(len(self.joint_names)):
                for c, (ax, k) in enumerate(zip(self.axes[j], ends, strict=True)):
                    te, ye = envelope(t, y[:, j]) if c == 0 else (t[:k], y[:k, j])
                    style = line_style(layer, len(series), c)
                    step = "steps-post" if held and c > 0 else "default"
                    self._artists += ax.plot(te, ye, color=color, drawstyle=step, label=label, **style)
                    finite = ye[np.isfinite(ye)]
                    if finite.size:
                        lo[j, c], hi[j, c] = min(lo[j, c], finite.min()), max(hi[j, c], finite.max())
        for j, name in enumerate(self.joint_names):
            limit = None if torque_limits is None else float(torque_limits[j])
            self.axes[j, 0].set_ylabel(f"{name}\n{unit}" + ("" if limit is None else f", limit ±{limit:g}"))
            if limit is not None:
                self._draw_limit(j, limit)
                lo[j], hi[j] = np.minimum(lo[j], -limit), np.maximum(hi[j], limit)
            for c, ax in enumerate(self.axes[j]):
                ax.set_ylim(*_span(lo[j, c], hi[j, c], zero=WINDOWS_S[c] != TRANSIENT_S))
        for ax, window in zip(self.axes[0], WINDOWS_S, strict=True):
            ax.set_xlim(0, t_end if window is None else min(window, t_end))
        self._legend()
        return self.fig

    def _draw_limit(self, j: int, limit: float) -> None:
        """The +-``limit`` lines of joint ``j`` in every column, under the traces; the first one labelled."""
        for c, ax in enumerate(self.axes[j]):
            for sign in (1, -1):
                label = "torque limit" if (j, c, sign) == (0, 0, 1) else None
                self._artists.append(ax.axhline(sign * limit, label=label, **LIMIT_STYLE))

    def _legend(self) -> None:
        """One legend in the header, right-aligned (it never covers data): the labelled lines of row 0."""
        handles, labels = self.axes[0, 0].get_legend_handles_labels()
        if len(handles) > 1:
            top = 1 - 0.08 / self.fig.get_figheight()
            legend = self.fig.legend(
                handles, labels, loc="upper right", bbox_to_anchor=(1 - 0.2 / WIDTH_IN, top),
                ncols=len(handles), fontsize="small", frameon=False,
            )  # fmt: skip
            self._artists.append(legend)


def _duration(seconds: float) -> str:
    """``0.05`` -> ``"50 ms"``, ``1.5`` -> ``"1.5 s"``."""
    return f"{seconds * 1000:g} ms" if seconds < 0.1 else f"{seconds:g} s"


def _columns(frame: pd.DataFrame, quantity: str, joint_names: Sequence[str]) -> np.ndarray:
    return frame[[f"{quantity}.{j}" for j in joint_names]].to_numpy()


_WHAT = {"error_deg": ("position errors q~(t)", "deg"), "tau_applied": ("applied torques", "Nm")}
_HELD = {"tau_applied"}  # held by the zero-order hold until the next sample


def controller_figure(
    frame: pd.DataFrame,
    quantity: str,
    *,
    label: str,
    joint_names: Sequence[str],
    color: str = PALETTE[0],
    torque_limits: Sequence[float] | None = None,
    canvas: JointFigure | None = None,
) -> Figure:
    """One controller's ``error_deg`` or ``tau_applied`` per joint: whole run and the zoom."""
    what, unit = _WHAT[quantity]
    canvas = canvas or JointFigure(joint_names)
    series = [(frame["time"].to_numpy(), _columns(frame, quantity, joint_names), color, label)]
    return canvas.draw(series, title=f"{label}: {what}", unit=unit, torque_limits=torque_limits, held=quantity in _HELD)


def overlay_figure(
    timeseries: pd.DataFrame,
    quantity: str,
    *,
    labels: Sequence[str],
    joint_names: Sequence[str],
    torque_limits: Sequence[float] | None = None,
    canvas: JointFigure | None = None,
) -> Figure:
    """Every controller's ``error_deg`` or ``tau_applied`` per joint on shared axes."""
    what, unit = _WHAT[quantity]
    canvas = canvas or JointFigure(joint_names)
    series = []
    for i, label in enumerate(labels):
        frame = timeseries[timeseries["controller"] == label]
        series.append((frame["time"].to_numpy(), _columns(frame, quantity, joint_names), controller_color(i), label))
    title = f"{' vs '.join(labels)}: {what}"
    return canvas.draw(series, title=title, unit=unit, torque_limits=torque_limits, held=quantity in _HELD)


def l2_figure(metrics: pd.DataFrame, *, reference: dict[str, float] | None = None) -> Figure:
    """Bar chart of the L2 index per controller (mean over set-points with one dot per set-point)."""
    from matplotlib.figure import Figure

    labels = list(dict.fromkeys(metrics["controller"]))
    multi = (metrics["segment"] == "mean").any()
    fig = Figure(figsize=BAR_SIZE_IN, dpi=DPI, layout="constrained")
    ax = fig.subplots()
    x = np.arange(len(labels))
    values = []
    for i, label in enumerate(labels):
        rows = metrics[metrics["controller"] == label]
        if multi:
            seg = rows[rows["segment"] != "mean"]["l2_deg"].to_numpy(dtype=float)
            value = float(rows[rows["segment"] == "mean"]["l2_deg"].iloc[0])
            jitter = np.linspace(-0.18, 0.18, len(seg)) if len(seg) > 1 else np.zeros(len(seg))
            ax.plot(
                i + jitter, seg, "o", ms=3, color="0.2", alpha=0.6, zorder=3, label="per set-point" if i == 0 else None
            )
        else:
            value = float(rows["l2_deg"].iloc[0])
        values.append(value)
        ax.bar(i, value, color=controller_color(i), width=0.6, zorder=1)
    if reference:
        ref = [(i, reference[lab]) for i, lab in enumerate(labels) if lab in reference]
        if ref:
            xi, yi = zip(*ref, strict=True)
            ax.plot(xi, yi, "D", ms=8, mfc="none", mec="k", mew=1.5, ls="none", zorder=4, label="paper")
    ax.set_xticks(x, [f"{label}\n{value:.4g} deg" for label, value in zip(labels, values, strict=True)])
    ax.set_ylabel("L2 index (deg)" + (", mean over set-points" if multi else ""))
    ax.set_title("L2 index, eq. 19 (smaller is better)")
    ax.grid(True, axis="y", alpha=0.3)
    if multi or reference:
        ax.legend(fontsize="small")
    top = max([v for v in values if np.isfinite(v)] + [r for r in (reference or {}).values()] + [1e-9])
    ax.set_ylim(0, top * 1.18)
    return fig


def lyapunov_figure(timeseries: pd.DataFrame, *, labels: Sequence[str]) -> Figure | None:
    """The Lyapunov function V (J, log scale) of every controller that has one, over time; None if none has."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=BAR_SIZE_IN, dpi=DPI, layout="constrained")
    ax = fig.subplots()
    drawn = 0
    for i, label in enumerate(labels):
        frame = timeseries[timeseries["controller"] == label]
        v = frame["lyapunov"].to_numpy(dtype=float)
        if not np.isfinite(v).any():
            continue
        ax.plot(frame["time"].to_numpy(), np.where(v > 0, v, np.nan), color=controller_color(i), label=label, lw=1.2)
        drawn += 1
    if not drawn:
        return None
    ax.set_yscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("V (J)")
    ax.set_title("Lyapunov function V = 1/2 qdot' M(q) qdot + sum Kp F(q~)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    return fig


def convergence_figure(history: pd.DataFrame, *, reading: Reading, title: str) -> Figure:
    """A tuning run's ``history.csv`` per iteration: the best so far in the objective's units, feasible share.

    Top: ``reading`` of the best candidate's objective (``best_objective``; for ``l2`` the L2 index
    in deg), not its penalised fitness; hollow markers while that best still saturates (no feasible
    candidate yet). Log scale when it spans more than a decade. Bottom: the percentage of the
    iteration's candidates that are feasible (``feasible_fraction``: not saturating, not diverged).
    """
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    fig = Figure(figsize=CONVERGENCE_SIZE_IN, dpi=120)  # fixed margins: one draw (a layout engine draws twice)
    fig.subplots_adjust(left=0.14, right=0.97, bottom=0.1, top=0.93, hspace=0.12)
    best_ax, share_ax = fig.subplots(2, 1, sharex=True, height_ratios=[2, 1])
    it = history["iteration"].to_numpy()
    best = reading.of(history["best_objective"].to_numpy(dtype=float))
    ok = history["best_feasible"].to_numpy(dtype=bool)
    color = controller_color(0)
    best_ax.plot(it, best, "-", color=color, lw=1.2)
    best_ax.plot(it[ok], best[ok], "o", color=color, ms=4, label="best, feasible")
    if not ok.all():
        best_ax.plot(it[~ok], best[~ok], "o", mfc="none", mec=color, ms=4, label="best, saturating (penalised)")
    finite = best[np.isfinite(best)]
    if finite.size and finite.min() > 0 and finite.max() > 10 * finite.min():
        best_ax.set_yscale("log")
    best_ax.set_ylabel(f"best {reading.name} ({reading.unit})")
    best_ax.set_title(title)
    best_ax.legend(fontsize="small")
    share_ax.bar(it, 100 * history["feasible_fraction"].to_numpy(dtype=float), width=0.7, color="0.55")
    share_ax.set_ylim(0, 100)
    share_ax.set_ylabel("feasible (%)")
    share_ax.set_xlabel("iteration (feasible: no clipped torque, not diverged)")
    share_ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    for ax in (best_ax, share_ax):
        ax.grid(True, alpha=0.3)
    return fig


def study_convergence_figure(convergence: pd.DataFrame, *, reading: Reading, title: str) -> Figure:
    """An optimiser study's ``convergence.csv``: per method the median best fitness over its runs, quartile band.

    Top: against the rollouts spent (the budget every method shares), the median (line and
    markers; nested widths as in the overlays, the first method widest, so coinciding medians stay
    visible) and the 25-75 % band over the runs of the best fitness so far, read in the
    objective's units (``reading``: for ``l2`` the L2 index in deg; a best that still saturates
    reads as its penalised fitness, far above the feasible ones); log scale when it spans more
    than a decade. Bottom: the percentage of each method's runs whose best is feasible.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=CONVERGENCE_SIZE_IN, dpi=120)  # fixed margins: one draw (a layout engine draws twice)
    fig.subplots_adjust(left=0.14, right=0.97, bottom=0.1, top=0.9, hspace=0.12)  # room for a two-line title
    best_ax, share_ax = fig.subplots(2, 1, sharex=True, height_ratios=[2, 1])
    values = []
    groups = list(convergence.groupby("method", sort=False))
    for i, (method, frame) in enumerate(groups):
        color = controller_color(i)
        style = line_style(i, len(groups), 1)  # nested widths: methods that coincide (ga, gso) show as stripes
        x = frame["rollouts"].to_numpy(dtype=float)
        lo, mid, hi = (frame[c].to_numpy(dtype=float) for c in ("q25", "median", "q75"))
        runs = int(frame["runs"].iloc[0])
        best_ax.fill_between(x, lo, hi, color=color, alpha=0.15, lw=0)
        best_ax.plot(x, mid, "-o", color=color, ms=3, label=f"{method} (median of {runs}, 25-75 %)", **style)
        share_ax.plot(x, 100 * frame["feasible_share"].to_numpy(dtype=float), "-", color=color, **style)
        values.append(np.concatenate([lo, mid, hi]))
    finite = np.concatenate(values) if values else np.empty(0)
    finite = finite[np.isfinite(finite)]
    if finite.size and finite.min() > 0 and finite.max() > 10 * finite.min():
        best_ax.set_yscale("log")
    best_ax.set_ylabel(f"best {reading.name} ({reading.unit})")
    best_ax.set_title(title, fontsize="medium")
    best_ax.legend(fontsize="small")
    share_ax.set_ylim(-2, 102)
    share_ax.set_ylabel("best feasible (% of runs)")
    share_ax.set_xlabel("rollouts (feasible: no clipped torque, not diverged)")
    for ax in (best_ax, share_ax):
        ax.grid(True, alpha=0.3)
    return fig


def task_space_figure(timeseries: pd.DataFrame, *, labels: Sequence[str]) -> Figure | None:
    """The end effector's x, y, z against time (the reference dashed, every controller over it) and its distance from
    the reference (mm), one panel each; None without the task-space columns (not a ``cartesian`` task)."""
    from matplotlib.figure import Figure

    if "x_ref.x" not in timeseries:
        return None
    fig = Figure(figsize=(WIDTH_IN, 8.0), dpi=DPI, layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    first = timeseries[timeseries["controller"] == labels[0]]
    t_ref = first["time"].to_numpy()
    for ax, axis in zip(axes[:3], ("x", "y", "z"), strict=True):
        for i, label in enumerate(labels):
            frame = timeseries[timeseries["controller"] == label]
            ax.plot(frame["time"], frame[f"x.{axis}"], color=controller_color(i), lw=1.2, label=label)
        ax.plot(t_ref, first[f"x_ref.{axis}"], "k--", lw=1.0, label="reference")
        ax.set_ylabel(f"{axis} (m)")
        ax.grid(True, alpha=0.3)
    for i, label in enumerate(labels):
        frame = timeseries[timeseries["controller"] == label]
        axes[3].plot(frame["time"], 1e3 * frame["position_error_m"], color=controller_color(i), lw=1.2, label=label)
    axes[3].set_ylabel("||x_ref - x|| (mm)")
    axes[3].set_xlabel("time (s)")
    axes[3].grid(True, alpha=0.3)
    axes[0].legend(fontsize="small", ncols=len(labels) + 1, loc="lower left", bbox_to_anchor=(0, 1.02))
    fig.suptitle("end effector: position against time, and its distance from the reference")
    return fig


def save_png(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as a PNG at its own resolution (fast zlib level, see :data:`PNG_COMPRESSION`), atomically."""
    from robotctl.results import write_atomic

    return write_atomic(path, lambda p: fig.savefig(p, format="png", pil_kwargs={"compress_level": PNG_COMPRESSION}))


def write_figures(
    run_dir: str | Path,
    *,
    timeseries: pd.DataFrame,
    metrics: pd.DataFrame,
    joint_names: Sequence[str],
    torque_limits: Sequence[float],
    reference_l2: dict[str, float] | None = None,
) -> list[Path]:
    """Write every figure of the run into ``run_dir``; returns their paths in report order."""
    run_dir = Path(run_dir)
    labels = list(dict.fromkeys(metrics["controller"]))
    written: list[Path] = []
    canvas = JointFigure(joint_names)

    def save(fig: Figure, name: str) -> None:
        written.append(save_png(fig, run_dir / name))

    if len(labels) > 1:
        save(
            overlay_figure(timeseries, "error_deg", labels=labels, joint_names=joint_names, canvas=canvas),
            "compare_errors.png",
        )
        save(
            overlay_figure(
                timeseries,
                "tau_applied",
                labels=labels,
                joint_names=joint_names,
                torque_limits=torque_limits,
                canvas=canvas,
            ),
            "compare_torques.png",
        )
    for i, label in enumerate(labels):
        frame = timeseries[timeseries["controller"] == label]
        if frame.empty:
            continue
        color = controller_color(i)
        name = safe_name(label)
        save(
            controller_figure(frame, "error_deg", label=label, joint_names=joint_names, color=color, canvas=canvas),
            f"errors_{name}.png",
        )
        save(
            controller_figure(
                frame,
                "tau_applied",
                label=label,
                joint_names=joint_names,
                color=color,
                torque_limits=torque_limits,
                canvas=canvas,
            ),
            f"torques_{name}.png",
        )
    save(l2_figure(metrics, reference=reference_l2), "l2_index.png")
    lyapunov = lyapunov_figure(timeseries, labels=labels) if "lyapunov" in timeseries else None
    if lyapunov is not None:
        save(lyapunov, "lyapunov.png")
    task_space = task_space_figure(timeseries, labels=labels)
    if task_space is not None:
        save(task_space, "task_space.png")
    return written
