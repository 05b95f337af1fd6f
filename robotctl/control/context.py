"""What a controller is handed at every control tick: one :class:`ControlContext` (numpy only)."""

from __future__ import annotations

import numpy as np


class ControlContext:
    """The controller's view of B >= 1 rollouts at one tick; the engine owns it.

    The engine makes one context per run and updates it in place before every tick, so a
    controller must not keep references to its arrays across ticks (copy what it needs). Arrays
    are ``(B, n)``: B rollouts (1 for a single run), n controlled joints.

    Attributes:
        dt: control period, s (the engine's; the same for the whole run).
        t: time of this tick, s (``k * dt``).
        q_ref: reference position, rad.
        q_meas: measured position (sensor model applied), rad.
        qdot_est: velocity estimate, the backward difference of ``q_meas``, rad/s (0 at tick 0).
        error: ``q_ref - q_meas``, rad.
        error_and_qdot: ``(2, B, n)``: ``error`` and ``qdot_est`` stacked (they are its two rows),
            for laws that shape both with one elementwise function call.
        gravity: g(q_meas), Nm: the nominal model's gravity torque at the measured position, only
            computed when the controller uses it (:attr:`Controller.uses_gravity`), zeros otherwise.
        tau: a ``(B, n)`` buffer a controller may write its torque into and return (the engine's
            command buffer, the actuators' controls themselves): returning it saves a copy.
    """

    __slots__ = ("dt", "t", "q_ref", "q_meas", "qdot_est", "error", "error_and_qdot", "gravity", "tau")

    def __init__(self, shape: tuple[int, int], *, dt: float, gravity: np.ndarray | None = None) -> None:
        self.dt = float(dt)
        self.t = 0.0
        self.error_and_qdot = np.zeros((2, *shape))
        self.error, self.qdot_est = self.error_and_qdot[0], self.error_and_qdot[1]
        self.q_ref = np.zeros(shape)
        self.q_meas = np.zeros(shape)
        self.gravity = np.zeros(shape) if gravity is None else gravity
        self.tau = np.zeros(shape)

    @property
    def shape(self) -> tuple[int, int]:
        """``(B, n)``."""
        return self.q_meas.shape  # type: ignore[return-value]
