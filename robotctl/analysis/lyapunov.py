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

from collections.abc import Sequence
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from robotctl.control import Controller, ShapedPD
from robotctl.logs import Trajectory
from robotctl.sim.physics import energy_model, reduced_model

if TYPE_CHECKING:
    from robotctl.robot import Robot

_STAGE_VEL = int(mujoco.mjtStage.mjSTAGE_VEL)


ENERGY_ROWS = 128
"""Samples whose kinetic energy MuJoCo computes in one batched call. Making the batch costs about 0.6 ms
plus 2 us per row and each call on it a few us of Python, while MuJoCo's work is the same per sample
whatever the rows: 128 rows are the fastest measured (reyes_3dof, AMD EPYC Zen 4) for runs of 5 s and of
40 s alike (512 rows: 17 % slower at 5 s). The values do not depend on it: each row is its own simulation."""


def _energy_batch(models: Sequence[mujoco.MjModel], rows: int) -> mjbatch.Batch:
    """A batch of ``rows`` simulations (row ``i`` on ``models[i]``, or all on ``models[0]``) that computes
    kinetic energy (``mj_energyVel``) when forwarded to the velocity stage, with everything that does
    not enter M(q) switched off (:func:`~robotctl.sim.physics.reduced_model`)."""

    def reduced(m: mujoco.MjModel) -> mujoco.MjModel:
        return reduced_model(energy_model(m))

    batch = mjbatch.Batch(reduced(models[0]), rows, 1)
    if len(models) > 1:
        batch.set_models([reduced(m) for m in models])
    batch.reset(stage=int(mujoco.mjtStage.mjSTAGE_NONE))
    return batch


def kinetic_energy(robot: Robot, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """1/2 qdot^T M(q) qdot (J) of every row of ``q`` (rad) and ``qdot`` (rad/s), ``(K, n)`` -> ``(K,)``.

    MuJoCo's own ``mj_energyVel`` on a :class:`mujoco.batch.Batch`, one simulation per sample,
    :data:`ENERGY_ROWS` at a time.
    """
    rows = max(1, min(ENERGY_ROWS, len(q)))
    batch = _energy_batch([robot.model], rows)
    qpos, qvel, energy = batch.bind("qpos"), batch.bind("qvel"), batch.bind("energy")
    out = np.empty(len(q))
    for start in range(0, len(q), rows):
        stop = min(start + rows, len(q))
        k = stop - start
        qpos[:k, robot.qpos_index] = q[start:stop]
        qvel[:k, robot.dof_index] = qdot[start:stop]
        batch.forward(None, _STAGE_VEL)
        out[start:stop] = energy[:k, 1]
    return out


def rollout_kinetic_energy(
    robot: Robot, q: np.ndarray, qdot: np.ndarray, models: Sequence[mujoco.MjModel] | None = None
) -> np.ndarray:
    """Kinetic energy (J) of B rollouts' logs ``q``, ``qdot`` ``(K, B, n)`` -> ``(K, B)``.

    Rollout ``b`` on ``models[b]`` (a variant of the robot: a payload, scaled masses), else on the
    robot's model; one batched MuJoCo call per tick.
    """
    K, B, _ = q.shape
    batch = _energy_batch(list(models) if models is not None else [robot.model], B)
    qpos, qvel, energy = batch.bind("qpos"), batch.bind("qvel"), batch.bind("energy")
    out = np.empty((K, B))
    with np.errstate(all="ignore"):  # rows past a diverged rollout's end may hold anything
        for k in range(K):
            qpos[:, robot.qpos_index] = q[k]
            qvel[:, robot.dof_index] = qdot[k]
            batch.forward(None, _STAGE_VEL)
            out[k] = energy[:, 1]
    return out


def spring_energy(controller: ShapedPD, error: np.ndarray) -> np.ndarray:
    """sum_i Kp_i F(q~_i) (J) of the errors ``(..., n)`` rad: the controller's share of V (gains (n,) or (B, n))."""
    return (controller.gains["kp"] * controller.shaping.potential(error)).sum(axis=-1)


def lyapunov(
    traj: Trajectory, controller: Controller, robot: Robot, *, kinetic: np.ndarray | None = None
) -> np.ndarray | None:
    """V at every sample of ``traj`` (J, ``(K + 1,)``), or None for a law with no known Lyapunov function.

    ``kinetic``: the kinetic energy of every sample, ``(K + 1,)`` J, as the engine logged it while the physics
    stepped (:attr:`Rollouts.kinetic_energy <robotctl.sim.rollouts.Rollouts.kinetic_energy>`, the same numbers
    as :func:`kinetic_energy`'s); None: computed here.
    """
    if not isinstance(controller, ShapedPD) or len(traj.time) == 0:
        return None
    if kinetic is None:
        kinetic = kinetic_energy(robot, traj.q_true, traj.qdot_true)
    return kinetic + spring_energy(controller, traj.q_ref - traj.q_true)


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
