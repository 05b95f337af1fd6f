"""Verdicts over a final window (robotctl.analysis.verdicts; metrics.csv: verdict, verdict_window_s, window_*,
swing_hz.*, chatter_share.*), on constructed signals and on real runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import robotctl
from robotctl.analysis.verdicts import (
    SEVERITY,
    SUCCESS,
    VerdictRules,
    flip_share,
    segment_verdict,
    swing_rate,
    window_figures,
    worst,
)

from .conftest import CONFIGS, short_spec_file

BAND = np.radians(0.5)
RULES = VerdictRules(band=BAND)
DT = 0.0025
LIMITS = np.array([4.0])


def times(duration: float) -> np.ndarray:
    return np.arange(round(duration / DT) + 1) * DT


def verdict(t, error, *, reference=None, torque=None, limits=LIMITS, status="ok", rules=RULES):
    """The verdict of one joint's (or several joints') error ``(K,)`` / ``(K, n)``; torques ``(K - 1, n)``."""
    error = error.reshape(len(t), -1)
    reference = np.zeros_like(error) if reference is None else reference.reshape(len(t), -1)
    torque = np.zeros((len(t) - 1, error.shape[1])) if torque is None else torque.reshape(len(t) - 1, -1)
    clipped = np.abs(torque) > limits
    figures = window_figures(t, error, reference, np.clip(torque, -limits, limits), clipped, limits, rules)
    return segment_verdict(status, figures, rules), figures


def swing(t: np.ndarray, *, amplitude_deg: float, hz: float, after: float) -> np.ndarray:
    """Decays into the band by 1 s, then from ``after`` s swings +-amplitude at ``hz`` (ending on a zero crossing)."""
    e = np.radians(45.0) * np.exp(-8.0 * t)
    late = t >= after
    e[late] += np.radians(amplitude_deg) * np.sin(2 * np.pi * hz * (t[late] - t[-1]))
    return e


def test_a_run_swinging_through_its_last_half_second_is_not_settled() -> None:
    t = times(5.0375)
    e = swing(t, amplitude_deg=2.5, hz=0.8, after=t[-1] - 0.5)
    assert abs(e[-1]) < BAND  # the final sample is within the band: a final-sample rule would say settled
    v, f = verdict(t, e)
    assert v == "not_settled"
    assert f.length == pytest.approx(0.1 * 5.0375, abs=DT) and np.degrees(f.max_error[0]) == pytest.approx(
        2.5, rel=0.05
    )
    faster, _ = verdict(t, swing(t, amplitude_deg=2.5, hz=3.0, after=t[-1] - 0.5))
    assert faster == "oscillating"


@pytest.mark.parametrize(("hz", "expected"), [(0.8, "not_settled"), (3.0, "oscillating")])
def test_the_same_sustained_swing_gets_the_same_verdict_in_5_s_and_in_10_s(hz: float, expected: str) -> None:
    for duration in (5.0, 10.0):
        t = times(duration)
        v, f = verdict(t, swing(t, amplitude_deg=2.5, hz=hz, after=1.0))
        assert v == expected, duration
        assert f.length == pytest.approx(max(0.5, 0.1 * duration), abs=DT)
    rates = [verdict(times(d), swing(times(d), amplitude_deg=2.5, hz=3.0, after=1.0))[1].swing_hz[0] for d in (5, 10)]
    assert rates[0] == pytest.approx(3.0, rel=0.1) and rates[1] == pytest.approx(3.0, rel=0.1)


def test_settled_needs_the_whole_window_within_the_band() -> None:
    t = times(5.0)
    for enters, expected in ((4.7, "not_settled"), (4.4, "settled")):
        e = np.where(t < enters, np.radians(2.0), 0.5 * BAND)
        assert verdict(t, e)[0] == expected


def test_chattering_counts_torque_flips_and_clipping_that_starts_and_stops() -> None:
    t = times(5.0)
    k = np.arange(len(t) - 1)
    e = np.full(len(t), 0.5 * BAND)
    flips = 1.0 + 2.0 * (-1.0) ** k  # 3 and -1 Nm in turn: steps of 4 Nm, a tenth of the limit is 0.4
    v, f = verdict(t, e, torque=flips)
    assert v == "chattering" and f.chatter[0] == pytest.approx(1.0, abs=0.01)
    jitter = 1.0 + 0.1 * (-1.0) ** k  # steps of 0.2 Nm: below a tenth of the limit
    assert verdict(t, e, torque=jitter)[0] == "settled"
    at_the_limit = 4.0 + 0.01 * (-1.0) ** k  # clipped on every other tick
    v, f = verdict(t, e, torque=at_the_limit)
    assert v == "chattering" and f.chatter[0] > 0.9


def test_a_torque_pressed_against_its_limit_is_saturated() -> None:
    t = times(5.0)
    v, f = verdict(t, np.full(len(t), np.radians(3.0)), torque=np.full(len(t) - 1, 5.0))
    assert v == "saturated" and f.saturated == 1.0 and f.chatter[0] == 0.0


def test_tracking_and_lost_hold_the_error_to_a_band_of_the_references_range() -> None:
    t = times(10.0)
    reference = 0.5 * np.sin(2 * np.pi * 0.5 * t)  # a range of 1 rad: a band of 0.1 rad
    for error, expected in ((0.05, "tracking"), (0.2, "lost")):
        v, f = verdict(t, error * np.sin(2 * np.pi * 0.5 * t), reference=reference)
        assert v == expected and f.moving and f.limit[0] == pytest.approx(0.1, rel=1e-3)
    assert {"settled", "tracking"} == SUCCESS


def test_rates_and_shares_by_hand() -> None:
    t = np.linspace(0.0, 1.0, 1001)
    five = 0.1 * np.sin(2 * np.pi * 5 * t)
    dither = 0.2 * BAND * np.sin(2 * np.pi * 50 * t)  # within the hysteresis (half the band)
    np.testing.assert_allclose(swing_rate(np.stack([five, dither], axis=1), t, BAND / 2), [5.0, 0.0], atol=0.05)
    torque = np.array([[0.0], [1.0], [0.0], [1.0], [1.0], [1.0]])  # reversals at ticks 1 and 2, none at 3 and 4
    assert flip_share(torque, np.zeros_like(torque, bool), np.array([0.5]))[0] == pytest.approx(2 / 4)


def test_the_order_of_the_rules_and_of_severity() -> None:
    t = times(5.0)
    e = np.full(len(t), np.radians(3.0))
    chatter = 1.0 + 2.0 * (-1.0) ** np.arange(len(t) - 1)
    assert verdict(t, e, torque=chatter, status="diverged")[0] == "diverged"
    assert verdict(t, e, torque=chatter, status="interrupted")[0] == "interrupted"
    assert verdict(t, e, torque=chatter, status="failed")[0] == "failed"  # a user law's fault
    assert verdict(t, e, torque=5.0 + 2.0 * (-1.0) ** np.arange(len(t) - 1))[0] == "chattering"
    assert segment_verdict("ok", None, RULES) == "not_settled"
    assert worst(["settled", "chattering", "not_settled"]) == "chattering"
    assert worst(["diverged", "failed", "interrupted"]) == "failed"
    assert SEVERITY[0] == "settled" and SEVERITY[-1] == "failed"


def test_compare_setpoints_verdicts_are_its_windows_numbers() -> None:
    r = robotctl.run(CONFIGS / "compare_setpoint.yaml", write=False)
    verdicts = dict(zip(r.metrics["controller"], r.metrics["verdict"], strict=True))
    assert verdicts == {"pd": "not_settled", "asinh": "settled", "atanh": "not_settled"}
    for label, v in verdicts.items():
        row = r.metrics.loc[r.metrics["controller"] == label].iloc[0]
        assert row["verdict_window_s"] == pytest.approx(0.5)
        window = row.filter(like="window_max_error_deg.").to_numpy(float)
        assert (v == "settled") == bool((window <= 0.5).all())
        settling = row.filter(like="settling_time_s.").to_numpy(float)
        assert (v == "settled") == bool((settling <= 4.5 + 1e-9).all())  # settled before the window opens
    assert np.isfinite(r.timeseries["lyapunov"]).all()


def test_tracking_sine_gives_computed_torque_and_pd_plus_a_tracking_verdict(tmp_path: Path) -> None:
    r = robotctl.run(short_spec_file(tmp_path, "tracking_sine.yaml", duration=4.0), write=False)
    verdicts = dict(zip(r.metrics["controller"], r.metrics["verdict"], strict=True))
    assert verdicts == {"pd": "lost", "asinh": "lost", "pd_plus": "tracking", "computed_torque": "tracking"}
    row = r.metrics.iloc[0]
    assert row["verdict_window_s"] == pytest.approx(2.0)  # one period of the 0.5 Hz reference
    assert row["window_band_deg.base"] == pytest.approx(0.1 * 90.0, rel=1e-6)  # a tenth of the base's 90 deg range


def test_pid_arm5_chatters_at_its_limits() -> None:
    r = robotctl.run(CONFIGS / "pid_arm5.yaml", write=False)
    row = r.metrics.iloc[0]
    assert row["status"] == "ok" and row["verdict"] == "chattering"
    assert row["chatter_share.joint5"] == 1.0  # the wrist's torque flips on every tick of the window


def test_a_multi_segment_run_takes_its_worst_segment(tmp_path: Path) -> None:
    r = robotctl.run(short_spec_file(tmp_path, "random_setpoints.yaml", duration=0.4), write=False)
    for label in r.metrics["controller"].unique():
        rows = r.metrics[r.metrics["controller"] == label]
        segments = list(rows.loc[rows["segment"] != "mean", "verdict"])
        assert rows.loc[rows["segment"] == "mean", "verdict"].item() == worst(segments)
        assert "tracking" not in segments  # set-points: the next segment's set-point at the end is not a motion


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
    assert set(rows["verdict"]) == {"settled"}


def test_a_cartesian_segment_is_judged_by_the_end_effectors_error_against_its_path() -> None:
    from robotctl.analysis.verdicts import VerdictRules, task_space_verdict, task_space_window

    rules = VerdictRules(band=np.radians(0.5), band_m=0.002, tracking_fraction=0.1)
    t = np.arange(0, 2.0, 0.0025)
    turn = np.pi * t  # one turn in 2 s
    circle = np.stack([0.1 * np.cos(turn), 0.1 * np.sin(turn), np.zeros_like(t)], axis=1)  # 0.2 m across: band 2 cm
    held = np.repeat(circle[-1:], t.size, axis=0)
    assert task_space_verdict("lost", task_space_window(t, np.full(t.size, 0.019), circle, rules)) == "tracking"
    assert task_space_verdict("tracking", task_space_window(t, np.full(t.size, 0.021), circle, rules)) == "lost"
    assert task_space_verdict("not_settled", task_space_window(t, np.full(t.size, 0.0019), held, rules)) == "settled"
    assert task_space_verdict("settled", task_space_window(t, np.full(t.size, 0.0021), held, rules)) == "not_settled"
    late = np.where(t > 1.9, 0.003, 0.0)  # outside the band only in the final window
    assert task_space_verdict("settled", task_space_window(t, late, held, rules)) == "not_settled"
    for kept in ("chattering", "saturated", "diverged", "interrupted"):
        assert task_space_verdict(kept, task_space_window(t, np.zeros(t.size), held, rules)) == kept


def test_a_cartesian_segment_keeps_a_failed_or_diverged_joint_space_verdict() -> None:
    from robotctl.analysis.verdicts import TaskSpaceWindow, task_space_verdict

    inside = TaskSpaceWindow(max_error=0.0, limit=0.002, moving=False)
    for verdict in ("failed", "diverged", "interrupted", "chattering", "saturated"):
        assert task_space_verdict(verdict, inside) == verdict
    assert task_space_verdict("not_settled", inside) == "settled"  # the end effector's rule decides the rest
