"""Study: the simulation loop, run records, YAML scenarios and studies, and the command line."""

from .api import Results, load_results, run
from .record import Record
from .simulate import SimulationError, simulate

__all__ = ["Record", "Results", "SimulationError", "load_results", "run", "simulate"]
