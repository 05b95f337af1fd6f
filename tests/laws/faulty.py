"""Laws that break the controller contract, one way each (named by file and class in the tests' specs)."""

from __future__ import annotations

import numpy as np

from robotctl.control import ControlContext, Controller

FAULT_TIME = 0.1
"""s: the laws that fault later than tick 0 do it from this time on (tick 40 at 2.5 ms)."""


class _Fine(Controller):
    """Zero torque until ``FAULT_TIME``, then :meth:`fault`."""

    gain_names = ("kp",)
    gravity_compensation_default = False

    def torque(self, ctx: ControlContext) -> np.ndarray:
        if ctx.t < FAULT_TIME - 1e-9:
            ctx.tau[...] = 0.0
            return ctx.tau
        return self.fault(ctx)

    def fault(self, ctx: ControlContext) -> object:
        raise NotImplementedError


class Raises(_Fine):
    def fault(self, ctx: ControlContext) -> object:
        raise RuntimeError("the law's own bug")


class WrongShape(_Fine):
    def fault(self, ctx: ControlContext) -> object:
        return np.zeros(7)


class Broadcastable(_Fine):
    """One row for every rollout: numpy would broadcast it; the contract says (B, n)."""

    def fault(self, ctx: ControlContext) -> object:
        return np.zeros(ctx.shape[1])


class ReturnsNone(_Fine):
    def fault(self, ctx: ControlContext) -> object:
        return None


class ReturnsList(_Fine):
    def fault(self, ctx: ControlContext) -> object:
        return [[0.0] * ctx.shape[1]] * ctx.shape[0]


class WrongDtype(_Fine):
    def fault(self, ctx: ControlContext) -> object:
        return np.zeros(ctx.shape, dtype=complex)


class ReturnsInf(_Fine):
    def fault(self, ctx: ControlContext) -> object:
        return np.full(ctx.shape, np.inf)


class ReturnsNan(_Fine):
    def fault(self, ctx: ControlContext) -> object:
        return np.full(ctx.shape, np.nan)


class ResetRaises(_Fine):
    def reset(self, ctx: ControlContext) -> None:
        raise ValueError("cannot size the buffers")


class InitRaises(_Fine):
    def __init__(self, gains, *, gravity_compensation=None) -> None:  # noqa: ANN001
        raise TypeError("the law's constructor is broken")


class IntegerTorque(_Fine):
    """Whole-number torques are real numbers: they run."""

    def fault(self, ctx: ControlContext) -> object:
        return np.zeros(ctx.shape, dtype=int)
