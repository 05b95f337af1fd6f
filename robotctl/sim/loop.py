"""One closed-loop run of a digital controller on a MuJoCo arm.

At every control tick ``k`` (time ``t_k = k * control_dt``):

1. the encoders read the true joint positions (quantised to whole counts);
2. the velocity estimate is the backward difference of successive measured positions
   (zero at the first tick);
3. the controller computes a torque from ``q_ref(t_k) - q_meas``, the velocity estimate and the
   model's gravity torque at ``q_meas``;
4. the torque is clipped to each actuator's limit and held (zero-order hold) for the
   ``control_dt / physics_dt`` physics steps until the next tick.

One more sample is taken at ``t_K = T`` (measured, not applied), so the logs have ``K + 1`` rows
covering ``[0, T]``. A NaN torque, a MuJoCo warning or Ctrl-C stops the run; what was logged up
to the last good tick is kept and the status says why. Divergence is checked every
:data:`CHUNK_TICKS` ticks: a NaN torque, and a warning after which MuJoCo reset the state (its
clock jumps back), are located at their exact tick; any other warning ends the run at the end of
the chunk in which it was raised.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from robotctl.control import Controller
from robotctl.errors import RobotctlError
from robotctl.robot import Robot
from robotctl.sim.sensors import Encoders
from robotctl.tasks import Schedule
from robotctl.trajectory import STATUS_DIVERGED, STATUS_INTERRUPTED, STATUS_OK, Trajectory

__all__ = [
    "CHUNK_TICKS",
    "STATUS_DIVERGED",
    "STATUS_INTERRUPTED",
    "STATUS_OK",
    "Trajectory",
    "rows_kept",
    "simulate",
    "substeps_of",
]

CHUNK_TICKS = 400
"""Ticks between divergence checks and progress updates (1 s of control at 2.5 ms)."""


def _warning_count(data: mujoco.MjData) -> int:
    return sum(data.warning[i].number for i in range(int(mujoco.mjtWarning.mjNWARNING)))


def _warning_names(data: mujoco.MjData, before: list[int]) -> str:
    names = []
    for i in range(int(mujoco.mjtWarning.mjNWARNING)):
        if data.warning[i].number > before[i]:
            names.append(mujoco.mjtWarning(i).name)
    return ", ".join(names)


def simulate(
    robot: Robot,
    controller: Controller,
    schedule: Schedule,
    *,
    control_dt: float,
    encoders: Encoders,
    progress: Callable[[int, int], None] | None = None,
) -> Trajectory:
    """Run ``controller`` on ``robot`` through ``schedule``; physics at ``robot.model.opt.timestep``.

    ``control_dt`` (s) must be an integer multiple of the physics step (the spec checks this).
    ``progress(done_ticks, total_ticks)`` is called after every chunk of ticks.
    """
    m = robot.model
    substeps = substeps_of(control_dt, m.opt.timestep)
    d = mujoco.MjData(m)
    d.qpos[robot.qpos_adr] = schedule.q0
    mujoco.mj_forward(m, d)
    warnings_before = [d.warning[i].number for i in range(int(mujoco.mjtWarning.mjNWARNING))]
    n_warn = sum(warnings_before)

    n = robot.n_joints
    K = schedule.n_ticks(control_dt)
    ref = schedule.reference(control_dt)
    time = np.arange(K + 1) * control_dt
    # The hot loop logs only what cannot be recomputed: true positions, commanded torques and
    # MuJoCo's clock (a reset after a warning shows as a jump back). Measured positions, the
    # velocity estimate and the clipped torque are exact functions of these, recomputed after the
    # run with the same floating-point operations (see Trajectory.from_log).
    q_true = np.full((K + 1, n), np.nan)
    tau_cmd = np.full((K + 1, n), np.nan)
    sim_time = np.full(K + 1, np.nan)

    qpos = d.qpos
    qi, ai = robot.qpos_index, robot.actuator_index
    buf = np.empty(n)
    ctrl_out = d.ctrl[ai] if isinstance(ai, slice) else buf  # a view of d.ctrl when contiguous
    scatter = not isinstance(ai, slice)
    hi = robot.torque_limits
    lo = -hi
    inv_dt = 1.0 / control_dt
    measure = encoders.measure
    gravity = robot.gravity_function() if controller.gravity_compensation else (lambda q: zero)
    zero = np.zeros(n)
    torque = controller.torque
    controller.reset((n,))
    prev = measure(qpos[qi])

    step, maximum, minimum, subtract = mujoco.mj_step, np.maximum, np.minimum, np.subtract
    vel = np.empty(n)

    status, message, rows = STATUS_OK, "", K + 1
    k = start = 0
    try:
        while k < K:
            start, stop = k, min(k + CHUNK_TICKS, K)
            for k in range(start, stop):  # noqa: B020 - the loop variable is the tick counter
                q_true[k] = qt = qpos[qi]
                qm = measure(qt)
                subtract(qm, prev, out=vel)
                vel *= inv_dt
                tau_cmd[k] = tau = torque(ref[k] - qm, vel, gravity(qm))
                prev = qm
                minimum(maximum(tau, lo, out=buf), hi, out=ctrl_out)
                if scatter:
                    d.ctrl[ai] = ctrl_out
                step(m, d, substeps)
                sim_time[k] = d.time
            bad = _first_bad_tick(start, stop, sim_time, control_dt, tau_cmd, d, n_warn)
            k = stop
            if bad is not None:
                status, rows = STATUS_DIVERGED, rows_kept(bad, tau_cmd)
                message = f"diverged at t = {time[bad]:.4f} s ({_warning_names(d, warnings_before) or 'NaN torque'})"
                break
            if progress is not None:
                progress(k, K)
        else:  # the closing sample at t = T: measured and computed, not applied
            q_true[K] = qpos[qi]
            qm = measure(q_true[K])
            tau_cmd[K] = torque(ref[K] - qm, (qm - prev) * inv_dt, gravity(qm))
    except KeyboardInterrupt:
        status, rows, message = STATUS_INTERRUPTED, k, f"interrupted at t = {time[k]:.4f} s"
        bad = _first_bad_tick(start, k, sim_time, control_dt, tau_cmd, d, n_warn) if k > start else None
        if bad is not None:  # the unfinished chunk had diverged before the interrupt
            status, rows = STATUS_DIVERGED, rows_kept(bad, tau_cmd)
            message = f"diverged at t = {time[bad]:.4f} s ({_warning_names(d, warnings_before) or 'NaN torque'})"
    traj = Trajectory.from_log(time, ref, q_true, tau_cmd, encoders=encoders, torque_limits=hi, control_dt=control_dt)
    return traj if status == STATUS_OK else traj.truncated(rows, status, message)


def substeps_of(control_dt: float, physics_dt: float) -> int:
    """Physics steps per control tick; :class:`RobotctlError` unless ``control_dt / physics_dt`` is whole."""
    ratio = control_dt / physics_dt
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise RobotctlError(
            f"control_dt ({control_dt:g} s) must be an integer multiple of the physics step ({physics_dt:g} s); "
            f"the ratio is {ratio:g}"
        )
    return round(ratio)


def rows_kept(bad: int, tau_cmd: np.ndarray) -> int:
    """Rows of a diverged run to keep: up to tick ``bad``, without it when its torque was not finite."""
    return bad + int(np.isfinite(tau_cmd[bad]).all())


def _first_bad_tick(
    start: int,
    stop: int,
    sim_time: np.ndarray,
    control_dt: float,
    tau_cmd: np.ndarray,
    d: mujoco.MjData,
    n_warn: int,
) -> int | None:
    """First tick in ``[start, stop)`` with a non-finite torque or after which MuJoCo reset, else None."""
    finite = np.isfinite(tau_cmd[start:stop]).all(axis=1)
    if _warning_count(d) == n_warn and finite.all():
        return None
    expected = np.arange(start + 1, stop + 1) * control_dt
    bad = ~finite | (np.abs(sim_time[start:stop] - expected) > 0.5 * control_dt)
    hits = np.flatnonzero(bad)
    return start + int(hits[0]) if hits.size else stop - 1
