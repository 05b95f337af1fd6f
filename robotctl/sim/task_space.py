"""The task-space context of the engine: the end effector and M(q)^-1 of the nominal model, for laws that ask.

:class:`TaskSpace` computes, for B rollouts at the measured positions and estimated velocities,
what a controller whose :attr:`~robotctl.control.Controller.needs` names ``"task_space"`` reads
(:data:`~robotctl.control.context.TASK_SPACE_FIELDS`): the end effector's pose and Jacobian
(:class:`~robotctl.end_effector.FrameKinematics`: ``mj_kinematics``, ``mj_comPos``, ``mj_jac``) and
its velocity J qdot; and, for one that names ``"inverse_mass_matrix"``, M(q)^-1 from MuJoCo's own
factorisation (``mj_crb``, ``mj_factorM``, ``mj_solveM`` on the unit vectors of the controlled
joints). One ``MjData`` of the reduced model (:func:`~robotctl.sim.physics.reduced_model`) serves
every rollout in turn, so a rollout's numbers are the same whatever B; J qdot is the row sums of
``J * qdot`` (one product and one reduction over the last axis) for the same reason.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robotctl.control.context import ControlContext
from robotctl.end_effector import FrameKinematics
from robotctl.robot import Robot
from robotctl.sim.physics import reduced_model


class TaskSpace:
    """The end effector's pose, velocity and Jacobian (and, with ``inverse_mass``, M^-1) for B rollouts.

    Write measured positions into :attr:`q` and velocity estimates into :attr:`v` (``(B, n)``), call
    ``compute(ids)`` (None: every rollout), read :attr:`position` ``(B, 3)`` m, :attr:`quat` ``(B, 4)``,
    :attr:`velocity` ``(B, 6)`` (m/s, rad/s), :attr:`jacobian` ``(B, 6, n)`` and :attr:`inverse_mass_matrix`
    ``(B, n, n)`` (None without ``inverse_mass``).
    """

    def __init__(self, robot: Robot, size: int, *, inverse_mass: bool = False) -> None:
        m, n = reduced_model(robot.model), robot.n_joints
        kinematics = FrameKinematics(robot, model=m)
        d = kinematics.data
        self.q, self.v = np.zeros((size, n)), np.zeros((size, n))
        self.position, self.quat = np.zeros((size, 3)), np.zeros((size, 4))
        self.velocity, self.jacobian = np.zeros((size, 6)), np.zeros((size, 6, n))
        self.inverse_mass_matrix = np.zeros((size, n, n)) if inverse_mass else None
        self._product = np.zeros((size, 6, n))
        units = np.zeros((n, m.nv))
        units[np.arange(n), robot.dof_adr] = 1.0
        solved = np.zeros((n, m.nv))
        dofs = robot.dof_index
        crb, factor, solve = mujoco.mj_crb, mujoco.mj_factorM, mujoco.mj_solveM
        inverse = self.inverse_mass_matrix

        def compute(ids: np.ndarray | None) -> None:
            for i in range(size) if ids is None else ids:
                self.position[i], self.quat[i] = kinematics.pose(self.q[i])
                self.jacobian[i] = kinematics.jacobian()
                if inverse is not None:
                    crb(m, d)
                    factor(m, d)
                    solve(m, d, solved, units)
                    inverse[i] = solved[:, dofs]
            np.multiply(self.jacobian, self.v[:, None, :], self._product)
            np.sum(self._product, axis=2, out=self.velocity)

        self.compute = compute


TASK_NEEDS = frozenset({"task_space", "inverse_mass_matrix"})
"""The needs (:attr:`~robotctl.control.Controller.needs`) a :class:`TaskSpace` evaluator serves."""


def bind(ctx: ControlContext, task_space: TaskSpace, needs: frozenset[str]) -> None:
    """Point ``ctx``'s task-space fields (and M^-1) at ``task_space``'s arrays, as a law with ``needs`` reads them."""
    ctx.inverse_mass_matrix = task_space.inverse_mass_matrix
    if "task_space" in needs:
        ctx.ee_position, ctx.ee_quat = task_space.position, task_space.quat
        ctx.ee_velocity, ctx.jacobian = task_space.velocity, task_space.jacobian
