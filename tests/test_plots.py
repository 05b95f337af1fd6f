"""Figures: written as non-empty PNGs of the stated pixel size; zoom exact, full view decimated faithfully."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from robotctl import plots
from robotctl.runner import run
from robotctl.spec import spec_from_dict

ROOT = Path(__file__).resolve().parents[1]
JOINTS = ("base", "shoulder", "elbow")


def png_size(path: Path) -> tuple[int, int]:
    """Width and height from a PNG's IHDR chunk."""
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is not a PNG"
    return struct.unpack(">II", head[16:24])


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    data = yaml.safe_load((ROOT / "configs" / "compare_setpoint.yaml").read_text())
    data["task"]["duration"] = 2.0  # longer than the zoom, short enough to be quick
    data["outputs"] = {"rerun": False, "report": False}
    spec = spec_from_dict(data, source=ROOT / "configs" / "compare_setpoint.yaml")
    return run(spec, out=tmp_path_factory.mktemp("run"))


@pytest.fixture(scope="module")
def compare_torques(result):
    """compare_torques.png's figure of the shortened compare_setpoint run."""
    labels = ["pd", "asinh", "atanh"]
    return plots.overlay_figure(
        result.timeseries, "tau_applied", labels=labels, joint_names=JOINTS, torque_limits=(60, 100, 4)
    )


def test_every_figure_is_a_png_of_the_expected_size(result):
    run_dir = result.run_dir
    expected = ["compare_errors.png", "compare_torques.png", "l2_index.png"]
    expected += [f"{kind}_{label}.png" for label in ("pd", "asinh", "atanh") for kind in ("errors", "torques")]
    expected += ["lyapunov.png"]
    for name in expected:
        path = run_dir / name
        assert path.is_file(), name
        assert path.stat().st_size > 10_000, f"{name} looks empty"
        size = plots.BAR_SIZE_IN if name in ("l2_index.png", "lyapunov.png") else None
        want = (round(size[0] * plots.DPI), round(size[1] * plots.DPI)) if size else plots.figure_size_px(3)
        assert png_size(path) == want, name


def test_single_controller_has_no_comparison(result, tmp_path):
    one = result.metrics[result.metrics["controller"] == "asinh"]
    frame = result.timeseries[result.timeseries["controller"] == "asinh"]
    written = plots.write_figures(
        tmp_path, timeseries=frame, metrics=one, joint_names=JOINTS, torque_limits=(60, 100, 4)
    )
    assert [p.name for p in written] == ["errors_asinh.png", "torques_asinh.png", "l2_index.png", "lyapunov.png"]


def test_no_lyapunov_figure_for_a_law_without_one(result, tmp_path):
    one = result.metrics[result.metrics["controller"] == "asinh"]
    frame = result.timeseries[result.timeseries["controller"] == "asinh"].assign(lyapunov=float("nan"))
    written = plots.write_figures(
        tmp_path, timeseries=frame, metrics=one, joint_names=JOINTS, torque_limits=(60, 100, 4)
    )
    assert "lyapunov.png" not in [p.name for p in written]


def test_zooms_are_exact_and_full_view_is_an_envelope(result):
    frame = result.timeseries[result.timeseries["controller"] == "pd"]
    fig = plots.controller_figure(frame, "error_deg", label="pd", joint_names=JOINTS)
    t = frame["time"].to_numpy()
    columns = len(plots.WINDOWS_S)
    assert plots.WINDOWS_S == (None, 1.5, 0.05)
    for j, joint in enumerate(JOINTS):
        full, *zooms = fig.axes[columns * j : columns * (j + 1)]
        for zoom, window in zip(zooms, plots.WINDOWS_S[1:], strict=True):
            zt, zy = zoom.lines[-1].get_data()
            k = np.searchsorted(t, window, side="right")
            np.testing.assert_array_equal(zt, t[:k])
            np.testing.assert_array_equal(zy, frame[f"error_deg.{joint}"].to_numpy()[:k])
            assert zoom.get_xlim() == (0.0, window)
        ft, fy = full.lines[-1].get_data()
        assert ft[-1] == t[-1]


