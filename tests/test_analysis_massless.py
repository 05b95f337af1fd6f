"""The massless L2 figure (robotctl.analysis.massless): closed form, numerical integration, the paper's gains."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from robotctl.analysis.massless import massless_l2, squared_error_integral, task_massless_l2
from robotctl.control.regulators import ASINH, ATANH, IDENTITY, Shaping
from robotctl.tasks import random_setpoints, setpoint

E0 = np.full(3, np.pi / 4)
TABLE2 = {
    "pd": (IDENTITY, [40.107, 50.0383, 5.093], [22.46, 31.5, 2.87]),
    "asinh": (ASINH, [37.6027, 62.8375, 5.4352], [13.2, 11.5, 2.64]),
    "atanh": (ATANH, [40.0262, 67.5914, 3.7289], [25.612, 29.84, 3.62]),
}


@pytest.mark.parametrize(("kind", "expected"), [("pd", 18.84), ("asinh", 12.43), ("atanh", 21.77)])
def test_the_massless_l2_of_table2_gains_over_5_s(kind: str, expected: float) -> None:
    shaping, kp, kv = TABLE2[kind]
    assert massless_l2(shaping, np.array(kp), np.array(kv), E0, 5.0) == pytest.approx(expected, rel=5e-3)


def test_the_pd_closed_form_is_the_integration_of_the_massless_limit() -> None:
    numeric = Shaping("identity, integrated", IDENTITY.f, None, IDENTITY.inverse, IDENTITY.potential)
    kp, kv = np.array([40.0, 5.0]), np.array([22.0, 8.0])  # time constants 0.55 s and 1.6 s: the horizon matters
    for T in (0.5, 5.0):
        closed = squared_error_integral(IDENTITY, kp, kv, np.array([0.7, -0.4]), T)
        np.testing.assert_allclose(squared_error_integral(numeric, kp, kv, np.array([0.7, -0.4]), T), closed, rtol=1e-8)
    # and by hand: e0^2 Kv / (2 Kp) (1 - exp(-2 Kp T / Kv))
    assert closed[0] == pytest.approx(0.49 * 22.0 / 80.0 * (1 - np.exp(-2 * 40.0 * 5.0 / 22.0)), rel=1e-12)


@pytest.mark.parametrize("shaping", [ASINH, ATANH])
def test_the_integration_agrees_with_an_independent_quadrature(shaping: Shaping) -> None:
    """Over a long horizon int q~^2 dt = int_0^e0 e^2 / v(e) de, v = f^-1((Kp/Kv) f(e)) the speed of the error."""
    kp, kv, e0 = 30.0, 10.0, 0.7
    r = kp / kv
    by_quad = quad(lambda e: e * e / float(shaping.inverse(r * shaping.f(np.array(e)))), 0.0, e0, limit=200)[0]
    integrated = squared_error_integral(shaping, np.array([kp]), np.array([kv]), np.array([e0]), 60.0)[0]
    assert integrated == pytest.approx(by_quad, rel=1e-6)


def test_more_gain_or_a_shorter_step_lowers_the_figure() -> None:
    shaping, kp, kv = TABLE2["asinh"]
    kp, kv = np.array(kp), np.array(kv)
    base = massless_l2(shaping, kp, kv, E0, 5.0)
    assert massless_l2(shaping, 2 * kp, kv, E0, 5.0) < base
    assert massless_l2(shaping, kp, kv, E0 / 2, 5.0) < base
    assert massless_l2(shaping, kp, 2 * kv, E0, 5.0) > base


def test_a_tasks_figure_is_the_mean_over_segments_from_the_previous_set_point() -> None:
    shaping, kp, kv = TABLE2["pd"]
    kp, kv = np.array(kp), np.array(kv)
    sched = random_setpoints(np.zeros(3), count=3, hold=2.0, low=np.zeros(3), high=np.full(3, 0.8), seed=4)
    starts = [sched.q0, *[s.q_d for s in sched.segments[:-1]]]
    by_hand = np.mean(
        [massless_l2(shaping, kp, kv, s.q_d - a, 2.0) for s, a in zip(sched.segments, starts, strict=True)]
    )
    assert task_massless_l2(shaping, kp, kv, sched) == pytest.approx(by_hand)
    single = setpoint(np.zeros(3), E0, 5.0)
    assert task_massless_l2(shaping, kp, kv, single) == pytest.approx(18.84, rel=5e-3)
