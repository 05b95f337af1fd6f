"""The sampled-data loop: physics substeps, zero-order hold, encoder model, torque saturation."""

from robotctl.sim.loop import Trajectory, simulate
from robotctl.sim.sensors import Encoders

__all__ = ["Encoders", "Trajectory", "simulate"]
