"""Study: the closed loop, run records, YAML scenarios and studies, the runner, the command line.

Sub-packages by job: :mod:`study.loop` (the closed loop and its seams), :mod:`study.schemas`
(scenario and study files), :mod:`study.runs` (the runner and its results store),
:mod:`study.bench` (``cdr-study bench``); :mod:`study.cli` is the command line.

The names below are imported on first use (PEP 562, :func:`plants._lazy.lazy_exports`):
``import study.cli`` does not load the schemas, the loop's numba kernels or the solvers.
"""

from __future__ import annotations

from plants._lazy import lazy_exports

#: public name -> the submodule that defines it
_LAZY = {
    "Record": ".core.record",
    "Results": ".runs.api",
    "SimulationError": ".loop.timing",
    "check_controller": ".loop.check",
    "load_results": ".runs.api",
    "load_scenario": ".schemas.scenario",
    "load_study": ".schemas.study",
    "run": ".runs.api",
    "run_scenario": ".runs.tasks",
    "run_study": ".runs.runner",
    "simulate": ".loop.run",
    "validate_scenario": ".schemas.scenario",
}

__all__ = list(_LAZY)
__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
