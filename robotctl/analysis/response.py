"""A set-point segment as the linearised loop runs it, clipped, with dry friction: the check's model of a run.

From the state the engine starts a segment in (the arm at rest at its start, the first velocity
estimate 0, the law's memory as its reset leaves it, no delayed torque yet), tick by tick:

- **anchors.** The arm and the law are linearised about the pose the modelled arm is at: the
  nearest anchor within :data:`ANCHOR_SPACING` rad of it on every joint, or a new one there. At an
  anchor the arm is MuJoCo's tick map (:class:`~robotctl.analysis.loop.ArmLinearisation`) about
  rest with the holding torque, the law its own torque and direct Jacobian there, the reference on
  the set-point (:class:`~robotctl.analysis.law.LawLineariser`); the law's memory is its
  realisation at the goal. So the model's loop is the loop at the pose where the arm is: a loop
  unstable at some pose chatters there, as the run does;
- the law's torque is clipped to the limits and delayed as the engine does;
- **dry friction** is MuJoCo's own behaviour in two regimes. A joint that slides feels -F_s sign(v)
  (the arm's map without dry friction, plus that force held over the tick). A joint at rest whose net
  torque (applied, less what holds the arm where it is: ``mj_inverse``) is within F_s is held:
  MuJoCo's soft friction constraint then lets it creep, which the arm's map linearised with that
  joint's friction on reproduces (a damper of some 20-400 Nm s/rad on the shipped arms). A sliding
  joint is held when its velocity reverses with its net torque within F_s; a held one slides when
  its net torque exceeds F_s.

The encoders quantise what the law measures, as in the engine; their noise is left out. The arm's
map is linearised at rest, and the forces of its motion (Coriolis, centrifugal: MuJoCo's bias forces)
are added at each tick. ``benchmarks/check_calibration.py`` measures how often what it predicts happens.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from robotctl.analysis.friction import creep_damping
from robotctl.analysis.law import LawLineariser, LinearLaw, OperatingPoint
from robotctl.analysis.loop import ArmLinearisation, PlantPoint
from robotctl.sensors import Encoders

ANCHOR_SPACING = 0.05
"""rad: anchors lie on a grid of this spacing; the modelled arm uses the anchor of the grid cell it is in."""

QUIET_SPEED = 0.02
"""rad/s: below this on every joint the forces of the arm's motion are left out, and the model may glide."""

QUIET_TICKS = 5
"""Ticks without a discrete change (anchor, held set, clipping) after which the model glides (:func:`trajectory`)."""

MOVING_GLIDE = 40
"""Ticks a glide lasts at most while the arm moves faster than :data:`QUIET_SPEED` (its motion's forces held)."""

SPEED_CHANGE = 0.25
"""A moving glide stops where a joint's velocity has changed by this fraction of the fastest at its start."""

BLOCK = 64
"""Ticks stepped one by one at the start of a glide; the rest follow a block at a time."""

STIFFNESS_STEP = 1e-6
"""rad: central differences of the holding torque for a glide's static stiffness."""


@dataclass(frozen=True)
class StepResponse:
    """The modelled segment; times in s from the segment's start, arrays ``(K + 1, n)`` (rad, Nm).

    ``error`` is ``q_d - q``; ``torque`` the law's, before clipping; ``applied`` what the arm got
    (its last row, the closing sample's, is never applied: zeros).
    """

    time: np.ndarray
    error: np.ndarray
    torque: np.ndarray
    applied: np.ndarray

    def clipping_time(self, limits: np.ndarray) -> np.ndarray:
        """Per joint, the end (s) of the last tick whose torque lies beyond the limit (0: never), ``(n,)``."""
        out = np.zeros(self.torque.shape[1])
        dt = float(self.time[1] - self.time[0]) if len(self.time) > 1 else 0.0
        for j in range(out.size):
            beyond = np.flatnonzero(np.abs(self.torque[:-1, j]) > limits[j])
            out[j] = self.time[beyond[-1]] + dt if beyond.size else 0.0
        return out


@dataclass
class _Anchor:
    """One linearisation pose of the model (a grid point): the law's torque and direct Jacobian there, the arm's
    maps by held set (a bit per joint), and the static stiffness of its holding torque (on first use)."""

    q: np.ndarray
    torque: np.ndarray
    Dq: np.ndarray
    Dv: np.ndarray
    hold: np.ndarray
    maps: dict[int, PlantPoint] = field(default_factory=dict)
    stiffness: np.ndarray | None = None


