"""The first paper's regulators with gravity compensation (Reyes-Cortes & Al-Hadithi 2020, eq. 16a-c).

    PD:    tau = Kp q~        - Kv qdot        + g(q)
    atanh: tau = Kp atanh(q~) - Kv atanh(qdot) + g(q)
    asinh: tau = Kp asinh(q~) - Kv asinh(qdot) + g(q)

Gains are diagonal: one value per joint (Kp in Nm/rad for PD, Nm for the hyperbolic laws).

The three share one tick: the shaping function is applied once to the stacked pair
``(q~, qdot)`` (:attr:`ControlContext.error_and_qdot`), the result is multiplied by the stacked
gains ``(Kp, -Kv)`` and the two rows are added. ``Kp f(q~) + (-Kv) f(qdot)`` is bit for bit
``Kp f(q~) - Kv f(qdot)`` (IEEE negation and subtraction are exact), in four numpy calls on
preallocated buffers.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import numpy as np

from robotctl.control.base import CONTROLLERS, Controller
from robotctl.control.context import ControlContext

ATANH_LIMIT = 1.0 - 1e-9
"""atanh is defined on (-1, 1) only: its arguments are clipped to +-ATANH_LIMIT (and counted)."""

Shape = Callable[[np.ndarray, np.ndarray], object]
"""``shape(x, out)``: an odd elementwise function of ``x`` written into ``out``."""


class _ShapedPD(Controller):
    """tau = Kp f(q~) - Kv f(qdot) + g, for an odd shaping function f (None: the identity)."""

    gain_names = ("kp", "kv")
    shape: ClassVar[Shape | None] = None

    def reset(self, ctx: ControlContext) -> None:
        rows = self.gain_rows(ctx.shape)
        gains = np.stack([rows["kp"], -rows["kv"]])  # (2, B, n)
        shaped = np.empty((2, *ctx.shape))
        self._tick = (ctx.error_and_qdot, gains, shaped, shaped[0], shaped[1], ctx.tau, self.shape)

    def torque(self, ctx: ControlContext) -> np.ndarray:
        pair, gains, shaped, p, d, tau, shape = self._tick  # the run's buffers, bound once in reset
        if shape is None:
            np.multiply(pair, gains, shaped)
        else:
            shape(pair, shaped)
            np.multiply(shaped, gains, shaped)
        np.add(p, d, tau)
        if self.gravity_compensation:
            np.add(tau, ctx.gravity, tau)
        return tau


@CONTROLLERS.register("pd")
class PD(_ShapedPD):
    """Linear PD with gravity compensation (eq. 16a)."""

    description = "tau = Kp q~ - Kv qdot + g(q)   (eq. 16a)"


def clipped_atanh(x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """atanh of ``x`` clipped to +-ATANH_LIMIT (never NaN), into ``out`` if given."""
    out = np.maximum(x, -ATANH_LIMIT, out=out)
    np.minimum(out, ATANH_LIMIT, out=out)
    return np.arctanh(out, out=out)


@CONTROLLERS.register("atanh")
class Atanh(_ShapedPD):
    """atanh regulator (eq. 16b); arguments outside (-1, 1) are clipped, so never NaN."""

    description = "tau = Kp atanh(q~) - Kv atanh(qdot) + g(q)   (eq. 16b; args clipped to (-1, 1))"
    shape = staticmethod(clipped_atanh)

    def clipped_ticks(self, error: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Ticks where q~ or qdot of a joint lay outside +-ATANH_LIMIT, per joint."""
        outside = (np.abs(error) > ATANH_LIMIT) | (np.abs(qdot) > ATANH_LIMIT)
        return outside.sum(axis=0).astype(int)


@CONTROLLERS.register("asinh")
class Asinh(_ShapedPD):
    """The paper's asinh regulator (eq. 16c)."""

    description = "tau = Kp asinh(q~) - Kv asinh(qdot) + g(q)   (eq. 16c)"
    shape = staticmethod(np.arcsinh)
