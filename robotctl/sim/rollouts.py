"""What the engine returns: the logs of B rollouts, and each one as a :class:`Trajectory`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robotctl.logs import Status, Trajectory, backward_difference
from robotctl.sensors import Encoders


def applied_torque(tau_cmd: np.ndarray, limits: np.ndarray, delay_ticks: int = 0) -> np.ndarray:
    """What the actuators receive for commanded torques ``tau_cmd`` (Nm, ``(K + 1, ...)``): clipped to +-``limits``.

    The operations of the engine's tick (maximum, then minimum), so the values are bit-identical.
    With a control delay of ``d`` ticks, row ``k`` is the command of row ``k - d`` (zero before ``d``).
    """
    clipped = np.minimum(np.maximum(tau_cmd, -limits), limits)
    if not delay_ticks:
        return clipped
    delayed = np.zeros_like(clipped)
    delayed[delay_ticks:] = clipped[: clipped.shape[0] - delay_ticks]
    return delayed


@dataclass
class Rollouts:
    """The logs of ``B`` rollouts; per-joint arrays are ``(K + 1, B, n)`` (tick first, as logged).

    Rows after a rollout's last good tick hold what the engine computed before it noticed, and are
    not part of that rollout's trajectory: ``rows[i]`` says how many rows are. Units: s, rad, Nm.
    """

    time: np.ndarray  # (K + 1,) s
    q_ref: np.ndarray  # (K + 1, B, n) rad
    q_true: np.ndarray  # (K + 1, B, n) rad
    qdot_true: np.ndarray  # (K + 1, B, n) rad/s, MuJoCo's joint velocity at each tick
    tau_cmd: np.ndarray  # (K + 1, B, n) Nm, what the controller asked for
    status: np.ndarray  # (B,) Status
    rows: np.ndarray  # (B,) int, valid rows per rollout
    messages: list[str]
    torque_limits: np.ndarray  # (n,) Nm, or (B, n) when each rollout has a model of its own
    control_dt: float  # s
    sensors: Encoders  # what measured q_true
    noise: np.ndarray | None = None  # (K + 1, B, n) rad, the sensor noise drawn for the run
    delay_ticks: int = 0  # control periods between computing a torque and applying it
    kinetic_energy: np.ndarray | None = None  # (K + 1, B) J at each tick's true state, when the engine logged it

    @property
    def q_meas(self) -> np.ndarray:
        """What the sensors reported, ``(K + 1, B, n)`` rad, bit-identical to what the controller saw."""
        return self.sensors.measure(self.q_true, self.noise)

    @property
    def size(self) -> int:
        """Number of rollouts, B."""
        return int(self.status.shape[0])

    @property
    def ok(self) -> np.ndarray:
        """(B,) bool: rollouts that ran to the end."""
        return self.status == Status.OK

    @property
    def qdot_est(self) -> np.ndarray:
        """The controller's velocity estimate, ``(K + 1, B, n)`` rad/s, bit-identical to what it was fed."""
        return backward_difference(self.q_meas, self.control_dt)

    @property
    def tau_applied(self) -> np.ndarray:
        """Torque the actuators received, ``(K + 1, B, n)`` Nm: the command clipped to the limits (and delayed)."""
        return applied_torque(self.tau_cmd, self.torque_limits, self.delay_ticks)

    def trajectory(self, i: int) -> Trajectory:
        """Rollout ``i`` as a :class:`Trajectory`, truncated to its valid rows."""
        noise = None if self.noise is None else self.noise[:, i]
        q_meas, tau_cmd = self.sensors.rollout(i).measure(self.q_true[:, i], noise), self.tau_cmd[:, i]
        limits = self.torque_limits if self.torque_limits.ndim == 1 else self.torque_limits[i]
        traj = Trajectory(
            time=self.time,
            q_ref=self.q_ref[:, i],
            q_meas=q_meas,
            q_true=self.q_true[:, i],
            qdot_true=self.qdot_true[:, i],
            qdot_est=backward_difference(q_meas, self.control_dt),
            tau_cmd=tau_cmd,
            tau_applied=applied_torque(tau_cmd, limits, self.delay_ticks),
        )
        if self.status[i] == Status.OK:
            return traj
        return traj.truncated(int(self.rows[i]), Status(self.status[i]), self.messages[i])