def traces(ax) -> dict[str, object]:
    """The controller lines of an axes by label (limit and zero lines excluded)."""
    return {
        line.get_label(): line
        for line in ax.lines
        if not line.get_label().startswith("_") and "limit" not in line.get_label()
    }


def limit_lines(ax) -> list:
    return [
        line
        for line in ax.lines
        if line.get_linestyle() != "-" and len(set(line.get_ydata())) == 1 and line.get_ydata()[0] != 0
    ]


def synthetic(t: np.ndarray, ys: dict[str, np.ndarray]) -> pd.DataFrame:
    """A timeseries frame with ``tau_applied`` and ``error_deg`` = ``ys[label]`` on every joint."""
    frames = []
    for label, y in ys.items():
        cols = {"time": t, "controller": label}
        for j in JOINTS:
            cols[f"tau_applied.{j}"] = cols[f"error_deg.{j}"] = y
        frames.append(pd.DataFrame(cols))
    return pd.concat(frames, ignore_index=True)


def test_no_trace_hides_another():
    """A chattering trace goes under the smooth ones; coincident traces nest, lower ones wider."""
    t = np.arange(801) * 0.0025
    smooth = 50.0 * np.exp(-t)
    chatter = np.where(np.arange(t.size) % 3 == 2, -60.0, 37.0) * (t < 0.33)
    labels = ["smooth", "chatter", "copy"]  # copy lies exactly on smooth
    frame = synthetic(t, {"smooth": smooth, "chatter": chatter, "copy": smooth.copy()})
    for quantity in ("tau_applied", "error_deg"):
        fig = plots.overlay_figure(frame, quantity, labels=labels, joint_names=JOINTS, torque_limits=(60, 100, 4))
        for ax in fig.axes:
            lines = traces(ax)
            z = {k: line.get_zorder() for k, line in lines.items()}
            w = {k: line.get_linewidth() for k, line in lines.items()}
            assert z["chatter"] < z["smooth"] < z["copy"], z
            # drawn later means narrower: each lower trace shows as an edge around the ones above it
            assert w["chatter"] > w["smooth"] > w["copy"], w
            assert w["smooth"] - w["copy"] >= 1.0  # points: a visible edge of at least half a point each side
    assert plots.layers([smooth[:, None], chatter[:, None], smooth[:, None]]) == [1, 0, 2]
    assert plots.ink([chatter[:, None]])[0] > 50 and plots.ink([smooth[:, None]])[0] == pytest.approx(1.0)


def test_saturated_trace_drawn_over_its_limit_and_limits_in_the_legend(compare_torques):
    """compare_setpoint: asinh holds the elbow at its 4 Nm limit at the start; the trace is above the line."""
    fig = compare_torques
    columns = len(plots.WINDOWS_S)
    for j, limit in enumerate((60, 100, 4)):
        for ax in fig.axes[columns * j : columns * (j + 1)]:
            limits = limit_lines(ax)
            assert sorted(line.get_ydata()[0] for line in limits) == [-limit, limit]
            lowest_trace = min(line.get_zorder() for line in traces(ax).values())
            assert max(line.get_zorder() for line in limits) < lowest_trace
            low, high = ax.get_ylim()
            assert low < -limit and high > limit  # the limit lines are inside the axes, not on its edge
    elbow_zoom = traces(fig.axes[columns * 2 + 1])["asinh"]
    assert np.sum(elbow_zoom.get_ydata() == 4.0) >= 10  # it does lie on the limit line
    legend = fig.legends[-1]
    assert [text.get_text() for text in legend.get_texts()] == ["pd", "asinh", "atanh", "torque limit"]
    assert fig.axes[0].get_ylabel().endswith("limit ±60")


