"""The context fields a law asks for (:attr:`Controller.needs <robotctl.control.Controller.needs>`), in one place.

A law that declares nothing pays nothing. For one that declares some of
:data:`~robotctl.control.context.ON_REQUEST`, :class:`Requested` holds the evaluators of the
nominal model that compute them (:mod:`robotctl.sim.physics`, :mod:`robotctl.sim.task_space`),
binds the context's fields to their output arrays once, and computes them at every tick from the
measured state and the reference:

- ``mass_matrix``, ``bias``: M(q_meas) and the bias forces at (q_meas, qdot_est) (:class:`Dynamics`);
- ``gravity_ref``, ``mass_matrix_ref``, ``bias_ref``: g, M and the bias forces at the reference
  (q_ref, qdot_ref);
- ``task_space``, ``inverse_mass_matrix``: the end effector's pose, velocity and Jacobian, and
  M(q_meas)^-1 (:class:`TaskSpace`); a ``task_space`` law also reads the Cartesian reference, which
  its caller sets (the engine from the schedule's samples, the check's law probe at its time).

The engine and the check's law probe (:mod:`robotctl.analysis.law`) both fill a context through it,
so a law is linearised on exactly the fields it runs on. :class:`Evaluators` makes each evaluator
once per robot and size (an engine keeps one for all its runs).
"""

from __future__ import annotations

import numpy as np

from robotctl.control.context import ControlContext
from robotctl.robot import Robot
from robotctl.sim.physics import Dynamics, Gravity
from robotctl.sim.task_space import TASK_NEEDS, TaskSpace
from robotctl.sim.task_space import bind as bind_task_space

MEASURED_DYNAMICS = frozenset({"mass_matrix", "bias"})
AT_REFERENCE = frozenset({"gravity_ref", "mass_matrix_ref", "bias_ref"})


class Evaluators:
    """The nominal model's evaluators for ``size`` rollouts of ``robot``, each made on first use and kept."""

    def __init__(self, robot: Robot, size: int) -> None:
        self.robot, self.size = robot, int(size)
        self._dynamics: dict[tuple[bool, str], Dynamics] = {}
        self._gravity_ref: Gravity | None = None
        self._task_space: dict[bool, TaskSpace] = {}

    def dynamics(self, *, bias: bool, at: str = "measured") -> Dynamics:
        """M(q) (and, with ``bias``, the bias forces): one evaluator for the measured state, one for the reference
        (``at``: ``"measured"`` or ``"reference"``)."""
        if (bias, at) not in self._dynamics:
            self._dynamics[bias, at] = Dynamics(self.robot, self.size, bias=bias)
        return self._dynamics[bias, at]

    def reference_gravity(self) -> Gravity:
        """g(q) at the reference."""
        if self._gravity_ref is None:
            self._gravity_ref = Gravity(self.robot, self.size)
        return self._gravity_ref

    def task_space(self, *, inverse_mass: bool) -> TaskSpace:
        """The end effector's pose, velocity and Jacobian (and, with ``inverse_mass``, M(q)^-1)."""
        if inverse_mass not in self._task_space:
            self._task_space[inverse_mass] = TaskSpace(self.robot, self.size, inverse_mass=inverse_mass)
        return self._task_space[inverse_mass]


class Requested:
    """The evaluators a law with ``needs`` asks for, bound to ``ctx``'s fields; see the module docstring.

    Use :meth:`of` (None for a law that asks for nothing), then :meth:`compute` at every tick.
    """

    def __init__(self, evaluators: Evaluators, needs: frozenset[str], ctx: ControlContext) -> None:
        self.dynamics = evaluators.dynamics(bias="bias" in needs) if MEASURED_DYNAMICS & needs else None
        if self.dynamics is not None:
            ctx.mass_matrix = self.dynamics.mass_matrix if "mass_matrix" in needs else None
            ctx.bias = self.dynamics.bias if "bias" in needs else None
        self.gravity_ref = evaluators.reference_gravity() if "gravity_ref" in needs else None
        if self.gravity_ref is not None:
            ctx.gravity_ref = self.gravity_ref.g
        wants = bool({"mass_matrix_ref", "bias_ref"} & needs)
        self.dynamics_ref = evaluators.dynamics(bias="bias_ref" in needs, at="reference") if wants else None
        if self.dynamics_ref is not None:
            ctx.mass_matrix_ref = self.dynamics_ref.mass_matrix if "mass_matrix_ref" in needs else None
            ctx.bias_ref = self.dynamics_ref.bias if "bias_ref" in needs else None
        self.task_space = None
        if TASK_NEEDS & needs:
            self.task_space = evaluators.task_space(inverse_mass="inverse_mass_matrix" in needs)
            bind_task_space(ctx, self.task_space, needs)

    @classmethod
    def of(cls, evaluators: Evaluators, needs: frozenset[str], ctx: ControlContext) -> Requested | None:
        """The evaluators of a law with ``needs`` bound to ``ctx``; None when it asks for nothing."""
        return cls(evaluators, needs, ctx) if needs else None

    def compute(
        self,
        q_meas: np.ndarray,
        qdot_est: np.ndarray,
        q_ref: np.ndarray,
        qdot_ref: np.ndarray,
        ids: np.ndarray | None,
    ) -> None:
        """Every asked-for field at this tick, ``(B, n)`` inputs (``ids``: the rollouts still stepping, None: all)."""
        if self.dynamics is not None:
            np.copyto(self.dynamics.q, q_meas)
            np.copyto(self.dynamics.v, qdot_est)
            self.dynamics.compute(ids)
        if self.gravity_ref is not None:
            np.copyto(self.gravity_ref.q, q_ref)
            self.gravity_ref.compute(ids)
        if self.dynamics_ref is not None:
            np.copyto(self.dynamics_ref.q, q_ref)
            np.copyto(self.dynamics_ref.v, qdot_ref)
            self.dynamics_ref.compute(ids)
        if self.task_space is not None:
            np.copyto(self.task_space.q, q_meas)
            np.copyto(self.task_space.v, qdot_est)
            self.task_space.compute(ids)
