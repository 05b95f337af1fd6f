"""The logged samples of one closed-loop run (numpy only: metrics and tables use it without MuJoCo)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np


class Status(StrEnum):
    """How a rollout ended; the value is what tables and ``summary.json`` say."""

    OK = "ok"
    DIVERGED = "diverged"  # the physics or the torque blew up (a MuJoCo warning, a non-finite torque)
    FAILED = "failed"  # a user law raised or returned what cannot be applied (robotctl.sim.faults)
    INTERRUPTED = "interrupted"
    NOT_RUN = "not run"


@dataclass
class Trajectory:
    """Logged samples of one run; every array has ``len(time)`` rows, per-joint arrays ``(K + 1, n)``.

    Units: s, rad, rad/s, Nm. ``q_true`` and ``qdot_true`` are MuJoCo's joint positions and
    velocities at each tick, ``q_meas`` what the sensors reported, ``qdot_est`` the controller's
    velocity estimate from it, ``tau_cmd`` what the controller asked for, ``tau_applied`` what the
    actuators received after clipping, held until the next sample (the closing sample's torque is
    computed but never applied).
    """

    time: np.ndarray
    q_ref: np.ndarray
    q_meas: np.ndarray
    q_true: np.ndarray
    qdot_true: np.ndarray
    qdot_est: np.ndarray
    tau_cmd: np.ndarray
    tau_applied: np.ndarray
    status: Status = Status.OK
    message: str = ""
    lyapunov: np.ndarray | None = None  # (K + 1,) J, V of the run (robotctl.analysis.lyapunov), None if unknown

    @property
    def error(self) -> np.ndarray:
        """Position error q~ = q_ref - q_true, rad, ``(K + 1, n)`` (what the paper's figures show)."""
        return self.q_ref - self.q_true

    @property
    def error_meas(self) -> np.ndarray:
        """Position error the controller saw, q_ref - q_meas, rad."""
        return self.q_ref - self.q_meas

    def truncated(self, rows: int, status: Status, message: str) -> Trajectory:
        """The first ``rows`` samples, marked with ``status``."""
        arrays = {name: getattr(self, name)[:rows] for name in _ARRAYS}
        lyapunov = None if self.lyapunov is None else self.lyapunov[:rows]
        return Trajectory(**arrays, status=status, message=message, lyapunov=lyapunov)


_ARRAYS = ("time", "q_ref", "q_meas", "q_true", "qdot_true", "qdot_est", "tau_cmd", "tau_applied")


def backward_difference(q_meas: np.ndarray, control_dt: float) -> np.ndarray:
    """Velocity estimate (rad/s) of successive measured positions along axis 0, zero for the first.

    The same floating-point operations as the engine's tick, ``(q_k - q_{k-1}) * (1 / control_dt)``,
    so the result is bit-identical to what the controller was fed.
    """
    qdot = np.zeros_like(q_meas)
    qdot[1:] = (q_meas[1:] - q_meas[:-1]) * (1.0 / control_dt)
    return qdot
