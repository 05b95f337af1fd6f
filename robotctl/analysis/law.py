"""A control law linearised through its own code: finite differences of its ticks, and its memory as a state space.

The law is any :class:`~robotctl.control.Controller` (a built-in or a user's): it is run on a
copy of itself, on one context of ``1 + 4 n`` rows filled the way the engine fills it (the
nominal model's g(q), and every field the law asks for, by the engine's own evaluators through the
engine's own binding, :mod:`robotctl.sim.requests`: M(q) and the bias forces at each row's measured
state, g, M and the bias forces at the reference, the end effector's pose, velocity and Jacobian;
a Cartesian task's reference at the tick's time). Row 0 holds the operating
point; rows ``1 + 2 i`` and ``2 + 2 i`` move input ``i`` of ``u = (q_meas, qdot_est)`` (2 n inputs)
by +-eps at the first tick only. Central differences of the torques at tick 0 give the law's
direct Jacobian ``D = d tau / d u`` (``(n, 2 n)``); at the later ticks, where every row gets the
operating point again, they give its Markov parameters ``Y_k = C A^(k-1) B``, which are exactly zero
for a law without memory (the rows compute the same numbers). A law with memory (PID's integral,
a user's filter) is realised from them by the eigensystem realisation algorithm (a Hankel matrix
of the Markov parameters, its SVD truncated at a relative 1e-9): ``s_(k+1) = A s_k + B u_k``,
``tau_k = tau_op + D u_k + C s_k``, the state ``s`` of the smallest dimension that reproduces the
law's response (for PID one integrator per joint, A = I).

The law's state at the operating point is the one :meth:`~robotctl.control.Controller.reset`
leaves; a law with memory is linearised about the state its reset gives (for a linear law such as
PID the state does not change the Jacobian).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from robotctl.control import ControlContext, Controller
from robotctl.robot import Robot
from robotctl.sim.physics import Gravity
from robotctl.sim.requests import Evaluators, Requested
from robotctl.tasks import Schedule

HANKEL_BLOCKS = 6
"""Block rows (and columns) of the Hankel matrix: a law's memory of up to ``6 n`` states is realised."""

RANK_TOLERANCE = 1e-9
"""Singular values of the Hankel matrix below this fraction of the largest (or of ``|D|``) are rounding."""


@dataclass(frozen=True)
class OperatingPoint:
    """Where a law is linearised: the reference and what the law measures there (rad, rad/s, rad/s^2; ``(n,)``)."""

    t: float
    q_ref: np.ndarray
    qdot_ref: np.ndarray
    qddot_ref: np.ndarray
    q_meas: np.ndarray
    qdot_est: np.ndarray


@dataclass(frozen=True)
class LinearLaw:
    """``tau_k = torque + D u_k + C s_k``, ``s_(k+1) = A s_k + B u_k``, ``u = (q_meas, qdot_est)`` deviations.

    Shapes: ``torque`` ``(n,)`` Nm, ``D`` ``(n, 2 n)``, ``A`` ``(r, r)``, ``B`` ``(r, 2 n)``, ``C``
    ``(n, r)``; r = 0 for a law without memory.
    """

    torque: np.ndarray
    D: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    @property
    def n(self) -> int:
        """Joints."""
        return self.D.shape[0]

    @property
    def stiffness(self) -> np.ndarray:
        """-d tau / d q_meas at the tick, ``(n, n)`` Nm/rad: the law's spring (PID: Kp + Ki dt)."""
        return -self.D[:, : self.n]

    @property
    def damping(self) -> np.ndarray:
        """-d tau / d qdot_est, ``(n, n)`` Nm s/rad: the law's damper."""
        return -self.D[:, self.n :]

    @property
    def integrates(self) -> bool:
        """Whether the law's memory holds an integrator of the position (a state mode at 1 that the position feeds)."""
        if self.A.size == 0:
            return False
        values, vectors = np.linalg.eig(self.A)
        left = np.linalg.inv(vectors)
        at_one = np.abs(values - 1.0) < 1e-6
        return bool(np.any(np.abs(left[at_one] @ self.B[:, : self.n]) > 1e-9))


