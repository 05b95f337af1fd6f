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
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from robotctl.control.base import CONTROLLERS, Controller, DesignTarget
from robotctl.control.context import ControlContext

ATANH_LIMIT = 1.0 - 1e-9
"""atanh is defined on (-1, 1) only: its arguments are clipped to +-ATANH_LIMIT (and counted)."""

Shape = Callable[[np.ndarray, np.ndarray], object]
"""``shape(x, out)``: an odd elementwise function of ``x`` written into ``out``."""


@dataclass(frozen=True)
class Shaping:
    """The odd function f of a shaped regulator, and what the analysis needs of it.

    ``f(x)`` (a new array), ``into(x, out)`` the same into a buffer for the engine's tick (None:
    the identity, which costs no call), ``inverse(y)`` with f(inverse(y)) = y on f's range, and
    ``potential(e)`` = F(e), the integral of f from 0 to e: the spring energy Kp F(q~) of the
    Lyapunov function (the first paper's eq. 8 for asinh). Elementwise over any shape.
    """

    name: str
    f: Callable[[np.ndarray], np.ndarray]
    into: Shape | None
    inverse: Callable[[np.ndarray], np.ndarray]
    potential: Callable[[np.ndarray], np.ndarray]


def clipped_atanh(x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """atanh of ``x`` clipped to +-ATANH_LIMIT (never NaN), into ``out`` if given."""
    out = np.empty(np.shape(x)) if out is None else out
    np.maximum(x, -ATANH_LIMIT, out=out)
    np.minimum(out, ATANH_LIMIT, out=out)
    return np.arctanh(out, out=out)


def _atanh_potential(e: np.ndarray) -> np.ndarray:
    """Integral of the clipped atanh: e atanh(e) + ln(1 - e^2) / 2 inside +-ATANH_LIMIT, linear beyond."""
    a = np.minimum(np.abs(np.asarray(e, dtype=float)), ATANH_LIMIT)
    inside = a * np.arctanh(a) + 0.5 * np.log1p(-a * a)
    return inside + np.arctanh(ATANH_LIMIT) * (np.abs(e) - a)


IDENTITY = Shaping(
    "identity",
    lambda x: np.array(x, dtype=float),
    None,
    lambda y: np.array(y, dtype=float),
    lambda e: 0.5 * np.square(e),
)
ASINH = Shaping(
    "asinh", np.arcsinh, np.arcsinh, np.sinh, lambda e: e * np.arcsinh(e) - np.sqrt(1.0 + np.square(e)) + 1.0
)
ATANH = Shaping("atanh", clipped_atanh, clipped_atanh, np.tanh, _atanh_potential)


class ShapedPD(Controller):
    """tau = Kp f(q~) - Kv f(qdot) + g, for an odd shaping function f (:class:`Shaping`).

    A law of this form (subclass it and set :attr:`shaping`) gets the analysis of
    :mod:`robotctl.analysis`: its L2 lower bound, its Lyapunov function along every run.
    """

    gain_names = ("kp", "kv")
    shaping: ClassVar[Shaping] = IDENTITY

    @classmethod
    def design_gains(cls, target: DesignTarget) -> dict[str, np.ndarray]:
        """Kp = m omega^2 / f'(0), Kv = 2 zeta m omega / f'(0): near the goal f(x) ~ f'(0) x, so each joint's
        error obeys m e'' + Kv f'(0) e' + Kp f'(0) e = 0, whose poles are omega's with damping ratio zeta."""
        h = 1e-6
        slope = float((cls.shaping.f(np.array(h)) - cls.shaping.f(np.array(-h))) / (2 * h))
        m, w = target.inertia, target.omega
        return {"kp": m * w**2 / slope, "kv": 2.0 * target.damping_ratio * m * w / slope}

    def reset(self, ctx: ControlContext) -> None:
        rows = self.gain_rows(ctx.shape)
        gains = np.stack([rows["kp"], -rows["kv"]])  # (2, B, n)
        shaped = np.empty((2, *ctx.shape))
        self._tick = (ctx.error_and_qdot, gains, shaped, shaped[0], shaped[1], ctx.tau, self.shaping.into)

    def tick_operands(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, Shape | None]:
        """What :meth:`torque` computes with, bound by :meth:`reset`: the context's ``(q~, qdot)`` pair, the
        gains ``(Kp, -Kv)``, the buffer of the shaped pair (each ``(2, B, n)``) and f's :attr:`Shaping.into`
        (None: the identity). The engine's compiled tick (:mod:`robotctl.sim.compiled`) runs :meth:`torque`'s
        operations on them itself."""
        pair, gains, shaped, _, _, _, shape = self._tick
        return pair, gains, shaped, shape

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
class PD(ShapedPD):
    """Linear PD with gravity compensation (eq. 16a)."""

    description = "tau = Kp q~ - Kv qdot + g(q)   (eq. 16a)"


@CONTROLLERS.register("atanh")
class Atanh(ShapedPD):
    """atanh regulator (eq. 16b); arguments outside (-1, 1) are clipped, so never NaN."""

    description = "tau = Kp atanh(q~) - Kv atanh(qdot) + g(q)   (eq. 16b; args clipped to (-1, 1))"
    shaping = ATANH
    clips = True

    def clipped_ticks(self, error: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Ticks where q~ or qdot of a joint lay outside +-ATANH_LIMIT, per joint."""
        outside = (np.abs(error) > ATANH_LIMIT) | (np.abs(qdot) > ATANH_LIMIT)
        return outside.sum(axis=0).astype(int)


@CONTROLLERS.register("asinh")
class Asinh(ShapedPD):
    """The paper's asinh regulator (eq. 16c)."""

    description = "tau = Kp asinh(q~) - Kv asinh(qdot) + g(q)   (eq. 16c)"
    shaping = ASINH
