"""Per-joint PID (Soleimani Amiri & Ramli 2021, eq. 40), gravity compensation optional.

    tau = Kp e + Ki integral(e dt) - Kd qdot [+ g(q)],   e = q_ref - q

The derivative acts on the measured velocity (backward difference of encoder positions), not on
the error, so a step in the reference does not kick the torque. The integral is a running sum of
``e * control_dt`` carried between ticks (no anti-windup: the torque limit is the only bound).
"""

from __future__ import annotations

import numpy as np

from robotctl.control.base import CONTROLLERS, Controller, DesignTarget
from robotctl.control.context import ControlContext


@CONTROLLERS.register("pid")
class PID(Controller):
    """PID per joint; gains kp (Nm/rad), ki (Nm/(rad s)), kd (Nm s/rad)."""

    gain_names = ("kp", "ki", "kd")
    gravity_compensation_default = False
    description = "tau = Kp e + Ki int(e) - Kd qdot [+ g(q)]   (eq. 40; derivative on measurement)"

    @classmethod
    def design_gains(cls, target: DesignTarget) -> dict[str, np.ndarray]:
        """The closed loop m s^3 + Kd s^2 + Kp s + Ki = m (s^2 + 2 zeta omega s + omega^2)(s + omega):
        Kd = (2 zeta + 1) m omega, Kp = (2 zeta + 1) m omega^2, Ki = m omega^3."""
        m, w, c = target.inertia, target.omega, 2.0 * target.damping_ratio + 1.0
        return {"kp": c * m * w**2, "ki": m * w**3, "kd": c * m * w}

    def reset(self, ctx: ControlContext) -> None:
        """Zero the integrator, shape ``(B, n)``; the integration step is the engine's ``dt``."""
        self.integral = np.zeros(ctx.shape)
        self._dt = ctx.dt

    def tick_operands(self) -> tuple[np.ndarray, np.ndarray, float]:
        """What :meth:`torque` computes with, after :meth:`reset`: the gains ``(Kp, Ki, Kd)`` stacked, ``(3, B, n)``
        (contiguous), the integrator (``(B, n)``, updated in place) and the step ``dt`` (s). The engine's compiled
        tick (:mod:`robotctl.sim.compiled`) runs :meth:`torque`'s operations on them itself."""
        shape = self.integral.shape
        gains = np.stack([np.broadcast_to(self.gains[k], shape) for k in self.gain_names])
        return np.ascontiguousarray(gains), self.integral, self._dt

    def torque(self, ctx: ControlContext) -> np.ndarray:
        error = ctx.error
        self.integral += error * self._dt
        tau = self.gains["kp"] * error + self.gains["ki"] * self.integral - self.gains["kd"] * ctx.qdot_est
        if self.gravity_compensation:
            tau += ctx.gravity
        return tau
