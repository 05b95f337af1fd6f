"""The L2 index that no arm can beat with given gains: the massless, frictionless limit.

For a shaped regulator tau = Kp f(q~) - Kv f(qdot) + g(q) on one joint with inertia I, viscous
friction b and gravity compensated, every I > 0 and b > 0 slows the error's decay; the fastest
error the gains allow is the limit I -> 0, b -> 0, in which the torque balance
Kp f(q~) = Kv f(qdot) fixes the velocity, so that with q~ = q_d - q::

    dq~/dt = -f^-1((Kp / Kv) f(q~))

(PD: q~ = q~0 exp(-Kp t / Kv), and int_0^T q~^2 dt = q~0^2 Kv / (2 Kp) (1 - exp(-2 Kp T / Kv))).
The bound of a segment is eq. 19 of that error, sqrt((1/T) sum_i int_0^T q~_i^2 dt), in degrees,
each joint decoupled, starting at rest from the previous set-point (q0 for the first segment):
for later segments this assumes the arm reached the previous set-point. A multi-segment task's
bound is the mean over segments, as the first paper reports its random set-points. The
integration is scipy's DOP853 at rtol 1e-10 (PD in closed form).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from robotctl.control.regulators import IDENTITY, Shaping
from robotctl.tasks import Schedule


def squared_error_integral(
    shaping: Shaping, kp: np.ndarray, kv: np.ndarray, e0: np.ndarray, duration: float
) -> np.ndarray:
    """int_0^T q~_i^2 dt (rad^2 s) of each joint in the massless, frictionless limit, ``(n,)``."""
    kp, kv, e0 = (np.asarray(v, dtype=float) for v in (kp, kv, e0))
    r = kp / kv
    if shaping is IDENTITY:
        return np.square(e0) / (2.0 * r) * -np.expm1(-2.0 * r * duration)
    n = e0.size

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        e = y[:n]
        return np.concatenate([-shaping.inverse(r * shaping.f(e)), np.square(e)])

    sol = solve_ivp(rhs, (0.0, duration), np.concatenate([e0, np.zeros(n)]), method="DOP853", rtol=1e-10, atol=1e-14)
    return sol.y[n:, -1]


def l2_lower_bound(shaping: Shaping, kp: np.ndarray, kv: np.ndarray, e0: np.ndarray, duration: float) -> float:
    """The L2 index (eq. 19, deg) of a step of ``e0`` (rad, ``(n,)``) held ``duration`` s, massless and frictionless."""
    total = squared_error_integral(shaping, kp, kv, e0, duration).sum()
    return float(np.degrees(np.sqrt(total / duration)))


def task_l2_lower_bound(shaping: Shaping, kp: np.ndarray, kv: np.ndarray, schedule: Schedule) -> float:
    """The bound of a whole task: each segment from the previous set-point, the mean over segments (deg)."""
    start, bounds = schedule.q0, []
    for seg in schedule.segments:
        bounds.append(l2_lower_bound(shaping, kp, kv, seg.q_d - start, seg.duration))
        start = seg.q_d
    return float(np.mean(bounds))
