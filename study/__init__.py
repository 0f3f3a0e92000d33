"""Study: the simulation loop, run records, YAML scenarios and the command line."""

from .record import Record
from .simulate import SimulationError, simulate

__all__ = ["Record", "SimulationError", "simulate"]
