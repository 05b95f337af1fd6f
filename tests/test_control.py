"""Controllers: pure numpy, batched over a leading axis, registered by name."""

from __future__ import annotations

import numpy as np
import pytest

from robotctl.control import CONTROLLERS, build_controller
from robotctl.control.regulators import ATANH_LIMIT
from robotctl.errors import SpecError, UnknownNameError

DT = 0.0025


def make(kind: str, n: int = 3, scale: float = 1.0) -> object:
    cls = CONTROLLERS.get(kind)
    gains = {g: np.linspace(1.0, 2.0, n) * scale for g in cls.gain_names}
    return build_controller(kind, gains, control_dt=DT)


@pytest.mark.parametrize("kind", CONTROLLERS.names())
def test_batched_rows_equal_single_runs(kind: str) -> None:
    rng = np.random.default_rng(0)
    err, qd, g = rng.normal(size=(3, 4, 3)) * 0.5
    batched = make(kind)
    batched.reset((4, 3))
    out_b = [batched.torque(err, qd, g) for _ in range(3)]  # three ticks (PID accumulates)
    for b in range(4):
        single = make(kind)
        single.reset((3,))
        out_s = [single.torque(err[b], qd[b], g[b]) for _ in range(3)]
        for tb, ts in zip(out_b, out_s, strict=True):
            np.testing.assert_array_equal(tb[b], ts)


@pytest.mark.parametrize("kind", CONTROLLERS.names())
def test_gravity_compensation_adds_g(kind: str) -> None:
    cls = CONTROLLERS.get(kind)
    gains = {g: np.ones(3) for g in cls.gain_names}
    on = build_controller(kind, gains, control_dt=DT, gravity_compensation=True)
    off = build_controller(kind, gains, control_dt=DT, gravity_compensation=False)
    on.reset((3,))
    off.reset((3,))
    g = np.array([0.5, -2.0, 3.0])
    e, v = np.array([0.1, 0.2, -0.3]), np.array([0.0, 0.1, 0.2])
    np.testing.assert_allclose(on.torque(e, v, g) - off.torque(e, v, g), g)


def test_atanh_never_returns_nan_when_the_error_exceeds_one_radian() -> None:
    c = make("atanh")
    c.reset((3,))
    err = np.array([1.5, -3.0, 1.0])
    tau = c.torque(err, np.array([2.0, 0.0, -5.0]), np.zeros(3))
    assert np.isfinite(tau).all()
    # clipped to +-(1 - 1e-9): atanh(1 - 1e-9) ~ 10.7, times kp
    np.testing.assert_allclose(tau[0] - c.gains["kv"][0] * -np.arctanh(ATANH_LIMIT), np.arctanh(ATANH_LIMIT))
    counts = c.clipped_ticks(np.array([[1.5, 0.1, 0.0], [0.2, 0.1, 0.0]]), np.array([[0.0, 2.0, 0.0], [0.0, 0.0, 0.0]]))
    np.testing.assert_array_equal(counts, [1, 1, 0])


def test_asinh_and_pd_agree_for_small_errors_and_differ_for_large() -> None:
    pd_, asinh = make("pd"), make("asinh")
    small, big = np.full(3, 1e-4), np.full(3, 2.0)
    zero = np.zeros(3)
    np.testing.assert_allclose(asinh.torque(small, zero, zero), pd_.torque(small, zero, zero), rtol=1e-8)
    assert (np.abs(asinh.torque(big, zero, zero)) < np.abs(pd_.torque(big, zero, zero))).all()


def test_pid_integrates_the_error_between_ticks() -> None:
    c = build_controller("pid", {"kp": np.zeros(1), "ki": np.ones(1), "kd": np.zeros(1)}, control_dt=DT)
    c.reset((1,))
    for _ in range(400):
        tau = c.torque(np.ones(1), np.zeros(1), np.zeros(1))
    np.testing.assert_allclose(tau, [1.0])  # integral of 1 over 400 * 2.5 ms = 1 s


def test_unknown_controller_lists_the_known() -> None:
    with pytest.raises(UnknownNameError, match="known: asinh, atanh, pd, pid"):
        build_controller("lqr", {}, control_dt=DT)


def test_missing_gain_is_named() -> None:
    with pytest.raises(SpecError, match="missing kv"):
        build_controller("pd", {"kp": np.ones(3)}, control_dt=DT)
