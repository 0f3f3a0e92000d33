"""Per-run metrics of a :class:`~study.core.record.Record`, and the demand check of a reference.

:func:`run_metrics` returns a flat ``{name: float}`` mapping (one ``summary.csv`` column each).
Each name's unit, words and *resolution* (the smallest difference of it that counts, the floor
of a claim's margin of practical equivalence) are stated once, in the metrics registry
:mod:`study.core.metric_registry`; this table says what each one means.
``<d>`` is a DOF name (``x``, ``z``), ``<j>`` a cable number counted from 1:

===================  ================================================================
name                 meaning
===================  ================================================================
max_err_<d>          max |x - xd|
rms_err_<d>          root mean square of x - xd over the plant steps
iae_<d>              integral of |x - xd| dt (rectangle rule on the plant grid)
limit_time_<d>       time with the limit binding on DOF d (``limit_active[:, d]``)
limit_time           time with the limit binding on any DOF
recovery_<d>         the time from the last release of the limit (on any DOF: the first
                     free step after its last binding step, or the end of the run if it
                     binds to the end) to the return for good, ``settle_<d>``:
                     ``max(0, settle_<d> - t_last_release)``; 0 if the error is back (or
                     never left the band) by then; NaN if it is not back at the end
                     (``settle_<d>`` NaN), and NaN if the limit never binds (the metric
                     does not apply: the report shows n/a, :mod:`reports.applies`). It is
                     finite whenever the limit bound and the error is back: never "never"
                     for a controller that returned
settle_<d>           when |x_d - xd_d| is back within its band for good: the end of the
                     last plant step it is outside (0 if never outside; NaN if it is
                     outside at the end). Needs no notion of "the limit binds", so it
                     compares any two controllers on the same reference
unreachable_time     time the actuator could not realise the (boxed) command
env_violations       control steps whose ``sig_violation`` signal is non-zero (the
                     controller's own count; empty, not 0, for a controller that
                     keeps no envelope and so emits none); and per DOF,
                     ``env_violations_<d>``, when the signal has one entry per DOF
env_outside_time     time the error was outside a finite recorded envelope
                     ``[env_lower, env_upper]`` (empty without an envelope: the
                     metric does not apply, the report shows n/a)
tension_max_<j>      max tension of cable j
tension_mean_<j>     mean tension of cable j
tension_rate_max     max |dF/dt| over all cables (first differences on the plant grid)
effort               integral of ||w_applied||^2 dt
effort_dyn           integral of ||w_applied + m g||^2 dt: the effort beyond holding
                     the weight (``m g`` is the gravity force, so ``-m g`` is hover;
                     ``g`` the rig's gravity vector per DOF, :func:`gravity_vector`:
                     on the vertical translation z, never a rigid platform's yaw)
solve_median/p95/max of the wall time of each ``controller.step``
fallbacks            control steps where the controller applied a fallback (its
                     ``sig_fallback`` signal non-zero: a failed or iteration-limited
                     solve); 0 if it emits none
ctrl_not_ok          control steps whose controller status was not ``ok``
chatter_<d>          total variation per second of the command w_cmd over the control
                     steps (N m/s for an angle); with ``chatter_reversals_<d>``,
                     ``chatter`` and the flag ``chattering``: :mod:`study.runs.chatter`
t_end                time simulated (the run may stop early)
===================  ================================================================

What the plant received outside the limits (the delivered force ``w_applied`` outside its box,
per DOF, and each cable's tension outside its bounds; NaN where there is no limit to exceed):
``box_excess_time_<d>``, ``box_excess_max_<d>``, ``box_excess_time``,
``tension_excess_time_<j>``, ``tension_excess_max_<j>``, ``tension_excess_time``, in s and N
(:mod:`study.runs.excess`).

Runs whose plant has a drive (``effects.drive``: winches and elastic cables, whose record
carries ``slack`` and ``torque_index`` (K, n_cables)) add the columns below; runs without one
do not have them (an empty ``summary.csv`` cell, as ``env_violations_<d>`` for a controller
without per-DOF violations), so a claim on them is *missing* there, never a fake zero:

===================  ================================================================
slack_time_<j>       plant steps in which cable j was slack at any substep, times dt
slack_count_<j>      times cable j went slack (onsets on the plant grid; a run that
                     starts slack counts one)
slack_time           time with any cable slack
slack_count          sum of ``slack_count_<j>``
torque_index_max_<j> max |torque index| of motor j (100 = the rated torque, 1.01 N m
                     in the paper; the index is the mean over each plant step)
torque_index_max     max over the motors
torque_rated_time    time with any motor at or beyond its rated torque
                     (|index| >= 100 %, the rated line of the paper's Figs. 6, 9, 12)
===================  ================================================================

The slack metrics are on the plant grid (a step counts whole when the cable was slack at any
substep); the drive's substep totals are in ``meta["effects"]["slack"]``.

:func:`demand_check` asks, before any controller runs, whether the reference itself can be
tracked: the generalised force its own feed-forward needs, ``w_ff = m (xd'' - g)`` (n_dof,) N,
checked against the box limits and, through the tension distribution, against the tension
bounds at the reference's pose. Where it fails, no controller can track the reference exactly.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..core.bands import BAND, BAND_ANGLE, dof_bands
from ..core.record import Record
from ..core.recordio import rows_equal
from .chatter import chatter_metrics
from .excess import limit_excess_metrics

__all__ = [
    "run_metrics",
    "drive_metrics",
    "gravity_vector",
    "RATED_INDEX",
    "TIMING_METRICS",
    "DemandResult",
    "demand_check",
    "intervals",
]


def _dt(rec: Record) -> float:
    dt = rec.meta.get("dt")
    if dt is None:
        t = rec.t
        dt = float(t[1] - t[0]) if len(t) > 1 else float("nan")
    return float(dt)


def intervals(mask: np.ndarray, t: np.ndarray, dt: float) -> list[tuple[float, float]]:
    """Maximal runs of ``True`` in ``mask`` (K,) as ``[(t_start, t_end), ...]`` s.

    A step ``k`` covers ``[t[k], t[k] + dt)``.
    """
    mask = np.asarray(mask, bool)
    if not mask.any():
        return []
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(float(t[s]), float(t[e - 1] + dt)) for s, e in zip(starts, ends, strict=True)]


def _recovery(
    err: np.ndarray, active: np.ndarray, band: float, dt: float, t: np.ndarray | None = None
) -> float:
    """Time from the last release of the limit to the return for good; see the module table.

    ``t`` is the plant grid (default ``k dt``); the release is timed on it as ``settle`` is."""
    if not active.any():
        return float("nan")
    t = np.arange(err.size) * dt if t is None else t
    settle = _settle(np.abs(err), band, t, dt)
    if np.isnan(settle):
        return float("nan")
    # The last release: the first free step after the last binding step (the end of the run,
    # t_end = t[-1] + dt, if the limit binds to the end).
    k = int(np.flatnonzero(active)[-1]) + 1
    release = float(t[k]) if k < t.size else float(t[-1] + dt)
    return float(max(0.0, settle - release))


def _settle(abs_err: np.ndarray, band: float, t: np.ndarray, dt: float) -> float:
    outside = np.flatnonzero(abs_err > band)
    if outside.size == 0:
        return 0.0
    if outside[-1] == abs_err.size - 1:
        return np.nan
    return float(t[outside[-1]] + dt)


def _nanmean(col: np.ndarray) -> float:
    """``np.nanmean`` of a 1-D float array, without its copy when there is no NaN (the same
    sum divided by the same count)."""
    if np.isnan(col).any():
        return float(np.nanmean(col))
    return float(np.ascontiguousarray(col).sum() / col.size)


def _nansum(a: np.ndarray) -> float:
    """``np.nansum`` of a C-ordered float array, without its copy when there is no NaN."""
    if np.isnan(a).any():
        return float(np.nansum(a))
    return float(np.ascontiguousarray(a).sum())


def _count_not_ok(status: np.ndarray) -> int:
    """Control steps whose status is neither ``ok`` nor empty (a step not taken)."""
    if status.ndim == 1 and status.size > 1 and rows_equal(status):
        # One status throughout (most runs): compared once, not every step's 24 letters.
        return status.size if str(status[0]) not in ("ok", "") else 0
    return int(np.count_nonzero((status != "ok") & (status != "")))


def gravity_vector(rig: Mapping, n_dof: int) -> np.ndarray:
    """The gravity acceleration per DOF (n_dof,) m/s^2 of a record's rig (``meta["rig"]``).

    The rig's own ``g_vec`` where the record carries it. An older record has only the
    magnitude ``gravity``; its vector is then the one the rig classes define: along -z, which
    is the translation z (DOF 2 of ``[x, y, z, phi, theta, psi]``) of a rigid platform
    (:class:`plants.rigid.RigidRig`, ``kind: rigid``) and the last DOF of a point mass
    (:class:`plants.rig.Rig`). Resumed studies recompute their metrics from such files.

    Parameters
    ----------
    rig : mapping
        The rig's description (``Rig.describe()``).
    n_dof : int
        DOF of the record.

    Returns
    -------
    (n_dof,) array, m/s^2
        NaN on the vertical DOF when the rig's gravity is not recorded.
    """
    if "g_vec" in rig:
        g_vec = np.asarray(rig["g_vec"], float)
        if g_vec.shape == (n_dof,):
            return g_vec
    g = float(rig.get("gravity", np.nan))
    g_vec = np.zeros(n_dof)
    if rig.get("kind") == "rigid" and n_dof == 6:
        g_vec[2] = -g  # the rigid platform's z translation, not its yaw (the last DOF)
    elif n_dof:
        g_vec[-1] = -g
    return g_vec


def _error_metrics(rec: Record, names, e, dt: float, band: float, band_angle: float) -> dict:
    """Per DOF the tracking error's max, RMS and IAE, the time a limit was active, the
    recovery and settling times; the time any limit was active and the time unreachable."""
    K = len(rec.t)
    out: dict[str, float] = {}
    abs_e = np.abs(e)
    active = np.asarray(rec.limit_active, bool)
    any_active = active.any(axis=1) if K else np.zeros(0, bool)
    for i, d in enumerate(names):
        out[f"max_err_{d}"] = float(abs_e[:, i].max()) if K else np.nan
        out[f"rms_err_{d}"] = float(np.sqrt(np.mean(e[:, i] ** 2))) if K else np.nan
        out[f"iae_{d}"] = float(abs_e[:, i].sum() * dt)
        out[f"limit_time_{d}"] = float(active[:, i].sum() * dt) if K else 0.0
    out["limit_time"] = float(any_active.sum() * dt)
    bands = dof_bands(rec.meta, len(names), band, band_angle)  # m or rad, per DOF
    for i, d in enumerate(names):
        out[f"recovery_{d}"] = _recovery(e[:, i], any_active, bands[i], dt, rec.t) if K else np.nan
    for i, d in enumerate(names):
        out[f"settle_{d}"] = _settle(abs_e[:, i], bands[i], rec.t, dt) if K else np.nan
    out["unreachable_time"] = float(np.asarray(rec.unreachable, bool).sum() * dt)
    return out


def _envelope_metrics(rec: Record, names, e, dt: float) -> dict:
    """The envelope's violations (in all, and per DOF) and the time outside it; NaN for a
    controller that keeps no envelope."""
    out: dict[str, float] = {}
    viol = rec.arrays.get("sig_violation")
    if viol is None:  # a controller that keeps no envelope: the count does not apply
        out["env_violations"] = np.nan
    elif viol.size == 0:
        out["env_violations"] = 0.0
    else:
        v = np.asarray(viol, float).reshape(len(viol), -1)
        hit = (v != 0) & (v == v)  # non-zero and not NaN (NaN counts as no violation)
        out["env_violations"] = float(np.count_nonzero(hit.any(axis=1)))
        if v.shape[1] == len(names):  # per DOF, as the envelope controller emits it
            for i, d in enumerate(names):
                out[f"env_violations_{d}"] = float(np.count_nonzero(hit[:, i]))
    lo, hi = rec.arrays.get("env_lower"), rec.arrays.get("env_upper")
    if lo is None or hi is None:  # a controller without an envelope: does not apply
        out["env_outside_time"] = np.nan
    else:
        with np.errstate(invalid="ignore"):
            outside = (np.isfinite(lo) & (e < lo)) | (np.isfinite(hi) & (e > hi))
        out["env_outside_time"] = float(np.any(outside, axis=1).sum() * dt) if len(rec.t) else 0.0
    return out


def _force_metrics(rec: Record, names, dt: float) -> dict:
    """Per cable the max and mean tension, the fastest tension change, the effort (with and
    without gravity's share), the fallbacks and the steps the controller did not solve."""
    K = len(rec.t)
    out: dict[str, float] = {}
    F = rec.tension
    for j in range(F.shape[1]):
        out[f"tension_max_{j + 1}"] = float(np.nanmax(F[:, j])) if K else np.nan
        out[f"tension_mean_{j + 1}"] = _nanmean(F[:, j]) if K else np.nan
    rate = np.abs(np.diff(F, axis=0)) / dt if K > 1 else np.zeros((0, F.shape[1]))
    out["tension_rate_max"] = float(np.nanmax(rate)) if rate.size else np.nan
    w = rec.w_applied
    rig = rec.meta.get("rig", {})
    m = float(rig.get("mass", np.nan))
    out["effort"] = float(_nansum(w**2) * dt)
    out["effort_dyn"] = float(_nansum((w + m * gravity_vector(rig, len(names))) ** 2) * dt)
    fb = rec.arrays.get("sig_fallback")
    out["fallbacks"] = (
        float(np.count_nonzero(np.nan_to_num(np.asarray(fb, float)))) if fb is not None else 0.0
    )
    status = np.asarray(rec.arrays.get("ctrl_status", np.zeros(0, "<U2")))
    out["ctrl_not_ok"] = float(_count_not_ok(status))
    return out


def _solve_metrics(rec: Record) -> dict:
    """The controller step time's median, 95th percentile and max, s."""
    out: dict[str, float] = {}
    st = rec.step_time[np.isfinite(rec.step_time)]
    if st.size and st.min() == st.max():
        # A compiled law's steps share the kernel's time equally: every statistic is that
        # one value (what median and percentile give for equal values), without their sorts.
        out["solve_median"] = out["solve_p95"] = out["solve_max"] = float(st[0])
    else:
        out["solve_median"] = float(np.median(st)) if st.size else np.nan
        out["solve_p95"] = float(np.percentile(st, 95)) if st.size else np.nan
        out["solve_max"] = float(st.max()) if st.size else np.nan
    return out


def run_metrics(
    rec: Record, band: float = BAND, band_angle: float = BAND_ANGLE
) -> dict[str, float]:
    """The metrics of one run (see the module docstring for each name and unit).

    Parameters
    ----------
    rec : Record
        A run's record; a run that stopped early is measured over what it recorded.
    band : float, m
        The recovery band of a position DOF.
    band_angle : float, rad
        The recovery band of an angle DOF (which DOF are angles: the record's rig,
        :func:`study.core.bands.rotational`).
    """
    names = list(
        rec.meta.get("rig", {}).get("dof_names") or [f"q{i}" for i in range(rec.x.shape[1])]
    )
    dt = _dt(rec)
    K = len(rec.t)
    e = rec.error if K else np.zeros((0, len(names)))
    out = _error_metrics(rec, names, e, dt, band, band_angle)
    out.update(_envelope_metrics(rec, names, e, dt))
    out.update(_force_metrics(rec, names, dt))
    out.update(limit_excess_metrics(rec, names, dt))  # box_excess_*, tension_excess_*
    out.update(drive_metrics(rec, dt))
    out.update(chatter_metrics(rec, names, dt))  # chatter_<d>, ...: study/runs/chatter.py
    out.update(_solve_metrics(rec))
    out["t_end"] = float(rec.t[-1] + dt) if K else 0.0
    return out


#: The rated line of the torque index, % (the motor's rated torque).
RATED_INDEX = 100.0


def drive_metrics(rec: Record, dt: float) -> dict[str, float]:
    """Slack and torque-index metrics of a run with a drive; ``{}`` without one.

    See the second table of the module docstring. ``dt`` is the plant step, s.
    """
    A = rec.arrays
    out: dict[str, float] = {}
    slack = A.get("slack")
    if slack is not None:
        s = np.asarray(slack, bool).reshape(len(slack), -1)
        onsets = s & ~np.vstack((np.zeros((1, s.shape[1]), bool), s[:-1]))
        for j in range(s.shape[1]):
            out[f"slack_time_{j + 1}"] = float(s[:, j].sum() * dt)
            out[f"slack_count_{j + 1}"] = float(onsets[:, j].sum())
        out["slack_time"] = float(s.any(axis=1).sum() * dt)
        out["slack_count"] = float(onsets.sum())
    ti = A.get("torque_index")
    if ti is not None:
        a = np.abs(np.asarray(ti, float).reshape(len(ti), -1))
        finite = np.isfinite(a)
        for j in range(a.shape[1]):
            col = a[finite[:, j], j]
            out[f"torque_index_max_{j + 1}"] = float(col.max()) if col.size else np.nan
        out["torque_index_max"] = float(np.max(a[finite])) if finite.any() else np.nan
        with np.errstate(invalid="ignore"):
            at_rated = np.any(a >= RATED_INDEX, axis=1)
        out["torque_rated_time"] = float(at_rated.sum() * dt)
    return out


#: Metrics that are wall-clock timings (differ from run to run; excluded from determinism checks).
TIMING_METRICS = ("solve_median", "solve_p95", "solve_max")


# ---------------------------------------------------------------------------- demand check
@dataclass(frozen=True)
class DemandResult:
    """Where a reference's own feed-forward cannot be delivered.

    Attributes
    ----------
    t : (K,) array, s
        Plant time grid.
    w_ff : (K, n_dof) array, N
        ``m (xd'' - g)``, the generalised force exact tracking needs.
    box_low, box_high : (K, n_dof) bool
        ``w_ff`` below the box's lower / above its upper bound.
    tension_unreachable : (K,) bool
        ``w_ff`` (unboxed) not realisable within the tension bounds at the reference's pose.
    infeasible : (K,) bool
        Any of the above.
    intervals : list of dict
        ``{"start": s, "end": s, "reason": ...}``, reasons ``"box_upper:z"``,
        ``"box_lower:z"``, ``"tension"`` and ``"any"`` (the union).
    """

    t: np.ndarray
    w_ff: np.ndarray
    box_low: np.ndarray
    box_high: np.ndarray
    tension_unreachable: np.ndarray
    infeasible: np.ndarray
    intervals: list[dict] = field(default_factory=list)
    dt: float = 1e-3

    @property
    def infeasible_time(self) -> float:
        """Total time, s, where no controller can track the reference exactly."""
        return float(self.infeasible.sum() * self.dt)

    def to_json(self) -> dict:
        return {
            "infeasible_time": self.infeasible_time,
            "n_intervals": sum(1 for i in self.intervals if i["reason"] == "any"),
            "intervals": self.intervals,
        }


def demand_check(
    rig, limits, reference, duration: float, dt: float = 1e-3, tol: float = 1e-9
) -> DemandResult:
    """Check the reference's feed-forward ``m (xd'' - g)`` against the limits.

    Parameters
    ----------
    rig : plants.Rig
    limits : plants.Limits or None
    reference : plants.Reference
    duration, dt : float, s
        The run's plant grid ``t_k = k dt``, ``k < round(duration / dt)``.
    tol : float, N
        Slack on the box bounds (numerical noise is not a violation).
    """
    from plants import Actuator, Limits
    from plants.actuator import bounds_on_grid

    limits = limits or Limits()
    K = int(round(duration / dt))
    t = np.arange(K) * dt
    ref = reference.sample(t)
    if hasattr(rig, "inverse_dynamics"):  # a rigid platform: M a + C x' - G, as a wrench
        x = np.hstack((ref.p, ref.v))
        w_ff = np.array([rig.inverse_dynamics(x[k], ref.a[k]) for k in range(K)]).reshape(K, -1)
    else:
        w_ff = rig.mass * (ref.a - rig.g_vec[None, :])
    act = Actuator(rig, limits)
    tlo, thi, blo, bhi = bounds_on_grid(limits, rig, t)  # the per-time functions' arithmetic
    low = w_ff < blo - tol
    high = w_ff > bhi + tol
    # The reachability of the feed-forward at each step: a batched test settles the steps whose
    # exact tensions lie clearly inside the bounds; the rest (and every rig whose geometry the
    # batch does not know) go through the actuator's own distributor, one step at a time.
    todo = ~_surely_reachable(rig, act.distributor.preload, ref.p, w_ff, tlo, thi)
    unreach = np.zeros(K, bool)
    for k in np.flatnonzero(todo):
        W = rig.wrench_matrix(ref.p[k], check=False)
        unreach[k] = not act.distributor.distribute(W, w_ff[k], tlo[k], thi[k]).reachable
    infeasible = low.any(axis=1) | high.any(axis=1) | unreach
    out = []
    for i, d in enumerate(rig.dof_names):
        for mask, side in ((high[:, i], "box_upper"), (low[:, i], "box_lower")):
            out += [
                {"start": a, "end": b, "reason": f"{side}:{d}"} for a, b in intervals(mask, t, dt)
            ]
    out += [{"start": a, "end": b, "reason": "tension"} for a, b in intervals(unreach, t, dt)]
    out += [{"start": a, "end": b, "reason": "any"} for a, b in intervals(infeasible, t, dt)]
    return DemandResult(t, w_ff, low, high, unreach, infeasible, out, dt)


def _surely_reachable(
    rig, preload: np.ndarray, p: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """(K,) bool: steps where ``w`` (K, n_dof) N is realisable within ``[lo, hi]`` (K, m) N at
    the poses ``p`` (K, n_dof) m, decided without doubt by a batched solve.

    ``plants.tension.TensionDistributor.distribute`` first tries the exact tensions (``W^-1 w``,
    or for more cables than DOF the ones nearest the preload on ``W F = w``) and calls them
    reachable when they lie within the bounds up to ``INSIDE_TOL``; the same tensions are
    computed here for all steps at once. A step is "sure" only when they lie inside the bounds
    by a margin far above the rounding that may differ between the batched and the per-step
    arithmetic; every other step is left to the distributor itself (False here), so the
    result is the distributor's. Point-mass rigs only (``plants.rig.Rig``'s own geometry), with
    no more DOF than cables; for any other rig every step is left to the distributor.
    """
    from plants.rig import Rig
    from plants.tension import INSIDE_TOL

    K, n = w.shape
    m = rig.n_cables
    if type(rig).wrench_matrix is not Rig.wrench_matrix or n > m or K == 0:
        return np.zeros(K, bool)
    d = rig.anchors[None, :, :] - p[:, None, :]  # (K, m, n), as Rig.cable_vectors
    length = np.sqrt((d * d).sum(axis=2))
    with np.errstate(divide="ignore", invalid="ignore"):
        W = np.swapaxes(d / length[:, :, None], 1, 2)  # (K, n, m)
        try:
            if n == m == 1:  # a 1x1 solve is this one division (LAPACK's, per matrix)
                F = w / W[:, :, 0]
            elif n == m:
                F = np.linalg.solve(W, w[:, :, None])[:, :, 0]
            else:
                r = w - W @ preload
                G = W @ np.swapaxes(W, 1, 2)
                F = preload + (np.swapaxes(W, 1, 2) @ np.linalg.solve(G, r[:, :, None]))[:, :, 0]
        except np.linalg.LinAlgError:  # a singular W at some step: leave all to the distributor
            return np.zeros(K, bool)
        margin = 1e-9 * (1.0 + np.abs(F))
        inside = (F >= lo - INSIDE_TOL + margin) & (F <= hi + INSIDE_TOL - margin)
    return inside.all(axis=1) & np.isfinite(F).all(axis=1)
