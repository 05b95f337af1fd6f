"""Tracking laws that use the arm's dynamics: computed torque and PD+ (PD plus model feedforward).

    computed_torque: tau = M(q) (qddot_ref + Kp e + Kv edot) + b(q, qdot)
    pd_plus:         tau = Kp e + Kv edot + M(q) qddot_ref + b(q, qdot)

e = q_ref - q_meas, edot = qdot_ref - qdot_est; M(q) is the nominal model's joint-space inertia at
the measured position and b(q, qdot) = C(q, qdot) qdot + g(q) its bias forces at the measured
position and estimated velocity (:attr:`ControlContext.mass_matrix`, :attr:`ControlContext.bias`,
both from MuJoCo). Computed torque's gains are per unit inertia (Kp in 1/s^2, Kv in 1/s: with an
exact model each joint's error obeys e'' + Kv e' + Kp e = 0); PD+'s are a PD's (Nm/rad, Nm s/rad).
Both hold g(q) in b, so neither has a gravity_compensation option.

M(q) v is computed as the row sums of ``M * v`` (one elementwise product and one reduction over
the last axis), which gives every rollout the same floating-point operations whatever B.
"""

from __future__ import annotations

import numpy as np

from robotctl.control.base import CONTROLLERS, Controller, DesignTarget
from robotctl.control.context import ControlContext


class _ModelBased(Controller):
    """Shared tick of the two laws: ``tau = M a + b + extra``, ``a`` and ``extra`` from the law."""

    gain_names = ("kp", "kv")
    gravity_compensation_default = None
    needs = frozenset({"mass_matrix", "bias"})

    def reset(self, ctx: ControlContext) -> None:
        B, n = ctx.shape
        rows = self.gain_rows(ctx.shape)
        self._kp, self._kv = rows["kp"], rows["kv"]
        self._e, self._edot, self._a = np.empty(ctx.shape), np.empty(ctx.shape), np.empty(ctx.shape)
        self._product = np.empty((B, n, n))

    def _feedback(self, ctx: ControlContext) -> None:
        """``self._e`` = Kp e, ``self._edot`` = Kv edot."""
        np.multiply(self._kp, ctx.error, self._e)
        np.subtract(ctx.qdot_ref, ctx.qdot_est, self._edot)
        np.multiply(self._kv, self._edot, self._edot)

    def _inertia_times(self, ctx: ControlContext, a: np.ndarray) -> np.ndarray:
        """M(q_meas) a into ``ctx.tau``, ``(B, n)``."""
        np.multiply(ctx.mass_matrix, a[:, None, :], self._product)
        return np.sum(self._product, axis=2, out=ctx.tau)


@CONTROLLERS.register("computed_torque")
class ComputedTorque(_ModelBased):
    """Computed torque (inverse dynamics) on the nominal model; gains kp (1/s^2), kv (1/s)."""

    description = "tau = M(q) (qddot_ref + Kp e + Kv edot) + b(q, qdot)   (b: Coriolis + gravity)"

    @classmethod
    def design_gains(cls, target: DesignTarget) -> dict[str, np.ndarray]:
        """Per unit inertia: Kp = omega^2, Kv = 2 zeta omega (each joint's error obeys e'' + Kv e' + Kp e = 0)."""
        w = np.asarray(target.omega, dtype=float)
        return {"kp": w**2, "kv": 2.0 * target.damping_ratio * w}

    def torque(self, ctx: ControlContext) -> np.ndarray:
        self._feedback(ctx)
        a = self._a
        np.add(ctx.qddot_ref, self._e, a)
        np.add(a, self._edot, a)
        tau = self._inertia_times(ctx, a)
        return np.add(tau, ctx.bias, tau)


@CONTROLLERS.register("pd_plus")
class PDPlus(_ModelBased):
    """PD plus the model's feedforward M(q) qddot_ref + b(q, qdot); gains kp (Nm/rad), kv (Nm s/rad)."""

    description = "tau = Kp e + Kv edot + M(q) qddot_ref + b(q, qdot)   (PD + feedforward)"

    @classmethod
    def design_gains(cls, target: DesignTarget) -> dict[str, np.ndarray]:
        """A PD's: Kp = m omega^2, Kv = 2 zeta m omega (the feedforward cancels the model's dynamics)."""
        m, w = target.inertia, target.omega
        return {"kp": m * w**2, "kv": 2.0 * target.damping_ratio * m * w}

    def torque(self, ctx: ControlContext) -> np.ndarray:
        self._feedback(ctx)
        tau = self._inertia_times(ctx, ctx.qddot_ref)
        np.add(tau, ctx.bias, tau)
        np.add(tau, self._e, tau)
        return np.add(tau, self._edot, tau)
