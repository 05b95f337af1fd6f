"""Where a joint can come to rest near its goal: dry friction against the law's steady torque.

A joint at rest at error ``e`` (rad, ``q_d - q``, the other joints on the goal) stays there when
the torque left over, the law's torque clipped to the limit minus the torque the simulated arm
needs to be held there (``mj_inverse`` at rest: gravity, springs), is within its dry friction F_s::

    R(e) = clip(tau_law(e)) - h(q_d - e)     |R(e)| <= F_s

The law's torque is its own code at rest (the measured position at the pose, zero velocity, the
reference on the goal); R rises with e for a law that pulls towards the goal, so the joint can rest
on one interval ``[lower, upper]``: for a shaped regulator with exact gravity compensation
``+-f^-1(F_s / Kp)`` (the first paper's steady-state error), shifted by ``offset`` (R(offset) = 0)
when the compensation is off or the plant differs (a payload). Each joint is taken alone.

A law with memory is taken by its linearisation (:mod:`robotctl.analysis.law`): one that
integrates the position error (PID) keeps raising its torque at any error until the joint slips,
so its interval shrinks to the goal (around which it may stick and slip: hunting); one that does
not is taken by its steady (DC) stiffness.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robotctl.analysis.law import LawProbe, LinearLaw, OperatingPoint
from robotctl.analysis.loop import ArmLinearisation
from robotctl.control import Controller
from robotctl.robot import Robot

CREEP_STEPS = 400
"""Physics steps over which the creep under half the dry friction is let settle (0.2 s at 0.5 ms: its lag is ~25 ms)."""

BISECTIONS = 44
"""Halvings of the search interval for each edge (pi 2^-44: 2e-13 rad)."""

SEARCH = np.pi
"""The largest error (rad) searched either way."""


@dataclass(frozen=True)
class RestBand:
    """Where one joint can rest near its goal, as errors ``q_d - q`` (rad; +-inf: not held that way)."""

    joint: str
    lower: float
    upper: float
    offset: float
    frictionloss: float
    hold: float  # Nm the plant needs at the goal
    limit: float  # Nm
    integrates: bool

    @property
    def worst(self) -> float:
        """The farthest from the goal the joint can rest, rad."""
        return float(max(abs(self.lower), abs(self.upper)))

    @property
    def holds_goal(self) -> bool:
        """Whether the actuator (with friction's help) can hold the arm at the goal."""
        return abs(self.hold) <= self.limit + self.frictionloss


def rest_bands(
    controller: Controller,
    law: LinearLaw,
    *,
    robot: Robot,
    arm: ArmLinearisation,
    goal: np.ndarray,
    control_dt: float,
) -> list[RestBand]:
    """Each joint's rest interval at ``goal`` (rad, ``(n,)``) under ``controller`` (``law``: its linearisation there).

    ``robot`` is the arm the law knows, ``arm`` the simulated one (its holding torque, limits and friction).
    """
    n = robot.n_joints
    limits, friction = arm.plant.torque_limits, arm.plant.frictionloss
    zeros = np.zeros(n)

    def holding(q: np.ndarray) -> np.ndarray:
        return np.stack([arm.rest_hold(row) for row in q])

    hold = holding(goal[None])[0]
    if law.A.size:
        return _with_memory(law, robot, hold, limits, friction)
    point = OperatingPoint(0.0, goal, zeros, zeros, goal, zeros)
    probe = LawProbe(controller, robot, control_dt=control_dt, rows=3 * n)
    joints = np.repeat(np.arange(n), 3)
    rows = np.arange(3 * n)
    target = np.tile([1.0, -1.0, 0.0], n) * friction[joints]  # per joint: R = +F_s (upper edge), -F_s, 0 (offset)

    def residual(e: np.ndarray) -> np.ndarray:
        q = np.tile(goal, (3 * n, 1))
        q[rows, joints] -= e
        tau = np.clip(probe.tick(0.0, point, q, np.zeros_like(q)), -limits, limits)
        return (tau - holding(q))[rows, joints] - target

    lo, hi = np.full(3 * n, -SEARCH), np.full(3 * n, SEARCH)
    below, above = residual(lo) <= 0, residual(hi) >= 0
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        up = residual(mid) >= 0
        hi, lo = np.where(up, mid, hi), np.where(up, lo, mid)
    # an edge the law cannot reach within the search: the joint is not held on that side
    edge = np.where(below & above, 0.5 * (lo + hi), np.where(above, -np.inf, np.inf))
    edge = edge.reshape(n, 3)
    return [
        RestBand(name, float(edge[j, 1]), float(edge[j, 0]), float(edge[j, 2]), float(friction[j]),
                 float(hold[j]), float(limits[j]), False)
        for j, name in enumerate(robot.joint_names)
    ]  # fmt: skip


def _with_memory(
    law: LinearLaw, robot: Robot, hold: np.ndarray, limits: np.ndarray, friction: np.ndarray
) -> list[RestBand]:
    """Rest intervals of a law with memory: none but the goal with an integrator, else by its DC stiffness."""
    n = law.n
    mismatch = np.clip(law.torque, -limits, limits) - hold
    if law.integrates:
        return [
            RestBand(name, 0.0, 0.0, 0.0, float(friction[j]), float(hold[j]), float(limits[j]), True)
            for j, name in enumerate(robot.joint_names)
        ]
    steady = law.D[:, :n] + law.C @ np.linalg.solve(np.eye(law.A.shape[0]) - law.A, law.B[:, :n])
    stiffness = -np.diag(steady)
    out = []
    for j, name in enumerate(robot.joint_names):
        k = stiffness[j]
        if k <= 0:
            out.append(RestBand(name, -np.inf, np.inf, np.nan, float(friction[j]), float(hold[j]), float(limits[j]),
                                False))  # fmt: skip
            continue
        out.append(RestBand(name, (-friction[j] - mismatch[j]) / k, (friction[j] - mismatch[j]) / k,
                            -mismatch[j] / k, float(friction[j]), float(hold[j]), float(limits[j]), False))  # fmt: skip
    return out


def creep_damping(arm: ArmLinearisation, q: np.ndarray) -> np.ndarray:
    """Per joint, the damper MuJoCo's soft dry friction acts as at rest at ``q``: force / creep velocity, Nm s/rad.

    Each joint with dry friction is pushed with half of it at rest, the arm held by its holding torque,
    for :data:`CREEP_STEPS` physics steps on the simulated model; inf for a joint without dry friction.
    """
    import mujoco

    plant = arm.plant
    m = plant.model
    d = mujoco.MjData(m)
    friction = plant.frictionloss
    out = np.full(plant.n_joints, np.inf)
    hold = arm.rest_hold(q)
    for j in np.flatnonzero(friction > 0):
        mujoco.mj_resetData(m, d)
        d.qpos[plant.qpos_adr], d.ctrl[plant.actuator_ids] = q, hold
        d.qfrc_applied[plant.dof_adr[j]] = 0.5 * friction[j]
        mujoco.mj_step(m, d, CREEP_STEPS)
        v = d.qvel[plant.dof_adr[j]]
        out[j] = 0.5 * friction[j] / v if v > 0 else np.inf
    return out
