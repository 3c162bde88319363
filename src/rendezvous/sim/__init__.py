"""The simulator: one stateful engine that owns time, the RNG, events and logging."""

from .engine import Simulation, StepInfo

__all__ = ["Simulation", "StepInfo"]
