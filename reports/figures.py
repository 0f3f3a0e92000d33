"""Paper figures from run records: each function takes data (and ``ax=None`` or ``fig=None``),
draws, and returns the figure. Nothing here writes a file (that is :mod:`reports.report`).

``records`` arguments accept one :class:`~study.core.record.Record`, a sequence of them, or a
mapping ``label -> Record``; a record's label is its controller label (see :func:`record_label`).
Artists that tests and readers look for carry a ``gid``: ``"target"``, ``"envelope"`` (band),
``"limit-active"`` (shaded intervals), ``"limit"`` (tension, box or torque limit lines),
``"recovery"`` (return marks: each controller's settle instant), ``"commanded"`` (commanded
force), ``"clip-marker"`` and
``"clip-value"`` (an off-scale command's marker and value), ``"zero"``, ``"reference"`` (a
controller not in a sweep), ``"path"``, ``"anchor"``, ``"cable"``, ``"frame"``.

Every figure keeps the figure rules of ``docs/architecture.md`` (checked by
``tests/figrules.py``): at most :data:`MAX_SERIES` controllers per axes (more are refused with
a ``ValueError``: draw them in :func:`series_groups`), one envelope band per axes, limit
shading under the data, panel labels (a), (b), ..., axis ranges from the data with minimum
spans, no offset text, one legend outside the axes, human labels, IEEE widths.

The figures live in one module per kind: :mod:`reports.figbase` (what they share),
:mod:`reports.timefigs` (over time), :mod:`reports.drivefigs` (tensions, torque index),
:mod:`reports.sweepfigs` (over a sweep, step times), :mod:`reports.rigfigs` (the rigs); this
module gathers their public names.

Long runs are sampled down (:func:`reports.style.decimate`) so a figure draws in well under a
second and its vector file stays small.
"""

from __future__ import annotations

from .drivefigs import has_torque_index, plot_tensions, plot_torque_index, torque_index
from .figbase import (
    dof_names,
    limit_intervals,
    record_label,
    recovery_instants,
    series_groups,
    settle_instants,
)
from .rigfigs import _planar, animate_run, plot_rig, plot_rigs  # noqa: F401  (_planar: tests)
from .style import MAX_SERIES
from .sweepfigs import (
    COMPILED_STEP_NOTE,
    plot_solve_times,
    plot_sweep,
    plot_sweep_metrics,
    timed_per_step,
)
from .timefigs import plot_comparison, plot_control_input, plot_error, plot_trajectory

__all__ = [
    "MAX_SERIES",
    "series_groups",
    "record_label",
    "dof_names",
    "limit_intervals",
    "recovery_instants",
    "settle_instants",
    "has_torque_index",
    "torque_index",
    "plot_trajectory",
    "plot_tensions",
    "plot_torque_index",
    "plot_control_input",
    "plot_error",
    "plot_comparison",
    "plot_sweep",
    "plot_sweep_metrics",
    "plot_solve_times",
    "timed_per_step",
    "COMPILED_STEP_NOTE",
    "plot_rig",
    "plot_rigs",
    "animate_run",
]
