"""The first paper's regulators with gravity compensation (Reyes-Cortes & Al-Hadithi 2020, eq. 16a-c).

    PD:    tau = Kp q~        - Kv qdot        + g(q)
    atanh: tau = Kp atanh(q~) - Kv atanh(qdot) + g(q)
    asinh: tau = Kp asinh(q~) - Kv asinh(qdot) + g(q)

Gains are diagonal: one value per joint (Kp in Nm/rad for PD, Nm for the hyperbolic laws).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import numpy as np

from robotctl.control.base import CONTROLLERS, Controller

ATANH_LIMIT = 1.0 - 1e-9
"""atanh is defined on (-1, 1) only: its arguments are clipped to +-ATANH_LIMIT (and counted)."""


class _ShapedPD(Controller):
    """tau = Kp f(q~) - Kv f(qdot) + g, for an odd shaping function f."""

    gain_names = ("kp", "kv")
    shape: ClassVar[Callable[[np.ndarray], np.ndarray]]

    def __init__(self, gains, *, control_dt, gravity_compensation=None) -> None:  # noqa: ANN001
        super().__init__(gains, control_dt=control_dt, gravity_compensation=gravity_compensation)
        self._kp, self._kv = self.gains["kp"], self.gains["kv"]

    def torque(self, error: np.ndarray, qdot: np.ndarray, gravity: np.ndarray) -> np.ndarray:
        f = self.shape
        tau = self._kp * f(error)
        tau -= self._kv * f(qdot)
        if self.gravity_compensation:
            tau += gravity
        return tau


@CONTROLLERS.register("pd")
class PD(_ShapedPD):
    """Linear PD with gravity compensation (eq. 16a)."""

    description = "tau = Kp q~ - Kv qdot + g(q)   (eq. 16a)"
    shape = staticmethod(np.asarray)


def _clipped_atanh(x: np.ndarray) -> np.ndarray:
    return np.arctanh(np.clip(x, -ATANH_LIMIT, ATANH_LIMIT))


@CONTROLLERS.register("atanh")
class Atanh(_ShapedPD):
    """atanh regulator (eq. 16b); arguments outside (-1, 1) are clipped, so never NaN."""

    description = "tau = Kp atanh(q~) - Kv atanh(qdot) + g(q)   (eq. 16b; args clipped to (-1, 1))"
    shape = staticmethod(_clipped_atanh)

    def clipped_ticks(self, error: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Ticks where q~ or qdot of a joint lay outside +-ATANH_LIMIT, per joint."""
        outside = (np.abs(error) > ATANH_LIMIT) | (np.abs(qdot) > ATANH_LIMIT)
        return outside.sum(axis=0).astype(int)


@CONTROLLERS.register("asinh")
class Asinh(_ShapedPD):
    """The paper's asinh regulator (eq. 16c)."""

    description = "tau = Kp asinh(q~) - Kv asinh(qdot) + g(q)   (eq. 16c)"
    shape = staticmethod(np.arcsinh)
