"""The unit and resolution of every ``summary.csv`` metric, by name pattern: stated once here.

The *resolution* of a metric is the smallest difference of it the study reads as real: below it
two runs are the same for any purpose a controls paper has (a tenth of a millimetre of tracking
error, a hundredth of a second of return time). A claim's practical-equivalence margin is at
least this (:mod:`reports.claims`, ``margin:`` in a study file); ``reports.claims.metric_unit``
reads the unit from here. It lives in :mod:`study.core` (beside the recovery bands,
:mod:`study.core.bands`) because the study schema, below :mod:`study.runs`, checks a claim's
metric against it at load.

Patterns are ``fnmatch`` globs over the names :mod:`study.runs.metrics` writes (its docstring
has their meaning), first match wins. ``<d>`` is a DOF, ``<j>`` a cable or motor:

==========================================  =======  ==========  ==============================
pattern                                     unit     resolution  why
==========================================  =======  ==========  ==============================
max_err_<d>, rms_err_<d>                    m        1e-4        0.1 mm
iae_<d>                                     m s      1e-4        0.1 mm held for 1 s
recovery_<d>, settle_<d>, limit_time*,      s        0.01        a hundredth of a second: ten
unreachable_time, env_outside_time,                              plant steps of 1 ms
box_excess_time*, tension_excess_time*,
slack_time*, torque_rated_time, t_end
solve_median, solve_p95, solve_max          s        1e-5        wall time of one step: the
                                                                 timer's jitter (10 us)
wall_time                                   s        0.01
tension_max_<j>, tension_mean_<j>,          N        0.01        a hundredth of a newton
box_excess_max_<d>, tension_excess_max_<j>
tension_rate_max, chatter_<d>               N/s      0.1
chatter                                     1/s      0.01        weights travelled per second
chatter_reversals_<d>                       -        0.01        a fraction
effort, effort_dyn                          N^2 s    0.1
torque_index_max*                           %        0.1         of the rated torque
env_violations*, fallbacks, ctrl_not_ok,    -        0           counts: any whole difference
slack_count*, chattering                                         is one
==========================================  =======  ==========  ==============================

An angle DOF of a rigid platform (``phi``, ``theta``, ``psi``) changes the unit, not the number:
``max_err_psi`` is in rad with resolution 1e-4 rad (0.1 mm at a 1 m lever arm), ``iae_psi`` in
rad s, ``box_excess_max_psi`` in N m, ``chatter_psi`` in N m/s (the weight at a 1 m lever arm,
as :mod:`study.runs.chatter` scales it).
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass

__all__ = ["Resolution", "RESOLUTIONS", "ANGLE_DOFS", "resolution_of", "is_metric"]

#: The DOF names that are angles (a rigid platform's Euler angles, ``plants.rigid``).
ANGLE_DOFS = ("phi", "theta", "psi")


@dataclass(frozen=True)
class Resolution:
    """The unit of a metric and the smallest difference of it that counts (in that unit)."""

    unit: str
    resolution: float


_POSITION = Resolution("m", 1e-4)
_TIME = Resolution("s", 0.01)
_FORCE = Resolution("N", 0.01)
_RATE = Resolution("N/s", 0.1)
_COUNT = Resolution("", 0.0)

#: (pattern, resolution), first match wins; the module table in order.
RESOLUTIONS: tuple[tuple[str, Resolution], ...] = (
    ("max_err_*", _POSITION),
    ("rms_err_*", _POSITION),
    ("iae_*", Resolution("m s", 1e-4)),
    ("recovery_*", _TIME),
    ("settle_*", _TIME),
    ("limit_time*", _TIME),
    ("unreachable_time", _TIME),
    ("env_outside_time", _TIME),
    ("box_excess_time*", _TIME),
    ("tension_excess_time*", _TIME),
    ("slack_time*", _TIME),
    ("torque_rated_time", _TIME),
    ("t_end", _TIME),
    ("solve_median", Resolution("s", 1e-5)),
    ("solve_p95", Resolution("s", 1e-5)),
    ("solve_max", Resolution("s", 1e-5)),
    ("wall_time", _TIME),
    ("tension_max_*", _FORCE),
    ("tension_mean_*", _FORCE),
    ("box_excess_max_*", _FORCE),
    ("tension_excess_max_*", _FORCE),
    ("tension_rate_max", _RATE),
    ("chatter_reversals_*", Resolution("", 0.01)),
    ("chatter_*", _RATE),
    ("chatter", Resolution("1/s", 0.01)),
    ("chattering", _COUNT),
    ("effort", Resolution("N^2 s", 0.1)),
    ("effort_dyn", Resolution("N^2 s", 0.1)),
    ("torque_index_max*", Resolution("%", 0.1)),
    ("env_violations*", _COUNT),
    ("fallbacks", _COUNT),
    ("ctrl_not_ok", _COUNT),
    ("slack_count*", _COUNT),
)

# A position's unit read about an angle DOF: the number stays (a 1 m lever arm).
_ANGLE_UNITS = {"m": "rad", "m s": "rad s", "N": "N m", "N/s": "N m/s"}


def _match(name: str) -> Resolution | None:
    return next((r for p, r in RESOLUTIONS if fnmatch.fnmatchcase(name, p)), None)


def is_metric(name: str) -> bool:
    """Whether ``name`` is a column :mod:`study.runs.metrics` writes (by the table above)."""
    return _match(name) is not None


def resolution_of(name: str) -> Resolution:
    """The unit and resolution of a metric (``Resolution("", 0.0)`` for a name not listed).

    >>> resolution_of("max_err_z")
    Resolution(unit='m', resolution=0.0001)
    >>> resolution_of("max_err_psi").unit
    'rad'
    """
    r = _match(name)
    if r is None:
        return _COUNT
    if name.rsplit("_", 1)[-1] in ANGLE_DOFS and r.unit in _ANGLE_UNITS:
        return Resolution(_ANGLE_UNITS[r.unit], r.resolution)
    return r
