"""Many closed-loop runs of one arm at once: the candidates of a tuning iteration, stepped together.

:func:`simulate_batch` is :func:`robotctl.sim.loop.simulate` over a leading batch axis: ``B``
copies of the arm start from the same state and run the same schedule, each under its own row of
the controller's gains (shape ``(B, n)``). The tick semantics are exactly those of ``simulate``,
per member (see its module docstring):

1. encoders quantise the true joint positions, ``(B, n)``;
2. the velocity estimate is the backward difference of successive measured positions;
3. the controller gets ``q_ref(t_k) - q_meas``, the velocity estimate and the model's gravity torque
   at each member's own ``q_meas`` (zero velocity, ``mj_rne`` without inertial terms);
4. the torque is clipped to the actuator limits and held for the ``control_dt / physics_dt``
   physics steps until the next tick; one closing sample is taken at ``t = T``.

Divergence (a non-finite torque, or a MuJoCo warning, after which MuJoCo resets that member) is
checked per member every :data:`~robotctl.sim.loop.CHUNK_TICKS` ticks, as ``simulate`` does; a
diverged member stops stepping and keeps the rows up to its last good tick. Every member's
trajectory is bit-identical to a ``simulate`` run of the same gains (the tests check it).

The physics runs on :class:`mujoco.batch.Batch` (MuJoCo >= 4.0; the successor of the ``mjbatch``
package, which pins ``mujoco==3.14`` and does not load with MuJoCo 4): one integration-state row
per member, stepped on a C++ thread pool with the GIL released, bit-identical to one ``MjData``
per member at any thread count. Gravity at the measured positions comes from a second batch of
the same model (constraints, passive forces, actuation and sensors disabled: they do not enter
g(q)), forwarded to the velocity stage on the calling thread, so ``qfrc_bias`` at zero velocity is
exactly g(q_meas).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from robotctl.control import Controller
from robotctl.errors import RobotctlError
from robotctl.robot import Robot
from robotctl.sim.loop import (
    CHUNK_TICKS,
    STATUS_DIVERGED,
    STATUS_INTERRUPTED,
    STATUS_OK,
    Trajectory,
    rows_kept,
    substeps_of,
)
from robotctl.sim.sensors import Encoders
from robotctl.tasks import Schedule

_NWARN = int(mujoco.mjtWarning.mjNWARNING)
_STAGE_NONE = int(mujoco.mjtStage.mjSTAGE_NONE)
_STAGE_VEL = int(mujoco.mjtStage.mjSTAGE_VEL)
_NOT_IN_GRAVITY = (
    mujoco.mjtDisableBit.mjDSBL_CONSTRAINT,
    mujoco.mjtDisableBit.mjDSBL_SPRING,
    mujoco.mjtDisableBit.mjDSBL_DAMPER,
    mujoco.mjtDisableBit.mjDSBL_ACTUATION,
    mujoco.mjtDisableBit.mjDSBL_SENSOR,
)
"""Pipeline parts that do not enter g(q): the gravity batch skips them."""


def available_cores() -> int:
    """Cores this process may run on (the default number of workers)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def check_workers(workers: int | None) -> int:
    """``workers`` as a positive int, ``None`` meaning every available core."""
    if workers is None:
        return available_cores()
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise RobotctlError(f"workers: expected a whole number >= 1, found {workers!r}")
    return int(workers)


@dataclass
class BatchTrajectories:
    """The logs of ``B`` runs; per-joint arrays are ``(K + 1, B, n)`` (tick first, as logged).

    Rows after a member's last good tick hold what the loop computed before it noticed, and are
    not part of that member's trajectory: ``rows[i]`` says how many rows are.
    """

    time: np.ndarray  # (K + 1,) s
    q_ref: np.ndarray  # (K + 1, n) rad
    q_true: np.ndarray  # (K + 1, B, n) rad
    tau_cmd: np.ndarray  # (K + 1, B, n) Nm
    status: np.ndarray  # (B,) str: ok, diverged or interrupted
    rows: np.ndarray  # (B,) int, valid rows per member
    messages: list[str]
    encoders: Encoders
    torque_limits: np.ndarray  # (n,) Nm
    control_dt: float

    @property
    def size(self) -> int:
        """Number of members, B."""
        return int(self.status.shape[0])

    @property
    def ok(self) -> np.ndarray:
        """(B,) bool: members that ran to the end."""
        return self.status == STATUS_OK

    def trajectory(self, i: int) -> Trajectory:
        """Member ``i`` as a :class:`Trajectory`, exactly as ``simulate`` would have returned it."""
        traj = Trajectory.from_log(
            self.time,
            self.q_ref,
            self.q_true[:, i],
            self.tau_cmd[:, i],
            encoders=self.encoders,
            torque_limits=self.torque_limits,
            control_dt=self.control_dt,
        )
        if self.status[i] == STATUS_OK:
            return traj
        return traj.truncated(int(self.rows[i]), str(self.status[i]), self.messages[i])


