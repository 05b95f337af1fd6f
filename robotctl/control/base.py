"""The controller interface and its registry."""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from robotctl.errors import SpecError
from robotctl.registry import Registry


class Controller:
    """Base class: per-joint gains, an optional gravity-compensation term, optional state.

    Subclasses set :attr:`gain_names` (the gains a spec must give, e.g. ``("kp", "kv")``),
    :attr:`gravity_compensation_default` and implement :meth:`torque`. Stateful controllers
    (PID) override :meth:`reset`.
    """

    gain_names: ClassVar[tuple[str, ...]] = ()
    gravity_compensation_default: ClassVar[bool] = True
    description: ClassVar[str] = ""

    def __init__(
        self,
        gains: Mapping[str, np.ndarray],
        *,
        control_dt: float,
        gravity_compensation: bool | None = None,
    ) -> None:
        missing = [g for g in self.gain_names if g not in gains]
        extra = [g for g in gains if g not in self.gain_names]
        if missing or extra:
            raise SpecError(
                f"{type(self).__name__} needs gains {', '.join(self.gain_names)}; "
                + (f"missing {', '.join(missing)}" if missing else f"unknown {', '.join(extra)}")
            )
        self.gains = {k: np.asarray(gains[k], dtype=float) for k in self.gain_names}
        self.control_dt = float(control_dt)
        self.gravity_compensation = (
            self.gravity_compensation_default if gravity_compensation is None else bool(gravity_compensation)
        )

    def reset(self, shape: tuple[int, ...]) -> None:
        """Clear internal state before a run; ``shape`` is ``(n,)`` or ``(B, n)``."""

    def torque(self, error: np.ndarray, qdot: np.ndarray, gravity: np.ndarray) -> np.ndarray:
        """Commanded torque (Nm) for position error (rad), velocity (rad/s), gravity torque (Nm)."""
        raise NotImplementedError

    def clipped_ticks(self, error: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Per joint, how many ticks had an argument clipped to the controller's domain.

        ``error`` and ``qdot`` are a logged run, shape ``(K, n)``; result shape ``(n,)`` int.
        Only atanh clips (its domain is (-1, 1)); the others return zeros.
        """
        return np.zeros(error.shape[-1], dtype=int)


CONTROLLERS: Registry[type[Controller]] = Registry("controller")
"""Controller classes by spec name (``pd``, ``atanh``, ``asinh``, ``pid``)."""


def build_controller(
    kind: str,
    gains: Mapping[str, np.ndarray],
    *,
    control_dt: float,
    gravity_compensation: bool | None = None,
) -> Controller:
    """Instantiate the registered controller ``kind`` (:class:`UnknownNameError` lists the known)."""
    cls = CONTROLLERS.get(kind)
    return cls(gains, control_dt=control_dt, gravity_compensation=gravity_compensation)
