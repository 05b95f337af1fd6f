"""Joint-space controllers as pure numpy, registered by name in :data:`CONTROLLERS`.

Every controller maps, at one control tick, the position error ``q~ = q_ref - q`` (rad), the
estimated velocity ``qdot`` (rad/s) and the gravity torque ``g`` at the measured position (Nm) to
a commanded torque (Nm). Arrays have shape ``(n,)`` or ``(B, n)`` (a batch of B runs, e.g. the
candidates of one tuning iteration); gains broadcast against them, so a gain vector may be ``(n,)``
or ``(B, n)``.
"""

from robotctl.control.base import CONTROLLERS, Controller, build_controller
from robotctl.control.pid import PID
from robotctl.control.regulators import PD, Asinh, Atanh

__all__ = ["CONTROLLERS", "Controller", "build_controller", "PD", "Atanh", "Asinh", "PID"]
