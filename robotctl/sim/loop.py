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
covering ``[0, T]``. A NaN, a MuJoCo warning (which makes MuJoCo reset the state) or Ctrl-C
stops the run; what was logged up to the last good tick is kept and the status says why.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from robotctl.control import Controller
from robotctl.robot import Robot
from robotctl.sim.sensors import Encoders
from robotctl.tasks import Schedule

CHUNK_TICKS = 400
"""Ticks between divergence checks and progress updates (1 s of control at 2.5 ms)."""

STATUS_OK, STATUS_DIVERGED, STATUS_INTERRUPTED = "ok", "diverged", "interrupted"


@dataclass
class Trajectory:
    """Logged samples of one run; every array has ``len(time)`` rows, per-joint arrays ``(K + 1, n)``.

    Units: s, rad, rad/s, Nm. ``tau_cmd`` is what the controller asked for, ``tau_applied`` what
    the actuators received after clipping (held until the next sample).
    """

    time: np.ndarray
    q_ref: np.ndarray
    q_meas: np.ndarray
    q_true: np.ndarray
    qdot_est: np.ndarray
    tau_cmd: np.ndarray
    tau_applied: np.ndarray
    status: str = STATUS_OK
    message: str = ""

    @property
    def error(self) -> np.ndarray:
        """Position error q~ = q_ref - q_true, rad, ``(K + 1, n)`` (what the paper's figures show)."""
        return self.q_ref - self.q_true

    @property
    def error_meas(self) -> np.ndarray:
        """Position error the controller saw, q_ref - q_meas, rad."""
        return self.q_ref - self.q_meas

    @classmethod
    def from_log(
        cls,
        time: np.ndarray,
        q_ref: np.ndarray,
        q_true: np.ndarray,
        tau_cmd: np.ndarray,
        *,
        encoders: Encoders,
        torque_limits: np.ndarray,
        control_dt: float,
    ) -> Trajectory:
        """Rebuild what the controller saw from the logged true positions and commanded torques.

        Uses the very operations of the loop, so the values are bit-identical to those it used.
        """
        q_meas = encoders.measure(q_true)
        qdot = np.zeros_like(q_meas)
        qdot[1:] = (q_meas[1:] - q_meas[:-1]) * (1.0 / control_dt)
        tau_applied = np.minimum(np.maximum(tau_cmd, -torque_limits), torque_limits)
        return cls(time, q_ref, q_meas, q_true, qdot, tau_cmd, tau_applied)

    def truncated(self, rows: int, status: str, message: str) -> Trajectory:
        """The first ``rows`` samples, marked with ``status``."""
        arrays = {name: getattr(self, name)[:rows] for name in _ARRAYS}
        return Trajectory(**arrays, status=status, message=message)


_ARRAYS = ("time", "q_ref", "q_meas", "q_true", "qdot_est", "tau_cmd", "tau_applied")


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
    substeps = round(control_dt / m.opt.timestep)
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
    qi, ai = robot._qpos_index, robot._actuator_index
    buf = np.empty(n)
    ctrl_out = d.ctrl[ai] if isinstance(ai, slice) else buf  # a view of d.ctrl when contiguous
    scatter = not isinstance(ai, slice)
    hi = robot.torque_limits
    lo = -hi
    inv_dt = 1.0 / control_dt
    measure = encoders.measure
    gravity = _gravity_at(robot) if controller.gravity_compensation else (lambda q: zero)
    zero = np.zeros(n)
    torque = controller.torque
    controller.reset((n,))
    prev = measure(qpos[qi])

    step, maximum, minimum, subtract = mujoco.mj_step, np.maximum, np.minimum, np.subtract
    vel = np.empty(n)

    status, message, rows = STATUS_OK, "", K + 1
    k = 0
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
                status, rows = STATUS_DIVERGED, bad + 1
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
    traj = Trajectory.from_log(time, ref, q_true, tau_cmd, encoders=encoders, torque_limits=hi, control_dt=control_dt)
    return traj if status == STATUS_OK else traj.truncated(rows, status, message)


def _gravity_at(robot: Robot) -> Callable[[np.ndarray], np.ndarray]:
    """A lean g(q) for the hot loop: returns a view of a buffer that the next call overwrites."""
    m, d = robot.model, mujoco.MjData(robot.model)
    qi, di, bias = robot._qpos_index, robot._dof_index, np.zeros(robot.model.nv)
    view = isinstance(di, slice)
    out = bias[di]
    kinematics, com_pos, rne = mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_rne

    def gravity(q: np.ndarray) -> np.ndarray:
        d.qpos[qi] = q
        kinematics(m, d)
        com_pos(m, d)
        rne(m, d, 0, bias)
        return out if view else bias[di]

    return gravity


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
