"""What a controller is handed at every control tick: one :class:`ControlContext` (numpy only)."""

from __future__ import annotations

import numpy as np

ON_REQUEST = ("mass_matrix", "bias", "task_space", "inverse_mass_matrix", "gravity_ref", "mass_matrix_ref", "bias_ref")
"""Context fields computed only for controllers that name them in :attr:`Controller.needs` (MuJoCo calls per tick):
the nominal model's M, M^-1 and bias forces and the end effector at the measured state, and its g, M and bias
forces at the reference.

``task_space`` stands for the end effector's fields (:data:`TASK_SPACE_FIELDS`) and the Cartesian
reference's (:data:`TASK_REFERENCE_FIELDS`), which only a ``cartesian`` task has."""

TASK_SPACE_FIELDS = ("ee_position", "ee_quat", "ee_velocity", "jacobian")
"""The end effector at the measured state, for a law whose :attr:`Controller.needs` names ``"task_space"``."""

TASK_REFERENCE_FIELDS = ("x_ref", "quat_ref", "xdot_ref", "xddot_ref", "posture")
"""The Cartesian reference, for the same laws."""


class ControlContext:
    """The controller's view of B >= 1 rollouts at one tick; the engine owns it.

    The engine makes one context per run and updates it in place before every tick, so a
    controller must not keep references to its arrays across ticks (copy what it needs). Arrays
    are ``(B, n)``: B rollouts (1 for a single run), n controlled joints.

    Attributes:
        dt: control period, s (the engine's; the same for the whole run).
        t: time of this tick, s (``k * dt``).
        q_ref: reference position, rad.
        qdot_ref: reference velocity, rad/s (zeros while the reference holds a set-point).
        qddot_ref: reference acceleration, rad/s^2 (likewise).
        q_meas: measured position (sensor model applied), rad.
        qdot_est: velocity estimate, the backward difference of ``q_meas``, rad/s (0 at tick 0).
        error: ``q_ref - q_meas``, rad.
        error_and_qdot: ``(2, B, n)``: ``error`` and ``qdot_est`` stacked (they are its two rows),
            for laws that shape both with one elementwise function call.
        gravity: g(q_meas), Nm: the nominal model's gravity torque at the measured position, only
            computed when the controller uses it (:attr:`Controller.uses_gravity`), zeros otherwise.
        mass_matrix: M(q_meas), kg m^2, ``(B, n, n)``: the nominal model's joint-space inertia
            (armature included) at the measured position; only for a controller whose
            :attr:`Controller.needs` names ``"mass_matrix"``, else None.
        bias: the nominal model's bias forces at (q_meas, qdot_est), Nm: Coriolis, centrifugal
            and gravity, C(q, qdot) qdot + g(q) (MuJoCo's ``qfrc_bias``); only for a controller
            whose :attr:`Controller.needs` names ``"bias"``, else None.
        inverse_mass_matrix: M(q_meas)^-1, 1/(kg m^2), ``(B, n, n)``: from MuJoCo's factorisation of the
            nominal model's inertia (``mj_solveM``; uncontrolled joints, if any, move freely under it);
            only for a controller whose :attr:`Controller.needs` names ``"inverse_mass_matrix"``, else None.
        gravity_ref: g(q_ref), Nm: the nominal model's gravity torque at the reference position
            (a PD + g(q_d) law's feed-forward); only for a controller whose :attr:`Controller.needs`
            names ``"gravity_ref"``, else None.
        mass_matrix_ref: M(q_ref), kg m^2, ``(B, n, n)``; only with ``"mass_matrix_ref"`` in
            :attr:`Controller.needs`, else None.
        bias_ref: the bias forces at (q_ref, qdot_ref), Nm, C(q_ref, qdot_ref) qdot_ref + g(q_ref);
            only with ``"bias_ref"`` in :attr:`Controller.needs`, else None.
        tau: a ``(B, n)`` buffer a controller may write its torque into and return (the engine's
            command buffer, the actuators' controls themselves): returning it saves a copy.

    The task-space fields, for a controller whose :attr:`Controller.needs` names ``"task_space"``
    (on a ``cartesian`` task; else each is None). World frame; 6-vectors are linear then angular:

    Attributes:
        ee_position: the end effector's position at q_meas, m, ``(B, 3)``.
        ee_quat: its orientation, unit quaternion (w, x, y, z), ``(B, 4)``.
        ee_velocity: its velocity J(q_meas) qdot_est, ``(B, 6)``: m/s, then rad/s.
        jacobian: J(q_meas), ``(B, 6, n)``: m/rad (linear rows), then rad/rad (angular rows).
        x_ref: the reference position, m, ``(B, 3)``.
        quat_ref: the reference orientation, ``(B, 4)``; None when the task leaves the orientation free.
        xdot_ref: the reference velocity, ``(B, 6)``, m/s then rad/s (the angular part zero when free).
        xddot_ref: the reference acceleration, ``(B, 6)``, m/s^2 then rad/s^2.
        posture: the arm's start pose, rad, ``(B, n)``: where a null-space posture term may pull (for a
            ``cartesian`` task, the IK solution of the path's start nearest the task's ``q0``).
    """

    __slots__ = (
        "dt", "t", "q_ref", "qdot_ref", "qddot_ref", "q_meas", "qdot_est", "error", "error_and_qdot", "gravity",
        "mass_matrix", "bias", "inverse_mass_matrix", "gravity_ref", "mass_matrix_ref", "bias_ref", "tau",
        *TASK_SPACE_FIELDS, *TASK_REFERENCE_FIELDS,
    )  # fmt: skip

    def __init__(self, shape: tuple[int, int], *, dt: float, gravity: np.ndarray | None = None) -> None:
        self.dt = float(dt)
        self.t = 0.0
        self.error_and_qdot = np.zeros((2, *shape))
        self.error, self.qdot_est = self.error_and_qdot[0], self.error_and_qdot[1]
        self.q_ref = np.zeros(shape)
        self.qdot_ref = np.zeros(shape)
        self.qddot_ref = np.zeros(shape)
        self.q_meas = np.zeros(shape)
        self.gravity = np.zeros(shape) if gravity is None else gravity
        self.mass_matrix: np.ndarray | None = None
        self.bias: np.ndarray | None = None
        self.inverse_mass_matrix: np.ndarray | None = None
        for name in (*TASK_SPACE_FIELDS, *TASK_REFERENCE_FIELDS):
            setattr(self, name, None)
        self.gravity_ref: np.ndarray | None = None
        self.mass_matrix_ref: np.ndarray | None = None
        self.bias_ref: np.ndarray | None = None
        self.tau = np.zeros(shape)

    @property
    def shape(self) -> tuple[int, int]:
        """``(B, n)``."""
        return self.q_meas.shape  # type: ignore[return-value]
