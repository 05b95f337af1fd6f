"""Controllers: pure numpy over one ControlContext, batched over a leading axis, registered by name."""

from __future__ import annotations

import numpy as np
import pytest

from robotctl.control import CONTROLLERS, ControlContext, build_controller
from robotctl.control.regulators import ATANH_LIMIT
from robotctl.errors import SpecError, UnknownNameError

DT = 0.0025


def make(kind: str, n: int = 3, scale: float = 1.0, **kw: object) -> object:
    """``kind`` with gains 1..2 over the joints (1.5 for a law's scalar gains); a gravity_compensation option only
    for laws that have one."""
    cls = CONTROLLERS.get(kind)
    gains = {g: np.linspace(1.0, 2.0, n) * scale for g in cls.gain_names}
    gains.update({g: np.full(n, 1.5 * scale) for g in cls.scalar_gains})
    if cls.gravity_compensation_default is None:
        kw.pop("gravity_compensation", None)
    return build_controller(kind, gains, **kw)


def context(error, qdot, gravity, dt: float = DT) -> ControlContext:
    """A context holding these (B, n) arrays, as the engine would hand it over.

    With a held reference (q_ref = 0, zero derivatives); the on-request fields are a diagonal mass
    matrix (0.5, 1, 1.5 kg m^2 ...), its inverse, bias forces equal to ``gravity`` (the arm at rest), and a
    task space whose position is the joints' (a Jacobian whose linear rows are the identity, for n = 3;
    the Cartesian reference held at 0, the orientation free, the posture at 0).
    """
    error = np.atleast_2d(np.asarray(error, float))
    ctx = ControlContext(error.shape, dt=dt)
    ctx.error[...] = error
    ctx.qdot_est[...] = np.atleast_2d(qdot)
    ctx.gravity = np.atleast_2d(np.asarray(gravity, float)).copy()
    ctx.q_meas = -error  # with q_ref = 0
    B, n = error.shape
    ctx.mass_matrix = np.broadcast_to(np.diag(np.linspace(0.5, 0.5 * n, n)), (B, n, n)).copy()
    ctx.bias = ctx.gravity.copy()
    ctx.inverse_mass_matrix = np.linalg.inv(ctx.mass_matrix)
    ctx.jacobian = np.zeros((B, 6, n))
    ctx.jacobian[:, np.arange(min(n, 3)), np.arange(min(n, 3))] = 1.0
    ctx.ee_position = ctx.q_meas[:, :3].copy()
    ctx.ee_quat = np.tile([1.0, 0.0, 0.0, 0.0], (B, 1))
    ctx.ee_velocity = np.einsum("bij,bj->bi", ctx.jacobian, ctx.qdot_est)
    ctx.x_ref, ctx.xdot_ref, ctx.xddot_ref = np.zeros((B, 3)), np.zeros((B, 6)), np.zeros((B, 6))
    ctx.posture = np.zeros((B, n))
    return ctx


def ticks(controller, ctx: ControlContext, count: int) -> list[np.ndarray]:
    """``count`` ticks on the same context; each torque copied (the returned buffer is reused)."""
    controller.reset(ctx)
    return [np.array(controller.torque(ctx)) for _ in range(count)]


@pytest.mark.parametrize("kind", CONTROLLERS.names())
def test_batched_rows_equal_single_runs(kind: str) -> None:
    rng = np.random.default_rng(0)
    err, qd, g = rng.normal(size=(3, 4, 3)) * 0.5
    out_b = ticks(make(kind), context(err, qd, g), 3)  # three ticks (PID accumulates)
    for b in range(4):
        out_s = ticks(make(kind), context(err[b], qd[b], g[b]), 3)
        for tb, ts in zip(out_b, out_s, strict=True):
            np.testing.assert_array_equal(tb[b], ts[0])


