"""The sampled-data closed loop the engine runs, linearised at one pose: the tick-to-tick map and its modes.

One control tick of :mod:`robotctl.sim.engine`, in deviations from an operating point:

1. the encoders read the joint positions, ``qm_k = P x_k`` (quantisation is left out: one count
   is 1e-6 to 1e-5 rad on the shipped arms, a limit on precision, not on stability);
2. the velocity estimate is the backward difference ``(qm_k - qm_(k-1)) / T``;
3. the law (:mod:`robotctl.analysis.law`, its own code differenced) gives ``tau_k = D (qm_k,
   qdot_k) + C s_k`` and its memory ``s_(k+1) = A s_k + B (qm_k, qdot_k)``;
4. the torque is clipped: a joint whose torque at the operating point lies beyond its limit feeds
   nothing back (slope 0); with a control delay of ``d`` ticks the torque applied now is the one of
   ``d`` ticks before (a shift register of d torques);
5. the torque is held over the ``N = T / physics_dt`` physics steps of the tick: MuJoCo's own
   transition Jacobians (``mjd_transitionFD``, centred) of each step, taken along the steps,
   composed: ``x_(k+1) = Phi x_k + Gamma u_k``, with ``Phi = A_N ... A_1`` and ``Gamma`` the sum of
   ``A_N ... A_(i+1) B_i`` (the zero-order hold of the semi-implicit steps, not of a continuous arm).

The state ``z = (x, qm_(k-1), s, delayed torques)`` (x MuJoCo's ``2 nv + na`` tangent state of the
simulated arm: payloads and scaled friction included) moves by one matrix ``z_(k+1) = M z_k``; the
loop is asymptotically stable at the pose iff the spectral radius of M is below 1. The pose is
linearised as if held: the reference at the pose (its velocity and acceleration for a moving
reference), the arm on it, the torque the plant needs there by MuJoCo's inverse dynamics.

Dry friction (``frictionloss``) is left out of the plant: it is a bounded force, which holds a
joint near rest (:mod:`robotctl.analysis.friction` says how near) but cannot hold back a loop
that is unstable without it; MuJoCo's soft friction constraint would otherwise enter the
linearisation as a stiff damper that is not there once the joint moves. Damping, armature, joint
springs, contacts and limits active at the pose are MuJoCo's own.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np

from robotctl.analysis.law import LinearLaw
from robotctl.robot import Robot

FD_EPS = 1e-6
"""Perturbation of ``mjd_transitionFD`` (centred differences)."""

INVOLVED = 0.3
"""A joint is involved in a mode when its share of the mode's motion is at least this fraction of the largest share."""


def friction_variant(model: mujoco.MjModel, robot: Robot, held: frozenset[int]) -> mujoco.MjModel:
    """A copy of ``model`` with MuJoCo's control clamp off (the loop clips torques itself) and dry friction only on
    the controlled joints ``held`` (indices; none: dry friction off)."""
    m = copy.deepcopy(model)
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL)
    if held:
        keep = np.zeros(m.nv, dtype=bool)
        keep[np.asarray(robot.dof_adr)[sorted(held)]] = True
        m.dof_frictionloss[~keep] = 0.0
    else:
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS)
    return m


@dataclass(frozen=True)
class PlantPoint:
    """The simulated arm held at one pose: its tick map and the torque that holds it there.

    ``Phi`` ``(nx, nx)``, ``Gamma`` ``(nx, n)`` (per N m of each controlled actuator) and ``Force``
    ``(nx, n)`` (per N m of generalised force on each controlled joint, held over the tick) as in
    the module docstring; ``position_rows`` and ``velocity_rows`` the rows of x that are the
    controlled joints' positions and velocities; ``hold`` ``(n,)`` Nm the actuators' torque that
    gives the reference's acceleration there (dry friction left out).
    """

    Phi: np.ndarray
    Gamma: np.ndarray
    Force: np.ndarray
    position_rows: np.ndarray
    velocity_rows: np.ndarray
    hold: np.ndarray


