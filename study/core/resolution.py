"""The unit and resolution of every ``summary.csv`` metric, by name pattern, read from the one
registry of metrics, :mod:`study.core.metric_registry` (whose docstring has the table and the
reasons).

The *resolution* of a metric is the smallest difference of it the study reads as real. A
claim's practical-equivalence margin is at least this (:mod:`reports.claims`, ``margin:`` in a
study file); ``reports.claims.metric_unit`` reads the unit from here. It lives in
:mod:`study.core` (beside the recovery bands, :mod:`study.core.bands`) because the study
schema, below :mod:`study.runs`, checks a claim's metric against it at load.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass

from .metric_registry import ANGLE_DOFS, METRICS, angle_unit

__all__ = ["Resolution", "RESOLUTIONS", "ANGLE_DOFS", "resolution_of", "is_metric"]


@dataclass(frozen=True)
class Resolution:
    """The unit of a metric and the smallest difference of it that counts (in that unit)."""

    unit: str
    resolution: float


_COUNT = Resolution("", 0.0)

#: (glob, resolution), first match wins: the registry's entries in order.
RESOLUTIONS: tuple[tuple[str, Resolution], ...] = tuple(
    (s.glob, Resolution(s.unit, s.resolution)) for s in METRICS
)


def _match(name: str) -> Resolution | None:
    return next((r for p, r in RESOLUTIONS if fnmatch.fnmatchcase(name, p)), None)


def is_metric(name: str) -> bool:
    """Whether ``name`` is a column :mod:`study.runs.metrics` writes (by the registry)."""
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
    return Resolution(angle_unit(name, r.unit), r.resolution)
