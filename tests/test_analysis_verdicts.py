"""Verdicts beside the status (robotctl.analysis.verdicts, metrics.csv column ``verdict``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import robotctl
from robotctl.analysis.verdicts import SEVERITY, segment_verdict, sign_changes, worst

from .conftest import CONFIGS, short_spec_file

BAND = np.radians(0.5)


def verdict(**kw):
    base = dict(status="ok", final_error=np.zeros(3), band=BAND, saturated_fraction=0.0, saturation_limit=0.1,
                changes=np.zeros(3, dtype=int), max_changes=4)  # fmt: skip
    return segment_verdict(**{**base, **kw})


def test_each_rule_and_its_order() -> None:
    assert verdict() == "settled"
    assert verdict(final_error=np.array([0.0, 2 * BAND, 0.0])) == "not_settled"
    assert verdict(changes=np.array([0, 5, 0]), final_error=np.full(3, 2 * BAND)) == "oscillating"
    assert verdict(saturated_fraction=0.2, changes=np.array([9, 9, 9])) == "saturated"
    assert verdict(status="diverged", saturated_fraction=0.9) == "diverged"
    assert verdict(status="interrupted") == "interrupted"
    assert verdict(status="failed", saturated_fraction=0.9) == "failed"
    assert worst(["settled", "saturated", "not_settled"]) == "saturated"
    assert worst(["diverged", "failed", "interrupted"]) == "failed"
    assert SEVERITY[0] == "settled" and SEVERITY[-1] == "failed"


def test_sign_changes_skip_the_band() -> None:
    t = np.linspace(0, 1, 1001)
    big = 0.1 * np.sin(2 * np.pi * 5 * t)  # five periods: ten sign changes
    small = 0.5 * BAND * np.sin(2 * np.pi * 50 * t)  # dithering inside the band
    assert sign_changes(np.stack([big, small], axis=1), BAND).tolist() == [9, 0]  # 10 crossings, the last at t = 1


def test_pid_arm5_is_no_longer_just_ok(tmp_path: Path) -> None:
    r = robotctl.run(short_spec_file(tmp_path, "pid_arm5.yaml", duration=1.0), write=False)
    row = r.metrics.iloc[0]
    assert row["status"] == "ok" and row["verdict"] == "saturated"


def test_the_three_regulators_settle_by_the_band(tmp_path: Path) -> None:
    r = robotctl.run(CONFIGS / "compare_setpoint.yaml", write=False)
    verdicts = dict(zip(r.metrics["controller"], r.metrics["verdict"], strict=True))
    assert set(verdicts.values()) <= {"settled", "not_settled"}
    for label, v in verdicts.items():
        final = r.metrics.loc[r.metrics["controller"] == label].filter(like="final_error_deg.").to_numpy()
        assert (v == "settled") == bool((final <= 0.5).all())
    assert np.isfinite(r.timeseries["lyapunov"]).all()


def test_a_multi_segment_run_takes_its_worst_segment(tmp_path: Path) -> None:
    r = robotctl.run(short_spec_file(tmp_path, "random_setpoints.yaml", duration=0.4), write=False)
    for label in r.metrics["controller"].unique():
        rows = r.metrics[r.metrics["controller"] == label]
        segments = list(rows.loc[rows["segment"] != "mean", "verdict"])
        assert rows.loc[rows["segment"] == "mean", "verdict"].item() == worst(segments)


def test_extra_readings_are_labelled_and_right(tmp_path: Path) -> None:
    import yaml

    path = short_spec_file(tmp_path, "asinh.yaml", duration=0.5)
    data = yaml.safe_load(path.read_text())
    data["metrics"] = {"extra": ["mean_error_norm", "joint_rms"]}
    path.write_text(yaml.safe_dump(data))
    r = robotctl.run(path, write=False)
    row, traj = r.metrics.iloc[0], r.trajectories["asinh"]
    err = np.degrees(traj.q_ref - traj.q_true)
    span = traj.time[-1]
    assert row["reading_mean_error_norm_deg"] == np.trapezoid(np.linalg.norm(err, axis=1), traj.time) / span
    rms = np.sqrt(np.trapezoid(err[:, 2] ** 2, traj.time) / span)
    assert row["reading_rms_deg.elbow"] == rms
    assert row["reading_mean_error_norm_deg"] < row["l2_deg"]  # a reading, not eq. 19 (which squares first)


def test_ik_targets_wrist_has_no_step_figures(tmp_path: Path) -> None:
    r = robotctl.run(CONFIGS / "ik_targets.yaml", write=False)
    # the wrist is held at 1.57 rad by every IK solution; under PD it never leaves the band, so it has no step.
    # (Table 6's PID flails, and since the arm collides it knocks the wrist out of the band at times: real steps.)
    rows = r.metrics[(r.metrics["segment"] != "mean") & (r.metrics["controller"] == "pd_gravity")]
    assert rows["overshoot_pct.joint5"].isna().all()