class ArmLinearisation:
    """Tick maps of the simulated arm ``plant`` (a :class:`Robot` on the simulated model) at ``substeps`` physics
    steps per tick: dry friction off, or on for the joints a friction force holds (:meth:`at`'s ``held``)."""

    def __init__(self, plant: Robot, *, substeps: int) -> None:
        self.plant, self.substeps = plant, int(substeps)
        self._models: dict[frozenset[int], tuple[mujoco.MjModel, mujoco.MjData]] = {}
        self._at_rest: dict[tuple[bytes, int], PlantPoint] = {}
        free = self.model(frozenset())
        self._data = mujoco.MjData(free)
        self.per_unit = actuator_moments(free, plant)
        self.per_force = np.linalg.inv(self.per_unit)
        self._gravity = plant.gravity_function()
        self._bias_data = mujoco.MjData(free)
        self._moving, self._resting = np.zeros(free.nv), np.zeros(free.nv)
        joints = np.asarray(plant.joint_ids)
        self._spring = free.jnt_stiffness[joints].copy()
        self._spring_at = free.qpos_spring[np.asarray(plant.qpos_adr)].copy()

    def model(self, held: frozenset[int]) -> mujoco.MjModel:
        """The analysis model with dry friction on the joints ``held`` only (cached)."""
        return self._variant(held)[0]

    def _variant(self, held: frozenset[int]) -> tuple[mujoco.MjModel, mujoco.MjData]:
        if held not in self._models:
            m = friction_variant(self.plant.model, self.plant, held)
            self._models[held] = (m, mujoco.MjData(m))
        return self._models[held]

    def hold(self, q: np.ndarray, qdot: np.ndarray, qddot: np.ndarray) -> np.ndarray:
        """The actuator torques (Nm, ``(n,)``) giving ``qddot`` at ``q``, ``qdot``: ``mj_inverse``, no dry friction."""
        m, d, r = self.model(frozenset()), self._data, self.plant
        d.qpos[r.qpos_adr], d.qvel[:], d.qacc[:] = q, 0.0, 0.0
        d.qvel[r.dof_adr], d.qacc[r.dof_adr] = qdot, qddot
        mujoco.mj_inverse(m, d)
        return self.per_force @ d.qfrc_inverse[r.dof_adr]

    def velocity_force(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """The generalised force on the controlled joints from their motion (Coriolis, centrifugal: MuJoCo's bias
        forces at ``qdot`` less those at rest), Nm, ``(n,)``: what a linearisation at rest leaves out."""
        m, d, r = self.model(frozenset()), self._bias_data, self.plant
        d.qpos[r.qpos_adr], d.qvel[r.dof_adr] = q, qdot
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        mujoco.mj_rne(m, d, 0, self._moving)
        d.qvel[:] = 0.0
        mujoco.mj_comVel(m, d)
        mujoco.mj_rne(m, d, 0, self._resting)
        return (self._resting - self._moving)[r.dof_adr]

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """The controlled joints' block of the mass matrix at ``q``, ``(n, n)`` kg m^2 (``mj_fullM``, armature in)."""
        m, d, r = self.model(frozenset()), self._bias_data, self.plant
        d.qpos[r.qpos_adr] = q
        mujoco.mj_fwdPosition(m, d)
        dense = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, dense)
        return dense[np.ix_(r.dof_adr, r.dof_adr)]

    def rest_hold(self, q: np.ndarray) -> np.ndarray:
        """:meth:`hold` at rest, cheaply: the actuator torques that balance gravity and the joints' springs at ``q``."""
        return self.per_force @ (self._gravity(q) + self._spring * (q - self._spring_at))

    def at_rest(self, q: np.ndarray, held: int) -> PlantPoint:
        """:meth:`at` at rest at ``q``, cached by pose and held set (``held``: a bit per controlled joint)."""
        key = (q.tobytes(), held)
        if key not in self._at_rest:
            zeros = np.zeros(q.size)
            joints = frozenset(j for j in range(q.size) if held >> j & 1)
            self._at_rest[key] = self.at(q, zeros, zeros, held=joints)
        return self._at_rest[key]

    def at(
        self, q: np.ndarray, qdot: np.ndarray, qddot: np.ndarray, *, held: frozenset[int] = frozenset()
    ) -> PlantPoint:
        """The tick map at ``q``, ``qdot``, ``qddot`` (rad, rad/s, rad/s^2, ``(n,)``), the torque ``hold`` applied:
        MuJoCo's transition Jacobians of each physics step of the tick, along the steps, composed."""
        r = self.plant
        hold = self.hold(q, qdot, qddot)
        m, d = self._variant(held)
        mujoco.mj_resetData(m, d)
        dofs, acts = np.asarray(r.dof_adr), np.asarray(r.actuator_ids)
        d.qpos[r.qpos_adr], d.qvel[dofs], d.ctrl[acts] = q, qdot, hold
        mujoco.mj_forward(m, d)
        nx = 2 * m.nv + m.na
        A, B = np.zeros((nx, nx)), np.zeros((nx, m.nu))
        Phi, Gamma = np.eye(nx), np.zeros((nx, len(acts)))
        for _ in range(self.substeps):
            mujoco.mjd_transitionFD(m, d, FD_EPS, True, A, B, None, None)
            Phi = A @ Phi
            Gamma = A @ Gamma + B[:, acts]
            mujoco.mj_step(m, d)
        return PlantPoint(Phi, Gamma, Gamma @ self.per_force, dofs.copy(), m.nv + dofs, hold)


def actuator_moments(model: mujoco.MjModel, robot: Robot) -> np.ndarray:
    """``(n, n)``: the generalised force on each controlled joint per unit control of each controlled actuator."""
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    out = np.empty((robot.n_joints, robot.n_joints))
    for i, a in enumerate(robot.actuator_ids):
        d.ctrl[:] = 0.0
        d.ctrl[a] = 1.0
        mujoco.mj_fwdActuation(model, d)
        out[:, i] = d.qfrc_actuator[robot.dof_adr]
    return out