class _Model:
    """The modelled segment's state and its tick (see the module docstring); :meth:`run` fills the logs."""

    def __init__(
        self, arm: ArmLinearisation, lineariser: LawLineariser, memory: LinearLaw, *, start: np.ndarray,
        goal: np.ndarray, t0: float, ticks: int, delay_ticks: int, encoders: Encoders | None,
    ) -> None:  # fmt: skip
        n = goal.size
        self.arm, self.lineariser, self.memory, self.goal, self.t0 = arm, lineariser, memory, goal, t0
        self.n, self.T, self.ticks, self.delay = n, lineariser.dt, ticks, int(delay_ticks)
        self.limits, self.friction = arm.plant.torque_limits, arm.plant.frictionloss
        self.bits = 1 << np.arange(n)
        self.anchors: dict[tuple[int, ...], _Anchor] = {}
        self.measure = (lambda q: q) if encoders is None else encoders.measure
        self.may_hold = self.friction > 0
        self.creep = self.friction / creep_damping(arm, goal)  # the fastest creep, rad/s: slower, friction holds
        self.q = np.asarray(start, float).copy()
        self.anchor = self.anchor_at(self.q, None)
        first = self.plant(self.anchor, np.zeros(n, bool))
        self.pos, self.vel = first.position_rows, first.velocity_rows
        self.x = np.zeros(first.Phi.shape[0])  # the arm's tangent state about the anchor (others about qpos0)
        self.s = np.zeros(memory.A.shape[0])
        self.previous, self.v_before = self.measure(self.q), np.zeros(n)
        self.pending = deque([np.zeros(n)] * self.delay)  # the engine applies 0 until the first delayed torque
        self.held = np.zeros(n, bool)
        self.error, self.torque = np.empty((ticks + 1, n)), np.empty((ticks + 1, n))
        self.applied = np.zeros((ticks + 1, n))

    def anchor_at(self, q: np.ndarray, current: _Anchor | None) -> _Anchor:
        """The anchor of the grid cell ``q`` is in (``current`` if ``q`` is still in its cell)."""
        if current is not None and np.abs(q - current.q).max() <= 0.5 * ANCHOR_SPACING:
            return current
        cell = tuple(np.rint(q / ANCHOR_SPACING).astype(int).tolist())
        if cell not in self.anchors:
            centre, zeros = np.array(cell, dtype=float) * ANCHOR_SPACING, np.zeros(self.n)
            torque, D = self.lineariser.direct(OperatingPoint(self.t0, self.goal, zeros, zeros, centre, zeros))
            hold = self.arm.rest_hold(centre).copy()
            self.anchors[cell] = _Anchor(centre, torque, D[:, : self.n].copy(), D[:, self.n :].copy(), hold)
        return self.anchors[cell]

    def plant(self, a: _Anchor, held: np.ndarray) -> PlantPoint:
        """The arm's map at anchor ``a`` with dry friction on the ``held`` joints."""
        key = int(self.bits @ held)
        if key not in a.maps:
            a.maps[key] = self.arm.at_rest(a.q, key)
        return a.maps[key]

    def run(self) -> StepResponse:
        """Tick by tick; once the model is quiet, :meth:`_glide` runs it in blocks until something changes."""
        k, quiet = 0, 0
        while True:
            changed = self._tick(k)
            if k == self.ticks:
                break
            k += 1
            quiet = 0 if changed else quiet + 1
            if quiet >= QUIET_TICKS and k < self.ticks:
                k, quiet = self._glide(k), 0
        return StepResponse(np.arange(self.ticks + 1) * self.T, self.error, self.torque, self.applied)

    def _tick(self, k: int) -> bool:
        """Tick ``k``; whether anything discrete changed in it (anchor, held set, clipping)."""
        a_before, held_before = self.anchor, self.held
        self.anchor = a = self.anchor_at(self.q, self.anchor)
        q, x = self.q, self.x
        measured = self.measure(q)
        qdot = (measured - self.previous) / self.T
        tau = a.torque + a.Dq @ (measured - a.q) + a.Dv @ qdot
        m = self.memory
        if m.C.size:
            tau += m.C @ self.s
            self.s = m.A @ self.s + m.B @ np.concatenate([measured - self.goal, qdot])
        self.error[k], self.torque[k] = self.goal - q, tau
        if k == self.ticks:
            return False
        clips = bool(np.any(np.abs(tau) > self.limits))
        self.pending.append(np.clip(tau, -self.limits, self.limits))
        applied = self.pending.popleft()
        self.applied[k] = applied
        net = applied - self.arm.rest_hold(q)
        within = np.abs(net) <= self.friction
        v = x[self.vel].copy()
        if k == 0:  # at rest at the start: held where the net torque is within the friction
            held = self.may_hold & within
        else:  # a sliding joint whose velocity reversed (or creeps) is held if it can be; a held one slides if not
            held = self.may_hold & within & (self.held | (v * self.v_before <= 0.0) | (np.abs(v) <= self.creep))
        self.held = held
        sliding = self.may_hold & ~held
        force = np.where(sliding, -self.friction * np.sign(np.where(v != 0.0, v, net)), 0.0)
        fast = float(np.abs(v).max(initial=0.0)) > QUIET_SPEED
        if fast:
            force = force + self.arm.velocity_force(q, v)
        p = self.plant(a, held)
        x[self.pos] = q - a.q
        self.x = p.Phi @ x + p.Gamma @ (applied - p.hold) + p.Force @ force
        self.previous, self.v_before = measured, v
        self.q = a.q + self.x[self.pos]
        return clips or a is not a_before or not np.array_equal(held, held_before)

    def _glide(self, k: int) -> int:
        """From tick ``k`` on, while nothing changes, in blocks of the affine tick map (quantisation left out).

        While the arm moves faster than :data:`QUIET_SPEED`, the forces of its motion are held at their value
        at tick ``k`` for at most :data:`MOVING_GLIDE` ticks. Returns the first tick not yet run: where
        something would change (anchor, held set, clipping, a sliding joint's direction, the speed), or the last.
        """
        n, a, held = self.n, self.anchor, self.held
        p = self.plant(a, held)
        if a.stiffness is None:
            a.stiffness = _stiffness(self.arm, a.q)
        v = self.x[self.vel].copy()
        sliding = self.may_hold & ~held
        force = np.where(sliding, -self.friction * np.sign(v), 0.0)
        speed = float(np.abs(v).max(initial=0.0))
        moving = speed > QUIET_SPEED
        if moving:
            force = force + self.arm.velocity_force(self.q, v)
        horizon = min(self.ticks - k, MOVING_GLIDE) if moving else self.ticks - k
        H, layout = _affine_map(p, a, self.memory, force, goal=self.goal, delay=self.delay, T=self.T)
        w = np.concatenate([self.x, self.previous, self.s, *self.pending, [1.0]])
        w[layout.x][self.pos] = self.q - a.q
        rows = trajectory(H, w, horizon)  # rows[i]: the state at the start of tick k + i
        xs = rows[:, layout.x]
        q = a.q + xs[:, self.pos]
        vs = xs[:, self.vel]
        qdot = (q - rows[:, layout.previous]) / self.T
        tau = a.torque + (q - a.q) @ a.Dq.T + qdot @ a.Dv.T
        if self.memory.C.size:
            tau += rows[:, layout.memory] @ self.memory.C.T
        applied = tau if not self.delay else rows[:, layout.pending][:, :n]
        net = applied - (a.hold + (q - a.q) @ a.stiffness.T)
        change = (
            np.any(np.abs(tau) > self.limits, axis=1)
            | (np.abs(q - a.q).max(axis=1) > 0.5 * ANCHOR_SPACING)
            | np.any(held & (np.abs(net) > self.friction), axis=1)
            | np.any(sliding & (vs * v <= 0.0), axis=1)
            | np.any(sliding & (np.abs(vs) <= self.creep) & (np.abs(net) <= self.friction), axis=1)
            | (np.abs(vs - v).max(axis=1, initial=0.0) > (SPEED_CHANGE * speed if moving else QUIET_SPEED))
        )
        stop = int(np.argmax(change)) if change.any() else len(rows) - 1
        if stop == 0:
            return k
        last = k + stop  # ticks k .. last - 1 are accepted; tick ``last`` runs one by one
        self.error[k:last], self.torque[k:last] = self.goal - q[:stop], tau[:stop]
        self.applied[k:last] = applied[:stop]
        end = rows[stop]
        self.x, self.previous = end[layout.x].copy(), end[layout.previous].copy()
        self.s = end[layout.memory].copy()
        self.q = a.q + self.x[self.pos]
        self.v_before = rows[stop - 1, layout.x][self.vel].copy()
        if self.delay:
            buffer = end[layout.pending]
            self.pending = deque(buffer[i * n : (i + 1) * n].copy() for i in range(self.delay))
        return last


