"""The controller interface and its registry."""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from robotctl.control.context import ControlContext
from robotctl.errors import SpecError
from robotctl.registry import Registry


class Controller:
    """Base class: per-joint gains, an optional gravity-compensation term, optional state.

    Subclasses set :attr:`gain_names` (the gains a spec must give, e.g. ``("kp", "kv")``),
    :attr:`gravity_compensation_default`, :attr:`needs` (the context fields computed on request)
    and implement :meth:`torque`. The engine calls
    :meth:`reset` once before the first tick of every run, with the run's context (its shape
    ``(B, n)`` and control period ``dt`` are then final), and :meth:`torque` at every tick.

    Gains are ``(n,)`` (the same for every rollout) or ``(B, n)`` (one row per rollout, e.g. the
    candidates of a tuning iteration).
    """

    gain_names: ClassVar[tuple[str, ...]] = ()
    gravity_compensation_default: ClassVar[bool | None] = True
    """Whether g(q_meas) is added unless the spec says; None: the law has no such option (its bias forces hold g)."""
    needs: ClassVar[frozenset[str]] = frozenset()
    """Context fields of :data:`~robotctl.control.context.ON_REQUEST` the law reads (``"mass_matrix"``,
    ``"bias"``): the engine computes them only for such a law."""
    clips: ClassVar[bool] = False
    """Whether the law clips its arguments to a domain (then :meth:`clipped_ticks` counts the ticks)."""
    description: ClassVar[str] = ""

    def __init__(self, gains: Mapping[str, np.ndarray], *, gravity_compensation: bool | None = None) -> None:
        missing = [g for g in self.gain_names if g not in gains]
        extra = [g for g in gains if g not in self.gain_names]
        if missing or extra:
            raise SpecError(
                f"{type(self).__name__} needs gains {', '.join(self.gain_names)}; "
                + (f"missing {', '.join(missing)}" if missing else f"unknown {', '.join(extra)}")
            )
        self.gains = {k: np.asarray(gains[k], dtype=float) for k in self.gain_names}
        if self.gravity_compensation_default is None and gravity_compensation is not None:
            raise SpecError(f"{type(self).__name__} has no gravity_compensation option (its law holds g(q) itself)")
        self.gravity_compensation = bool(
            self.gravity_compensation_default if gravity_compensation is None else gravity_compensation
        )

    @property
    def uses_gravity(self) -> bool:
        """Whether :attr:`ControlContext.gravity` must be computed (it costs a MuJoCo call per tick)."""
        return self.gravity_compensation

    def gain_rows(self, shape: tuple[int, int]) -> dict[str, np.ndarray]:
        """Every gain broadcast to ``shape`` ``(B, n)``, contiguous (same-shape operands are cheapest)."""
        return {k: np.ascontiguousarray(np.broadcast_to(v, shape)) for k, v in self.gains.items()}

    def reset(self, ctx: ControlContext) -> None:
        """Prepare for a run: clear state, size buffers to ``ctx.shape``; ``ctx.dt`` is the period."""

    def torque(self, ctx: ControlContext) -> np.ndarray:
        """Commanded torque (Nm, ``(B, n)``) at this tick; may be a buffer the next call overwrites."""
        raise NotImplementedError

    def clipped_ticks(self, error: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Per joint, how many ticks had an argument clipped to the controller's domain.

        ``error`` and ``qdot`` are a logged run, shape ``(K, n)``; result shape ``(n,)`` int.
        Only atanh clips (its domain is (-1, 1)); the others return zeros.
        """
        return np.zeros(error.shape[-1], dtype=int)


CONTROLLERS: Registry[type[Controller]] = Registry("controller")
"""Controller classes by spec name (``pd``, ``atanh``, ``asinh``, ``pid``, ``computed_torque``, ``pd_plus``)."""