@pytest.mark.parametrize("kind", CONTROLLERS.names())
def test_gains_per_rollout_give_each_row_its_own_law(kind: str) -> None:
    cls = CONTROLLERS.get(kind)
    rows = {g: np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]) for g in cls.gain_names}
    rows.update({g: np.array([[1.0] * 3, [4.0] * 3]) for g in cls.scalar_gains})
    err, qd, g = np.full((2, 3), 0.3), np.full((2, 3), -0.2), np.zeros((2, 3))
    both = ticks(build_controller(kind, rows), context(err, qd, g), 2)
    for b in range(2):
        one = ticks(build_controller(kind, {k: v[b] for k, v in rows.items()}), context(err[b], qd[b], g[b]), 2)
        np.testing.assert_array_equal(both[-1][b], one[-1][0])


@pytest.mark.parametrize(
    "kind", [k for k in CONTROLLERS.names() if CONTROLLERS.get(k).gravity_compensation_default is not None]
)
def test_gravity_compensation_adds_g(kind: str) -> None:
    g = np.array([0.5, -2.0, 3.0])
    e, v = np.array([0.1, 0.2, -0.3]), np.array([0.0, 0.1, 0.2])
    on = ticks(make(kind, gravity_compensation=True), context(e, v, g), 1)[0]
    off = ticks(make(kind, gravity_compensation=False), context(e, v, g), 1)[0]
    np.testing.assert_allclose(on - off, g[None])
    assert make(kind, gravity_compensation=False).uses_gravity is False


def test_atanh_never_returns_nan_when_the_error_exceeds_one_radian() -> None:
    c = make("atanh")
    tau = ticks(c, context([1.5, -3.0, 1.0], [2.0, 0.0, -5.0], np.zeros(3)), 1)[0][0]
    assert np.isfinite(tau).all()
    # clipped to +-(1 - 1e-9): atanh(1 - 1e-9) ~ 10.7, times kp
    np.testing.assert_allclose(tau[0] - c.gains["kv"][0] * -np.arctanh(ATANH_LIMIT), np.arctanh(ATANH_LIMIT))
    counts = c.clipped_ticks(np.array([[1.5, 0.1, 0.0], [0.2, 0.1, 0.0]]), np.array([[0.0, 2.0, 0.0], [0.0, 0.0, 0.0]]))
    np.testing.assert_array_equal(counts, [1, 1, 0])


def test_shaped_laws_are_kp_f_error_minus_kv_f_qdot_bit_for_bit() -> None:
    rng = np.random.default_rng(1)
    err, qd = rng.normal(size=(2, 5, 3))
    for kind, f in (("pd", lambda x: x), ("asinh", np.arcsinh)):
        c = make(kind, gravity_compensation=False)
        tau = ticks(c, context(err, qd, np.zeros((5, 3))), 1)[0]
        expected = c.gains["kp"] * f(err)
        expected -= c.gains["kv"] * f(qd)
        np.testing.assert_array_equal(tau, expected)


def test_asinh_and_pd_agree_for_small_errors_and_differ_for_large() -> None:
    zero = np.zeros(3)

    def torque(kind: str, e: np.ndarray) -> np.ndarray:
        return ticks(make(kind), context(e, zero, zero), 1)[0]

    small, big = np.full(3, 1e-4), np.full(3, 2.0)
    np.testing.assert_allclose(torque("asinh", small), torque("pd", small), rtol=1e-8)
    assert (np.abs(torque("asinh", big)) < np.abs(torque("pd", big))).all()


def test_pid_integrates_the_error_over_the_engines_period() -> None:
    c = build_controller("pid", {"kp": np.zeros(1), "ki": np.ones(1), "kd": np.zeros(1)})
    np.testing.assert_allclose(ticks(c, context([1.0], [0.0], [0.0]), 400)[-1], [[1.0]])  # 400 * 2.5 ms = 1 s
    np.testing.assert_allclose(ticks(c, context([1.0], [0.0], [0.0], dt=0.001), 400)[-1], [[0.4]])


def test_unknown_controller_lists_the_known() -> None:
    with pytest.raises(UnknownNameError, match="known: asinh, atanh, computed_torque, osc, pd, pd_plus, pid"):
        build_controller("lqr", {})


def test_missing_gain_is_named() -> None:
    with pytest.raises(SpecError, match="missing kv"):
        build_controller("pd", {"kp": np.ones(3)})