def test_transient_zoom_shows_atanh_base_chatter(result, compare_torques):
    """The first 50 ms of compare_setpoint: atanh's base torque jumps between about +37 and -60 Nm every tick."""
    fig = compare_torques
    transient = fig.axes[len(plots.WINDOWS_S) - 1]  # base row, last column
    assert transient.get_xlim() == (0.0, 0.05)
    line = traces(transient)["atanh"]
    t, y = line.get_data()
    assert len(t) == 21 and t[-1] == pytest.approx(0.05)  # every tick at 2.5 ms, nothing averaged
    assert y.min() == -60.0 and y.max() > 35.0
    assert np.sum(np.abs(np.diff(y)) > 50.0) >= 10  # tick-to-tick jumps, not a smooth line
    assert line.get_drawstyle() == "steps-post"  # held by the zero-order hold
    low, high = transient.get_ylim()
    assert low < -60.0 and high > y.max()
    errors = plots.overlay_figure(result.timeseries, "error_deg", labels=["pd", "asinh", "atanh"], joint_names=JOINTS)
    assert traces(errors.axes[len(plots.WINDOWS_S) - 1])["atanh"].get_drawstyle() == "default"


def test_convergence_figure_reads_the_objective_and_the_feasible_share():
    from robotctl.tune.objectives import READINGS

    history = pd.DataFrame(
        {
            "iteration": [0, 1, 2, 3],
            "best": [1.0e6 + 400.0, 1.0e6 + 300.0, 144.0, 121.0],
            "mean": [9e5, 8e5, 7e5, 6e5],
            "worst": [2e6, 2e6, 2e6, 2e6],
            "best_objective": [400.0, 300.0, 144.0, 121.0],
            "best_feasible": [False, False, True, True],
            "feasible_fraction": [0.0, 0.0, 0.25, 0.5],
        }
    )
    fig = plots.convergence_figure(history, reading=READINGS["l2"], title="t")
    best_ax, share_ax = fig.axes
    assert best_ax.get_ylabel() == "best L2 index (deg)"
    curve = best_ax.lines[0]
    np.testing.assert_array_equal(curve.get_ydata(), [20.0, np.sqrt(300.0), 12.0, 11.0])  # sqrt of deg^2
    marks = {line.get_label(): line for line in best_ax.lines[1:]}
    np.testing.assert_array_equal(marks["best, feasible"].get_xdata(), [2, 3])
    np.testing.assert_array_equal(marks["best, saturating (penalised)"].get_xdata(), [0, 1])
    assert marks["best, saturating (penalised)"].get_markerfacecolor() == "none"
    assert max(max(line.get_ydata()) for line in best_ax.lines) < 1e3  # no penalty, no mean
    assert [p.get_height() for p in share_ax.patches] == [0.0, 0.0, 25.0, 50.0]
    assert share_ax.get_ylim() == (0.0, 100.0) and "feasible" in share_ax.get_ylabel()
    abs_fig = plots.convergence_figure(history, reading=READINGS["abs_error"], title="t")
    np.testing.assert_array_equal(abs_fig.axes[0].lines[0].get_ydata(), history["best_objective"])
    assert abs_fig.axes[0].get_ylabel().endswith("(deg)")


