"""The loop's timing rules, each written once.

* the control period of a run is the scenario's ``period``, else the controller's own, else the
  plant step ``dt`` (:func:`control_period`);
* it must be a whole multiple of ``dt`` (:func:`whole_multiple`, :func:`control_ratio`), and so
  must the duration (:func:`grid_steps`: the time grid is exact or refused, never rounded);
* what is held between control steps is one of :data:`HOLDS`, :data:`DEFAULT_HOLD` by default.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "HOLDS",
    "DEFAULT_HOLD",
    "SimulationError",
    "check_timing",
    "control_period",
    "control_ratio",
    "grid_steps",
    "grid_problem",
    "whole_multiple",
]

#: What the actuator holds between control steps: the tensions (as a winch holds them) or the
#: generalised force (re-distributed into tensions every plant step).
HOLDS = ("tension", "wrench")
DEFAULT_HOLD = "tension"

# Relative slack of the whole-multiple check: period / dt is a float quotient.
_RATIO_TOL = 1e-9


class SimulationError(ValueError):
    """Arguments to :func:`study.simulate` that cannot make a run."""


def check_timing(duration: float, dt: float, hold: str) -> None:
    """Raise :class:`SimulationError` unless ``duration`` and ``dt`` (s) are > 0 and ``hold``
    is one of :data:`HOLDS`."""
    if not (np.isfinite(duration) and duration > 0):
        raise SimulationError(f"duration must be > 0 s, got {duration}")
    if not (np.isfinite(dt) and dt > 0):
        raise SimulationError(f"dt must be > 0 s, got {dt}")
    if hold not in HOLDS:
        raise SimulationError(f"hold must be one of {HOLDS}, got {hold!r}")


def grid_problem(duration: float, dt: float) -> str:
    """Why ``duration`` is not a whole number of plant steps of ``dt`` s ("" when it is,
    to :data:`_RATIO_TOL` relative): names both and the nearest valid durations."""
    if whole_multiple(duration, dt):
        return ""
    r = duration / dt
    lo, hi = max(1, int(r // 1)), max(1, int(r // 1)) + 1
    near = " or ".join(f"{k * dt:.12g}" for k in dict.fromkeys((lo, hi)))
    return (
        f"duration {duration:g} s is not a whole number of plant steps of dt {dt:g} s "
        f"(duration / dt = {r:.12g}); the nearest valid durations are {near} s"
    )


def grid_steps(duration: float, dt: float) -> int:
    """Plant steps of a run, ``duration / dt``; :class:`SimulationError` unless a whole
    number (a run never ends early or late by a rounded step count)."""
    problem = grid_problem(duration, dt)
    if problem:
        raise SimulationError(problem)
    return int(round(duration / dt))


def control_period(period: float | None, controller_period: float | None, dt: float) -> float:
    """The control period of a run, s: the scenario's, else the controller's, else ``dt``."""
    return period or controller_period or dt


def whole_multiple(period: float, dt: float) -> bool:
    """True when ``period`` is a whole multiple (>= 1) of ``dt`` (to 1e-9 relative)."""
    r = period / dt
    return round(r) >= 1 and abs(r - round(r)) <= _RATIO_TOL * max(1.0, r)


def control_ratio(period: float, dt: float) -> int:
    """Plant steps per control step; :class:`SimulationError` unless a whole multiple."""
    if not whole_multiple(period, dt):
        raise SimulationError(f"control period {period} s is not a whole multiple of dt {dt} s")
    return int(round(period / dt))
