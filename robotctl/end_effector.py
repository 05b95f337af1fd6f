"""The end effector as task-space code sees it: a frame fixed on a body, its pose, Jacobian and Jacobian derivative.

Every task-space computation (the IK conversion of a Cartesian path, the task-space context of
the engine, the task-space metrics) goes through :class:`EndEffectorFrame`: body ``body`` of the
model and a fixed offset in that body's frame (position ``pos``, m; orientation ``quat``, w x y z).
A site is such a frame (its body, ``site_pos``, ``site_quat``), and so is a body with an offset;
:meth:`EndEffectorFrame.of` is the one place where the robot's end effector becomes a frame.

At a configuration (:class:`FrameKinematics`, one private ``MjData``; joints that are not
controlled sit at ``qpos0``):

- pose: ``x = xpos[body] + xmat[body] pos`` and ``quat = xquat[body] * quat`` after
  ``mj_kinematics`` (for a site, MuJoCo's ``site_xpos`` and ``site_xmat`` to rounding);
- Jacobian: ``mj_jac`` at the frame's world point on its body, after ``mj_comPos``: 6 rows (linear,
  m per rad; angular, rad per rad), one column per controlled joint;
- Jacobian derivative: ``mj_jacDot`` at the same point, after ``mj_comVel`` at the joint velocities.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:
    from robotctl.robot import Robot
    from robotctl.tasks import Schedule


@dataclass(frozen=True)
class EndEffectorFrame:
    """A frame fixed on body ``body``: origin ``pos`` (m, ``(3,)``) and orientation ``quat`` (``(4,)``) in its frame."""

    body: int
    pos: np.ndarray
    quat: np.ndarray

    @classmethod
    def of(cls, robot: Robot) -> EndEffectorFrame:
        """The frame of ``robot``'s end effector (its site); :class:`~robotctl.robot.NoSiteError` when it has none."""
        site = robot.required_end_effector().site
        m = robot.model
        return cls(int(m.site_bodyid[site]), np.array(m.site_pos[site]), np.array(m.site_quat[site]))

    def pose(self, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """World position (m, ``(3,)``) and orientation (``(4,)``) of the frame in ``d`` (after ``mj_kinematics``)."""
        b = self.body
        position = d.xpos[b] + d.xmat[b].reshape(3, 3) @ self.pos
        quat = np.empty(4)
        mujoco.mju_mulQuat(quat, d.xquat[b], self.quat)
        return position, quat


class FrameKinematics:
    """Pose, Jacobian and its derivative of ``robot``'s end-effector frame at configurations of the controlled joints.

    ``fixed`` maps MuJoCo ``qpos`` addresses to held values (joints held during IK); every other
    joint that is not controlled sits at ``qpos0``. ``model`` defaults to the robot's. Arrays returned
    are new (``pose``) or views of buffers the next call overwrites (``jacobian``, ``jacobian_dot``).
    """

    def __init__(
        self,
        robot: Robot,
        *,
        frame: EndEffectorFrame | None = None,
        model: mujoco.MjModel | None = None,
        fixed: dict[int, float] | None = None,
    ) -> None:
        self.model = robot.model if model is None else model
        self.frame = EndEffectorFrame.of(robot) if frame is None else frame
        self.data = mujoco.MjData(self.model)
        for adr, value in (fixed or {}).items():
            self.data.qpos[adr] = value
        self._qi, self._di = robot.qpos_index, robot.dof_index
        nv = self.model.nv
        self._jac = np.zeros((6, nv))
        self._jacp, self._jacr = self._jac[:3], self._jac[3:]
        self._point = np.zeros(3)

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position (m, ``(3,)``) and orientation (``(4,)``) at the controlled joints' positions ``q`` (rad, ``(n,)``);
        the data stays at that configuration."""
        d = self.data
        d.qpos[self._qi] = q
        mujoco.mj_kinematics(self.model, d)
        position, quat = self.frame.pose(d)
        self._point[:] = position
        return position, quat

    def poses(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions ``(K, 3)`` m and orientations ``(K, 4)`` at each row of ``Q`` (``(K, n)`` rad)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        positions, quats = np.empty((len(Q), 3)), np.empty((len(Q), 4))
        for k, q in enumerate(Q):
            positions[k], quats[k] = self.pose(q)
        return positions, quats

    def jacobian(self) -> np.ndarray:
        """``(6, n)`` at the configuration of the last :meth:`pose`: linear rows (m/rad), then angular (rad/rad)."""
        m, d = self.model, self.data
        mujoco.mj_comPos(m, d)
        mujoco.mj_jac(m, d, self._jacp, self._jacr, self._point, self.frame.body)
        return self._jac[:, self._di]

    def jacobian_dot(self, qdot: np.ndarray) -> np.ndarray:
        """``(6, n)`` time derivative of the Jacobian at the last :meth:`pose` moving at ``qdot`` (rad/s, ``(n,)``),
        after :meth:`jacobian` (which forwards the positions it needs)."""
        m, d = self.model, self.data
        d.qvel[:] = 0.0
        d.qvel[self._di] = qdot
        mujoco.mj_comVel(m, d)
        mujoco.mj_jacDot(m, d, self._jacp, self._jacr, self._point, self.frame.body)
        return self._jac[:, self._di]


def ee_pose_function(
    robot: Robot, schedules: Sequence[Schedule]
) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None:
    """The end effector's poses at joint positions, ``Q (K, n) -> (positions (K, 3), orientations (K, 4))``, for the
    task-space metrics, figures and time series; None when no segment of ``schedules`` follows a Cartesian path."""
    if all(seg.path is None for s in schedules for seg in s.segments):
        return None
    return FrameKinematics(robot).poses
