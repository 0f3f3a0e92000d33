"""What the plant received outside the limits: the delivered force beyond its box and the cable
tensions beyond their bounds.

A controller's command is boxed before it is distributed over the cables, but what the platform
receives is ``w_applied = W(p) F``: a command the cables cannot realise within the box (an
unlimited x command of a two-cable rig, whose cables cannot pull sideways without pulling up)
is realised as the nearest reachable wrench, which may leave the box on another DOF. A run
counted as "box-limited" is only that if the delivered force kept the box. Per DOF ``d`` and
per cable ``j``:

========================  ======  ===========================================================
box_excess_time_<d>       s       time with ``w_applied[:, d]`` outside
                                  ``[box_lower, box_upper]`` by more than :data:`EXCESS_TOL`
box_excess_max_<d>        N       the largest such excess (0 if none); N m for an angle DOF
box_excess_time           s       time with any DOF outside its box
tension_excess_time_<j>   s       time with the tension of cable j outside
                                  ``[tension_lower, tension_upper]`` by more than the tolerance
tension_excess_max_<j>    N       the largest such excess (0 if none)
tension_excess_time       s       time with any cable outside its bounds
========================  ======  ===========================================================

A DOF without a box (both bounds infinite throughout) or a cable without bounds has nothing to
exceed: its columns are NaN (n/a), not a reassuring 0, and the aggregates count only the DOF and
cables that have a limit (NaN when none has). A run without the bounds recorded (format-1
records) has none of these columns.
"""

from __future__ import annotations

import numpy as np

from ..core.record import Record

__all__ = ["EXCESS_TOL", "excess", "limit_excess_metrics"]

#: An excess counts beyond this, N: far below any force the study reports, above the rounding
#: of ``W F`` (about 1e-14 N on these rigs), so a delivered force exactly on its bound is inside.
EXCESS_TOL = 1e-6


def excess(value: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """How far ``value`` is outside ``[lower, upper]``, elementwise (0 inside; NaN stays NaN).

    Parameters
    ----------
    value, lower, upper : (K, n) arrays
        Values and their bounds (``-inf``/``+inf`` for no bound), in one unit.
    """
    with np.errstate(invalid="ignore"):
        return np.maximum(np.maximum(value - upper, lower - value), 0.0)


def _columns(out: dict, prefix: str, labels, value, lower, upper, dt: float) -> None:
    K = len(value)
    bounded = np.isfinite(lower).any(axis=0) | np.isfinite(upper).any(axis=0)
    over = excess(value, lower, upper) if K else np.zeros(value.shape)
    outside = over > EXCESS_TOL  # NaN compares False: a NaN value exceeds nothing
    for i, label in enumerate(labels):
        if not bounded[i]:
            out[f"{prefix}_time_{label}"] = out[f"{prefix}_max_{label}"] = np.nan
            continue
        out[f"{prefix}_time_{label}"] = float(outside[:, i].sum() * dt)
        col = over[:, i][np.isfinite(over[:, i])]
        out[f"{prefix}_max_{label}"] = float(col.max()) if col.size else 0.0
    any_out = outside[:, bounded].any(axis=1) if K else np.zeros(0, bool)
    out[f"{prefix}_time"] = float(any_out.sum() * dt) if bounded.any() else np.nan


def limit_excess_metrics(rec: Record, names: list[str], dt: float) -> dict[str, float]:
    """The columns of the module table for one run.

    Parameters
    ----------
    rec : Record
        The run; needs ``w_applied``, ``box_lower``/``box_upper`` (K, n_dof) and ``tension``,
        ``tension_lower``/``tension_upper`` (K, n_cables). Missing bounds: no columns.
    names : list of str
        The DOF names, in the order of ``w_applied``'s columns.
    dt : float, s
        The plant step.
    """
    A = rec.arrays
    out: dict[str, float] = {}
    if "box_lower" in A and "box_upper" in A:
        w = np.asarray(rec.w_applied, float)
        _columns(out, "box_excess", names, w, A["box_lower"], A["box_upper"], dt)
    if "tension_lower" in A and "tension_upper" in A:
        F = np.asarray(rec.tension, float)
        cables = [str(j + 1) for j in range(F.shape[1])]
        _columns(out, "tension_excess", cables, F, A["tension_lower"], A["tension_upper"], dt)
    return out