def test_atanh_clip_is_one_minus_1e9_and_gives_this_torque() -> None:
    assert ATANH_LIMIT == 1.0 - 1e-9
    kp, kv = np.array([40.0262, 67.5914, 3.7289]), np.array([13.2, 11.5, 2.64])  # Table 2's atanh gains
    c = build_controller("atanh", {"kp": kp, "kv": kv}, gravity_compensation=False)
    tau = ticks(c, context([1.5, 0.0, 0.0], [0.0, 0.0, 0.0], np.zeros(3)), 1)[0][0]
    # atanh(1 - 1e-9) = 10.708206522644144, written out: a looser clip (1 - 1e-3: 3.80) moves this
    assert tau[0] == pytest.approx(40.0262 * 10.708206522644144, rel=1e-12)
    assert tau[0] == pytest.approx(428.60881591665907, rel=1e-12)


@pytest.mark.parametrize("kind", CONTROLLERS.names())
def test_every_law_damps_motion(kind: str) -> None:
    """At zero error the torque opposes the measured velocity of every joint (the -Kv / -Kd term's sign)."""
    c = make(kind, gravity_compensation=False)
    zero = np.zeros(3)
    forward = ticks(c, context(zero, [0.3, 0.5, 0.7], zero), 1)[0][0]
    backward = ticks(c, context(zero, [-0.3, -0.5, -0.7], zero), 1)[0][0]
    assert (forward < 0).all() and (backward > 0).all()


def _moving_context(rng: np.random.Generator, B: int = 4, n: int = 3) -> ControlContext:
    """A context with a moving reference and a random symmetric positive definite mass matrix per rollout."""
    ctx = context(rng.normal(size=(B, n)), rng.normal(size=(B, n)), rng.normal(size=(B, n)))
    ctx.qdot_ref[...] = rng.normal(size=(B, n))
    ctx.qddot_ref[...] = rng.normal(size=(B, n))
    A = rng.normal(size=(B, n, n))
    ctx.mass_matrix = A @ A.transpose(0, 2, 1) + np.eye(n)
    ctx.bias = rng.normal(size=(B, n))
    return ctx


def test_computed_torque_is_m_times_the_commanded_acceleration_plus_the_bias() -> None:
    ctx = _moving_context(np.random.default_rng(5))
    kp, kv = np.array([400.0, 300.0, 200.0]), np.array([40.0, 35.0, 30.0])
    tau = ticks(build_controller("computed_torque", {"kp": kp, "kv": kv}), ctx, 1)[0]
    a = ctx.qddot_ref + kp * ctx.error + kv * (ctx.qdot_ref - ctx.qdot_est)
    np.testing.assert_allclose(tau, np.einsum("bij,bj->bi", ctx.mass_matrix, a) + ctx.bias, rtol=1e-13)


def test_pd_plus_is_a_pd_on_the_tracking_error_plus_the_models_feedforward() -> None:
    ctx = _moving_context(np.random.default_rng(6))
    kp, kv = np.array([40.0, 50.0, 5.0]), np.array([22.0, 31.0, 2.9])
    tau = ticks(build_controller("pd_plus", {"kp": kp, "kv": kv}), ctx, 1)[0]
    feedforward = np.einsum("bij,bj->bi", ctx.mass_matrix, ctx.qddot_ref) + ctx.bias
    np.testing.assert_allclose(tau, kp * ctx.error + kv * (ctx.qdot_ref - ctx.qdot_est) + feedforward, rtol=1e-13)


@pytest.mark.parametrize("kind", ["computed_torque", "pd_plus"])
def test_model_based_laws_ask_for_the_dynamics_and_refuse_a_gravity_option(kind: str) -> None:
    cls = CONTROLLERS.get(kind)
    assert cls.needs == {"mass_matrix", "bias"} and not make(kind).uses_gravity
    with pytest.raises(SpecError, match="no gravity_compensation option"):
        build_controller(kind, {"kp": np.ones(3), "kv": np.ones(3)}, gravity_compensation=True)


@pytest.mark.parametrize("kind", ["pd", "asinh", "atanh", "pid"])
def test_the_regulators_ask_for_nothing_extra(kind: str) -> None:
    assert CONTROLLERS.get(kind).needs == frozenset()
