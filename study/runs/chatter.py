"""Chattering of the commanded generalised force, measured the same way for every controller.

A command chatters when it jumps back and forth from one control step to the next (a
sign-like term of a law switching on noise, a high gain amplifying it). Two numbers per DOF
``d`` describe it, on the command of each control step ``u_j = w_cmd`` at ``t_ctrl[j]``
(``j = 0 .. J-1``, increments ``du_j = u_j - u_{j-1}``); see ``docs/metrics.md``:

========================  ======  ===========================================================
chatter_<d>               N/s     total variation of the command per second,
                                  ``sum_j |du_j| / t_end`` (N m/s for an angle DOF of a rigid
                                  platform, whose generalised force is a moment)
chatter_reversals_<d>     -       fraction of the ``J - 1`` increments that reverse the sign of
                                  the previous non-zero increment (increments below
                                  :data:`ZERO_STEP` of the command's size count as zero: a held
                                  command does not reverse)
chatter                   1/s     the worst DOF's ``chatter_<d>`` over the weight ``m g`` (for
                                  an angle DOF, the weight at a 1 m lever arm, N m): how many
                                  weights the command travels per second
chattering                -       1 if some DOF chatters: ``chatter_<d> / (m g)`` above
                                  :data:`CHATTER_RATE` and ``chatter_reversals_<d>`` above
                                  :data:`CHATTER_REVERSALS`; else 0
========================  ======  ===========================================================

A smooth command reverses only at its extrema (a sine of frequency ``f`` at control period
``T``: a fraction ``2 f T``), and white measurement noise passed through any law reverses
about 2/3 of its increments, so the reversal fraction alone does not separate a noisy PD
from a chattering law: the flag also needs the command to travel far (many weights a
second), which a small jitter does not.
"""

from __future__ import annotations

import numpy as np

from ..core.record import Record

__all__ = [
    "chatter_metrics",
    "total_variation_rate",
    "reversal_fraction",
    "CHATTER_RATE",
    "CHATTER_REVERSALS",
]

#: Flag threshold on ``chatter_<d> / (m g)``, 1/s: the command travels more than ten weights a
#: second. Measured on the two-cable rig, 1e-4 m / 1e-3 m/s noise (``docs/metrics.md``): ENV
#: 23/s, LQR 17/s, PD 2.6/s, the 10 ms linear MPC 0.7/s; every controller below 0.4/s without
#: noise.
CHATTER_RATE = 10.0
#: Flag threshold on ``chatter_reversals_<d>``: more than half of the increments reverse.
CHATTER_REVERSALS = 0.5
#: An increment below this fraction of the command's largest magnitude counts as zero, so
#: that rounding on a held command is not counted as reversals.
ZERO_STEP = 1e-9


def total_variation_rate(u: np.ndarray, duration: float) -> np.ndarray:
    """Total variation of ``u`` (J, n) per second of ``duration`` s: (n,) in u's unit per s."""
    u = np.asarray(u, float)
    if u.shape[0] < 2 or not duration > 0:
        return np.full(u.shape[1:], np.nan)
    with np.errstate(invalid="ignore"):  # a diverged run's inf - inf: NaN, left out
        return np.nansum(np.abs(np.diff(u, axis=0)), axis=0) / duration


def reversal_fraction(u: np.ndarray) -> np.ndarray:
    """(n,): the fraction of the increments of ``u`` (J, n) whose sign is opposite to that of
    the previous non-zero increment (see the module docstring)."""
    u = np.asarray(u, float)
    J, n = u.shape
    if J < 3:
        return np.full(n, np.nan)
    with np.errstate(invalid="ignore"):  # a diverged run's inf - inf: NaN, no sign
        du = np.diff(u, axis=0)
        size = np.nanmax(np.where(np.isfinite(u), np.abs(u), 0.0), axis=0)
        s = np.sign(du) * (np.abs(du) > ZERO_STEP * np.maximum(size, 1.0))
    s = np.nan_to_num(s)
    out = np.empty(n)
    for i in range(n):
        nz = s[:, i][s[:, i] != 0]  # the non-zero increments in order: a reversal is a flip
        out[i] = np.count_nonzero(nz[1:] != nz[:-1]) / (J - 1)
    return out


def chatter_metrics(rec: Record, names: list[str], dt: float) -> dict[str, float]:
    """The chattering columns of one run (module docstring); ``names`` the DOF, ``dt`` s."""
    K = len(rec.t)
    n = len(names)
    # A loop's record always has both; a record built by hand may lack them (NaN columns then).
    t_ctrl = np.asarray(rec.arrays.get("t_ctrl", np.zeros(0)), float)
    w = np.asarray(rec.arrays.get("w_cmd", np.zeros((0, n))), float).reshape(-1, n)
    if K and t_ctrl.size and w.shape[0] == K:
        # The command of each control step: the held w_cmd at the step's plant row.
        rows = np.clip(np.rint(t_ctrl / dt).astype(int), 0, K - 1)
        u = w[rows]
    else:
        u = np.zeros((0, n))
    t_end = K * dt
    tv = total_variation_rate(u, t_end) if u.shape[0] else np.full(n, np.nan)
    rev = reversal_fraction(u) if u.shape[0] else np.full(n, np.nan)
    rig = rec.meta.get("rig", {})
    weight = float(rig.get("mass", np.nan)) * float(rig.get("gravity", np.nan))
    # An angle's generalised force is a moment: its scale is the weight at a 1 m lever arm,
    # m g N m, the same number as a position's m g N.
    per_weight = tv / weight if weight > 0 else np.full(n, np.nan)
    out: dict[str, float] = {}
    for i, d in enumerate(names):
        out[f"chatter_{d}"] = float(tv[i])
        out[f"chatter_reversals_{d}"] = float(rev[i])
    finite = np.isfinite(per_weight)
    out["chatter"] = float(per_weight[finite].max()) if finite.any() else np.nan
    with np.errstate(invalid="ignore"):
        flags = (per_weight > CHATTER_RATE) & (rev > CHATTER_REVERSALS)
    out["chattering"] = float(flags.any())
    return out
