"""Operational-space control: the end effector driven in task space through the task-space inertia.

    tau = J^T Lambda (Kp e + Kd (xdot_ref - xdot) + xddot_ref) + N^T (Kn (q_0 - q) - Dn qdot) + b(q, qdot)

on the task-space context (:attr:`~robotctl.control.Controller.needs`), world frame:

- e = (x_ref - x, log(quat_ref quat^-1)): the position error (m) and, when the task holds an
  orientation, the rotation vector that turns the end effector's orientation into the reference's
  (rad); with a free orientation the task is the three position rows alone;
- xdot = J qdot_est, the end effector's velocity; Kp = kp (position rows) and ko (orientation rows),
  per unit task inertia, 1/s^2; Kd = 2 zeta sqrt(Kp) (zeta the damping ratio): with an exact model
  each task coordinate's error obeys e'' + Kd e' + Kp e = 0;
- Lambda = (J M^-1 J^T)^-1, the task-space inertia, from MuJoCo's M^-1 (``mj_solveM``,
  :attr:`ControlContext.inverse_mass_matrix`); a pseudo-inverse (eigenvalues below
  :data:`LAMBDA_RTOL` of the largest dropped) where J loses rank, e.g. an orientation held by an arm
  with fewer than six joints;
- the posture term acts in the null space of the task (an arm with more joints than task rows):
  N^T = I - J^T Jbar^T with the dynamically consistent inverse Jbar = M^-1 J^T Lambda, pulling toward
  ``q_0``, the arm's start pose (:attr:`ControlContext.posture`), a joint-space spring Kn = kn (Nm/rad,
  per joint) damped at Dn = 2 zeta sqrt(Kn M_jj) (M_jj the joint's own inertia, the diagonal of M(q)).
  The spring is in Nm/rad, not per unit inertia (M (Kn e - Dn qdot)): a spring weighted by M makes a
  light joint cheap to move, so the light wrist of a 6-DOF arm on a position-only path took up the
  motion and ran into its limits (measured on ``servo_arm_6dof``: 9 to 33 mm RMS on the 10 cm circle,
  against 0.4 mm with the joint-space spring);
- b(q, qdot) = C(q, qdot) qdot + g(q), the nominal model's bias forces (no gravity_compensation
  option: b holds g). The Jdot qdot term of the full law is left out: the reference acceleration
  carries the path's, and the feedback takes the rest.

Every product is an elementwise product and a sum over one axis (as :mod:`robotctl.control.tracking`
does), so a rollout's numbers do not depend on the batch it runs in.
"""

from __future__ import annotations

import numpy as np

from robotctl.control.base import CONTROLLERS, Controller
from robotctl.control.context import ControlContext
from robotctl.rotations import orientation_error

LAMBDA_RTOL = 1e-8
"""Eigenvalues of J M^-1 J^T below this fraction of the largest are dropped when it is inverted (rank lost)."""


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` over the last two axes (``(B, i, j)`` by ``(B, j, k)``) as a product and a sum over ``j``."""
    return np.sum(a[..., :, :, None] * b[..., None, :, :], axis=-2)


def matvec(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``a @ v`` (``(B, i, j)`` by ``(B, j)``) as a product and a sum over the last axis."""
    return np.sum(a * v[..., None, :], axis=-1)


def task_inertia(jacobian: np.ndarray, inverse_mass: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lambda = (J M^-1 J^T)^-1 ``(B, k, k)`` and M^-1 J^T ``(B, n, k)`` of Jacobians ``(B, k, n)``.

    The inverse is a pseudo-inverse that drops eigenvalues below :data:`LAMBDA_RTOL` of the largest.
    """
    minv_jt = matmul(inverse_mass, np.swapaxes(jacobian, -1, -2))
    inverse = matmul(jacobian, minv_jt)
    return np.linalg.pinv(inverse, rcond=LAMBDA_RTOL, hermitian=True), minv_jt


@CONTROLLERS.register("osc")
class OperationalSpace(Controller):
    """Operational-space control; gains kp, ko (1/s^2, one each), zeta (one), kn (Nm/rad, per joint)."""

    gain_names = ("kp", "ko", "zeta", "kn")
    scalar_gains = frozenset({"kp", "ko", "zeta"})
    gravity_compensation_default = None
    needs = frozenset({"task_space", "inverse_mass_matrix", "mass_matrix", "bias"})
    description = (
        "tau = J^T Lambda (Kp e + Kd edot + xddot_ref) + N^T (Kn (q0 - q) - Dn qdot) + b(q, qdot)   "
        "(task space, Kd = 2 zeta sqrt(Kp))"
    )

    def reset(self, ctx: ControlContext) -> None:
        rows = self.gain_rows(ctx.shape)
        zeta = rows["zeta"][:, :1]
        stiffness = np.concatenate(
            [np.repeat(rows["kp"][:, :1], 3, axis=1), np.repeat(rows["ko"][:, :1], 3, axis=1)], 1
        )
        self._kp, self._kd = stiffness, 2.0 * zeta * np.sqrt(stiffness)  # (B, 6)
        self._kn, self._zeta2 = rows["kn"], 2.0 * zeta  # (B, n), (B, 1)
        self._eye = np.eye(ctx.shape[1])

    def torque(self, ctx: ControlContext) -> np.ndarray:
        k = 3 if ctx.quat_ref is None else 6
        error = ctx.x_ref - ctx.ee_position
        if k == 6:
            error = np.concatenate([error, orientation_error(ctx.quat_ref, ctx.ee_quat)], axis=1)
        rate = ctx.xdot_ref[:, :k] - ctx.ee_velocity[:, :k]
        accel = self._kp[:, :k] * error + self._kd[:, :k] * rate + ctx.xddot_ref[:, :k]
        J = ctx.jacobian[:, :k, :]
        J_T = np.swapaxes(J, 1, 2)
        inertia, minv_jt = task_inertia(J, ctx.inverse_mass_matrix)
        tau = matvec(J_T, matvec(inertia, accel))
        if ctx.shape[1] > k:
            damping = self._zeta2 * np.sqrt(self._kn * np.diagonal(ctx.mass_matrix, axis1=1, axis2=2))
            posture = self._kn * (ctx.posture - ctx.q_meas) - damping * ctx.qdot_est
            projector = self._eye - matmul(J_T, np.swapaxes(matmul(minv_jt, inertia), 1, 2))
            tau = tau + matvec(projector, posture)
        return tau + ctx.bias
