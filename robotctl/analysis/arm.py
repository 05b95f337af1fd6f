"""What the analysis reads of a loaded arm over one task, from MuJoCo's own model.

Inertia: the diagonal of the joint-space mass matrix (``mj_fullM``, armature included) at every
pose the task's reference visits (q0, every set-point, the transitions sampled every few ticks);
the smallest value of each joint is the worst case of a sampled-data limit, the largest the worst
case of a PI-D loop. Gravity: g(q) (the model's own, as the controllers compensate it) at those
poses and at random poses over the joint ranges (unlimited joints over [-pi, pi]); the largest
|g_i| is a sampled bound, not a proof. Friction and limits are the model's.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robotctl.robot import Robot
from robotctl.seeds import generator
from robotctl.tasks import Schedule

GRAVITY_SAMPLES = 4000
"""Random poses over the joint ranges at which g(q) is evaluated for its bound."""

POSE_STRIDE = 10
"""The reference is read every this many ticks for the poses the task visits."""


@dataclass(frozen=True)
class ArmFacts:
    """The arm over one task; arrays are per controlled joint, ``(n,)``.

    Units: kg m^2 (inertia), Nm s/rad (damping), Nm (friction, limits, gravity), s.
    """

    joint_names: tuple[str, ...]
    inertia_min: np.ndarray
    inertia_max: np.ndarray
    armature: np.ndarray
    damping: np.ndarray
    frictionloss: np.ndarray
    torque_limits: np.ndarray
    gravity_max: np.ndarray
    gravity_q0: np.ndarray
    control_dt: float
    poses: int  # how many poses of the task the inertia was read at

    def as_dict(self) -> dict[str, object]:
        """Plain-JSON form, per joint by name."""
        per_joint = ("inertia_min", "inertia_max", "armature", "damping", "frictionloss", "torque_limits")
        out: dict[str, object] = {
            k: dict(zip(self.joint_names, getattr(self, k).tolist(), strict=True)) for k in per_joint
        }
        out["gravity_max"] = dict(zip(self.joint_names, self.gravity_max.tolist(), strict=True))
        out["gravity_q0"] = dict(zip(self.joint_names, self.gravity_q0.tolist(), strict=True))
        out.update(control_dt=self.control_dt, poses=self.poses)
        return out


def task_poses(schedule: Schedule, control_dt: float) -> np.ndarray:
    """The poses the reference visits, ``(P, n)`` rad: q0, every set-point and the reference every few ticks."""
    ref = schedule.reference(control_dt)
    return np.vstack([schedule.q0[None], schedule.q_d_matrix(), ref[::POSE_STRIDE]])


def mass_matrices(robot: Robot, poses: np.ndarray) -> np.ndarray:
    """M(q) of the controlled joints (armature included) at each pose, ``(P, n, n)`` kg m^2."""
    m, d = robot.model, mujoco.MjData(robot.model)
    dense = np.zeros((m.nv, m.nv))
    out = np.empty((len(poses), robot.n_joints, robot.n_joints))
    dof = np.asarray(robot.dof_adr)
    for i, q in enumerate(poses):
        d.qpos[robot.qpos_adr] = q
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fullM(m, d, dense)
        out[i] = dense[np.ix_(dof, dof)]
    return out


def joint_inertia(robot: Robot, poses: np.ndarray) -> np.ndarray:
    """Diagonal of the mass matrix (armature included) at each pose, ``(P, n)`` kg m^2."""
    return np.diagonal(mass_matrices(robot, poses), axis1=1, axis2=2).copy()


def gravity_bound(robot: Robot, poses: np.ndarray, *, samples: int = GRAVITY_SAMPLES, seed: int = 0) -> np.ndarray:
    """Largest |g_i(q)| (Nm) over ``poses`` and ``samples`` random poses within the joint ranges, ``(n,)``."""
    lo, hi = robot.joint_limits[:, 0].copy(), robot.joint_limits[:, 1].copy()
    lo[~np.isfinite(lo)], hi[~np.isfinite(hi)] = -np.pi, np.pi
    rng = generator(seed)
    sampled = lo + (hi - lo) * rng.random((samples, robot.n_joints))
    return np.abs(robot.gravity_torque(np.vstack([poses, sampled]))).max(axis=0)


def arm_facts(robot: Robot, schedule: Schedule, *, control_dt: float, seed: int = 0) -> ArmFacts:
    """The facts of ``robot`` over the task ``schedule`` (random poses drawn from ``seed``)."""
    poses = task_poses(schedule, control_dt)
    inertia = joint_inertia(robot, poses)
    m = robot.model
    return ArmFacts(
        joint_names=robot.joint_names,
        inertia_min=inertia.min(axis=0),
        inertia_max=inertia.max(axis=0),
        armature=m.dof_armature[robot.dof_adr].copy(),
        damping=robot.damping,
        frictionloss=robot.frictionloss,
        torque_limits=robot.torque_limits,
        gravity_max=gravity_bound(robot, poses, seed=seed),
        gravity_q0=robot.gravity_torque(schedule.q0),
        control_dt=float(control_dt),
        poses=int(poses.shape[0]),
    )
