"""A cartesian run end to end: metrics, run folder, figures, report, recording, and the shipped experiments' figures."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader
from typer.testing import CliRunner

from robotctl import plots, recording
from robotctl.cli import app
from robotctl.end_effector import FrameKinematics
from robotctl.metrics import task_space_figures, time_lag
from robotctl.paths import Circle, Line, PathMotion, Quintic, Trapezoidal
from robotctl.results import CARTESIAN_REFERENCE_FILE
from robotctl.runner import run
from robotctl.spec import spec_from_dict

from .conftest import ROOT

ARM6 = {"model": str(ROOT / "mjcf" / "servo_arm_6dof" / "scene.xml"), "actuators": "torque"}
SPEC = {
    "name": "short_line",
    "robot": ARM6,
    "task": {
        "kind": "cartesian",
        "path": {"line": {"start": [0.45, -0.03, 0.28], "end": [0.45, 0.03, 0.3]}},
        "orientation": "held",
        "timing": {"profile": "quintic", "duration": 0.5},
        "hold": 0.1,
    },
    "controllers": [
        {"kind": "pd", "gains": {"kp": [200, 300, 150, 20, 20, 20], "kv": [20, 30, 15, 1, 1, 1]}},
        {"kind": "computed_torque", "gains": {"kp": 1600, "kv": 80}},
        {"kind": "osc", "gains": {"kp": 1600, "ko": 1600, "zeta": 1.0, "kn": 10}},
    ],
}
LABELS = ("pd", "computed_torque", "osc")


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    data = {**SPEC, "outputs": {"figures": False}}  # task_space.png alone is drawn below (each figure costs ~1 s)
    return run(spec_from_dict(data), out=tmp_path_factory.mktemp("cartesian"))


def test_the_time_lag_is_the_delay_and_a_late_end_effector_is_still_on_the_path() -> None:
    circle = Circle(np.array([0.3, 0.0, 0.3]), 0.1, np.array([0.0, 0.0, 1.0]))
    path = PathMotion(circle, Trapezoidal(circle.length, 0.1, 0.5), 0.0)
    t = np.arange(2600) * 0.0025
    late = path.at(t - 0.0413).position  # the end effector exactly on the path, 41.3 ms behind
    assert time_lag(path, t, late) == pytest.approx(0.0413, abs=2e-4)
    figures = task_space_figures(path, t, late, np.tile([1.0, 0, 0, 0], (t.size, 1)))
    assert figures["rms_path_deviation_m"] < 1e-12 and figures["max_path_deviation_m"] < 1e-12
    assert figures["max_position_error_m"] == pytest.approx(0.0413 * 0.1, rel=1e-3)  # 41.3 ms at 0.1 m/s
    assert "rms_orientation_error_rad" not in figures  # a free orientation has none
    ahead = path.at(t + 0.02).position
    assert time_lag(path, t, ahead) == pytest.approx(-0.02, abs=2e-4)


def test_a_held_orientation_adds_its_errors() -> None:
    line = Line(np.zeros(3), np.array([0.1, 0.0, 0.0]))
    held = np.array([1.0, 0.0, 0.0, 0.0])
    path = PathMotion(line, Quintic(0.1, 1.0), 0.0, (held, held))
    t = np.arange(401) * 0.0025
    turned = np.tile([np.cos(0.005), 0.0, 0.0, np.sin(0.005)], (t.size, 1))  # 0.01 rad about z
    figures = task_space_figures(path, t, path.at(t).position, turned)
    assert figures["rms_orientation_error_rad"] == pytest.approx(0.01)
    assert figures["max_orientation_error_rad"] == pytest.approx(0.01)
    assert figures["rms_position_error_m"] == 0.0 and figures["time_lag_s"] == pytest.approx(0.0, abs=1e-9)


def test_metrics_have_the_task_space_figures_of_the_end_effector(result) -> None:
    metrics = result.metrics.set_index("controller")
    frame = pd.read_parquet(result.run_dir / "timeseries.parquet")
    for label in LABELS:
        rows = frame[frame["controller"] == label]
        error = rows["position_error_m"].to_numpy()
        t = rows["time"].to_numpy()
        rms = np.sqrt(np.trapezoid(error**2, t) / t[-1])
        assert metrics.loc[label, "rms_position_error_m"] == pytest.approx(rms, rel=1e-12)
        assert metrics.loc[label, "max_position_error_m"] == pytest.approx(error.max(), rel=1e-12)
        assert metrics.loc[label, "max_orientation_error_rad"] == pytest.approx(
            rows["orientation_error_rad"].max(), rel=1e-12
        )
        for c in ("rms_path_deviation_m", "time_lag_s", "rms_orientation_error_rad"):
            assert np.isfinite(metrics.loc[label, c])
    on_disk = pd.read_csv(result.run_dir / "metrics.csv")
    assert {"rms_position_error_m", "time_lag_s", "rms_path_deviation_m"} <= set(on_disk.columns)
    assert metrics.loc["pd", "time_lag_s"] > 10 * abs(metrics.loc["computed_torque", "time_lag_s"])  # PD trails


def test_the_timeseries_holds_the_end_effector_and_its_reference(result) -> None:
    frame = pd.read_parquet(result.run_dir / "timeseries.parquet")
    reference = result.experiment.schedule.cartesian_reference(result.experiment.control_dt)
    kinematics = FrameKinematics(result.experiment.robot)
    rows = frame[frame["controller"] == "osc"]
    np.testing.assert_array_equal(rows[["x_ref.x", "x_ref.y", "x_ref.z"]].to_numpy(), reference.position)
    q = rows[[f"q_true.joint{i}" for i in range(1, 7)]].to_numpy()
    np.testing.assert_array_equal(rows[["x.x", "x.y", "x.z"]].to_numpy(), kinematics.poses(q)[0])


def test_the_run_folder_stores_the_reference_and_its_conversion(result) -> None:
    stored = pd.read_parquet(result.run_dir / CARTESIAN_REFERENCE_FILE)
    schedule, dt = result.experiment.schedule, result.experiment.control_dt
    reference, motion = schedule.cartesian_reference(dt), schedule.conversion.motion
    np.testing.assert_array_equal(stored[["x", "y", "z"]].to_numpy(), reference.position)
    np.testing.assert_array_equal(stored[["qw", "qx", "qy", "qz"]].to_numpy(), reference.quat)
    np.testing.assert_array_equal(stored[["wx", "wy", "wz"]].to_numpy(), reference.velocity[:, 3:])
    np.testing.assert_array_equal(stored[["ax", "ay", "az"]].to_numpy(), reference.acceleration[:, :3])
    np.testing.assert_array_equal(stored[[f"qddot_ref.joint{i}" for i in range(1, 7)]].to_numpy(), motion.qddot)
    assert stored["reached"].all() and stored["ik_residual_m"].max() < 1e-12 and "ik_residual_rad" in stored
    summary = result.summary["cartesian_reference"]
    assert summary["samples"] == len(stored) and summary["not_reached"] == 0


def test_the_report_and_the_figure_show_the_task_space(result, tmp_path) -> None:
    report = (result.run_dir / "report.md").read_text()
    assert "Task space (the end effector against its Cartesian reference)" in report
    assert "RMS position error (mm)" in report and "time lag (ms)" in report
    assert "the end effector follows a line from (0.45, -0.03, 0.28) m" in report
    figure = plots.task_space_figure(result.timeseries, labels=LABELS)
    ax = figure.axes[3]
    assert [line.get_label() for line in ax.get_lines()] == list(LABELS)
    osc = result.timeseries[result.timeseries["controller"] == "osc"]
    np.testing.assert_allclose(ax.get_lines()[2].get_ydata(), 1e3 * osc["position_error_m"])  # mm
    assert plots.save_png(figure, tmp_path / "task_space.png").stat().st_size > 10_000
    joint_space = result.timeseries.drop(columns=[c for c in result.timeseries if c.startswith("x")])
    assert plots.task_space_figure(joint_space, labels=LABELS) is None


def strip(store, path: str) -> np.ndarray:
    table = store.reader(index=None, contents=path).to_arrow_table()
    column = table.column(f"{path}:LineStrips3D:strips").combine_chunks()
    while pa.types.is_list(column.type) or pa.types.is_fixed_size_list(column.type):
        column = column.flatten()
    return column.to_numpy().reshape(-1, 3)


def test_the_recording_shows_the_reference_path_and_every_traced_path(result) -> None:
    store = RrdReader(result.run_dir / recording.RECORDING_FILE).stream().collect()
    exp = result.experiment
    reference = exp.schedule.cartesian_reference(exp.control_dt).position
    np.testing.assert_allclose(strip(store, "/reference/path"), reference, atol=1e-6)  # stored as float32
    frame = pd.read_parquet(result.run_dir / "timeseries.parquet")
    for label in LABELS:
        rows = frame[frame["controller"] == label]
        traced = rows[["x.x", "x.y", "x.z"]].to_numpy()[recording.pose_rows(rows["time"].to_numpy())]
        np.testing.assert_allclose(strip(store, f"/{label}/arm/end_effector_path"), traced, atol=1e-6)


def test_the_run_table_has_the_task_space_columns(tmp_path) -> None:
    path = tmp_path / "short.yaml"
    data = {**SPEC, "outputs": {"rerun": False, "figures": False, "report": False}}
    data["task"] = {**SPEC["task"], "timing": {"profile": "quintic", "duration": 0.1}, "hold": 0.0}
    path.write_text(json.dumps(data))  # JSON is YAML
    out = CliRunner().invoke(app, ["run", str(path), "--out", str(tmp_path / "run")])
    assert out.exit_code == 0, out.output
    assert "RMS pos" in out.output and "lag" in out.output  # short headers, and what they mean below
    assert "RMS pos: RMS distance of the end effector from its path point, m" in " ".join(out.output.split())


PINNED = ROOT / "tests" / "pinned"


def test_on_the_shipped_circle_the_model_based_laws_track_within_2_mm_and_pd_trails() -> None:
    """What the pinned table of configs/cartesian_circle.yaml says (its pinned test runs the experiment itself)."""
    metrics = pd.read_csv(PINNED / "cartesian_circle.csv").set_index("controller")
    for label in ("computed_torque", "osc"):
        assert metrics.loc[label, "rms_position_error_m"] <= 0.002
        assert metrics.loc[label, "saturated_ticks"] == 0 and metrics.loc[label, "status"] == "ok"
    assert metrics.loc["pd", "time_lag_s"] > 0.05 and metrics.loc["pd", "rms_path_deviation_m"] < 0.002
    assert metrics.loc["pd", "rms_position_error_m"] > 5 * metrics.loc["computed_torque", "rms_position_error_m"]