def test_study_convergence_figure_draws_each_methods_median_band_and_feasible_share():
    from robotctl.tune.objectives import READINGS

    conv = pd.DataFrame(
        {
            "method": ["pso"] * 3 + ["ga"] * 3,
            "iteration": [0, 1, 2] * 2,
            "rollouts": [4, 8, 12, 4, 6, 8],
            "runs": [5] * 6,
            "q25": [1000.0, 12.0, 11.0, 1000.0, 1000.0, 13.0],
            "median": [1000.1, 13.0, 11.5, 1000.1, 1000.1, 14.0],
            "q75": [1000.2, 14.0, 12.0, 1000.2, 1000.2, 15.0],
            "feasible_share": [0.0, 0.8, 1.0, 0.0, 0.2, 0.6],
        }
    )
    fig = plots.study_convergence_figure(conv, reading=READINGS["l2"], title="t")
    best_ax, share_ax = fig.axes
    assert best_ax.get_ylabel() == "best L2 index (deg)" and best_ax.get_yscale() == "log"  # penalised: ~1000
    pso, ga = best_ax.lines
    np.testing.assert_array_equal(pso.get_xdata(), [4, 8, 12])  # against the rollouts spent
    np.testing.assert_array_equal(ga.get_ydata(), [1000.1, 1000.1, 14.0])
    assert pso.get_label() == "pso (median of 5, 25-75 %)" and pso.get_linewidth() > ga.get_linewidth()
    band = best_ax.collections[1].get_paths()[0].vertices  # ga's 25-75 % band
    assert band[:, 1].min() == 13.0 and band[:, 1].max() == 1000.2
    np.testing.assert_array_equal(share_ax.lines[1].get_ydata(), [0.0, 20.0, 60.0])
    assert "rollouts" in share_ax.get_xlabel()


def test_envelope_keeps_every_extreme_and_both_ends():
    rng = np.random.default_rng(1)
    t = np.arange(40_001) * 0.0025
    y = np.cumsum(rng.normal(size=t.size))
    y[12_345] = 1e3  # a one-sample spike must survive
    te, ye = plots.envelope(t, y)
    assert len(te) <= 2 * plots.ENVELOPE_BUCKETS + 2
    assert np.all(np.diff(te) > 0)
    assert te[0] == t[0] and te[-1] == t[-1]
    assert ye.max() == y.max() and ye.min() == y.min()
    assert 1e3 in ye
    short_t, short_y = plots.envelope(t[:100], y[:100])
    np.testing.assert_array_equal(short_t, t[:100])
    np.testing.assert_array_equal(short_y, y[:100])


def test_long_run_figures_stay_fast(tmp_path):
    """100 s at 400 Hz (one controller of the random set-point run)."""
    import time

    t = np.arange(40_001) * 0.0025
    rng = np.random.default_rng(0)
    frames, rows = [], []
    for label in ("pd",):
        cols = {"time": t, "controller": label}
        for q in ("error_deg", "tau_applied"):
            for j in JOINTS:
                cols[f"{q}.{j}"] = rng.normal(size=t.size)
        frames.append(pd.DataFrame(cols))
        rows.append({"controller": label, "segment": "0", "l2_deg": 1.0})
    start = time.perf_counter()
    written = plots.write_figures(
        tmp_path,
        timeseries=pd.concat(frames, ignore_index=True),
        metrics=pd.DataFrame(rows),
        joint_names=JOINTS,
        torque_limits=(60, 100, 4),
    )
    assert len(written) == 3
    assert time.perf_counter() - start < 8  # ~0.6 s here; the bound only catches a lost decimation


def test_l2_bar_chart_marks_the_paper(tmp_path):
    metrics = pd.DataFrame(
        [
            {"controller": c, "segment": s, "l2_deg": v}
            for c in ("pd", "asinh")
            for s, v in (("0", 10.0), ("1", 12.0), ("mean", 11.0))
        ]
    )
    fig = plots.l2_figure(metrics, reference={"pd": 11.55})
    ax = fig.axes[0]
    assert [p.get_height() for p in ax.patches] == [11.0, 11.0]
    assert any(line.get_label() == "paper" for line in ax.lines)
    assert ax.get_xticklabels()[0].get_text().startswith("pd")


def test_safe_names_and_colours():
    assert plots.safe_name("asinh (tuned) #2") == "asinh_tuned_2"
    assert plots.controller_rgb(0) == (0x1F, 0x77, 0xB4)
    assert plots.controller_color(len(plots.PALETTE)) == plots.PALETTE[0]
