"""Metrics that apply to some runs only, and what a report shows where one does not.

``summary.csv`` leaves a metric's cell empty where it does not apply (an envelope metric of a
controller that keeps no envelope, a slack time of a plant without a drive, a recovery time
where the limit never binds: :mod:`study.runs.metrics`); a report shows such a cell as
``n/a``, never as a 0 that reads as a result, nor as the ``-`` of a run that failed.

A recovery time (``recovery_<d>``) is empty in two cases, told apart by the row's
``limit_time``: 0 (the limit never binds) is n/a; a limit that bound with the error not back at
the end reads ``never``, as a settle time that never came does.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

__all__ = ["NA", "applies_to", "cell_text", "does_not_apply"]

#: What a cell says where its metric does not apply.
NA = "n/a"

#: The kinds of need (``MetricSpec.applies``) whose metric a report shows as n/a where a run
#: lacks it (a box excess of a DOF or a run without a box: ``study.runs.excess``).
_NA_NEEDS = ("envelope", "drive", "limit", "box", "tension")


def _num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def applies_to(col: str) -> str | None:
    """What a run needs for ``col`` to apply (the metrics registry's words,
    :data:`study.core.metric_registry.APPLIES`), or None for a metric of every run."""
    from study.core.metric_registry import APPLIES, metric_spec

    spec = metric_spec(col)
    return APPLIES[spec.applies] if spec is not None and spec.applies in _NA_NEEDS else None


def does_not_apply(col: str, row: Mapping) -> bool:
    """Whether ``col`` does not apply to the run of summary row ``row`` (its cell is n/a):
    an empty cell of a metric that needs something (:func:`applies_to`), and for a metric
    that needs a binding limit (``recovery_<d>``) only where the row's ``limit_time`` is 0
    (an empty recovery of a run whose limit bound means the error is not back)."""
    if applies_to(col) is None or not math.isnan(_num(row.get(col))):
        return False
    if _needs_limit(col):
        return _num(row.get("limit_time")) == 0.0
    return True


def cell_text(
    col: str,
    value: float,
    status: str = "ok",
    fmt: str = "{:.4g}",
    row: Mapping | None = None,
) -> str:
    """A metric's cell: the number, ``n/a`` where the metric does not apply to the run (empty
    for a run that ended ok), ``never`` for a settling time that never came (and a recovery
    time of a run whose limit bound and whose error is not back), ``-`` otherwise.

    Parameters
    ----------
    col : str
        The summary column.
    value : float
        Its value in display units (NaN when empty).
    status : str
        The run's status.
    fmt : str
        How a number prints.
    row : mapping, optional
        The run's summary row: tells an empty recovery time that does not apply (the limit
        never binds, ``limit_time`` 0) from one that never came. Without it such a cell is
        ``-``.
    """
    if not math.isnan(value):
        return fmt.format(value)
    if col.startswith("settle"):
        return "never"
    if applies_to(col) is None or status != "ok":
        return "-"
    if _needs_limit(col):
        if row is None:
            return "-"
        return NA if does_not_apply(col, {**row, col: math.nan}) else "never"
    return NA


def _needs_limit(col: str) -> bool:
    from study.core.metric_registry import metric_spec

    spec = metric_spec(col)
    return spec is not None and spec.applies == "limit"
