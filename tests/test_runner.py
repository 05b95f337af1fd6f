"""robotctl.run: the Python API under the CLI, and the run folder it writes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

import robotctl
from robotctl.results import TIMESERIES_QUANTITIES

from .conftest import short_spec_file


def test_run_writes_the_run_folder(short_compare: Path, tmp_path: Path) -> None:
    result = robotctl.run(short_compare, out=tmp_path / "run")
    run_dir = tmp_path / "run"
    assert result.run_dir == run_dir and result.ok
    for name in ("spec.yaml", "metrics.csv", "timeseries.parquet", "summary.json"):
        assert (run_dir / name).stat().st_size > 0
    metrics = pd.read_csv(run_dir / "metrics.csv")
    assert list(metrics["controller"]) == ["pd", "asinh", "atanh"]
    for col in ("controller", "l2_deg", "final_error_deg", "saturated_ticks", "atanh_clipped_ticks", "status"):
        assert col in metrics.columns
    ts = pd.read_parquet(run_dir / "timeseries.parquet")
    assert len(ts) == 3 * 201
    for q in TIMESERIES_QUANTITIES:
        for joint in ("base", "shoulder", "elbow"):
            assert f"{q}.{joint}" in ts.columns
    pd.testing.assert_frame_equal(ts, result.timeseries, check_categorical=False)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["versions"]["mujoco"] and summary["seed"] == 0 and len(summary["spec_sha256"]) == 64
    assert summary["status"] == {"pd": "ok", "asinh": "ok", "atanh": "ok"}
    resolved = yaml.safe_load((run_dir / "spec.yaml").read_text())
    assert resolved["sim"]["control_dt"] == 0.0025


def test_same_spec_twice_gives_identical_metrics(short_compare: Path, tmp_path: Path) -> None:
    robotctl.run(short_compare, out=tmp_path / "a")
    robotctl.run(short_compare, out=tmp_path / "b")
    assert (tmp_path / "a" / "metrics.csv").read_bytes() == (tmp_path / "b" / "metrics.csv").read_bytes()


def test_random_setpoints_report_segments_and_their_mean(tmp_path: Path) -> None:
    spec = short_spec_file(tmp_path, "random_setpoints.yaml", duration=0.5)
    m = robotctl.run(spec, write=False).metrics
    pd_rows = m[m["controller"] == "pd"]
    assert list(pd_rows["segment"]) == ["0", "1", "2", "mean"]
    mean = pd_rows[pd_rows["segment"] == "mean"].iloc[0]
    assert mean["l2_deg"] == pytest.approx(pd_rows["l2_deg"].iloc[:3].mean())
    assert mean["final_error_deg"] == pytest.approx(pd_rows["final_error_deg"].iloc[:3].mean())


def test_the_metrics_agree_with_the_time_series(short_compare: Path) -> None:
    result = robotctl.run(short_compare, write=False)
    ts = result.timeseries[result.timeseries["controller"] == "asinh"]
    err = ts[[f"error_deg.{j}" for j in ("base", "shoulder", "elbow")]].to_numpy()
    row = result.metrics.set_index("controller").loc["asinh"]
    assert row["final_error_deg"] == pytest.approx(np.linalg.norm(err[-1]))
    t = ts["time"].to_numpy()
    assert row["l2_deg"] == pytest.approx(np.sqrt(np.trapezoid((err**2).sum(1), t) / 0.5))


def test_ctrl_c_writes_what_was_finished(short_compare: Path, tmp_path: Path) -> None:
    calls = []

    def progress(label, done, total):
        calls.append(label)
        if label == "asinh":
            raise KeyboardInterrupt

    spec = robotctl.load_spec(short_spec_file(tmp_path, "compare_setpoint.yaml", duration=2.0))
    result = robotctl.run(spec, out=tmp_path / "run", progress=progress)
    assert result.interrupted
    assert result.statuses == {"pd": "ok", "asinh": "interrupted", "atanh": "not run"}
    metrics = pd.read_csv(tmp_path / "run" / "metrics.csv")
    assert list(metrics["status"]) == ["ok", "interrupted"]
    assert len(pd.read_parquet(tmp_path / "run" / "timeseries.parquet")) == 801 + 400


def test_ctrl_c_while_the_run_folder_is_written_waits_until_it_is_complete(
    short_compare: Path, tmp_path: Path, monkeypatch
) -> None:
    import os
    import signal

    import robotctl.runner as runner

    real = runner.write_tables

    def interrupted_write(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)  # a real Ctrl-C, in the middle of writing
        real(*args, **kwargs)

    monkeypatch.setattr(runner, "write_tables", interrupted_write)
    result = robotctl.run(short_compare, out=tmp_path / "run")
    assert result.interrupted and result.interrupted_by_user
    assert result.statuses == {"pd": "ok", "asinh": "ok", "atanh": "ok"}
    for name in ("metrics.csv", "timeseries.parquet", "summary.json", "report.md", "run.rrd"):
        assert (tmp_path / "run" / name).stat().st_size > 0


def test_noise_and_delay_from_the_spec_and_every_controller_sees_the_same_noise(tmp_path: Path) -> None:
    spec = short_spec_file(
        tmp_path,
        "compare_setpoint.yaml",
        sim={"delay_ticks": 1},
        sensors={"encoder_counts": "exact", "noise_std": [1e-4, 1e-4, 2e-4], "noise_seed": 5},
    )
    result = robotctl.run(spec, write=False)
    noise = {label: traj.q_meas - traj.q_true for label, traj in result.trajectories.items()}
    np.testing.assert_allclose(noise["pd"], noise["asinh"], atol=1e-15)  # common random numbers
    np.testing.assert_allclose(noise["pd"], noise["atanh"], atol=1e-15)
    assert np.std(noise["pd"][:, 2]) == pytest.approx(2e-4, rel=0.2)
    limits = result.experiment.robot.torque_limits
    for traj in result.trajectories.values():
        assert not traj.tau_applied[0].any()  # one tick of delay: nothing applied at the first tick
        np.testing.assert_array_equal(traj.tau_applied[1:], np.clip(traj.tau_cmd[:-1], -limits, limits))
    quiet = robotctl.run(short_spec_file(tmp_path, "compare_setpoint.yaml"), write=False)
    assert not np.array_equal(quiet.metrics["l2_deg"], result.metrics["l2_deg"])
