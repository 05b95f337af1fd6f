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
