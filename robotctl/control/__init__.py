"""Joint-space controllers as pure numpy, registered by name in :data:`CONTROLLERS`.

Every controller maps, at one control tick, a :class:`ControlContext` (time, reference and its
velocity and acceleration, measured position, velocity estimate, position error
``q~ = q_ref - q_meas``, gravity torque at the measured position and, for laws that declare them
in :attr:`Controller.needs`, the mass matrix and bias forces, and the task-space context: the end
effector's pose, velocity and Jacobian, M^-1 and the Cartesian reference) to a commanded torque (Nm). Arrays
have shape ``(B, n)``: B rollouts (1 for a single run, more for e.g. the candidates of one tuning
iteration); a gain vector may be ``(n,)`` or ``(B, n)``. Controllers outside the package are named
by file or module path, or offered by entry points (:mod:`robotctl.control.loading`).
"""

from robotctl.control.base import CONTROLLERS, Controller, DesignTarget, GainDesignError
from robotctl.control.context import ControlContext
from robotctl.control.loading import build_controller
from robotctl.control.operational import OperationalSpace
from robotctl.control.pid import PID
from robotctl.control.regulators import PD, Asinh, Atanh, ShapedPD, Shaping
from robotctl.control.tracking import ComputedTorque, PDPlus

__all__ = [
    "CONTROLLERS",
    "PD",
    "PDPlus",
    "PID",
    "Asinh",
    "Atanh",
    "ComputedTorque",
    "ControlContext",
    "Controller",
    "DesignTarget",
    "GainDesignError",
    "OperationalSpace",
    "ShapedPD",
    "Shaping",
    "build_controller",
]
