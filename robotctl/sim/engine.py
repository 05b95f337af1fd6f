"""The sampled-data engine: B >= 1 closed-loop rollouts of one arm under a digital controller.

One engine serves a single run (B = 1) and a batch (the candidates of a tuning iteration, the
samples of a sweep) with the same code and the same floating-point operations, so a rollout's
numbers do not depend on the company it runs in. At every control tick ``k`` (``t_k = k dt``):

1. the sensor model reads the true joint positions (encoders: whole counts; plus Gaussian noise
   drawn in advance from a seed, if asked for), ``(B, n)``;
2. the velocity estimate is the backward difference of successive measurements (0 at tick 0);
3. the controller gets one :class:`~robotctl.control.ControlContext`: t, q_ref(t_k) and its
   derivatives qdot_ref, qddot_ref (zeros for a reference that only holds set-points), q_meas,
   qdot_est, q~ = q_ref - q_meas and, if it uses it, the nominal model's g(q_meas); a controller
   that declares it (:attr:`~robotctl.control.Controller.needs`) also gets the nominal model's
   M(q_meas) and bias forces at (q_meas, qdot_est) (:class:`~robotctl.sim.physics.Dynamics`),
   g, M and the bias forces at the reference (q_ref, qdot_ref), and the task-space context: the end
   effector's pose, velocity and Jacobian, M(q_meas)^-1 and the Cartesian reference
   (:class:`~robotctl.sim.task_space.TaskSpace`), each computed for such a law alone
   (:mod:`robotctl.sim.requests`): a law that declares nothing costs nothing more;
4. its torque is clipped to the actuator limits and held (zero-order hold) for the
   ``dt / physics_dt`` physics steps until the next tick; with a control delay of ``d`` ticks
   (``delay_ticks``) the torque computed at tick ``k`` is the one applied at tick ``k + d``, and
   zero torque is applied before the first one arrives.

One more sample is taken at ``t_K = T`` (measured and computed, not applied), so the logs have
``K + 1`` rows covering ``[0, T]``. The engine owns ``dt``: it hands it to the controller
(:attr:`ControlContext.dt`) and refuses a period that is not a whole number of physics steps.

Divergence (a non-finite torque, or a MuJoCo warning) is checked per rollout every
:data:`CHUNK_TICKS` ticks by one :class:`~robotctl.sim.divergence.DivergenceCheck`, which locates
the exact tick; a diverged rollout stops stepping and keeps its rows up to its last good tick.
A law robotctl does not ship is checked as it runs (:mod:`robotctl.sim.faults`): an exception in
its ``reset`` or ``torque``, an output that is not a real ``(B, n)`` array, or a non-finite torque
stops its rollouts at that tick with status ``failed`` and a message naming its file, class, tick
and what was wrong; the laws robotctl ships pay nothing for it.
Ctrl-C stops every rollout at the current tick, keeps what was finished, and marks them
interrupted. Nothing in the tick loop allocates: every array is a preallocated buffer of one
shape ``(B, n)``, so each numpy call costs its minimum (about 0.2 us).

Seams for what varies between rollouts: ``models`` (one compiled model per rollout, e.g. from
``mujoco.MjSpec`` edits; the controller's g(q) stays the nominal model's), per-rollout references
(a list of schedules), per-rollout gains (``(B, n)`` controller gains), the sensor model
(``sensors``: its quantisation constants, :meth:`~robotctl.sensors.Encoders.quantum`, one row per
rollout if they differ, and the measurement noise, pre-drawn from a seed per rollout as a
``(K + 1, B, n)`` array added in the tick), and the actuation step between the torque and the
physics step (``after`` in the tick: where the control delay applies the torque of ``d`` ticks before).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from itertools import repeat

import mujoco
import numpy as np
from mujoco.batch import SimulationError

from robotctl.control import ControlContext, Controller
from robotctl.errors import RobotctlError, whole_number
from robotctl.logs import Status, Trajectory
from robotctl.robot import Robot
from robotctl.sensors import Encoders
from robotctl.sim.compiled import CompiledTicks
from robotctl.sim.divergence import Divergence, DivergenceCheck
from robotctl.sim.faults import LawFault, checked_reset, checked_torque, failure_message, is_built_in
from robotctl.sim.physics import BatchPhysics, DataPhysics, Gravity, make_physics
from robotctl.sim.requests import Evaluators, Requested
from robotctl.sim.rollouts import Rollouts
from robotctl.tasks import Schedule
from robotctl.timing import substeps_of

CHUNK_TICKS = 400
"""Ticks between divergence checks and progress updates (1 s of control at 2.5 ms)."""

Progress = Callable[[int, int], None]
"""``progress(done_ticks, total_ticks)``, called after every chunk of ticks."""


class Engine:
    """Reusable: B rollouts of ``robot`` at control period ``control_dt`` (s); create once, run many.

    ``sensors`` defaults to the robot's encoders. ``threads`` step the physics (results do not
    depend on it). ``delay_ticks``: whole control periods between computing a torque and applying
    it. ``models`` gives each rollout a model of its own, a variant of the robot's (same
    layout and time step; :meth:`Robot.adopt` checks it and normalises a copy). The models are
    copied when the engine is made: later edits are not seen. ``kinetic_energy``: B > 1 rollouts also log the
    arm's kinetic energy at every tick, MuJoCo's ``mj_energyVel`` of the true state as the physics computes it
    (:attr:`Rollouts.kinetic_energy <robotctl.sim.rollouts.Rollouts.kinetic_energy>`), when the controlled joints
    are all the arm's (:func:`~robotctl.sim.physics.make_physics`); a single rollout only on the compiled route
    (:mod:`robotctl.sim.compiled`). Otherwise none is logged.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        control_dt: float,
        size: int = 1,
        sensors: Encoders | None = None,
        threads: int = 1,
        models: Sequence[mujoco.MjModel] | None = None,
        delay_ticks: int = 0,
        kinetic_energy: bool = False,
    ) -> None:
        size = whole_number(size, what="batch size", minimum=1)
        self.delay_ticks = whole_number(delay_ticks, what="delay_ticks")
        if models is not None and len(models) != size:
            raise RobotctlError(f"models: expected one per rollout ({size}), found {len(models)}")
        robot = robot.copy()
        self.robot, self.size, self.control_dt = robot, int(size), float(control_dt)
        self.substeps = substeps_of(self.control_dt, robot.model.opt.timestep)
        step = robot.model.opt.timestep
        for i, m in enumerate(models or ()):
            if m.opt.timestep != step:
                raise RobotctlError(f"models[{i}]: physics step {m.opt.timestep:g} s, expected the robot's {step:g} s")
        self.sensors = sensors if sensors is not None else Encoders(robot.encoder_counts)
        adopted = [robot.adopt(m, where=f"models[{i}]") for i, m in enumerate(models or ())]
        self.torque_limits = np.stack([lim for _, lim in adopted]) if adopted else robot.torque_limits
        """``(n,)`` Nm, or ``(B, n)`` with per-rollout models."""
        physics_models = [m for m, _ in adopted] if adopted else None
        self.physics = make_physics(
            robot, self.size, threads=threads, models=physics_models, kinetic_energy=kinetic_energy
        )
        self._gravity: tuple[Gravity, Gravity] | None = None
        self._gravity_rows: list[Gravity] | None = None
        self.evaluators = Evaluators(robot, self.size)
        """The nominal model's evaluators of the context fields laws ask for (:mod:`robotctl.sim.requests`)."""

    def gravity_slots(self) -> tuple[Gravity, Gravity]:
        """Two evaluators of the nominal model's g(q) for B rollouts (this tick's and the last one's)."""
        if self._gravity is None:
            self._gravity = (Gravity(self.robot, self.size), Gravity(self.robot, self.size))
        return self._gravity

    def gravity_rows(self) -> list[Gravity]:
        """One evaluator of the nominal model's g(q) per rollout (each an ``MjData`` and its three MuJoCo calls), for
        the compiled tick of a batch (:mod:`robotctl.sim.compiled`); made on first use and kept."""
        if self._gravity_rows is None:
            self._gravity_rows = [Gravity(self.robot, 1) for _ in range(self.size)]
        return self._gravity_rows

    def run(
        self, controller: Controller, schedule: Schedule | Sequence[Schedule], *, progress: Progress | None = None
    ) -> Rollouts:
        """Run every rollout through ``schedule`` (one, or one per rollout of equal length) under ``controller``.

        A MuJoCo error (``mujoco.FatalError``) in a tick stops the rollouts there (``diverged``, the ticks before
        kept); one before the first tick, where MuJoCo cannot start the run, is a :class:`RobotctlError`.
        """
        try:
            run = _Run(self, controller, schedule)
        except mujoco.FatalError as error:
            raise RobotctlError(f"MuJoCo cannot start the run: {mujoco_error_text(str(error))}") from None
        return run.execute(progress)


