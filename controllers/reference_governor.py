"""Scalar reference governor (Gilbert and Kolmanovsky; Garone, Di Cairano and Kolmanovsky 2017)
over the computed-torque PD on the point mass.

The nominal law is the PD of :mod:`controllers.pd` applied to a *governed* reference
``g = [p_g, v_g, a_g]`` (3 n; position m, velocity m/s, acceleration m/s^2) instead of the
desired sample ``r(t) = [p_d, v_d, a_d]``:

    w = m (a_g + kp (p_g - p) + kd (v_g - v) - g).

With ``w`` held over the control period ``h`` the point mass ``m p'' = w + m g`` is exactly
``x+ = A x + B w + c`` (``x = [p, v]``, :func:`controllers._qp.zoh_point_mass`), so for a
``g`` held constant the closed loop ``x+ = (A + B K_x) x + B K_g g + B w_0 + c`` is linear and
the command it predicts at the steps ``j = 0 .. N-1`` of the horizon is affine in the state and
in ``g``: ``w_j = M_x,j x_0 + M_g,j g + m_j``. Each control step the governor moves ``g`` toward
``r(t_k)``,

    g_k = g_{k-1} + kappa_k (r(t_k) - g_{k-1}),

with the largest ``kappa_k`` in ``[0, 1]`` for which the predicted commands ``w_j`` stay in the
box ``[box_lo(t_k + j h) + margin, box_hi(t_k + j h) - margin]`` (and, with a tension limit,
the tensions ``F_j = P w_j + f_0`` of the closed-form distribution at the *current* pose, held
over the horizon, in their bounds). Every predicted quantity is affine in ``kappa``, so each
row gives an interval of ``kappa`` and the answer is explicit: the least upper end of the
intervals. ``g_{-1} = [p(0), 0, 0]`` (hold where the platform starts). ``kappa = 1`` gives
``g = r(t_k)`` exactly, and the law is then the PD's, bit for bit.

Assumptions (where the guarantee holds): the plant is the controller's model (mass, gravity,
no effects) and holds ``w`` over the period (``hold: wrench``); the hover force ``-m g`` is
strictly inside the box (the steady state of every constant ``g``); the horizon is long enough
for the closed loop's transient to settle (the set of admissible ``(x, g)`` is then finitely
determined, so admissibility over the horizon implies it for ever and ``kappa = 0`` stays
admissible at the next step: recursive feasibility). The tension rows freeze ``W(p)`` and are
an approximation. When no ``kappa`` is admissible (the initial state, a limit below the
weight, model error) the step's status is ``infeasible`` and ``kappa`` minimises the largest
predicted violation (N) on a grid of 101 values. The rigid platform is not supported.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from ._params import per_dof
from ._qp import bounds_over, zoh_point_mass
from .base import Command, ControlContext, Controller, ControllerParams, Observation, Signal
from .pd import Gain
from .spatial import require_point_mass

__all__ = ["ReferenceGovernor", "ReferenceGovernorParams", "prediction_matrices", "max_kappa"]


class ReferenceGovernorParams(ControllerParams):
    """Parameters of :class:`ReferenceGovernor` (gains: one number or one per DOF)."""

    kp: Gain = Field(400.0, description="nominal PD position gain, 1/s^2")
    kd: Gain = Field(40.0, description="nominal PD velocity gain, 1/s")
    horizon: float = Field(1.0, gt=0, le=60, description="prediction horizon, s")
    margin: float = Field(0.0, ge=0, description="tightening of every bound, N")


def prediction_matrices(
    n: int, mass: float, g: np.ndarray, h: float, kp: np.ndarray, kd: np.ndarray, N: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The predicted commands ``w_j = Mx[j] x0 + Mg[j] gov + m0[j]``, ``j = 0 .. N-1``.

    Parameters
    ----------
    n : int
        DOF of the point mass.
    mass : float, kg
    g : (n,) array, m/s^2
    h : float, s
        Control period (the ZOH step).
    kp, kd : (n,) arrays, 1/s^2 and 1/s
    N : int
        Horizon, steps.

    Returns
    -------
    Mx : (N, n, 2n) array, N/m and N s/m
    Mg : (N, n, 3n) array, N/m, N s/m and kg
    m0 : (N, n) array, N
    """
    A, B, c = zoh_point_mass(n, mass, g, h)
    Kx = -mass * np.hstack((np.diag(kp), np.diag(kd)))
    Kg = mass * np.hstack((np.diag(kp), np.diag(kd), np.eye(n)))
    w0 = -mass * g
    Acl, Bg, s = A + B @ Kx, B @ Kg, B @ w0 + c
    Mx, Mg, m0 = np.empty((N, n, 2 * n)), np.empty((N, n, 3 * n)), np.empty((N, n))
    Phi, Gam, off = np.eye(2 * n), np.zeros((2 * n, 3 * n)), np.zeros(2 * n)
    for j in range(N):
        Mx[j], Mg[j], m0[j] = Kx @ Phi, Kx @ Gam + Kg, Kx @ off + w0
        Phi, Gam, off = Acl @ Phi, Acl @ Gam + Bg, Acl @ off + s
    return Mx, Mg, m0


