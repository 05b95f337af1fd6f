"""A task-space controller written outside robotctl: Cartesian impedance with gravity compensation.

    F   = K (x_ref - x) + D (xdot_ref - xdot)                       (position, N)
        + Kr log(quat_ref quat^-1) + Dr (w_ref - w)                 (orientation, Nm; when the task holds one)
    tau = J^T F - Dn qdot + g(q)

The end effector behaves like a spring-damper attached to its reference: stiffness k (N/m) and
damping d (N s/m) on the position, kr (Nm/rad) and dr (Nm s/rad) on the orientation, each one
number for the whole law; dn (Nm s/rad, per joint) damps the joints, so that the motions the task
does not see (the null space of a redundant arm) settle too. There is no model of the arm's
inertia: a stiffer spring follows the path more closely, at the price of torque.

It reads the task-space context by declaring it (``needs``): the engine then hands it, at every
tick, the end effector's pose (``ctx.ee_position``, ``ctx.ee_quat``), its velocity J qdot
(``ctx.ee_velocity``), the Jacobian (``ctx.jacobian``) and the Cartesian reference (``ctx.x_ref``,
``ctx.quat_ref``, ``ctx.xdot_ref``); a spec names it by file and class, relative to the spec:

    controllers:
      - kind: cartesian_impedance.py:CartesianImpedance
        gains: {k: 2000, d: 60, kr: 5, dr: 0.2, dn: 0.05}
"""

from __future__ import annotations

import numpy as np

from robotctl.control import ControlContext, Controller
from robotctl.rotations import orientation_error


class CartesianImpedance(Controller):
    """tau = J^T (K e + D edot) - Dn qdot + g(q); gains k (N/m), d (N s/m), kr (Nm/rad), dr (Nm s/rad), dn."""

    gain_names = ("k", "d", "kr", "dr", "dn")
    scalar_gains = frozenset({"k", "d", "kr", "dr"})  # one number each for the law; dn is per joint
    needs = frozenset({"task_space"})
    description = "tau = J^T (K (x_ref - x) + D (xdot_ref - xdot)) - Dn qdot + g(q)   (examples/cartesian_impedance.py)"

    def reset(self, ctx: ControlContext) -> None:
        """The gains at the run's shape: the task space's six rows (B, 6) and the joints' damping (B, n)."""
        rows = self.gain_rows(ctx.shape)
        linear, angular = np.ones((1, 3)), np.ones((1, 3))
        self._stiffness = np.concatenate([rows["k"][:, :1] * linear, rows["kr"][:, :1] * angular], axis=1)
        self._damping = np.concatenate([rows["d"][:, :1] * linear, rows["dr"][:, :1] * angular], axis=1)
        self._dn = rows["dn"]

    def torque(self, ctx: ControlContext) -> np.ndarray:
        rows = 3 if ctx.quat_ref is None else 6  # a free orientation: the position rows only
        error = ctx.x_ref - ctx.ee_position
        if rows == 6:
            error = np.concatenate([error, orientation_error(ctx.quat_ref, ctx.ee_quat)], axis=1)
        rate = ctx.xdot_ref[:, :rows] - ctx.ee_velocity[:, :rows]
        force = self._stiffness[:, :rows] * error + self._damping[:, :rows] * rate  # (B, rows)
        tau = np.sum(ctx.jacobian[:, :rows, :] * force[:, :, None], axis=1) - self._dn * ctx.qdot_est  # J^T F
        if self.gravity_compensation:
            tau += ctx.gravity
        return tau
