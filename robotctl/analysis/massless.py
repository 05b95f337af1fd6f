"""The massless L2 figure: the L2 index of each joint's decoupled, massless, frictionless first-order response.

For a shaped regulator tau = Kp f(q~) - Kv f(qdot) + g(q) on one joint alone, with inertia I -> 0,
no friction and gravity compensated, the torque balance Kp f(q~) = Kv f(qdot) fixes the velocity,
so that with q~ = q_d - q::

    dq~/dt = -f^-1((Kp / Kv) f(q~))

(PD: q~ = q~0 exp(-Kp t / Kv), and int_0^T q~^2 dt = q~0^2 Kv / (2 Kp) (1 - exp(-2 Kp T / Kv))).
The figure of a segment is eq. 19 of that error, sqrt((1/T) sum_i int_0^T q~_i^2 dt), in degrees,
each joint on its own, starting at rest from the previous set-point (q0 for the first segment); a
multi-segment task's figure is the mean over segments, as the first paper reports its random
set-points. PD is in closed form; the other laws are integrated over time, or over the logarithm of the
error where the response is too fast for that (:func:`squared_error_integral`).

What it is and is not: for one PD joint with inertia I > 0 and viscous friction b >= 0 in
continuous time, int q~^2 dt = q~0^2 [(Kv + b)/(2 Kp) + I/(2 (Kv + b))] is never below it, so for
a single continuous joint it is a lower bound. A coupled arm is not a set of single joints: one
joint's motion drives another (a shoulder whipping the elbow past its set-point and back), and a
sampled loop differs from the continuous one; runs of coupled arms come in below it (measured in
``benchmarks/check_calibration.py``). It is a reference figure of how fast the gains alone let
each joint go, not a bound no arm can beat.
"""

from __future__ import annotations

import numpy as np

from robotctl.control.regulators import IDENTITY, Shaping
from robotctl.tasks import Schedule


def squared_error_integral(
    shaping: Shaping, kp: np.ndarray, kv: np.ndarray, e0: np.ndarray, duration: float
) -> np.ndarray:
    """int_0^T q~_i^2 dt (rad^2 s) of each joint's massless, frictionless response, ``(n,)``.

    PD in closed form; another law over time (scipy's DOP853, rtol 1e-10), or, for a joint whose error would
    fall faster than :data:`STIFF_RATE`, over the logarithm of its error (:func:`_shaped_integral`).
    """
    from scipy.integrate import solve_ivp  # about 0.3 s to import: only for a law other than PD

    kp, kv, e0 = (np.asarray(v, dtype=float) for v in (kp, kv, e0))
    r = kp / kv
    if shaping is IDENTITY:
        return np.square(e0) / (2.0 * r) * -np.expm1(-2.0 * r * duration)
    r = np.broadcast_to(r, e0.shape)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        rate = np.maximum(r, np.abs(shaping.inverse(r * shaping.f(e0)) / e0))
    stiff = ~(rate <= STIFF_RATE)
    out = np.zeros(e0.size)
    for j in np.flatnonzero(stiff):
        out[j] = _shaped_integral(shaping, float(r[j]), abs(float(e0[j])), float(duration))
    easy = np.flatnonzero(~stiff & (e0 != 0))
    if easy.size:
        m, ratio = easy.size, r[easy]

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            e = y[:m]
            return np.concatenate([-shaping.inverse(ratio * shaping.f(e)), np.square(e)])

        y0 = np.concatenate([e0[easy], np.zeros(m)])
        sol = solve_ivp(rhs, (0.0, duration), y0, method="DOP853", rtol=1e-10, atol=1e-14)
        out[easy] = sol.y[m:, -1]
    return out


STIFF_RATE = 1e3
"""1/s: a joint whose massless error would fall faster than this is integrated over the logarithm of its error."""


LOG_SPAN = 200.0
"""In u = ln(e0 / e) the integration stops here at the latest: beyond, e^3 < e0^3 1e-260 adds nothing."""


def _shaped_integral(shaping: Shaping, r: float, a: float, duration: float) -> float:
    """int_0^T e^2 dt for de/dt = -f^-1(r f(e)) from ``a`` > 0, integrated over u = ln(a / e) instead of time.

    dt / du = e / g(e) with g(e) = f^-1(r f(e)) the error's speed, and d(int e^2 dt) / du = e^3 / g(e): in u the
    right-hand sides are bounded (e / g(e) tends to 1 / r), so a response too fast for a time-stepping solver
    (an asinh law of Kp / Kv in the hundreds asks for speeds beyond 1e80 rad/s) is as easy as a slow one. The
    integration (scipy's DOP853, rtol 1e-10) stops where t reaches T, or at u = :data:`LOG_SPAN`.
    """
    from scipy.integrate import solve_ivp  # about 0.3 s to import: only for a law other than PD

    if a == 0.0:
        return 0.0

    def rhs(u: float, y: np.ndarray) -> np.ndarray:
        e = a * np.exp(-u)
        with np.errstate(over="ignore"):
            speed = float(shaping.inverse(r * shaping.f(np.array(e))))
        lag = e / speed if np.isfinite(speed) and speed > 0 else 0.0
        return np.array([lag, e * e * lag])

    def reaches_the_end(u: float, y: np.ndarray) -> float:
        return y[0] - duration

    reaches_the_end.terminal = True  # type: ignore[attr-defined]
    sol = solve_ivp(rhs, (0.0, LOG_SPAN), np.zeros(2), method="DOP853", rtol=1e-10, atol=1e-14,
                    events=reaches_the_end)  # fmt: skip
    return float(sol.y[1, -1])


def massless_l2(shaping: Shaping, kp: np.ndarray, kv: np.ndarray, e0: np.ndarray, duration: float) -> float:
    """The massless L2 figure (eq. 19, deg) of a step of ``e0`` (rad, ``(n,)``) held ``duration`` s."""
    total = squared_error_integral(shaping, kp, kv, e0, duration).sum()
    return float(np.degrees(np.sqrt(total / duration)))


def task_massless_l2(shaping: Shaping, kp: np.ndarray, kv: np.ndarray, schedule: Schedule) -> float:
    """The massless L2 figure of a whole task: each segment from the previous set-point, the mean (deg)."""
    start, figures = schedule.q0, []
    for seg in schedule.segments:
        figures.append(massless_l2(shaping, kp, kv, seg.q_d - start, seg.duration))
        start = seg.q_d
    return float(np.mean(figures))
