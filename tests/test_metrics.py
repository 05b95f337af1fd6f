"""Metrics: the L2 index and step-response figures on signals with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from robotctl.metrics import l2_index, step_response


def test_l2_of_a_signal_with_a_known_integral() -> None:
    # e(t) = (3 t, 4 t) deg on [0, 2] s: ||e||^2 = 25 t^2, integral = 25 * 8 / 3, L2 = sqrt(that / 2)
    t = np.linspace(0.0, 2.0, 20001)
    e = np.stack([3 * t, 4 * t], axis=1)
    assert l2_index(t, e) == pytest.approx(np.sqrt(25 * 8 / 3 / 2), rel=1e-7)


def test_l2_of_a_decaying_exponential() -> None:
    # e(t) = 10 exp(-t) deg on [0, 5]: integral of 100 exp(-2t) = 50 (1 - exp(-10))
    t = np.linspace(0.0, 5.0, 50001)
    assert l2_index(t, 10 * np.exp(-t)) == pytest.approx(np.sqrt(50 * (1 - np.exp(-10)) / 5), rel=1e-7)


def test_step_response_of_a_first_order_lag() -> None:
    tau = 0.2
    t = np.linspace(0.0, 3.0, 30001)
    q = 1.0 - np.exp(-t / tau)
    r = step_response(t, q, 1.0, band=0.02)
    assert r["overshoot_pct"] == 0.0
    assert r["rise_time_s"] == pytest.approx(tau * np.log(9), abs=2e-4)  # 10 % -> 90 %
    assert r["settling_time_s"] == pytest.approx(-tau * np.log(0.02), abs=2e-4)


def test_overshoot_and_never_settling() -> None:
    t = np.linspace(0.0, 1.0, 1001)
    q = 1.0 + 0.3 * np.sin(20 * t) * (t > 0.05)
    r = step_response(t, np.where(t < 0.05, 0.0, q), 1.0, band=0.01)
    assert r["overshoot_pct"] == pytest.approx(30.0, abs=0.1)
    assert np.isnan(r["settling_time_s"])


def test_a_step_no_larger_than_the_band_has_no_step_figures() -> None:
    """A joint that stays put (configs/ik_targets.yaml's wrist) gets nan, not 0 % or a 107 % overshoot."""
    t = np.linspace(0.0, 1.0, 101)
    for q_d in (0.0, 0.004):  # no step, and a step inside a 0.005 rad band
        r = step_response(t, 0.001 * np.sin(30 * t), q_d, band=0.005)
        assert all(np.isnan(v) for v in r.values())


def _tracking_run(schedule, offset_deg: np.ndarray, dt: float = 0.01):
    """A trajectory that lags its reference by a constant ``offset_deg`` per joint, and its metric settings."""
    from robotctl.control import build_controller
    from robotctl.logs import Trajectory
    from robotctl.metrics import MetricsSettings
    from robotctl.spec import MetricsSpec

    q_ref = schedule.reference(dt)
    t = np.arange(q_ref.shape[0]) * dt
    q = q_ref - np.radians(offset_deg)
    zeros = np.zeros_like(q)
    traj = Trajectory(time=t, q_ref=q_ref, q_meas=q, q_true=q, qdot_true=zeros, qdot_est=zeros, tau_cmd=zeros,
                      tau_applied=zeros)  # fmt: skip
    n = q.shape[1]
    controller = build_controller("pd", {"kp": np.ones(n), "kv": np.ones(n)})
    names = tuple(f"j{i}" for i in range(n))
    return traj, MetricsSettings(controller, np.full(n, 10.0), names, MetricsSpec())


def test_tracking_errors_of_a_constant_lag_behind_a_sinusoid() -> None:
    from robotctl.metrics import run_metrics
    from robotctl.tasks import Sinusoid, sine_trajectory

    motion = Sinusoid(np.array([0.5, 0.2]), np.array([0.5, 1.0]), np.zeros(2), np.zeros(2))
    schedule = sine_trajectory(np.zeros(2), motion, 2.0)
    traj, ms = _tracking_run(schedule, np.array([3.0, -4.0]))
    row = run_metrics(traj, schedule, label="x", ms=ms).iloc[0]
    assert row["rms_tracking_error_deg.j0"] == pytest.approx(3.0) and row["rms_tracking_error_deg.j1"] == pytest.approx(
        4.0
    )
    assert row["max_tracking_error_deg.j1"] == pytest.approx(4.0)
    assert row["rms_tracking_error_deg"] == pytest.approx(5.0) and row["max_tracking_error_deg"] == pytest.approx(5.0)
    assert row["tracking_l2_deg"] == pytest.approx(5.0)
    # a motion's segment measures every error against the moving reference, and has no step figures
    assert row["l2_deg"] == pytest.approx(5.0) and row["final_error_deg"] == pytest.approx(5.0)
    assert not any(c.startswith("overshoot_pct") for c in row.index)


def test_waypoint_moves_get_a_row_each_and_the_whole_run_l2_in_the_mean_row() -> None:
    from robotctl.metrics import run_metrics
    from robotctl.tasks import minimum_jerk_trajectory

    schedule = minimum_jerk_trajectory(np.zeros(1), np.array([0.0, 1.0, 3.0]), np.array([[0.0], [1.0], [0.0]]))
    traj, ms = _tracking_run(schedule, np.array([2.0]))
    traj.q_true[traj.time >= 1.0 - 1e-9] = traj.q_ref[traj.time >= 1.0 - 1e-9]  # no error in the second move
    frame = run_metrics(traj, schedule, label="x", ms=ms)
    assert list(frame["segment"]) == ["0", "1", "mean"]
    assert (
        frame["max_tracking_error_deg"].iloc[0] == pytest.approx(2.0) and frame["max_tracking_error_deg"].iloc[1] == 0
    )
    # over the whole 3 s: 2 deg for the first second only (the trapezoid's half sample at t = 1 aside)
    assert frame["tracking_l2_deg"].iloc[-1] == pytest.approx(np.sqrt(4.0 / 3.0), rel=0.01)
    assert frame["tracking_l2_deg"].iloc[:2].isna().all()


def test_a_held_reference_gets_no_tracking_columns() -> None:
    from robotctl.metrics import run_metrics
    from robotctl.tasks import setpoint

    schedule = setpoint(np.zeros(2), np.full(2, 0.5), 1.0)
    traj, ms = _tracking_run(schedule, np.array([1.0, 1.0]))
    frame = run_metrics(traj, schedule, label="x", ms=ms)
    assert not [c for c in frame.columns if "tracking" in c or "path_error" in c]