@dataclass(frozen=True)
class _Layout:
    """Where each part of the modelled state lies in the affine map's state vector."""

    x: slice
    previous: slice
    memory: slice
    pending: slice


def _affine_map(
    p: PlantPoint, a: _Anchor, memory: LinearLaw, force: np.ndarray, *, goal: np.ndarray, delay: int, T: float
) -> tuple[np.ndarray, _Layout]:
    """One tick of the model with nothing changing, as one matrix over ``(x, previous, memory, pending, 1)``."""
    n, nx, r = goal.size, p.Phi.shape[0], memory.A.shape[0]
    layout = _Layout(slice(0, nx), slice(nx, nx + n), slice(nx + n, nx + n + r),
                     slice(nx + n + r, nx + n + r + delay * n))  # fmt: skip
    size = nx + n + r + delay * n + 1
    one = size - 1
    P = np.zeros((n, size))
    P[np.arange(n), p.position_rows] = 1.0  # q - a.q
    previous = np.eye(n, size, layout.previous.start)
    qdot = (P - previous) / T
    qdot[:, one] += a.q / T
    torque = a.Dq @ P + a.Dv @ qdot + memory.C @ np.eye(r, size, layout.memory.start)
    torque[:, one] += a.torque
    applied = torque if not delay else np.eye(n, size, layout.pending.start)
    H = np.zeros((size, size))
    H[layout.x] = p.Phi @ np.eye(nx, size, 0) + p.Gamma @ applied
    H[layout.x, one] += p.Force @ force - p.Gamma @ p.hold
    H[layout.previous] = P
    H[layout.previous, one] += a.q
    if r:
        qm = P.copy()
        qm[:, one] += a.q - goal
        H[layout.memory] = memory.A @ np.eye(r, size, layout.memory.start) + memory.B @ np.vstack([qm, qdot])
    if delay:
        start = layout.pending.start
        for i in range(delay - 1):
            H[start + i * n : start + (i + 1) * n] = np.eye(n, size, start + (i + 1) * n)
        H[start + (delay - 1) * n : start + delay * n] = torque
    H[one, one] = 1.0
    return H, layout


