"""Batched simulation: B scenarios of one rig structure and one controller as one set of arrays.

A parameter sweep of one rig and one controller is embarrassingly parallel along the sweep axis.
:func:`simulate_batch` integrates all its cases together: every state, command, bound and
recorded array carries a leading batch axis (``(B, n_dof)`` per step, stored time-major as
``(K, B, n_dof)``), so one numpy operation advances every case and the interpreter's per-step
cost is paid once per step instead of once per case and step.

Each case's :class:`~study.record.Record` equals what :func:`study.simulate` gives for that case
alone (to rounding, well inside 1e-9; checked in ``tests/test_batched.py``): the same arrays and
the same status semantics per case (a case that diverges or whose command is not finite stops
at that step while the others go on; ``envelope_violation`` as in the single run). The one
difference is ``solve_time``: the batched controller step is timed once and each active case is
given an equal share of it.

What is batched
---------------
* rigs with 1 or 2 DOF (the paper's rigs); mass, gravity, anchors, frame, ``tension_min`` and
  ``preload`` may differ per case, the numbers of DOF and cables may not;
* limits of any kind, constant or scheduled, different per case. The actuator's common path
  (the wrench realised exactly within the bounds, or held tensions re-clipped) is vectorised;
  the rare steps of a case that need a QP (redundant rig with a bound active, an unreachable
  wrench on a rig with more than one cable) call that case's own :class:`~plants.Actuator`,
  exactly as the single run does. The 1-cable nearest-wrench problem has a closed form, used
  vectorised;
* controllers with a batched form: :class:`~controllers.envelope.EnvelopeController`
  (:class:`~controllers.envelope_batched.BatchedEnvelope`). :func:`batchable` says why a set
  of cases cannot be batched; :func:`simulate_many` falls back to one-by-one then.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from controllers.envelope import EnvelopeController
from controllers.envelope_batched import SIGNALS, BatchedEnvelope
from plants import Actuator, Limits, Reference, Rig
from plants.actuator import at_limit, on_bound
from plants.limits import Schedule
from plants.tension import _DELTA, _TOL

from .record import CTRL_FIELDS, PLANT_FIELDS, Record
from .simulate import SimulationError, _control_ratio, _divergence, check_timing, simulate

__all__ = ["BatchCase", "simulate_batch", "simulate_many", "batchable", "BATCHED_FORMS"]

#: Controller class -> its batched form.
BATCHED_FORMS: dict[type, type] = {EnvelopeController: BatchedEnvelope}

#: Bytes of recorded arrays per chunk of cases (the batch keeps them all until the end).
CHUNK_BYTES = 768 * 2**20


@dataclass
class BatchCase:
    """One case of a batch: what :func:`study.simulate` takes besides the shared timing."""

    rig: Rig
    limits: Limits | None
    controller: object
    reference: Reference
    x0: np.ndarray | None = None
    noise: tuple[float, float] = (0.0, 0.0)
    seed: int = 0
    meta: Mapping | None = field(default=None)


def batchable(cases: Sequence[BatchCase]) -> str:
    """``""`` when the cases can run as one batch, else the reason they cannot."""
    if not cases:
        return "no cases"
    c0 = cases[0]
    ctrl_cls = type(c0.controller)
    if ctrl_cls not in BATCHED_FORMS:
        return f"controller {ctrl_cls.__name__} has no batched form"
    n, m = c0.rig.n_dof, c0.rig.n_cables
    if n not in (1, 2):
        return f"rigs with {n} DOF are not batched"
    for c in cases:
        if type(c.controller) is not ctrl_cls:
            return "cases use different controller classes"
        if (c.rig.n_dof, c.rig.n_cables) != (n, m):
            return "cases use rigs of different sizes"
        if c.controller.period != c0.controller.period:
            return "cases use different control periods"
    return ""


def simulate_many(
    cases: Sequence[BatchCase],
    duration: float,
    dt: float = 1e-3,
    *,
    period: float | None = None,
    hold: str = "tension",
    batch: bool = True,
) -> list[Record]:
    """Run every case: batched (in chunks) when :func:`batchable`, else one by one."""
    if not batch or batchable(cases):
        return [_single(c, duration, dt, period, hold) for c in cases]
    size = chunk_size(cases[0].rig, duration, dt, period or cases[0].controller.period or dt)
    out: list[Record] = []
    for i in range(0, len(cases), size):
        out += simulate_batch(cases[i : i + size], duration, dt, period=period, hold=hold)
    return out


def chunk_size(rig: Rig, duration: float, dt: float, period: float) -> int:
    """Cases per batch so that the recorded arrays stay within :data:`CHUNK_BYTES`."""
    K = int(round(duration / dt))
    J = K / max(1, round(period / dt))
    n, m = rig.n_dof, rig.n_cables
    per_case = 8 * (K * (12 * n + 3 * m + 2) + J * (len(SIGNALS) * n + 4))
    return int(max(1, min(4096, CHUNK_BYTES // max(per_case, 1))))


def _single(c: BatchCase, duration, dt, period, hold) -> Record:
    return simulate(
        c.rig,
        c.limits,
        c.controller,
        c.reference,
        duration,
        dt,
        period=period,
        hold=hold,
        x0=c.x0,
        noise=c.noise,
        seed=c.seed,
        meta=c.meta,
    )


# ---------------------------------------------------------------------------- bounds
def _schedule_grid(s: Schedule, t: np.ndarray) -> np.ndarray:
    """``s(t)`` for every time of ``t`` (K,): :meth:`plants.limits.Schedule.on_grid`."""
    return s.on_grid(t)


def _col(v, K: int, varies: bool):
    """A bound as (K, 1|c) when on the grid (a scalar schedule gives (K,)), else as is."""
    v = np.asarray(v, float)
    return v.reshape(K, -1) if varies and v.ndim >= 1 and v.shape[0] == K else v


class _Bounds:
    """Per-case tension and box bounds, constant ((B, .) arrays) or on the time grid."""

    def __init__(self, rigs, limits, t_grid):
        B = len(rigs)
        n, m = rigs[0].n_dof, rigs[0].n_cables
        self.has_box = np.array([lim.box is not None for lim in limits])
        self.any_box = bool(self.has_box.any())
        self.t_varies = any(lim.tension is not None and lim.tension.time_varying for lim in limits)
        self.b_varies = any(lim.box is not None and lim.box.time_varying for lim in limits)
        K, t_varies, b_varies = t_grid.size, self.t_varies, self.b_varies
        shape_t = (K, B, m) if self.t_varies else (B, m)
        shape_b = (K, B, n) if self.b_varies else (B, n)
        self.tlo, self.thi = np.empty(shape_t), np.empty(shape_t)
        self.blo, self.bhi = np.empty(shape_b), np.empty(shape_b)
        for b, (rig, lim) in enumerate(zip(rigs, limits, strict=True)):
            tmin = np.full(m, rig.tension_min)
            if lim.tension is None:
                lo, hi = tmin, np.inf
            elif self.t_varies:
                lo = np.maximum(_schedule_grid(lim.tension.lower, t_grid), tmin)
                hi = _schedule_grid(lim.tension.upper, t_grid)
            else:
                tl, hi = lim.tension.bounds(0.0)
                lo = np.maximum(tl, tmin)
            self.tlo[..., b, :], self.thi[..., b, :] = _col(lo, K, t_varies), _col(hi, K, t_varies)
            if lim.box is None:
                lo, hi = -np.inf, np.inf
            elif self.b_varies:
                lo = _schedule_grid(lim.box.lower, t_grid)
                hi = _schedule_grid(lim.box.upper, t_grid)
            else:
                lo, hi = lim.box.bounds(0.0)
            self.blo[..., b, :], self.bhi[..., b, :] = _col(lo, K, b_varies), _col(hi, K, b_varies)

    def tension(self, k):
        if self.t_varies:
            return self.tlo[k], self.thi[k]
        return self.tlo, self.thi

    def box(self, k):
        if self.b_varies:
            return self.blo[k], self.bhi[k]
        return self.blo, self.bhi

    def grid(self, which: str, b: int, kd: int) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = (self.tlo, self.thi) if which == "tension" else (self.blo, self.bhi)
        varies = self.t_varies if which == "tension" else self.b_varies
        if varies:
            return lo[:kd, b].copy(), hi[:kd, b].copy()
        # Read-only broadcast views: constant bounds need no K copies.
        return np.broadcast_to(lo[b], (kd, lo.shape[-1])), np.broadcast_to(
            hi[b], (kd, hi.shape[-1])
        )


def _changed(w, w_cmd):
    return np.abs(w - w_cmd) > 1e-6 * (1.0 + np.abs(w_cmd))


def _matvec(W, F):
    """``W @ F`` per case: (B, n, m) x (B, m) -> (B, n), summed over cables in order."""
    out = W[:, :, 0] * F[:, None, 0]
    for j in range(1, W.shape[2]):
        out = out + W[:, :, j] * F[:, None, j]
    return out


# ---------------------------------------------------------------------------- the batch
class _Plant:
    """Geometry, RK4 and actuator of B rigs of one size (the vectorised single-run code)."""

    def __init__(self, rigs: Sequence[Rig], limits: Sequence[Limits], t_grid, dt):
        self.n, self.m = rigs[0].n_dof, rigs[0].n_cables
        self.anchors = np.stack([r.anchors for r in rigs])  # (B, m, n)
        self.inv_m = np.array([1.0 / r.mass for r in rigs])[:, None]
        self.g = np.stack([r.g_vec for r in rigs])  # (B, n)
        self.flo = np.stack([r.frame_lower for r in rigs]) - 1e-9
        self.fhi = np.stack([r.frame_upper for r in rigs]) + 1e-9
        self.preload = np.stack([np.broadcast_to(r.preload, (self.m,)) for r in rigs]) * 1.0
        self.bounds = _Bounds(rigs, limits, t_grid)
        self.actuators = [Actuator(r, lim) for r, lim in zip(rigs, limits, strict=True)]
        self.t_grid, self.dt = t_grid, dt

    def geometry(self, p):
        d = self.anchors - p[:, None, :]
        length = np.sqrt((d * d).sum(axis=2))
        return d, length

    # -------------------------------------------------------------- actuator
    def from_wrench(self, k, W, w_cmd, active):
        blo, bhi = self.bounds.box(k)
        tlo, thi = self.bounds.tension(k)
        w = np.minimum(np.maximum(w_cmd, blo), bhi)
        n, m = self.n, self.m
        if n == m == 1:
            F = w / W[:, 0]
        elif n == m == 2:
            a, b, c, dd = W[:, 0, 0], W[:, 0, 1], W[:, 1, 0], W[:, 1, 1]
            det = a * dd - b * c
            F = np.stack((dd * w[:, 0] - b * w[:, 1], a * w[:, 1] - c * w[:, 0]), axis=1)
            F = F / det[:, None]
        else:
            r = w - _matvec(W, self.preload)
            G = np.einsum("bij,bkj->bik", W, W)
            det = G[:, 0, 0] * G[:, 1, 1] - G[:, 0, 1] * G[:, 1, 0]
            y = np.stack(
                (
                    G[:, 1, 1] * r[:, 0] - G[:, 0, 1] * r[:, 1],
                    G[:, 0, 0] * r[:, 1] - G[:, 1, 0] * r[:, 0],
                ),
                axis=1,
            )
            F = self.preload + _matvec(W.transpose(0, 2, 1), y / det[:, None])
        inside = ((F >= tlo - _TOL) & (F <= thi + _TOL)).all(axis=1)
        F = np.minimum(np.maximum(F, tlo), thi)
        wrench = _matvec(W, F)
        reachable = np.ones(len(F), bool)
        out = ~inside & active
        if out.any():
            if n == m == 1:
                # min (W F - w)^2 + delta (F - F_pre)^2 on lo <= F <= hi, in closed form:
                # what the single run's OSQP solve converges to (to its 1e-10 tolerances).
                Wo = W[out, 0]
                Fo = (Wo * w[out] + _DELTA * self.preload[out]) / (Wo * Wo + _DELTA)
                lo, hi = (tlo[out], thi[out])
                F[out] = np.minimum(np.maximum(Fo, lo), hi)
                wrench[out] = Wo * F[out]
                reachable[out] = np.abs(wrench[out] - w[out]).max(axis=1) <= 1e-6
            else:
                t = self.t_grid[k]
                for b in np.flatnonzero(out):
                    act = self.actuators[b].from_wrench(t, W[b], w_cmd[b])
                    F[b], wrench[b], reachable[b] = act.tension, act.w_applied, act.reachable
        flag = (self.bounds.has_box | ~reachable)[:, None]
        binding = flag & _changed(wrench, w_cmd)
        return F, wrench, reachable, binding

    def from_tension(self, k, W, f_cmd, active):
        tlo, thi = self.bounds.tension(k)
        F = np.minimum(np.maximum(f_cmd, tlo), thi)
        w = _matvec(W, F)
        clipped = (F != f_cmd).any(axis=1)
        binding = np.zeros(w.shape, bool)
        if clipped.any():
            binding = clipped[:, None] & _changed(w, _matvec(W, f_cmd))
        reachable = np.ones(len(F), bool)
        if self.bounds.any_box:
            lo, hi = self.bounds.box(k)
            leave = ((w < lo - 1e-9) | (w > hi + 1e-9)).any(axis=1) & active
            t = self.t_grid[k]
            for b in np.flatnonzero(leave):
                act = self.actuators[b].from_tension(t, W[b], f_cmd[b])
                F[b], w[b], reachable[b], binding[b] = (
                    act.tension,
                    act.w_applied,
                    act.reachable,
                    act.binding,
                )
        return F, w, reachable, binding

    # -------------------------------------------------------------- dynamics
    def rk4(self, x, F):
        dt = self.dt
        h = 0.5 * dt
        c = dt / 6.0
        fj = F * self.inv_m  # (B, m): the single run's float(F) * inv_m
        if self.n == 1:
            a = self.anchors[:, :, 0]
            g = self.g

            def acc(q):
                terms = np.where(a > q, fj, -fj)
                s = terms[:, :1]
                for j in range(1, terms.shape[1]):
                    s = s + terms[:, j : j + 1]
                return g + s

            p, v = x[:, :1], x[:, 1:]
            k1v = acc(p)
            k2p, k2v = v + h * k1v, acc(p + h * v)
            k3p, k3v = v + h * k2v, acc(p + h * k2p)
            k4p, k4v = v + dt * k3v, acc(p + dt * k3p)
            return np.concatenate(
                (p + c * (v + 2.0 * (k2p + k3p) + k4p), v + c * (k1v + 2.0 * (k2v + k3v) + k4v)),
                axis=1,
            )
        a0, a1 = self.anchors[:, :, 0], self.anchors[:, :, 1]
        g0, g1 = self.g[:, 0], self.g[:, 1]
        nz = F != 0.0

        def acc(qx, qz):
            ax, az = g0, g1
            for j in range(fj.shape[1]):
                dx, dz = a0[:, j] - qx, a1[:, j] - qz
                with np.errstate(divide="ignore", invalid="ignore"):
                    s = np.where(nz[:, j], fj[:, j] / np.sqrt(dx * dx + dz * dz), 0.0)
                ax = ax + s * dx
                az = az + s * dz
            return ax, az

        px, pz, vx, vz = x[:, 0], x[:, 1], x[:, 2], x[:, 3]
        k1x, k1z = acc(px, pz)
        k2px, k2pz = vx + h * k1x, vz + h * k1z
        k2x, k2z = acc(px + h * vx, pz + h * vz)
        k3px, k3pz = vx + h * k2x, vz + h * k2z
        k3x, k3z = acc(px + h * k2px, pz + h * k2pz)
        k4px, k4pz = vx + dt * k3x, vz + dt * k3z
        k4x, k4z = acc(px + dt * k3px, pz + dt * k3pz)
        return np.stack(
            (
                px + c * (vx + 2.0 * (k2px + k3px) + k4px),
                pz + c * (vz + 2.0 * (k2pz + k3pz) + k4pz),
                vx + c * (k1x + 2.0 * (k2x + k3x) + k4x),
                vz + c * (k1z + 2.0 * (k2z + k3z) + k4z),
            ),
            axis=1,
        )


def simulate_batch(
    cases: Sequence[BatchCase],
    duration: float,
    dt: float = 1e-3,
    *,
    period: float | None = None,
    hold: str = "tension",
) -> list[Record]:
    """Run B cases as one batch; one :class:`~study.record.Record` per case, in order.

    Parameters
    ----------
    cases : sequence of BatchCase
        Must pass :func:`batchable`.
    duration, dt, period, hold
        As :func:`study.simulate`, shared by every case.

    Returns
    -------
    list of Record
        Each equal to ``study.simulate`` of that case alone, except ``solve_time`` (a share of
        the batched controller step's wall time).

    Raises
    ------
    SimulationError
        Bad shared arguments, or a case that :func:`study.simulate` would refuse (named).
    """
    why = batchable(cases)
    if why:
        raise SimulationError(f"cannot batch these cases: {why}")
    check_timing(duration, dt, hold)
    B = len(cases)
    rigs = [c.rig for c in cases]
    limits = [c.limits or Limits() for c in cases]
    ctrls = [c.controller for c in cases]
    period = period or ctrls[0].period or dt
    ratio = _control_ratio(period, dt)
    n, m = rigs[0].n_dof, rigs[0].n_cables
    K = int(round(duration / dt))
    J = (K + ratio - 1) // ratio
    t_grid = np.arange(K) * dt

    refs, x = [], np.empty((B, 2 * n))
    for b, c in enumerate(cases):
        if c.reference.n_dof != n:
            raise SimulationError(
                f"case {b}: reference has {c.reference.n_dof} DOF, rig {c.rig.name!r} has {n}"
            )
        r = c.reference.sample(t_grid)
        refs.append(r)
        x0 = np.concatenate((r.p[0], np.zeros(n))) if c.x0 is None else c.x0
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (2 * n,):
            raise SimulationError(f"case {b}: x0 must have shape ({2 * n},), got {x0.shape}")
        c.rig.check_position(x0[:n])
        x[b] = x0
    ref_p = np.stack([r.p for r in refs], axis=1)  # (K, B, n)
    ref_v = np.stack([r.v for r in refs], axis=1)
    plant = _Plant(rigs, limits, t_grid, dt)
    try:
        ctrl = BATCHED_FORMS[type(ctrls[0])](
            [c.params for c in ctrls], n, 1.0 / plant.inv_m[:, 0], plant.g, period
        )
    except ValueError as exc:
        raise SimulationError(f"controller 'envelope' cannot run this scenario: {exc}") from exc

    # Records are batch-major (B, K, .): each case's arrays are then contiguous views, not
    # gathered copies (the profile showed a per-case gather from time-major (K, B, .) arrays
    # costing as much as the whole loop), but writing one strided column per step is slow too.
    # So each step writes a row of a small time-major block, and a full block is transposed
    # into the records at once (cache-sized, fast). np.empty is enough: every row a case keeps
    # is written, and the loop stops early only when every case has stopped.
    shapes = {
        "x": (n, float),
        "xdot": (n, float),
        "w_cmd": (n, float),
        "w_applied": (n, float),
        "tension": (m, float),
        "limit_active": (n, bool),
        "env_lower": (n, float),
        "env_upper": (n, float),
    }
    S = {k: np.empty((B, K, c), dt_) for k, (c, dt_) in shapes.items()}
    S["unreachable"] = np.zeros((B, K), bool)
    blk = _Block(S, B, K)
    solve_time = np.full(J, np.nan)
    violating = np.zeros((J, B), bool)  # time-major, transposed at the end
    sig = {s: np.empty((B, J, n)) for s in SIGNALS}
    sblk = _Block(sig, B, J)

    status = ["ok"] * B
    message = [""] * B
    k_done = np.full(B, K)
    active = np.ones(B, bool)
    noise = np.array([[float(s) for s in c.noise] for c in cases])  # (B, 2)
    noisy = (noise > 0).any(axis=1)
    rngs = [np.random.default_rng(c.seed) for c in cases]
    draws = _Draws(rngs, noisy, n, J)
    w_last = np.full((B, n), np.nan)
    w_cmd = f_hold = bind_hold = None
    env_lo = env_hi = np.full((B, n), np.nan)
    wrench_hold = hold == "wrench"
    recheck = plant.bounds.t_varies or plant.bounds.any_box

    for k in range(K):
        t = t_grid[k]
        p, v = x[:, :n], x[:, n:]
        d, length = plant.geometry(p)
        ok = (
            np.isfinite(x).all(axis=1)
            & (p >= plant.flo).all(axis=1)
            & (p <= plant.fhi).all(axis=1)
            & (length.min(axis=1) >= 1e-6)
        )
        bad = active & ~ok
        if bad.any():
            for b in np.flatnonzero(bad):
                status[b] = "diverged"
                message[b] = f"t={t:.6g} s: {_divergence(rigs[b], x[b])}"
            active, k_done = _stop(active, k_done, bad, k, x, d, length, plant)
            if not active.any():
                break
            p, v = x[:, :n], x[:, n:]
        W = (d / length[..., None]).transpose(0, 2, 1)  # (B, n, m)
        if k % ratio == 0:
            j = k // ratio
            p_obs, v_obs = p, v
            if draws.any:
                zp, zv = draws.take(j)
                p_obs = p + noise[:, :1] * zp
                v_obs = v + noise[:, 1:] * zv
            t0 = time.perf_counter()
            with np.errstate(all="ignore"):
                w_new, viol, s = ctrl.step(t, p_obs, v_obs, ref_p[k], ref_v[k], w_last)
            solve_time[j] = (time.perf_counter() - t0) / active.sum()
            finite = np.isfinite(w_new).all(axis=1)
            bad = active & ~finite
            if bad.any():
                for b in np.flatnonzero(bad):
                    status[b] = "controller_error"
                    message[b] = (
                        f"{type(ctrls[b]).__name__} at control step {j} (t={t:.6g} s): "
                        f"wrench command is not finite: {w_new[b].tolist()}"
                    )
                active, k_done = _stop(active, k_done, bad, k, x, d, length, plant)
                if not active.any():
                    break
                p, v = x[:, :n], x[:, n:]
                W = (d / length[..., None]).transpose(0, 2, 1)
            w_new = np.where(active[:, None], w_new, 0.0)
            violating[j] = viol
            i = j - sblk.k0
            for key, val in s.items():
                sblk.rows[key][i] = val
            if i + 1 == sblk.L:
                sblk.flush(j + 1)
            env_lo, env_hi = s["env_lower"], s["env_upper"]
            w_cmd = w_new
            F, w_app, reach, binding = plant.from_wrench(k, W, w_cmd, active)
            f_hold, bind_hold = F, binding
            if plant.bounds.any_box:  # as in study.simulate: a held command on the bound
                bind_hold = binding | on_bound(w_app, *plant.bounds.box(k))
        elif wrench_hold:
            F, w_app, reach, binding = plant.from_wrench(k, W, w_cmd, active)
        elif recheck:
            F, w_app, reach, b2 = plant.from_tension(k, W, f_hold, active)
            binding = bind_hold | b2
        else:
            F, w_app, reach, binding = f_hold, _matvec(W, f_hold), None, bind_hold
        i = k - blk.k0
        R = blk.rows
        R["x"][i], R["xdot"][i] = p, v
        R["w_cmd"][i], R["w_applied"][i], R["tension"][i] = w_cmd, w_app, F
        R["limit_active"][i] = binding
        R["env_lower"][i], R["env_upper"][i] = env_lo, env_hi
        if reach is not None and not reach.all():
            S["unreachable"][~reach, k] = True
        if i + 1 == blk.L:
            blk.flush(k + 1)
        w_last = w_app
        x = plant.rk4(x, F)
    blk.flush(k_done.max())
    sblk.flush(J)
    violating = np.ascontiguousarray(violating.T)

    records = []
    for b, c in enumerate(cases):
        records.append(
            _record(
                b,
                c,
                int(k_done[b]),
                ratio,
                status[b],
                message[b],
                S,
                sig,
                violating,
                solve_time,
                refs[b],
                t_grid,
                plant.bounds,
                dict(dt=dt, period=period, duration=duration, hold=hold),
                limits[b],
            )
        )
    return records


class _Block:
    """Time-major blocks of rows, transposed into the batch-major records when full."""

    L = 256

    def __init__(self, S, B, K):
        self.S, self.K, self.k0 = S, K, 0
        self.rows = {
            k: np.empty((self.L, B, *a.shape[2:]), a.dtype) for k, a in S.items() if a.ndim == 3
        }

    def flush(self, k_end):
        k_end = min(int(k_end), self.k0 + self.L)
        L = k_end - self.k0
        if L > 0:
            for key, buf in self.rows.items():
                self.S[key][:, self.k0 : k_end] = buf[:L].transpose(1, 0, 2)
        self.k0 = k_end


def _stop(active, k_done, bad, k, x, d, length, plant):
    """Stop the ``bad`` cases at step ``k``; park their state where the arithmetic stays finite."""
    active = active & ~bad
    k_done = np.where(bad, k, k_done)
    n = plant.n
    # A stopped case keeps being computed (its rows are cut later); put it mid-frame at rest
    # so that it raises no warnings and never reaches the per-case fallbacks.
    park = 0.5 * (plant.flo + plant.fhi)
    x[bad, :n], x[bad, n:] = park[bad], 0.0
    dd, ll = plant.geometry(x[:, :n])
    d[bad], length[bad] = dd[bad], ll[bad]
    return active, k_done


class _Draws:
    """Per case, the single run's noise draws (``standard_normal(n)`` for p, then for v, per
    control step), generated in blocks of control steps: a generator's stream does not depend
    on how the draws are grouped into calls."""

    BLOCK = 512

    def __init__(self, rngs, noisy, n, J):
        self.rngs, self.noisy, self.n, self.J = rngs, noisy, n, J
        self.any = bool(noisy.any())
        self.start = -1
        self.zp = self.zv = None

    def take(self, j):
        if not (self.start <= j < self.start + self.BLOCK) or self.start < 0:
            self.start = j
            L = min(self.BLOCK, self.J - j)
            B, n = len(self.rngs), self.n
            z = np.zeros((B, L, 2, n))
            for b in np.flatnonzero(self.noisy):
                z[b] = self.rngs[b].standard_normal(L * 2 * n).reshape(L, 2, n)
            self.zp, self.zv = z[:, :, 0], z[:, :, 1]
        i = j - self.start
        return self.zp[:, i], self.zv[:, i]


def _record(
    b,
    case,
    kd,
    ratio,
    status,
    message,
    S,
    sig,
    violating,
    solve_time,
    ref,
    t_grid,
    bounds,
    timing,
    limits,
) -> Record:
    jd = (kd + ratio - 1) // ratio
    A = {"t": t_grid[:kd].copy()}
    A["xd"], A["xd_dot"], A["xd_ddot"] = ref.p[:kd], ref.v[:kd], ref.a[:kd]
    for key, arr in S.items():
        A[key] = arr[b, :kd]
    A["tension_lower"], A["tension_upper"] = bounds.grid("tension", b, kd)
    A["box_lower"], A["box_upper"] = bounds.grid("box", b, kd)
    A["t_ctrl"] = t_grid[::ratio][:jd].copy()
    A["solve_time"] = solve_time[:jd].copy()
    A["solver_time"] = np.full(jd, np.nan)
    st = np.full(jd, "ok", dtype="<U24")
    st[violating[b, :jd]] = "violation"
    A["ctrl_status"] = st
    A = {k: A[k] for k in (*PLANT_FIELDS, *CTRL_FIELDS)}
    # The same "delivered force on a limit" flags as study.simulate adds after its loop.
    A["limit_active"] = A["limit_active"] | at_limit(
        case.rig,
        A["x"],
        A["w_applied"],
        A["box_lower"],
        A["box_upper"],
        A["tension"],
        A["tension_lower"],
        A["tension_upper"],
    )
    for key in SIGNALS:
        A[f"sig_{key}"] = sig[key][b, :jd]
    if status == "ok":
        n_viol = int(np.count_nonzero(violating[b, :jd]))
        if n_viol:
            status = "envelope_violation"
            message = f"the controller reported an envelope violation at {n_viol} control step(s)"
    ctrl = case.controller
    info = {
        "rig": case.rig.describe(),
        "limits": limits.describe(),
        "controller": {
            "name": ctrl.name or type(ctrl).__name__,
            "class": f"{type(ctrl).__module__}:{type(ctrl).__qualname__}",
            "params": ctrl.params.model_dump(mode="json"),
        },
        **timing,
        "noise": [float(s) for s in case.noise],
        "seed": case.seed,
    }
    info.update(case.meta or {})
    return Record(A, status, message, info)


# ---------------------------------------------------------------------------- runner side
def _group_key(scenario: dict) -> str | None:
    """The batch group of a resolved scenario dict, or None if it cannot be batched."""
    from controllers.registry import resolve

    from .config import Scenario

    try:
        scen = Scenario.model_validate(scenario)
        cls = resolve(scen.controller.name)
        if cls not in BATCHED_FORMS:
            return None
        rig = scen.rig.build()
    except Exception:  # the worker reports it, one by one
        return None
    if rig.n_dof not in (1, 2):
        return None
    key = {
        "controller": f"{cls.__module__}:{cls.__qualname__}",
        "size": [rig.n_dof, rig.n_cables],
        "timing": [scen.dt, scen.period, scen.duration, scen.hold],
        "ctrl_period": scen.controller.params.get("period"),
    }
    return json.dumps(key, sort_keys=True)


def plan_tasks(tasks: list[dict], jobs: int) -> list[dict]:
    """Group the runner's tasks into batch tasks where they can be batched.

    Runs that share controller class (with a batched form), rig size and timing (dt, period,
    duration, hold) form a group; a group is split into chunks of at most
    :func:`chunk_size` runs and at least ``jobs`` chunks when it is large enough, so every
    worker gets a share. A batch task is ``{"id": "batch:<first id>", "batch": [task, ...]}``.
    Other tasks are passed through unchanged.
    """
    groups: dict[str, list[dict]] = {}
    out: list[dict] = []
    for task in tasks:
        key = _group_key(task["scenario"])
        if key is None:
            out.append(task)
        else:
            groups.setdefault(key, []).append(task)
    for members in groups.values():
        if len(members) == 1:
            out.append(members[0])
            continue
        s = members[0]["scenario"]
        from .config import Scenario

        scen = Scenario.model_validate(s)
        rig = scen.rig.build()
        period = scen.period or scen.controller.params.get("period") or scen.dt
        size = chunk_size(rig, scen.duration, scen.dt, period)
        size = max(1, min(size, -(-len(members) // jobs)))
        for i in range(0, len(members), size):
            part = members[i : i + size]
            out.append({"id": f"batch:{part[0]['id']}", "batch": part})
    return out


def execute_task(task: dict) -> dict:
    """Worker entry: a batch task (see :func:`plan_tasks`) or one run (``execute_run``)."""
    from ._threads import single_threaded_blas
    from .runner import execute_run

    if "batch" not in task:
        return execute_run(task)
    single_threaded_blas()
    return {"id": task["id"], "batch": execute_batch(task["batch"])}


def execute_batch(tasks: list[dict]) -> list[dict]:
    """Run the tasks of one batch group together; one-by-one when the batch cannot run.

    Returns one result dict per task, as ``study.runner.execute_run`` gives; ``wall`` is the
    batch's wall time shared equally.
    """
    from .config import Scenario
    from .runner import execute_run

    t0 = time.perf_counter()
    try:
        cases, timing = [], None
        for task in tasks:
            scen = Scenario.model_validate(task["scenario"])
            rig, limits, controller, reference = scen.build()
            meta = {"scenario": scen.model_dump(mode="json")}
            meta.update({"run_id": task["id"], "study": task["study"], "label": task["label"]})
            t = (scen.duration, scen.dt, scen.period, scen.hold)
            if timing not in (None, t):
                raise SimulationError("runs of a batch differ in timing")
            timing = t
            x0 = None if scen.x0 is None else np.asarray(scen.x0, dtype=float)
            noise = (scen.noise.position_std, scen.noise.velocity_std)
            cases.append(BatchCase(rig, limits, controller, reference, x0, noise, scen.seed, meta))
        duration, dt, period, hold = timing
        recs = simulate_batch(cases, duration, dt, period=period, hold=hold)
    except Exception:  # anything: the one-by-one path reports it per run
        return [execute_run(task) for task in tasks]
    wall = (time.perf_counter() - t0) / len(tasks)
    return [
        {
            "id": task["id"],
            "record": rec,
            "status": rec.status,
            "message": rec.message,
            "wall": wall,
        }
        for task, rec in zip(tasks, recs, strict=True)
    ]


def expand_results(results, tasks: list[dict]):
    """Yield per-run results from the executor's results for :func:`plan_tasks`' tasks.

    A batch task's result is expanded into its runs; a batch task that crashed or failed as a
    whole gives that status to each of its runs (a rerun of the study retries them).
    """
    members = {t["id"]: t["batch"] for t in tasks if "batch" in t}
    try:
        for res in results:
            if "batch" in res:
                yield from res["batch"]
            elif res["id"] in members:
                for task in members[res["id"]]:
                    yield {**res, "id": task["id"], "record": None}
            else:
                yield res
    finally:
        close = getattr(results, "close", None)
        if close is not None:
            close()  # shut the executor down now, as the runner does for its own iterator
