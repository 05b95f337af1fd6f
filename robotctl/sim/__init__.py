"""The sampled-data engine: physics substeps, zero-order hold, sensor model, torque saturation.

:class:`Engine` runs B >= 1 rollouts of one arm (a single run is B = 1) and returns
:class:`Rollouts`; :func:`simulate` is one rollout as a :class:`~robotctl.logs.Trajectory`.
"""

from robotctl.sim.engine import CHUNK_TICKS, Engine, simulate
from robotctl.sim.rollouts import Rollouts, applied_torque

__all__ = ["CHUNK_TICKS", "Engine", "Rollouts", "applied_torque", "simulate"]
