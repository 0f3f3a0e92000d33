"""Metrics that apply to some runs only, and what a report shows where one does not.

``summary.csv`` leaves a metric's cell empty where it does not apply (an envelope metric of a
controller that keeps no envelope, a slack time of a plant without a drive:
:mod:`study.runs.metrics`); a report shows such a cell as ``n/a``, never as a 0 that reads
as a result, nor as the ``-`` of a run that failed.
"""

from __future__ import annotations

import math

__all__ = ["NA", "applies_to", "cell_text"]

#: What a cell says where its metric does not apply.
NA = "n/a"

#: The kinds of need (``MetricSpec.applies``) whose metric a report shows as n/a where a run
#: lacks it; a box or tension excess without the limit stays ``-`` for now.
_NA_NEEDS = ("envelope", "drive")


def applies_to(col: str) -> str | None:
    """What a run needs for ``col`` to apply (the metrics registry's words,
    :data:`study.core.metric_registry.APPLIES`), or None for a metric of every run."""
    from study.core.metric_registry import APPLIES, metric_spec

    spec = metric_spec(col)
    return APPLIES[spec.applies] if spec is not None and spec.applies in _NA_NEEDS else None


def cell_text(col: str, value: float, status: str = "ok", fmt: str = "{:.4g}") -> str:
    """A metric's cell: the number, ``n/a`` where the metric does not apply to the run (empty
    for a run that ended ok), ``never`` for a settling time that never came, ``-`` otherwise.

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
    """
    if not math.isnan(value):
        return fmt.format(value)
    if col.startswith("settle"):
        return "never"
    if applies_to(col) is not None and status == "ok":
        return NA
    return "-"
