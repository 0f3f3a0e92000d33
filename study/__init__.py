"""Study: the closed loop, run records, YAML scenarios and studies, the runner, the command line.

Sub-packages by job: :mod:`study.loop` (the closed loop and its seams), :mod:`study.schemas`
(scenario and study files), :mod:`study.runs` (the runner and its results store),
:mod:`study.bench` (``cdr-study bench``); :mod:`study.cli` is the command line.
"""

from .core.record import Record
from .loop import SimulationError, simulate
from .loop.check import check_controller
from .runs.api import Results, load_results, run
from .runs.runner import run_study
from .runs.tasks import run_scenario
from .schemas.scenario import load_scenario, validate_scenario
from .schemas.study import load_study

__all__ = [
    "Record",
    "Results",
    "SimulationError",
    "check_controller",
    "load_results",
    "load_scenario",
    "load_study",
    "run",
    "run_scenario",
    "run_study",
    "simulate",
    "validate_scenario",
]