def max_kappa(y0: np.ndarray, d: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[float, bool]:
    """The largest ``kappa`` in ``[0, 1]`` with ``lo <= y0 + kappa d <= hi`` row by row.

    Returns ``(kappa, True)``, or, when no ``kappa`` is admissible, ``(kappa, False)`` with the
    ``kappa`` of a 101-point grid that minimises the largest violation (the largest of them on
    a tie).
    """
    y0, d, lo, hi = (np.ravel(x) for x in (y0, d, lo, hi))
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(d > 0, (hi - y0) / d, np.where(d < 0, (lo - y0) / d, np.inf))
        low = np.where(d > 0, (lo - y0) / d, np.where(d < 0, (hi - y0) / d, -np.inf))
    still = d == 0  # rows kappa does not move: admissible or not whatever kappa is
    fixed_ok = bool(np.all((y0[still] >= lo[still]) & (y0[still] <= hi[still])))
    k_hi, k_lo = min(1.0, float(up.min(initial=np.inf))), max(0.0, float(low.max(initial=-np.inf)))
    if fixed_ok and k_lo <= k_hi:
        return k_hi, True
    # The largest violation is the upper envelope of the lines alpha + beta kappa (and 0).
    # No kappa does better than the largest of the lines' minima on [0, 1], so a line that
    # never rises above that bound cannot decide the answer: only the others are gridded.
    alpha = np.concatenate((y0 - hi, lo - y0))
    beta = np.concatenate((d, -d))
    floor = max(0.0, float(np.minimum(alpha, alpha + beta).max(initial=0.0)))
    keep = np.maximum(alpha, alpha + beta) > floor
    if not keep.any():
        return 1.0, False  # every kappa is as bad as any other
    grid = np.linspace(1.0, 0.0, 101)  # descending: argmin's first hit is the largest kappa
    worst = (alpha[keep][None, :] + grid[:, None] * beta[keep][None, :]).max(axis=1)
    return float(grid[int(np.argmin(np.maximum(worst, floor)))]), False


class ReferenceGovernor(Controller):
    """Scalar reference governor over the computed-torque PD (point mass): the command stays
    in the box (and tension bounds) on the nominal plant.

    Signals: ``kappa`` (the step's scalar), ``v_pos`` / ``v_vel`` / ``v_acc`` (the governed
    reference ``g``), ``infeasible`` (1 when no kappa was admissible).
    """

    name = "reference_governor"
    output = "wrench"
    Params = ReferenceGovernorParams
    signals = (
        Signal(
            "kappa",
            "scalar",
            "-",
            "governor step kappa in [0, 1] (1: the reference)",
            record="on_request",
        ),
        Signal("v_pos", "dof", "m", "governed reference position p_g", record="on_request"),
        Signal("v_vel", "dof", "m/s", "governed reference velocity v_g", record="on_request"),
        Signal("v_acc", "dof", "m/s^2", "governed reference acceleration a_g", record="on_request"),
        Signal(
            "infeasible",
            "scalar",
            "0/1",
            "no kappa kept the prediction admissible",
            record="on_request",
        ),
    )

    def reset(self, ctx: ControlContext) -> None:
        prm, rig = self.params, ctx.rig
        require_point_mass(
            rig, "reference_governor: its prediction is the point mass's linear closed loop"
        )
        n, h = rig.n_dof, ctx.period
        self._ctx, self._n, self._h = ctx, n, h
        self._mass, self._g = rig.mass, rig.g_vec
        self._kp, self._kd = per_dof(prm.kp, n, "kp"), per_dof(prm.kd, n, "kd")
        self._N = N = max(1, int(np.ceil(prm.horizon / h - 1e-9)))
        self._Mx, self._Mg, self._m0 = prediction_matrices(
            n, self._mass, self._g, h, self._kp, self._kd, N
        )
        self._times = h * np.arange(N)
        self._box_varies = ctx.limits.box is not None and ctx.limits.box.time_varying
        tl = ctx.limits.tension
        self._tension = tl is not None
        self._ten_varies = tl is not None and tl.time_varying
        self._box_cache: list = []
        self._ten_cache: list = []
        self._gov: np.ndarray | None = None

    def _rows(self, obs: Observation, y0: np.ndarray, d: np.ndarray) -> tuple:
        """The constraint rows ``lo <= y0 + kappa d <= hi`` of the horizon, flattened."""
        ctx, margin = self._ctx, self.params.margin
        times = obs.t + self._times
        blo, bhi = bounds_over(ctx.box_bounds, times, self._box_varies, self._box_cache)
        rows = [(y0, d, blo + margin, bhi - margin)]
        if self._tension:
            W = ctx.rig.wrench_matrix(obs.p)
            n, m = W.shape
            if n == m:
                P, f0 = np.linalg.inv(W), np.zeros(m)
            else:
                P = W.T @ np.linalg.inv(W @ W.T)
                f0 = (np.eye(m) - P @ W) @ np.full(m, ctx.rig.preload)
            flo, fhi = bounds_over(ctx.tension_bounds, times, self._ten_varies, self._ten_cache)
            rows.append((y0 @ P.T + f0, d @ P.T, flo + margin, fhi - margin))
        return tuple(np.concatenate([r[i].ravel() for r in rows]) for i in range(4))

    def step(self, obs: Observation) -> Command:
        n, ref = self._n, obs.ref
        r = np.concatenate((ref.p, ref.v, ref.a))
        if self._gov is None:
            self._gov = np.concatenate((obs.p, np.zeros(2 * n)))
        gov = self._gov
        x0 = np.concatenate((obs.p, obs.v))
        y0 = self._Mx @ x0 + self._Mg @ gov + self._m0  # (N, n): kappa = 0
        d = self._Mg @ (r - gov)  # (N, n): the change per unit kappa
        kappa, ok = max_kappa(*self._rows(obs, y0, d))
        # kappa = 1 is the reference itself (not gov + (r - gov), which rounds).
        self._gov = gov = r.copy() if kappa == 1.0 else gov + kappa * (r - gov)
        pg, vg, ag = gov[:n], gov[n : 2 * n], gov[2 * n :]
        w = self._mass * (ag + self._kp * (pg - obs.p) + self._kd * (vg - obs.v) - self._g)
        signals = {
            "kappa": kappa,
            "v_pos": pg,
            "v_vel": vg,
            "v_acc": ag,
            "infeasible": 0.0 if ok else 1.0,
        }
        return Command(w, "wrench", "ok" if ok else "infeasible", float("nan"), signals)