@dataclass(frozen=True)
class Mode:
    """One eigenvalue of the tick map: ``value`` (complex), and what it means over time.

    ``decay_s``: the time its amplitude takes to fall by e (inf at or beyond the unit circle; negative
    when it grows: the time to grow by e); ``frequency_hz``: its oscillation (Nyquist, 1 / (2 T), for
    a negative real value: a sign flip every tick); ``damping_ratio`` of the equivalent continuous
    pole; ``joints``: the joints whose positions move in it (each at least :data:`INVOLVED` of the largest).
    """

    value: complex
    decay_s: float
    frequency_hz: float
    damping_ratio: float
    joints: tuple[str, ...]

    @property
    def magnitude(self) -> float:
        """|value|: the factor its amplitude is multiplied by every tick."""
        return float(abs(self.value))

    def describe(self) -> str:
        """One phrase: the magnitude, the oscillation and the joints."""
        where = "+".join(self.joints) if self.joints else "the law's memory"
        wave = f"{self.frequency_hz:.3g} Hz" if self.frequency_hz > 0 else "not oscillating"
        return f"|lambda| = {self.magnitude:.5f} ({wave}, damping ratio {self.damping_ratio:.3g}) on {where}"


@dataclass(frozen=True)
class TickMap:
    """The closed loop at one pose: ``matrix`` ``(N, N)`` over the state ``z`` of the module docstring.

    ``positions`` (``(n, N)``) reads the joints' position deviations from z.
    """

    matrix: np.ndarray
    positions: np.ndarray
    control_dt: float
    joint_names: tuple[str, ...]

    def modes(self) -> list[Mode]:
        """Every eigenvalue, the largest magnitude first."""
        values, vectors = np.linalg.eig(self.matrix)
        order = np.argsort(-np.abs(values), kind="stable")
        return [self._mode(values[i], vectors[:, i]) for i in order]

    def spectral_radius(self) -> float:
        """The largest |eigenvalue|: a deviation grows or shrinks by this factor per tick in the long run."""
        return float(np.max(np.abs(np.linalg.eigvals(self.matrix))))

    def _mode(self, value: complex, vector: np.ndarray) -> Mode:
        T = self.control_dt
        magnitude, angle = abs(value), abs(float(np.angle(value)))
        if magnitude == 0.0:
            decay, ratio = 0.0, 1.0
        else:
            rate = np.log(magnitude)
            decay = np.inf if rate == 0.0 else -T / rate
            ratio = float(-rate / np.hypot(rate, angle))
        share = np.abs(self.positions @ vector)
        top = float(share.max())
        joints = tuple(
            name for name, s in zip(self.joint_names, share, strict=True) if top > 1e-12 and s >= INVOLVED * top
        )
        return Mode(complex(value), float(decay), angle / (2 * np.pi * T), ratio, joints)


def tick_map(
    plant: PlantPoint, law: LinearLaw, *, limits: np.ndarray, delay_ticks: int, control_dt: float,
    joint_names: tuple[str, ...],
) -> TickMap:  # fmt: skip
    """Assemble the closed-loop map of the module docstring from the plant and the law at one pose."""
    n, T, d = law.n, control_dt, int(delay_ticks)
    nx, r = plant.Phi.shape[0], law.A.shape[0]
    P = np.zeros((n, nx))
    P[np.arange(n), plant.position_rows] = 1.0
    clip = (np.abs(plant.hold) < limits).astype(float)
    size = nx + n + r + d * n
    ix, ip, js, jw = 0, nx, nx + n, nx + n + r  # offsets of x, qm_prev, s, the delayed torques
    # the law's inputs u = (qm, qdot) as rows over z
    U = np.zeros((2 * n, size))
    U[:n, ix : ix + nx] = P
    U[n:, ix : ix + nx] = P / T
    U[n:, ip : ip + n] = -np.eye(n) / T
    torque = law.D @ U
    torque[:, js : js + r] += law.C
    clipped = clip[:, None] * torque
    M = np.zeros((size, size))
    applied = clipped if d == 0 else np.eye(n, size, jw)  # the oldest delayed torque
    M[ix : ix + nx] = plant.Phi @ np.eye(nx, size, ix) + plant.Gamma @ applied
    M[ip : ip + n] = P @ np.eye(nx, size, ix)
    if r:
        M[js : js + r] = law.A @ np.eye(r, size, js) + law.B @ U
    if d:
        for i in range(d - 1):
            M[jw + i * n : jw + (i + 1) * n] = np.eye(n, size, jw + (i + 1) * n)
        M[jw + (d - 1) * n : jw + d * n] = clipped
    positions = np.zeros((n, size))
    positions[:, ix : ix + nx] = P
    return TickMap(M, positions, float(control_dt), tuple(joint_names))
