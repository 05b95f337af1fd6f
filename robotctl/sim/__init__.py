"""The sampled-data loop: physics substeps, zero-order hold, encoder model, torque saturation."""

from robotctl.sim.batch import BatchSimulator, BatchTrajectories, simulate_batch
from robotctl.sim.loop import Trajectory, simulate
from robotctl.sim.sensors import Encoders

__all__ = ["BatchSimulator", "BatchTrajectories", "Encoders", "Trajectory", "simulate", "simulate_batch"]
