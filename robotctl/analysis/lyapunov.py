"""Lyapunov functions along a run: the regulators' energy, from MuJoCo's mass matrix at the true q.

For a shaped regulator tau = Kp f(q~) - Kv f(qdot) + g(q) (pd, asinh, atanh)::

    V(q~, qdot) = 1/2 qdot^T M(q) qdot + sum_i Kp_i F(q~_i),   F(e) = int_0^e f(s) ds

the arm's kinetic energy plus the controller's spring energy (F = e^2/2 for PD; for asinh
e asinh(e) - sqrt(e^2 + 1) + 1, the first paper's eq. 8 without its cross terms, which vanish with
epsilon_0 -> 0; for atanh e atanh(e) + ln(1 - e^2)/2). In continuous time, without saturation and
with the gravity compensated exactly, dV/dt = -qdot^T Kv f(qdot) - qdot^T B qdot <= 0; a sampled
controller, encoders, friction and clipped torques make it rise at times, which is what the
run's figures of V report. q~ = q_ref - q_true and qdot are MuJoCo's; the kinetic energy is MuJoCo's
(``mj_energyVel``, batched).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from robotctl.control import Controller, ShapedPD
from robotctl.trajectory import Trajectory

if TYPE_CHECKING:
    from robotctl.robot import Robot


ENERGY_ROWS = 512
"""Samples whose kinetic energy MuJoCo computes in one batched call."""


def kinetic_energy(robot: Robot, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """1/2 qdot^T M(q) qdot (J) of every row of ``q`` (rad) and ``qdot`` (rad/s), ``(K, n)`` -> ``(K,)``.

    MuJoCo's own ``mj_energyVel`` (``mjENBL_ENERGY``) on a :class:`mujoco.batch.Batch`, one
    simulation per sample, :data:`ENERGY_ROWS` at a time, forwarded to the velocity stage with
    everything that does not enter M(q) switched off.
    """
    import copy

    import mujoco
    from mujoco import batch as mjbatch

    m = copy.deepcopy(robot.model)
    m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    for bit in (
        mujoco.mjtDisableBit.mjDSBL_CONSTRAINT,
        mujoco.mjtDisableBit.mjDSBL_ACTUATION,
        mujoco.mjtDisableBit.mjDSBL_SENSOR,
        mujoco.mjtDisableBit.mjDSBL_SPRING,
        mujoco.mjtDisableBit.mjDSBL_DAMPER,
    ):
        m.opt.disableflags |= int(bit)
    rows = max(1, min(ENERGY_ROWS, len(q)))
    batch = mjbatch.Batch(m, rows, 1)
    batch.reset(stage=int(mujoco.mjtStage.mjSTAGE_NONE))
    qpos, qvel, energy = batch.bind("qpos"), batch.bind("qvel"), batch.bind("energy")
    out = np.empty(len(q))
    for start in range(0, len(q), rows):
        stop = min(start + rows, len(q))
        k = stop - start
        qpos[:k, robot.qpos_index] = q[start:stop]
        qvel[:k, robot.dof_index] = qdot[start:stop]
        batch.forward(None, int(mujoco.mjtStage.mjSTAGE_VEL))
        out[start:stop] = energy[:k, 1]
    return out


def lyapunov(traj: Trajectory, controller: Controller, robot: Robot) -> np.ndarray | None:
    """V at every sample of ``traj`` (J, ``(K + 1,)``), or None for a law with no known Lyapunov function."""
    if not isinstance(controller, ShapedPD) or len(traj.time) == 0:
        return None
    spring = (controller.gains["kp"] * controller.shaping.potential(traj.q_ref - traj.q_true)).sum(axis=1)
    return kinetic_energy(robot, traj.q_true, traj.qdot_true) + spring


def increases(values: np.ndarray, *, tolerance: float) -> tuple[float, float]:
    """(fraction of steps where V rose by more than ``tolerance`` x its first value, the largest rise in J).

    ``values`` are V over one segment's samples; a segment's first sample (the jump to a new
    set-point) is its own start, so it is never counted as a rise.
    """
    if len(values) < 2:
        return float("nan"), float("nan")
    rise = np.diff(values)
    threshold = tolerance * max(abs(float(values[0])), np.finfo(float).tiny)
    return float(np.mean(rise > threshold)), float(max(rise.max(), 0.0))
