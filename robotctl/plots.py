"""Figures of a run (matplotlib, Agg, PNG), laid out like the first paper's Figures 3-8.

Per controller ``<label>``:

- ``errors_<label>.png``: position error q~ = q_ref - q_true (deg) of every joint, one row per joint;
  the left column is the whole run, the right column zooms on the first :data:`ZOOM_S` seconds;
- ``torques_<label>.png``: applied torque (Nm) of every joint, same layout, with the actuator limits;

for a comparison (more than one controller) ``compare_errors.png`` and ``compare_torques.png`` overlay
all controllers, and ``l2_index.png`` is a bar chart of the L2 index (eq. 19) per controller (mean
over set-points, with one dot per set-point, for multi-segment tasks; the paper's value as a
diamond when the run reproduces one of its experiments).

The full-length panels are decimated to a min/max envelope of :data:`ENVELOPE_BUCKETS` buckets per
line (every peak kept, so the picture is the same as with every sample); zoom panels draw every
sample. Figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas, never pyplot, so
no global state and no GUI backend is involved. Every figure is :data:`WIDTH_IN` x ``height`` inches
at :data:`DPI` (see :func:`figure_size_px`). ``convergence.png`` of a tuning run is
:func:`convergence_figure`.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from robotctl.tune.objectives import Reading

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


class JointFigure:
    """A figure with one row per joint and two columns, the whole run and the first :data:`ZOOM_S` s.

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
            wspace=0.12,
            hspace=0.56 / ROW_IN,
        )
        self.axes = self.fig.subplots(n, 2, squeeze=False, sharex="col", width_ratios=[2.2, 1])
        self.title = self.fig.suptitle("", y=1 - 0.12 / height, va="top")
        for ax in self.axes.flat:
            ax.grid(True, alpha=0.3)
            ax.axhline(0.0, color="0.4", lw=0.6)
        self.axes[-1, 0].set_xlabel("time (s)")
        self.axes[-1, 1].set_xlabel(f"time (s), first {ZOOM_S:g} s")
        self._artists: list = []

    def draw(
        self,
        series: Sequence[Series],
        *,
        title: str,
        unit: str,
        torque_limits: Sequence[float] | None = None,
    ) -> Figure:
        """Draw ``series`` (whole run decimated by :func:`envelope`, zoom exact) and return the figure."""
        for artist in self._artists:
            artist.remove()
        self._artists = []
        self.title.set_text(title)
        t_end = max((float(t[-1]) for t, *_ in series if len(t)), default=1.0) or 1.0
        lo = np.full((len(self.joint_names), 2), np.inf)
        hi = np.full((len(self.joint_names), 2), -np.inf)
        for t, y, color, label in series:
            if not len(t):
                continue
            k = int(np.searchsorted(t, ZOOM_S, side="right"))
            for j in range(len(self.joint_names)):
                full, zoom = self.axes[j]
                te, ye = envelope(t, y[:, j])
                self._artists += full.plot(te, ye, lw=0.8, color=color, label=label if j == 0 else None)
                self._artists += zoom.plot(t[:k], y[:k, j], lw=1.0, color=color)
                for c, values in enumerate((y[:, j], y[:k, j])):
                    finite = values[np.isfinite(values)]
                    if finite.size:
                        lo[j, c] = min(lo[j, c], finite.min())
                        hi[j, c] = max(hi[j, c], finite.max())
        for j, name in enumerate(self.joint_names):
            full, zoom = self.axes[j]
            full.set_ylabel(f"{name}\n{unit}")
            if torque_limits is not None:
                limit = float(torque_limits[j])
                for ax in (full, zoom):
                    for sign in (1, -1):
                        self._artists.append(ax.axhline(sign * limit, color="0.35", lw=0.9, ls="--"))
                lo[j] = np.minimum(lo[j], -limit)
                hi[j] = np.maximum(hi[j], limit)
            for c, ax in enumerate((full, zoom)):
                a, b = (lo[j, c], hi[j, c]) if np.isfinite(lo[j, c]) else (-1.0, 1.0)
                a, b = min(a, 0.0), max(b, 0.0)
                pad = 0.06 * (b - a) or 1.0
                ax.set_ylim(a - pad, b + pad)
        self.axes[0, 0].set_xlim(0, t_end)
        self.axes[0, 1].set_xlim(0, min(ZOOM_S, t_end))
        if sum(label is not None for *_, label in series) > 1:
            self._artists.append(self.axes[0, 0].legend(loc="upper right", fontsize="small"))
        return self.fig


def _columns(frame: pd.DataFrame, quantity: str, joint_names: Sequence[str]) -> np.ndarray:
    return frame[[f"{quantity}.{j}" for j in joint_names]].to_numpy()


_WHAT = {"error_deg": ("position errors q~(t)", "deg"), "tau_applied": ("applied torques", "Nm")}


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
    series = [(frame["time"].to_numpy(), _columns(frame, quantity, joint_names), color, None)]
    return canvas.draw(series, title=f"{label}: {what}", unit=unit, torque_limits=torque_limits)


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
    return canvas.draw(series, title=f"{' vs '.join(labels)}: {what}", unit=unit, torque_limits=torque_limits)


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


def save_png(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as a PNG at its own resolution (fast zlib level, see :data:`PNG_COMPRESSION`)."""
    fig.savefig(path, format="png", pil_kwargs={"compress_level": PNG_COMPRESSION})
    return path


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
    return written