def mujoco_error_text(error: str) -> str:
    """MuJoCo's error message (``mujoco.FatalError``'s, several lines) in one line: its first, and where it says its
    memory arena ran out, what to change."""
    text = error.strip().splitlines()[0].strip() if error.strip() else "(no message)"
    if "<size memory" in error:
        text += '; increase <size memory="..."/> in the model\'s MJCF'
    return text


def simulate(
    robot: Robot,
    controller: Controller,
    schedule: Schedule,
    *,
    control_dt: float,
    encoders: Encoders | None = None,
    delay_ticks: int = 0,
    progress: Progress | None = None,
) -> Trajectory:
    """One rollout (B = 1) of ``controller`` on ``robot`` through ``schedule``, as a :class:`Trajectory`."""
    engine = Engine(robot, control_dt=control_dt, sensors=encoders, delay_ticks=delay_ticks)
    return engine.run(controller, schedule, progress=progress).trajectory(0)


def _contiguous(a: np.ndarray) -> bool:
    return bool(a.flags.c_contiguous)


def _references(
    schedule: Schedule | Sequence[Schedule], dt: float, size: int
) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray] | None]:
    """(q0 ``(B, n)``, reference ``(K + 1, B, n)``, its velocity and acceleration ``(K + 1, B, n)`` or None)
    of one schedule for all rollouts, or one each; None when no schedule's reference moves."""
    schedules = [schedule] if isinstance(schedule, Schedule) else list(schedule)
    if len(schedules) not in (1, size):
        raise RobotctlError(f"schedules: expected one, or one per rollout ({size}), found {len(schedules)}")
    ticks = {s.n_ticks(dt) for s in schedules}
    if len(ticks) != 1:
        raise RobotctlError(
            f"schedules: every rollout's schedule must have the same length; found {sorted(ticks)} ticks"
        )
    q0 = np.stack([s.q0 for s in schedules])
    ref = np.stack([s.reference(dt) for s in schedules], axis=1)
    shape = (ref.shape[0], size, ref.shape[2])

    def per_rollout(a: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(np.broadcast_to(a, shape))

    rates = [s.reference_rates(dt) for s in schedules]
    moving = None
    if any(r is not None for r in rates):
        zeros = np.zeros(ref.shape[:1] + ref.shape[2:])
        velocity, acceleration = (
            per_rollout(np.stack([zeros if r is None else r[i] for r in rates], axis=1)) for i in (0, 1)
        )
        moving = velocity, acceleration
    return np.ascontiguousarray(np.broadcast_to(q0, shape[1:])), per_rollout(ref), moving


def _cartesian_references(
    schedule: Schedule | Sequence[Schedule], dt: float, size: int
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray]:
    """The end effector's reference of one schedule for all rollouts, or one each: position ``(K + 1, B, 3)``,
    orientation ``(K + 1, B, 4)`` (None when free), velocity and acceleration ``(K + 1, B, 6)``."""
    schedules = [schedule] if isinstance(schedule, Schedule) else list(schedule)
    refs = [s.cartesian_reference(dt) for s in schedules]
    if any(r is None for r in refs):
        raise RobotctlError("a controller that needs the task-space context runs on a cartesian task only")
    if len({r.rows for r in refs}) != 1:
        raise RobotctlError("schedules: every rollout's path must hold an orientation, or none")

    def stacked(field: str) -> np.ndarray:
        a = np.stack([getattr(r, field) for r in refs], axis=1)
        return np.ascontiguousarray(np.broadcast_to(a, (a.shape[0], size, a.shape[2])))

    quat = None if refs[0].quat is None else stacked("quat")
    return stacked("position"), quat, stacked("velocity"), stacked("acceleration")


class _Run:
    """One run of an engine: the logs, the context, the tick loop and the bookkeeping of statuses.

    Every tick's arithmetic runs on contiguous ``(B, n)`` buffers (numpy's cost on a strided view of
    MuJoCo's state rows is about three times that on a contiguous array); MuJoCo's memory is only
    copied into and out of. The true positions are copied into their log row and read from there;
    measured positions live in two alternating buffers (this tick's and the previous one's, for
    the backward difference), which for a single rollout are the position inputs of two
    :class:`Gravity` evaluators themselves, so measuring is writing g's input; the torque is
    written straight into the actuators' controls when those are contiguous (a single rollout),
    and MuJoCo clamps it to the limits.
    """

    def __init__(self, engine: Engine, controller: Controller, schedule: Schedule | Sequence[Schedule]) -> None:
        B, n, dt = engine.size, engine.robot.n_joints, engine.control_dt
        self.engine, self.controller, self.shape, self.physics = engine, controller, (B, n), engine.physics
        q0, self.ref, self.rates = _references(schedule, dt, B)
        self.K = self.ref.shape[0] - 1
        self.time = np.arange(self.K + 1) * dt
        self.q_true, self.qdot_true, self.tau_cmd = (np.full((self.K + 1, B, n), np.nan) for _ in range(3))
        self.kinetic = None if self.physics.energy is None else np.full((self.K + 1, B), np.nan)
        self.status = np.full(B, Status.OK, dtype=object)
        self.rows = np.full(B, self.K + 1)
        self.messages = [""] * B
        self.active = np.ones(B, dtype=bool)
        self.ids: np.ndarray | None = None  # None: every rollout steps
        self.slots = engine.gravity_slots() if controller.uses_gravity else None
        direct = self.slots is not None and all(_contiguous(s.q) and _contiguous(s.g) for s in self.slots)
        if self.slots is not None and not direct:  # measurements are copied in: one evaluator serves
            self.slots = (self.slots[0], self.slots[0])
        self.measured = [s.q for s in self.slots] if direct else [np.zeros(self.shape), np.zeros(self.shape)]
        self.copy_gravity = self.slots is not None and not direct  # measurements to g's inputs, g back
        self.quantum = engine.sensors.quantum(self.shape)
        self.noise = engine.sensors.draw_noise(self.K + 1, B)  # (K + 1, B, n) rad, or None
        self.delay = engine.delay_ticks
        # the torques applied, tick by tick: the commanded ones, or with a delay those of d ticks before
        self.applied = self.tau_cmd if not self.delay else np.zeros_like(self.tau_cmd)
        self.inv_dt = np.full(self.shape, 1.0 / dt)
        self.ctx = ControlContext(self.shape, dt=dt)
        needs = controller.needs
        self.requested = Requested.of(engine.evaluators, needs, self.ctx)
        self.cartesian = None
        if "task_space" in needs:
            self.cartesian = _cartesian_references(schedule, dt, B)
            self.ctx.posture = q0
        ctrl = self.physics.ctrl
        self.direct_ctrl = ctrl is not None and _contiguous(ctrl) and not self.delay
        self.ctx.tau = ctrl if self.direct_ctrl else np.zeros(self.shape)
        self.physics.start(q0)
        self.check = DivergenceCheck(self.physics, time=self.time, substeps=engine.substeps, applied=self.applied)
        self.user_law = not is_built_in(controller)
        self.torque = checked_torque(controller, self.shape) if self.user_law else controller.torque
        self.fault: LawFault | None = None  # what the user law did wrong, once it did
        self.plain = self._plain_route()
        if not self.user_law:
            controller.reset(self.ctx)
        else:
            try:
                checked_reset(controller, self.ctx)
            except LawFault as fault:
                self.fault = fault
        self.compiled = CompiledTicks.of(self) if self._seamless() else None
        """The plain route's ticks in one compiled call per chunk, where they apply (:mod:`robotctl.sim.compiled`)."""
        if self.compiled is not None and self.compiled.kinetic is not None:
            self.kinetic = self.compiled.kinetic

    def _seamless(self) -> bool:
        """Whether the run uses none of the tick's seams: rollouts whose joints and actuators are contiguous, under a
        law robotctl ships that asks for nothing but (perhaps) g(q), without noise, delay or a moving reference."""
        return (
            self.physics.q is not None
            and self.physics.v is not None
            and self.physics.ctrl is not None
            and not self.delay
            and self.noise is None
            and self.rates is None
            and self.requested is None
            and self.cartesian is None
            and not self.user_law
        )

    def _plain_route(self) -> bool:
        """Whether the ticks take :meth:`_plain_ticks`: one rollout on its ``MjData``, without seams
        (:meth:`_seamless`), its torque written into the controls, its g(q), if used, the two slots' three MuJoCo
        calls."""
        gravity = self.slots is None or (not self.copy_gravity and all(s.data is not None for s in self.slots))
        one = self.shape[0] == 1 and isinstance(self.physics, DataPhysics) and self.direct_ctrl
        return one and self._seamless() and gravity

    def execute(self, progress: Progress | None) -> Rollouts:
        """Every chunk of ticks, then the closing sample; Ctrl-C and divergence end rollouts early.

        Ctrl-C inside a chunk keeps every tick before it; anywhere else (between chunks, during the
        divergence check, during the closing sample) it keeps the ticks already checked.
        """
        K, k = self.K, 0  # k: ticks run and checked
        if self.fault is not None:  # the law's reset failed: nothing ran
            return self._failed(0)
        with np.errstate(all="ignore"):  # a diverging rollout may overflow; its rows are dropped
            try:
                # the "previous" measurement of tick 0 is its own, so its velocity estimate is 0
                noise0 = None if self.noise is None else self.noise[0]
                np.copyto(self.measured[1], self.engine.sensors.measure(self.physics.positions(), noise0))
                while k < K and self.active.any():
                    stop = min(k + CHUNK_TICKS, K)
                    self.check.chunk_starts()
                    done = self._ticks(k, stop)
                    cut = done < stop and self.fault is None  # Ctrl-C, perhaps after tick done's physics
                    self._diverged(self.check.check(k, done, self.tau_cmd, self.active, interrupted=cut))
                    if self.fault is not None:
                        return self._failed(done)
                    if done < stop:
                        return self._interrupted(done)
                    k = stop
                    if progress is not None:
                        progress(k, K)
                if self.active.any() and self._ticks(K, K + 1, closing=True) == K:
                    return self._failed(K) if self.fault is not None else self._interrupted(K)
                if self.active.any() and self.compiled is not None and self.compiled.kinetic is not None:
                    self.kinetic[K] = self.physics.kinetic_energy_now()  # (no physics step starts from it)
            except KeyboardInterrupt:
                return self._interrupted(k)
        return self._rollouts()

    def _ticks(self, start: int, stop: int, *, closing: bool = False) -> int:
        """Ticks ``[start, stop)``; returns the first tick not finished (``stop`` unless Ctrl-C came).

        ``closing``: the sample at t = T, measured and computed but never applied.
        """
        if self.compiled is not None and not closing:
            return self.compiled(start, stop)
        if self.plain and not closing:
            return self._plain_ticks(start, stop)
        ctx, torque, inv_dt, physics, ids = self.ctx, self.torque, self.inv_dt, self.physics, self.ids
        error, qdot, tau_buffer = ctx.error, ctx.qdot_est, ctx.tau
        qm, prev = self.measured[start % 2], self.measured[1 - start % 2]
        slot, slot_prev = (self.slots[start % 2], self.slots[1 - start % 2]) if self.slots else (None, None)
        copy_gravity, g_buffer = self.copy_gravity, ctx.gravity
        exact, gather, actuate = self.quantum is None, physics.q is None or physics.v is None, not self.direct_ctrl
        after = closing or actuate  # anything to do between the torque and the physics step
        counts_per_rad, rad_per_count = self.quantum or (None, None)
        step, (s0, s1, s2) = physics.step, physics.step_args(ids, self.engine.substeps)
        subtract, multiply, rint = np.subtract, np.multiply, np.rint
        qt, vt = physics.q, physics.v
        noisy, delay, applied = self.noise is not None, self.delay, self.applied
        energy, kinetic = self.physics.energy, self.kinetic
        noise = self.noise[start:stop] if noisy else self.time[start:stop]  # (a placeholder without noise)
        requested, moving, cartesian = self.requested, self.rates is not None, None
        if self.cartesian is not None:
            cartesian = zip(*(repeat(None) if a is None else a[start:stop] for a in self.cartesian), strict=False)
        rates = zip(self.rates[0][start:stop], self.rates[1][start:stop], strict=True) if moving else None
        rows = zip(
            range(start, stop), self.ref[start:stop], self.time[start:stop].tolist(), self.q_true[start:stop],
            self.qdot_true[start:stop], self.tau_cmd[start:stop], applied[start:stop], noise, strict=True,
        )  # fmt: skip
        K = self.K
        k = start
        try:
            for k, rk, t, q_row, v_row, tau_row, applied_row, noise_row in rows:  # noqa: B007 - k is read after
                if gather:
                    qt, vt = physics.positions(), physics.velocities()
                q_row[...] = qt  # the true positions: logged, and read from the log (contiguous)
                v_row[...] = vt
                if energy is not None:
                    kinetic[k] = energy
                if exact:
                    np.copyto(qm, q_row)
                else:  # Encoders.measure, inlined: whole counts
                    multiply(q_row, counts_per_rad, qm)
                    rint(qm, qm)
                    multiply(qm, rad_per_count, qm)
                if noisy:
                    np.add(qm, noise_row, qm)
                subtract(qm, prev, qdot)
                multiply(qdot, inv_dt, qdot)
                subtract(rk, qm, error)
                if slot is not None:
                    if copy_gravity:
                        slot.q[...] = qm
                        slot.compute(ids)
                        g_buffer[...] = slot.g
                    else:
                        slot.compute(ids)
                        ctx.gravity = slot.g
                if moving:
                    ctx.qdot_ref, ctx.qddot_ref = next(rates)
                if requested is not None:
                    requested.compute(qm, qdot, rk, ctx.qdot_ref, ids)
                if cartesian is not None:
                    ctx.x_ref, ctx.quat_ref, ctx.xdot_ref, ctx.xddot_ref = next(cartesian)
                ctx.t, ctx.q_ref, ctx.q_meas = t, rk, qm
                tau = torque(ctx)
                if tau is not tau_buffer:
                    tau_buffer[...] = tau
                tau_row[...] = tau_buffer
                if after:
                    if closing:
                        break
                    if delay:
                        if k + delay <= K:
                            applied[k + delay] = tau_buffer
                        physics.actuate(applied_row)
                    else:
                        physics.actuate(tau_buffer)
                try:
                    step(s0, s1, s2)
                except SimulationError as failure:  # some of a batch's rollouts failed in tick k; the others ran it
                    self.mujoco_failed(start, k, self.failing(failure, stepping=True))
                    if not self.active.any():
                        return stop
                    ids = self.ids
                    s0, s1, s2 = physics.step_args(ids, self.engine.substeps)
                qm, prev, slot, slot_prev = prev, qm, slot_prev, slot
        except KeyboardInterrupt:
            return k
        except LawFault as fault:  # a user law's (checked_torque): tick k is not kept
            self.fault = fault
            return k
        except (mujoco.FatalError, SimulationError) as failure:  # MuJoCo could not go on (its arena ran out, say)
            self.mujoco_failed(start, k, self.failing(failure), closing=closing)
        return stop

    def _plain_ticks(self, start: int, stop: int) -> int:
        """:meth:`_ticks` on the plain route (:meth:`_plain_route`): the same operations on the same buffers in the
        same order, so the same numbers to the bit, without the branches and seams the route does not use.

        The true state is logged and measured straight from MuJoCo's (contiguous) rows, g(q) is the three
        MuJoCo calls of :class:`Gravity` made here, and the torque is written into the actuators' controls.
        """
        ctx, torque, inv_dt, physics = self.ctx, self.torque, self.inv_dt, self.physics
        error, qdot, tau = ctx.error, ctx.qdot_est, ctx.tau
        qt, vt, q_log, v_log, tau_log = physics.q, physics.v, self.q_true, self.qdot_true, self.tau_cmd
        qm, prev = self.measured[start % 2], self.measured[1 - start % 2]
        exact = self.quantum is None
        counts_per_rad, rad_per_count = self.quantum or (None, None)
        step, (s0, s1, s2) = physics.step, physics.step_args(None, self.engine.substeps)
        subtract, multiply, rint, copyto = np.subtract, np.multiply, np.rint, np.copyto
        kinematics, com_pos, rne = mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_rne
        slot = slot_prev = None
        if self.slots is not None:  # (MjData, bias, g) of this tick's measurement and the last one's
            gm = self.slots[0].model
            slot, slot_prev = ((s.data, s.bias, s.g) for s in (self.slots[start % 2], self.slots[1 - start % 2]))
        k = start
        try:
            times = self.time[start:stop].tolist()  # Python floats, as the context's t (a chunk at a time)
            for k, rk, t in zip(range(start, stop), self.ref[start:stop], times, strict=True):  # noqa: B007
                q_log[k] = qt
                v_log[k] = vt
                if exact:
                    copyto(qm, qt)
                else:
                    multiply(qt, counts_per_rad, qm)
                    rint(qm, qm)
                    multiply(qm, rad_per_count, qm)
                subtract(qm, prev, qdot)
                multiply(qdot, inv_dt, qdot)
                subtract(rk, qm, error)
                if slot is not None:
                    gd, bias, ctx.gravity = slot
                    kinematics(gm, gd)
                    com_pos(gm, gd)
                    rne(gm, gd, 0, bias)
                ctx.t, ctx.q_ref, ctx.q_meas = t, rk, qm
                out = torque(ctx)
                if out is not tau:
                    tau[...] = out
                tau_log[k] = tau
                step(s0, s1, s2)
                qm, prev, slot, slot_prev = prev, qm, slot_prev, slot
        except KeyboardInterrupt:
            return k
        except mujoco.FatalError as failure:
            self.mujoco_failed(start, k, {0: str(failure)})
        return stop

    def _diverged(self, found: list[Divergence]) -> None:
        """Mark the rollouts that diverged; a user law's non-finite torque is its fault (``failed``)."""
        for d in found:
            if d.non_finite is not None and self.user_law:
                fault = LawFault("torque", f"returned a non-finite torque ({d.non_finite})")
                message = failure_message(self.controller, fault, tick=d.tick, t=self.time[d.tick])
                status = Status.FAILED
            else:
                status, message = Status.DIVERGED, d.message
            self.status[d.member], self.rows[d.member], self.messages[d.member] = status, d.rows, message
            self.active[d.member] = False
        if found:
            self.ids = np.flatnonzero(self.active)

    def _failed(self, k: int) -> Rollouts:
        """The user law failed at tick ``k``: every rollout still running stops there, its ticks before kept."""
        assert self.fault is not None
        message = failure_message(self.controller, self.fault, tick=k, t=self.time[k])
        for i in np.flatnonzero(self.active):
            self.status[i], self.rows[i], self.messages[i] = Status.FAILED, k, message
        return self._rollouts()

    def failing(self, error: Exception, *, stepping: bool = False) -> dict[int, str]:
        """The rollouts a MuJoCo error (``mujoco.FatalError`` of one rollout, ``mujoco.batch.SimulationError`` of some
        of a batch's) stopped, with each one's message. ``stepping``: the error came from the physics step of a
        batch, which names the simulations that failed (the others ran the step); otherwise the tick was cut short,
        and every active rollout stops."""
        if stepping and isinstance(error, SimulationError) and isinstance(self.physics, BatchPhysics):
            return {int(i): self.physics.error(int(i)) or str(error) for i in error.ids}
        return {int(i): str(error) for i in np.flatnonzero(self.active)}

    def mujoco_failed(self, start: int, k: int, failing: dict[int, str], *, closing: bool = False) -> None:
        """MuJoCo raised an error in tick ``k`` of the chunk from ``start`` for the rollouts of ``failing`` (each with
        MuJoCo's message): each diverged there, its ticks before ``k`` kept, unless it diverged earlier in the chunk
        (:class:`DivergenceCheck`, as at the chunk's end); the others go on. ``closing``: in the closing sample."""
        members = np.array(sorted(failing), dtype=int)
        mask = np.zeros(self.shape[0], dtype=bool)
        mask[members] = True
        earlier = [] if closing else self.check.check(start, k, self.tau_cmd, mask & self.active, interrupted=True)
        self._diverged(earlier)
        for i in members:
            if not self.active[i]:
                continue
            message = f"diverged at t = {self.time[k]:.4f} s (MuJoCo error: {mujoco_error_text(failing[i])})"
            self.status[i], self.rows[i], self.messages[i] = Status.DIVERGED, k, message
            self.active[i] = False
        self.ids = np.flatnonzero(self.active)

    def _interrupted(self, k: int) -> Rollouts:
        for i in np.flatnonzero(self.active):
            self.status[i], self.rows[i] = Status.INTERRUPTED, k
            self.messages[i] = f"interrupted at t = {self.time[k]:.4f} s"
        return self._rollouts()

    def _rollouts(self) -> Rollouts:
        return Rollouts(
            time=self.time,
            q_ref=self.ref,
            q_true=self.q_true,
            qdot_true=self.qdot_true,
            tau_cmd=self.tau_cmd,
            status=self.status,
            rows=self.rows,
            messages=self.messages,
            torque_limits=self.engine.torque_limits,
            control_dt=self.engine.control_dt,
            sensors=self.engine.sensors,
            noise=self.noise,
            delay_ticks=self.delay,
            kinetic_energy=self.kinetic,
        )