class BatchSimulator:
    """Reusable batched physics for one robot and one batch size (create once, run many times).

    ``workers`` threads (default: every available core) step the members; results do not depend
    on it. The robot's model is copied when the simulator is made: later edits to it are not seen.
    """

    def __init__(self, robot: Robot, size: int, *, workers: int | None = None) -> None:
        if isinstance(size, bool) or not isinstance(size, int | np.integer) or size < 1:
            raise RobotctlError(f"batch size: expected a whole number >= 1, found {size!r}")
        self.robot = robot
        self.size = int(size)
        self.workers = check_workers(workers)
        nthread = min(self.workers, self.size)
        m = robot.model
        self._physics = mjbatch.Batch(m, self.size, nthread)
        self._qpos = self._physics.bind("qpos")
        self._ctrl = self._physics.bind("ctrl")
        self._time = self._physics.bind("time")
        self._warning = self._physics.warning  # (B, mjNWARNING, 2): lastinfo, number
        gm = copy.deepcopy(m)
        for bit in _NOT_IN_GRAVITY:
            gm.opt.disableflags |= int(bit)
        self._gravity_model = gm
        self._gravity_batch: mjbatch.Batch | None = None

    def _gravity(self) -> tuple[mjbatch.Batch, np.ndarray, np.ndarray]:
        if self._gravity_batch is None:
            # on the calling thread only: a second thread pool next to the physics one costs more
            # (its workers compete with the physics workers) than g(q) itself, ~1 us per member
            self._gravity_batch = mjbatch.Batch(self._gravity_model, self.size, 1)
        g = self._gravity_batch
        return g, g.bind("qpos"), g.bind("qfrc_bias")

    def run(
        self,
        controller: Controller,
        schedule: Schedule,
        *,
        control_dt: float,
        encoders: Encoders,
        progress: Callable[[int, int], None] | None = None,
    ) -> BatchTrajectories:
        """Run the batch once through ``schedule``; ``controller``'s gains are ``(B, n)`` or ``(n,)``.

        ``progress(done_ticks, total_ticks)`` is called after every chunk of ticks.
        """
        robot, B = self.robot, self.size
        m = robot.model
        substeps = substeps_of(control_dt, m.opt.timestep)
        n = robot.n_joints
        K = schedule.n_ticks(control_dt)
        ref = schedule.reference(control_dt)
        time = np.arange(K + 1) * control_dt
        qi, ai, di = robot.qpos_index, robot.actuator_index, robot.dof_index

        b = self._physics
        b.reset(stage=_STAGE_NONE)
        qpos, ctrl, sim_clock, warning = self._qpos, self._ctrl, self._time, self._warning
        qpos[:, qi] = schedule.q0
        b.forward()  # as simulate's mj_forward before the loop: warnings here are the baseline
        warnings_before = warning[:, :, 1].copy()
        n_warn = warnings_before.sum(axis=1)

        q_true = np.full((K + 1, B, n), np.nan)
        tau_cmd = np.full((K + 1, B, n), np.nan)
        sim_time = np.full((K + 1, B), np.nan)
        status = np.full(B, STATUS_OK, dtype=object)
        rows = np.full(B, K + 1)
        messages = [""] * B

        hi = robot.torque_limits
        lo = -hi
        inv_dt = 1.0 / control_dt
        measure = encoders.measure
        buf = np.empty((B, n))
        if controller.gravity_compensation:
            gbatch, gqpos, gbias = self._gravity()
            gbatch.reset(stage=_STAGE_NONE)

            def gravity(qm: np.ndarray) -> np.ndarray:
                """g(q_meas) of the members still stepping (``ids``, read when called), ``(B, n)``."""
                gqpos[:, qi] = qm
                gbatch.forward(ids, _STAGE_VEL)
                return gbias[:, di]

        else:
            zero = np.zeros((B, n))

            def gravity(qm: np.ndarray) -> np.ndarray:
                return zero

        torque = controller.torque
        controller.reset((B, n))
        step = b.step
        active = np.ones(B, dtype=bool)
        ids: np.ndarray | None = None  # None: every member steps
        prev = measure(qpos[:, qi])

        k = start = 0
        with np.errstate(all="ignore"):  # a diverging member may overflow; its rows are dropped
            try:
                while k < K:
                    start, stop = k, min(k + CHUNK_TICKS, K)
                    for k in range(start, stop):  # noqa: B020 - the loop variable is the tick counter
                        qt = qpos[:, qi]
                        q_true[k] = qt
                        qm = measure(qt)
                        tau = torque(ref[k] - qm, (qm - prev) * inv_dt, gravity(qm))
                        prev = qm
                        tau_cmd[k] = tau
                        np.minimum(np.maximum(tau, lo, out=buf), hi, out=buf)
                        ctrl[:, ai] = buf
                        step(ids, substeps)
                        sim_time[k] = sim_clock
                    k = stop
                    newly = self._check_chunk(
                        start, stop, active, sim_time, control_dt, tau_cmd, warning, n_warn, warnings_before, time
                    )
                    for i, bad, message in newly:
                        status[i], rows[i], messages[i] = STATUS_DIVERGED, rows_kept(bad, tau_cmd[:, i]), message
                        active[i] = False
                    if newly:
                        if not active.any():
                            break
                        ids = np.flatnonzero(active)
                    if progress is not None:
                        progress(k, K)
                else:  # the closing sample at t = T: measured and computed, not applied
                    q_true[K] = qpos[:, qi]
                    qm = measure(q_true[K])
                    tau_cmd[K] = torque(ref[K] - qm, (qm - prev) * inv_dt, gravity(qm))
            except KeyboardInterrupt:
                unfinished = (
                    self._check_chunk(
                        start, k, active, sim_time, control_dt, tau_cmd, warning, n_warn, warnings_before, time
                    )
                    if k > start
                    else []
                )
                for i in np.flatnonzero(active):
                    status[i], rows[i] = STATUS_INTERRUPTED, k
                    messages[i] = f"interrupted at t = {time[k]:.4f} s"
                for i, bad, message in unfinished:  # diverged in the unfinished chunk, before the interrupt
                    status[i], rows[i], messages[i] = STATUS_DIVERGED, rows_kept(bad, tau_cmd[:, i]), message
        return BatchTrajectories(
            time=time,
            q_ref=ref,
            q_true=q_true,
            tau_cmd=tau_cmd,
            status=status,
            rows=rows,
            messages=messages,
            encoders=encoders,
            torque_limits=hi,
            control_dt=control_dt,
        )

    @staticmethod
    def _check_chunk(
        start: int,
        stop: int,
        active: np.ndarray,
        sim_time: np.ndarray,
        control_dt: float,
        tau_cmd: np.ndarray,
        warning: np.ndarray,
        n_warn: np.ndarray,
        warnings_before: np.ndarray,
        time: np.ndarray,
    ) -> list[tuple[int, int, str]]:
        """Members that diverged in ticks ``[start, stop)``: (member, first bad tick, message).

        Per member, the rule of ``simulate``'s ``_first_bad_tick``: a non-finite torque, or a tick
        after which MuJoCo's clock jumped back (its reset after a warning).
        """
        finite = np.isfinite(tau_cmd[start:stop]).all(axis=2)  # (ticks, B)
        counts = warning[:, :, 1].sum(axis=1)
        suspect = active & ((counts != n_warn) | ~finite.all(axis=0))
        out = []
        if not suspect.any():
            return out
        expected = np.arange(start + 1, stop + 1) * control_dt
        for i in np.flatnonzero(suspect):
            bad_rows = ~finite[:, i] | (np.abs(sim_time[start:stop, i] - expected) > 0.5 * control_dt)
            hits = np.flatnonzero(bad_rows)
            bad = start + int(hits[0]) if hits.size else stop - 1
            raised = [mujoco.mjtWarning(w).name for w in range(_NWARN) if warning[i, w, 1] > warnings_before[i, w]]
            message = f"diverged at t = {time[bad]:.4f} s ({', '.join(raised) or 'NaN torque'})"
            out.append((int(i), bad, message))
        return out


def simulate_batch(
    robot: Robot,
    controller: Controller,
    schedule: Schedule,
    *,
    control_dt: float,
    encoders: Encoders,
    size: int | None = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> BatchTrajectories:
    """Run ``controller`` (gains ``(B, n)``) on ``B`` copies of ``robot`` through ``schedule``.

    ``size`` is B; by default it is read from the leading axis of the controller's gains. For
    repeated batches of one size, make a :class:`BatchSimulator` once and call its ``run``.
    """
    if size is None:
        shapes = {np.shape(g) for g in controller.gains.values()}
        leading = {s[0] for s in shapes if len(s) == 2}
        if len(leading) != 1:
            raise RobotctlError(
                "simulate_batch: expected (B, n) gains to read the batch size from, or size=B; "
                f"found gain shapes {sorted(shapes)}"
            )
        size = leading.pop()
    sim = BatchSimulator(robot, size, workers=workers)
    return sim.run(controller, schedule, control_dt=control_dt, encoders=encoders, progress=progress)
