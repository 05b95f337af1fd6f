"""A controller written outside robotctl: a PD whose spring saturates smoothly.

    tau = s tanh(Kp q~ / s) - Kv qdot + g(q)

Near q~ = 0 it is the PD of the first paper (slope Kp, Nm/rad); far from it the spring's torque
tends to +-s (Nm), so a large step asks at most s + Kv |qdot| + |g| of the actuators. A spec names
it by file and class, relative to the spec's folder (my_controller.yaml, beside this file):

    controllers:
      - kind: my_controller.py:SaturatedPD
        gains: {kp: [...], kv: [...], s: [...]}

robotctl validates the gains by :attr:`gain_names` (one value per joint, or one for all), tunes
any of them (``robotctl tune``), checks the loop it closes (``robotctl check`` reads the law through
its own code), sweeps it (``robotctl sweep``) and, since it says how (:meth:`SaturatedPD.design_gains`),
designs them (``gains: auto``), with no edit to robotctl.

To write your own law, change :meth:`torque`: it gets one ``ctx`` per control tick, with arrays of
shape ``(B, n)`` (B rollouts run together, n joints): ``ctx.error`` (q_ref - q_meas, rad),
``ctx.qdot_est`` (rad/s), ``ctx.gravity`` (g(q_meas), Nm, when gravity compensation is on) and
more (docs/guide/controllers.md). Declare the gains a spec must give in :attr:`gain_names`.
"""

from __future__ import annotations

import numpy as np

from robotctl.control import ControlContext, Controller, DesignTarget


class SaturatedPD(Controller):
    """tau = s tanh(Kp q~ / s) - Kv qdot + g(q); gains kp (Nm/rad), kv (Nm s/rad), s (Nm)."""

    gain_names = ("kp", "kv", "s")
    description = "tau = s tanh(Kp q~ / s) - Kv qdot + g(q)   (my_controller.py)"

    @classmethod
    def design_gains(cls, target: DesignTarget) -> dict[str, np.ndarray]:
        """A PD's near the goal (Kp = m omega^2, Kv = 2 zeta m omega); the spring's torque at most what the
        actuator has left beside gravity (s = the budget)."""
        m, w = target.inertia, target.omega
        return {"kp": m * w**2, "kv": 2.0 * target.damping_ratio * m * w, "s": np.asarray(target.budget, float)}

    def reset(self, ctx: ControlContext) -> None:
        """Bind the gains at the run's shape (B, n) once; nothing is allocated per tick."""
        rows = self.gain_rows(ctx.shape)
        self._kp, self._kv, self._s = rows["kp"], rows["kv"], rows["s"]
        self._spring = np.empty(ctx.shape)

    def torque(self, ctx: ControlContext) -> np.ndarray:
        """The torque of this tick, Nm ``(B, n)``, computed in place (numpy's ``out`` arguments: no array is
        made per tick); ``ctx.tau`` is the engine's buffer, returned."""
        spring, tau = self._spring, ctx.tau
        np.multiply(self._kp, ctx.error, spring)
        np.divide(spring, self._s, spring)
        np.tanh(spring, spring)
        np.multiply(spring, self._s, spring)
        np.multiply(self._kv, ctx.qdot_est, tau)
        np.subtract(spring, tau, tau)
        if self.gravity_compensation:
            np.add(tau, ctx.gravity, tau)
        return tau