def _stiffness(arm: ArmLinearisation, q: np.ndarray) -> np.ndarray:
    """d (holding torque at rest) / d q at ``q``, ``(n, n)`` Nm/rad: gravity's and the springs' stiffness."""
    n = q.size
    out = np.empty((n, n))
    for j in range(n):
        step = np.zeros(n)
        step[j] = STIFFNESS_STEP
        out[:, j] = (arm.rest_hold(q + step) - arm.rest_hold(q - step)) / (2 * STIFFNESS_STEP)
    return out


def trajectory(H: np.ndarray, w0: np.ndarray, ticks: int) -> np.ndarray:
    """``w_k = H^k w0`` for k = 0..ticks, ``(ticks + 1, size)``: :data:`BLOCK` states one by one, then each
    block the previous one times ``H^BLOCK``."""
    out = np.empty((ticks + 1, w0.size))
    out[0] = w0
    first = min(BLOCK, ticks + 1)
    for k in range(1, first):
        out[k] = H @ out[k - 1]
    jump = np.linalg.matrix_power(H, BLOCK).T
    for k in range(first, ticks + 1, BLOCK):
        stop = min(k + BLOCK, ticks + 1)
        out[k:stop] = out[k - BLOCK : stop - BLOCK] @ jump
    return out


def step_response(
    arm: ArmLinearisation,
    lineariser: LawLineariser,
    memory: LinearLaw,
    *,
    start: np.ndarray,
    goal: np.ndarray,
    t0: float,
    ticks: int,
    delay_ticks: int,
    encoders: Encoders | None = None,
) -> StepResponse:
    """The modelled segment over ``ticks`` ticks from rest at ``start`` to the set-point ``goal`` (rad, ``(n,)``).

    ``memory`` is the law linearised at the goal (its memory is used); ``t0`` the segment's start (s);
    ``encoders`` quantise what the law measures, as in the engine (their noise is left out; None: exact).
    """
    model = _Model(arm, lineariser, memory, start=start, goal=goal, t0=t0, ticks=ticks, delay_ticks=delay_ticks,
                   encoders=encoders)  # fmt: skip
    return model.run()