class LawProbe:
    """A copy of ``controller`` on a context of ``rows`` rows, ticked the way the engine ticks it.

    ``robot`` is the arm as the controller knows it (its nominal g, M and bias forces, its end
    effector); ``schedule`` the task, whose Cartesian reference a task-space law reads (at the tick's
    time, and its start pose as the posture), as the engine gives it.
    """

    def __init__(
        self, controller: Controller, robot: Robot, *, control_dt: float, rows: int, schedule: Schedule | None = None
    ) -> None:
        n = robot.n_joints
        self.controller, self.shape, self.dt = copy.deepcopy(controller), (rows, n), float(control_dt)
        self.ctx = ControlContext(self.shape, dt=control_dt)
        self.gravity = Gravity(robot, rows) if self.controller.uses_gravity else None
        needs = self.controller.needs
        self.requested = Requested.of(Evaluators(robot, rows), needs, self.ctx)
        self.schedule = schedule if "task_space" in needs else None
        if self.schedule is not None:
            self.ctx.posture = np.ascontiguousarray(np.broadcast_to(schedule.q0, self.shape))
        self.reset()

    def reset(self) -> None:
        """The law's state as at the start of a run (:meth:`~robotctl.control.Controller.reset`)."""
        self.controller.reset(self.ctx)

    def tick(self, t: float, point: OperatingPoint, q_meas: np.ndarray, qdot_est: np.ndarray) -> np.ndarray:
        """The law's torques (Nm, ``(rows, n)``, a copy) for measured positions and velocities ``(rows, n)``."""
        ctx = self.ctx
        q_meas = np.ascontiguousarray(np.broadcast_to(q_meas, self.shape))
        ctx.qdot_est[...] = qdot_est
        np.subtract(np.broadcast_to(point.q_ref, self.shape), q_meas, ctx.error)
        ctx.t, ctx.q_ref, ctx.q_meas = t, np.ascontiguousarray(np.broadcast_to(point.q_ref, self.shape)), q_meas
        ctx.qdot_ref = np.ascontiguousarray(np.broadcast_to(point.qdot_ref, self.shape))
        ctx.qddot_ref = np.ascontiguousarray(np.broadcast_to(point.qddot_ref, self.shape))
        if self.gravity is not None:
            self.gravity.q[...] = q_meas
            self.gravity.compute(None)
            ctx.gravity = self.gravity.g
        if self.requested is not None:
            self.requested.compute(q_meas, ctx.qdot_est, ctx.q_ref, ctx.qdot_ref, None)
        if self.schedule is not None:
            self._cartesian_reference(t)
        return np.array(self.controller.torque(ctx), dtype=float, copy=True)

    def _cartesian_reference(self, t: float) -> None:
        """The task's Cartesian reference at ``t`` (s) in every row, as the engine sets it."""
        ref = self.schedule.cartesian_at(np.array([t]))
        if ref is None:
            raise ValueError("a controller that needs the task-space context runs on a cartesian task only")
        rows = self.shape[0]

        def each(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else np.ascontiguousarray(np.broadcast_to(a[0], (rows, a.shape[1])))

        ctx = self.ctx
        ctx.x_ref, ctx.quat_ref = each(ref.position), each(ref.quat)
        ctx.xdot_ref, ctx.xddot_ref = each(ref.velocity), each(ref.acceleration)


class LawLineariser:
    """Linearisations of one law at any operating point, on one :class:`LawProbe` of ``1 + 4 n`` rows.

    ``eps`` is the step of the central differences, scaled by each input's size (at least 1).
    """

    def __init__(
        self,
        controller: Controller,
        robot: Robot,
        *,
        control_dt: float,
        eps: float = 1e-6,
        schedule: Schedule | None = None,
    ) -> None:
        self.n, self.dt, self.eps = robot.n_joints, float(control_dt), float(eps)
        self.probe = LawProbe(controller, robot, control_dt=control_dt, rows=1 + 4 * self.n, schedule=schedule)

    def _inputs(self, point: OperatingPoint) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(the operating inputs ``(2 n,)``, their steps ``(2 n,)``, the perturbed rows ``(1 + 4 n, 2 n)``)."""
        base = np.concatenate([point.q_meas, point.qdot_est])
        step = self.eps * np.maximum(1.0, np.abs(base))
        rows = np.tile(base, (1 + 4 * self.n, 1))
        for i in range(2 * self.n):
            rows[1 + 2 * i, i] += step[i]
            rows[2 + 2 * i, i] -= step[i]
        return base, step, rows

    def _differences(self, tau: np.ndarray, step: np.ndarray) -> np.ndarray:
        return ((tau[1::2] - tau[2::2]) / (2.0 * step[:, None])).T

    def direct(self, point: OperatingPoint) -> tuple[np.ndarray, np.ndarray]:
        """(the torque ``(n,)`` Nm, D ``(n, 2 n)``) at the first tick after a reset: the law's direct Jacobian only."""
        n = self.n
        _, step, rows = self._inputs(point)
        self.probe.reset()
        tau = self.probe.tick(point.t, point, rows[:, :n], rows[:, n:])
        return tau[0].copy(), self._differences(tau, step)

    def linearise(self, point: OperatingPoint) -> LinearLaw:
        """The law's linearisation at ``point``, its memory realised (see the module docstring)."""
        n = self.n
        base, step, first = self._inputs(point)
        ticks = 2 * HANKEL_BLOCKS + 1
        markov = np.empty((ticks, n, 2 * n))
        torque = np.empty(n)
        self.probe.reset()
        for k in range(ticks):
            u = first if k == 0 else np.broadcast_to(base, first.shape)
            tau = self.probe.tick(point.t + k * self.dt, point, u[:, :n], u[:, n:])
            if k == 0:
                torque = tau[0].copy()
            markov[k] = self._differences(tau, step)
        return realise(markov, torque=torque)


def realise(markov: np.ndarray, *, torque: np.ndarray) -> LinearLaw:
    """The smallest state space with Markov parameters ``markov`` (``(K, n, m)``: D, then C A^(k-1) B).

    Eigensystem realisation: the Hankel matrices H0 = [Y_(i+j+1)] and H1 = [Y_(i+j+2)] of
    :data:`HANKEL_BLOCKS` blocks, H0 = U S V' truncated at :data:`RANK_TOLERANCE`, A = S^-1/2 U' H1 V
    S^-1/2, B = S^1/2 V' (first m columns), C = U S^1/2 (first n rows); ``torque`` (Nm, ``(n,)``) the law's
    torque at the operating point.
    """
    K, n, m = markov.shape
    D, later = markov[0], markov[1:]
    p = (K - 1) // 2
    scale = max(float(np.abs(D).max(initial=0.0)), float(np.abs(later).max(initial=0.0)))
    if p < 1 or scale == 0.0 or float(np.abs(later).max(initial=0.0)) <= RANK_TOLERANCE * scale:
        return LinearLaw(torque, D, np.zeros((0, 0)), np.zeros((0, m)), np.zeros((n, 0)))
    H0 = np.block([[later[i + j] for j in range(p)] for i in range(p)])
    H1 = np.block([[later[i + j + 1] for j in range(p)] for i in range(p)])
    U, s, Vt = np.linalg.svd(H0)
    r = int(np.count_nonzero(s > RANK_TOLERANCE * max(s[0], scale)))
    U, s, Vt = U[:, :r], s[:r], Vt[:r]
    root = np.sqrt(s)
    A = (U.T @ H1 @ Vt.T) / root[:, None] / root[None, :]
    B = root[:, None] * Vt[:, :m]
    C = U[:n] * root[None, :]
    return LinearLaw(torque, D, A, B, C)
