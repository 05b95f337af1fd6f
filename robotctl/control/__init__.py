"""Joint-space controllers as pure numpy, registered by name in :data:`CONTROLLERS`.

Every controller maps, at one control tick, a :class:`ControlContext` (time, reference, measured
position, velocity estimate, position error ``q~ = q_ref - q_meas``, gravity torque at the
measured position) to a commanded torque (Nm). Arrays have shape ``(B, n)``: B rollouts (1 for a
single run, more for e.g. the candidates of one tuning iteration); a gain vector may be ``(n,)``
or ``(B, n)``.
"""

from robotctl.control.base import CONTROLLERS, Controller, build_controller
from robotctl.control.context import ControlContext
from robotctl.control.pid import PID
from robotctl.control.regulators import PD, Asinh, Atanh, ShapedPD, Shaping

__all__ = [
    "CONTROLLERS",
    "PD",
    "PID",
    "Asinh",
    "Atanh",
    "ControlContext",
    "Controller",
    "ShapedPD",
    "Shaping",
    "build_controller",
]
