"""Control-barrier-function QP over the computed-torque PD (Ames et al. 2017): a safety filter.

The nominal law is the computed-torque PD of :mod:`controllers.pd`,
``w_nom = m (a_d + kp (p_d - p) + kd (v_d - v) - g)``. Each control step a QP returns the
generalised force ``w`` closest to ``w_nom`` that keeps the input inside its limits and an
error band ``|e_i| <= b_i`` (``e = p - p_d``, m) forward invariant, through the barrier

    h_i = b_i^2 - e_i^2        (m^2; the QP uses h~_i = h_i / b_i^2, the same zero set)

of relative degree two (``w`` appears in ``h''``), handled as an exponential CBF (Nguyen and
Sreenath 2016), i.e. a high-order CBF with linear class-K functions (Xiao and Belta 2019):
``psi_1 = h~' + alpha_1 h~``, ``psi_2 = psi_1' + alpha_2 psi_1 >= 0``, which on the point
mass ``m p'' = w + m g`` is the row ``a_i w_i <= c_i`` (:func:`barrier_row`). Divided by its
authority ``s_i = max(|a_i|, 0.02 / (m b_i))`` the row is a bound on the force, relaxed by the
slack ``sigma_i >= 0`` (N). The QP (``decision: wrench``) is

    min_{w, sigma}  ||w - w_nom||^2 + rho ||sigma||^2
    s.t.            box_lo(t) <= w <= box_hi(t),  (a_i / s_i) w_i - sigma_i <= c_i / s_i,
                    sigma >= 0,

and with ``decision: tension`` the tensions are the decision variables, ``w = W(p) F``:

    min_{w, F, sigma}  ||w - w_nom||^2 + eps ||F - F_nom||^2 + rho ||sigma||^2
    s.t.  W(p) F - w = 0,  F_lo(t) <= F <= F_hi(t),  box_lo(t) <= w <= box_hi(t),  barrier,

with ``F_nom`` the closed-form distribution of ``w_nom`` nearest the preload (the small ``eps``
picks one tension set on a redundant rig). When ``w_nom`` (``F_nom``) already meets every
constraint with ``sigma = 0`` it is the QP's minimiser (cost 0) and is returned as it is,
without a solve: with the band inactive and no limits the controller *is* the PD, bit for bit.
A QP the solver does not solve is recorded (``Command.status`` the solver's word, signal
``fallback`` = 1) and the nominal command clipped into its bounds is applied.

Forward invariance of ``{h >= 0}`` holds in continuous time for ``sigma = 0`` when
``h(0) >= 0`` and ``psi_1(0) >= 0``; sampled at the control period it holds to O(period). The
equations and the choices behind them: docs/model-and-controller.md, "Constraint-enforcing
baselines".
The rigid platform is not supported (refused at reset).
"""

from __future__ import annotations

import time
from typing import Annotated, Any, Literal

import numpy as np
import osqp
import scipy.sparse as sp
from pydantic import Field, model_validator

from ._params import per_dof
from ._qp import (
    _CLARABEL_LIMITS,
    OSQP_ACCURATE,
    QPResult,
    osqp_result,
    solve_qpsolvers,
)
from .base import Command, ControlContext, Controller, ControllerParams, Observation, Signal
from .pd import Gain
from .spatial import require_point_mass

__all__ = ["CBFQP", "CBFQPParams", "barrier_row"]

Positive = Annotated[float, Field(gt=0)]
#: One band for every DOF, one per DOF, ``None`` (no barrier on that DOF or on any).
Band = Positive | None | list[Positive | None]


class CBFQPParams(ControllerParams):
    """Parameters of :class:`CBFQP` (gains, band: one number for every DOF or one per DOF)."""

    kp: Gain = Field(400.0, description="nominal PD position gain, 1/s^2")
    kd: Gain = Field(40.0, description="nominal PD velocity gain, 1/s")
    band: Band = Field(0.05, description="error band b_i (|e_i| <= b_i), m; null: no barrier")
    alpha1: float = Field(10.0, gt=0, description="first class-K gain of the HOCBF, 1/s")
    alpha2: float = Field(10.0, gt=0, description="second class-K gain of the HOCBF, 1/s")
    rho: float = Field(1e4, gt=0, description="weight on the barrier's slack (in N), -")
    eps: float = Field(1e-6, gt=0, description="tension regularisation weight (tension QP), -")
    decision: Literal["auto", "wrench", "tension"] = Field(
        "auto",
        description="decision variable: the generalised force, the tensions (w = W(p) F), or "
        "auto: tensions when the scenario sets a tension limit, else the generalised force",
    )
    solver: str = Field(
        "clarabel",
        description="clarabel (own API, built on each step's data: the default), osqp (own "
        "API, set up once, updated in place), or any other qpsolvers solver name",
    )
    solver_options: dict[str, Any] = Field(
        default_factory=dict, description="passed to the solver as they are"
    )

    @model_validator(mode="after")
    def _solver_known(self):
        from ._qp import check_qp_solver  # a solver or options that cannot work: at load

        check_qp_solver(self.solver, self.solver_options, own=("osqp",))
        return self


def barrier_row(
    e: np.ndarray,
    de: np.ndarray,
    a_d: np.ndarray,
    g: np.ndarray,
    mass: float,
    band: np.ndarray,
    alpha1: float,
    alpha2: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The HOCBF constraint ``a_i w_i <= c_i`` on the generalised force, per DOF.

    Parameters
    ----------
    e, de : (n,) arrays, m and m/s
        Error ``p - p_d`` and its rate.
    a_d : (n,) array, m/s^2
        Reference acceleration.
    g : (n,) array, m/s^2
        Gravity vector of the model.
    mass : float, kg
    band : (n,) array, m
        ``b_i`` (``inf`` for a DOF without a barrier: ``a_i = 0``, ``c_i = inf``).
    alpha1, alpha2 : float, 1/s

    Returns
    -------
    a : (n,) array, 1/(N s^2)
    c : (n,) array, 1/s^2
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        inv_b2 = np.where(np.isfinite(band), 1.0 / band**2, 0.0)
    a = 2.0 * e * inv_b2 / mass
    c = (
        -2.0 * (de * de + e * (g - a_d)) * inv_b2
        - 2.0 * (alpha1 + alpha2) * e * de * inv_b2
        + alpha1 * alpha2 * (1.0 - e * e * inv_b2)
    )
    return a, np.where(np.isfinite(band), c, np.inf)


class CBFQP(Controller):
    """CBF-QP safety filter over the computed-torque PD: input limits and an error band.

    Signals: ``h`` (m^2, ``b^2 - e^2`` per DOF, NaN without a band), ``slack`` (N, what the
    command relaxes the barrier's row by), ``w_nom`` (N, the PD's command), ``fallback`` (1
    when the QP was not solved and the clipped nominal command was applied), ``solved`` (1
    when a QP was solved, 0 when the nominal command met every constraint as it was).
    """

    name = "cbf_qp"
    output = "wrench"
    Params = CBFQPParams
    signals = (
        Signal(
            "h",
            "dof",
            "m^2",
            "barrier b^2 - e^2 (NaN on a DOF without a band)",
            record="on_request",
        ),
        Signal(
            "slack",
            "dof",
            "N",
            "relaxation of the barrier row (a bound on w_i) by the command",
            record="on_request",
        ),
        Signal("w_nom", "dof", "N", "the nominal PD's generalised force", record="on_request"),
        Signal("fallback", "scalar", "0/1", "QP not solved: clipped nominal command applied"),
        Signal(
            "solved",
            "scalar",
            "0/1",
            "a QP was solved (0: nominal command feasible)",
            record="on_request",
        ),
    )

    # ------------------------------------------------------------------ set-up (once)
    def reset(self, ctx: ControlContext) -> None:
        prm, rig = self.params, ctx.rig
        require_point_mass(rig, "cbf_qp: its barrier is written for the point mass m p'' = w + m g")
        n, m = rig.n_dof, rig.n_cables
        self._ctx, self._n, self._m = ctx, n, m
        self._mass, self._g = rig.mass, rig.g_vec
        self._kp = per_dof(prm.kp, n, "kp")
        self._kd = per_dof(prm.kd, n, "kd")
        band = prm.band if isinstance(prm.band, list) else [prm.band]
        self._band = per_dof([np.inf if b is None else b for b in band], n, "band")
        # Floor of the barrier row's authority |a_i| (1/(N s^2)): that at |e_i| = b_i / 100.
        self._a_floor = np.where(np.isfinite(self._band), 0.02 / (self._mass * self._band), 1.0)
        tension = prm.decision == "tension" or (
            prm.decision == "auto" and ctx.limits.tension is not None
        )
        self._tension = tension
        self._nf = m if tension else 0
        self._setup_qp()

    def _setup_qp(self) -> None:
        """The QP's fixed Hessian, the constant part of its (dense) constraint matrix, and the
        CSC pattern OSQP is set up with."""
        import clarabel  # here, not per step: an import statement costs a lookup each call

        self._clarabel_mod = clarabel
        n, nf, prm = self._n, self._nf, self.params
        nz = 2 * n + nf  # z = [w, F, delta]
        self._P = sp.diags(np.concatenate((np.ones(n), np.full(nf, prm.eps), np.full(n, prm.rho))))
        self._P = sp.csc_matrix(self._P)
        self._P_triu = sp.triu(self._P, format="csc")
        r0 = n + nf if nf else 0  # rows: [W F - w = 0, tension bounds], box, barrier, delta
        A = np.zeros((r0 + 3 * n, nz))
        idx = np.arange(n)
        if nf:
            A[idx, idx] = -1.0
            A[n + np.arange(nf), n + np.arange(nf)] = 1.0
        A[r0 + idx, idx] = 1.0  # box on w
        A[r0 + n + idx, n + nf + idx] = -1.0  # barrier: a_i w_i - delta_i
        A[r0 + 2 * n + idx, n + nf + idx] = 1.0  # delta >= 0
        self._A0, self._r0 = A, r0
        # OSQP's fixed pattern: the constant entries, W's block and the barrier's diagonal.
        mask = A != 0
        if nf:
            mask[:n, n : n + nf] = True
        mask[r0 + n + idx, idx] = True
        pattern = sp.csc_matrix(mask.astype(float))
        pattern.sort_indices()
        cols = np.repeat(np.arange(nz), np.diff(pattern.indptr))
        self._csc = (pattern.indices, pattern.indptr, pattern.indices.copy(), cols)
        self._rows, self._nz = A.shape[0], nz
        self._osqp_ready = False

    def _matrix(self, W: np.ndarray | None, a: np.ndarray) -> np.ndarray:
        """This step's constraint matrix (dense, rows x nz)."""
        n, r0 = self._n, self._r0
        A = self._A0.copy()
        if W is not None:
            A[:n, n : n + self._nf] = W
        A[r0 + n + np.arange(n), np.arange(n)] = a
        return A

    # ------------------------------------------------------------------ per step
    def qp(self, obs: Observation) -> dict:
        """This step's QP in OSQP form ``min 1/2 z'Pz + q'z, l <= A z <= u``, ``z = [w, F,
        delta]`` (``F`` only with tension decisions), with the nominal command and the
        barrier row; for the tests and :meth:`step`."""
        ctx, n, nf = self._ctx, self._n, self._nf
        ref = obs.ref
        w_nom = self._mass * (
            ref.a + self._kp * (ref.p - obs.p) + self._kd * (ref.v - obs.v) - self._g
        )
        e, de = obs.p - ref.p, obs.v - ref.v
        a, c = barrier_row(e, de, ref.a, self._g, self._mass, self._band, *self._alphas)
        # The row divided by its authority on w (floored): a force bound, relaxed in N.
        scale = np.maximum(np.abs(a), self._a_floor)
        a_s, c_s = a / scale, c / scale
        self._a_s = a_s
        blo, bhi = ctx.box_bounds(obs.t)
        W = F_nom = None
        q = np.zeros(self._nz)
        q[:n] = -w_nom
        lo_parts, hi_parts = [], []
        if nf:
            W = ctx.rig.wrench_matrix(obs.p)
            F_nom = _closed_form(W, w_nom, ctx.rig.preload)
            flo, fhi = ctx.tension_bounds(obs.t)
            q[n : n + nf] = -self.params.eps * F_nom
            lo_parts += [np.zeros(n), flo]
            hi_parts += [np.zeros(n), fhi]
        lo_parts += [blo, np.full(n, -np.inf), np.zeros(n)]
        hi_parts += [bhi, c_s, np.full(n, np.inf)]
        return dict(
            q=q,
            l=np.concatenate(lo_parts),
            u=np.concatenate(hi_parts),
            A=self._matrix(W, a_s),
            w_nom=w_nom,
            F_nom=F_nom,
            W=W,
            a=a,
            c=c,
            scale=scale,
            e=e,
        )

    @property
    def _alphas(self) -> tuple[float, float]:
        return self.params.alpha1, self.params.alpha2

    def _nominal_feasible(self, qp: dict) -> bool:
        """``w_nom`` (and ``F_nom``) meet every row with ``delta = 0``: the QP's minimiser."""
        n, nf = self._n, self._nf
        z = np.concatenate((qp["w_nom"], qp["F_nom"] if nf else [], np.zeros(n)))
        Az = qp["A"] @ z
        if nf:
            Az[:n] = 0.0  # W F_nom = w_nom holds by construction (to round-off)
        return bool(np.all(Az >= qp["l"]) and np.all(Az <= qp["u"]))

    def _solve(self, qp: dict) -> QPResult:
        prm = self.params
        l, u, q, A = qp["l"], qp["u"], qp["q"], qp["A"]
        if prm.solver == "clarabel":
            return self._clarabel(q, A, l, u)
        if prm.solver == "osqp":
            indices, indptr, rows, cols = self._csc
            Ax = A[rows, cols]  # the pattern's values in CSC order
            if not self._osqp_ready:
                self._osqp = osqp.OSQP()
                Asp = sp.csc_matrix((Ax, indices, indptr), shape=A.shape)
                settings = {**OSQP_ACCURATE, **prm.solver_options}
                self._osqp.setup(self._P_triu, q, Asp, l, u, **settings)
                self._osqp_ready = True
            else:
                self._osqp.update(q=q, l=l, u=u, Ax=Ax)
            t0 = time.perf_counter()
            res = osqp_result(self._osqp.solve(raise_error=False))
            res.solve_time = time.perf_counter() - t0
            return res
        return solve_qpsolvers(self._P, q, A, l, u, prm.solver, **prm.solver_options)

    def _clarabel(self, q: np.ndarray, A: np.ndarray, l: np.ndarray, u: np.ndarray) -> QPResult:
        """Clarabel built afresh on this step's data (``A z + s = b``, ``s`` in the zero cone
        for ``l == u`` rows, else in the nonnegative cone for each finite bound).

        Not :class:`controllers._qp.ClarabelQP`'s set-up-once-and-update: Clarabel keeps the
        equilibration of the data it was built with, and updated from its set-up data (zero
        ``b``) to this QP's it reported a feasible QP (e.g. a box below the weight)
        ``PrimalInfeasible``; built on the data itself it solves it. On a QP this small the
        build costs less than the conversions of :func:`~controllers._qp.solve_qpsolvers`.
        """
        clarabel = self._clarabel_mod
        eq = l == u
        up, lo = np.isfinite(u) & ~eq, np.isfinite(l) & ~eq
        G = sp.csc_matrix(np.vstack((A[eq], A[up], -A[lo])))
        b = np.concatenate((u[eq], u[up], -l[lo]))
        cones = [clarabel.ZeroConeT(int(eq.sum()))] if eq.any() else []
        cones.append(clarabel.NonnegativeConeT(int(up.sum() + lo.sum())))
        st = clarabel.DefaultSettings()
        st.verbose = False
        for key, val in self.params.solver_options.items():
            setattr(st, key, val)  # names checked at load (check_qp_solver)
        t0 = time.perf_counter()
        sol = clarabel.DefaultSolver(self._P_triu, q, G, b, cones, st).solve()
        wall = time.perf_counter() - t0
        word = str(sol.status)
        ok = word == "Solved"
        x = np.asarray(sol.x)
        status = "ok" if ok else _CLARABEL_LIMITS.get(word, word)
        return QPResult(x, None, status, ok, int(sol.iterations), wall, sol.obj_val)

    def step(self, obs: Observation) -> Command:
        n, nf = self._n, self._nf
        qp = self.qp(obs)
        h = np.where(np.isfinite(self._band), self._band**2 - qp["e"] ** 2, np.nan)
        status, solver_time, fallback, solved = "ok", float("nan"), 0.0, 0.0
        l, u = qp["l"], qp["u"]
        box = slice(n + nf if nf else 0, 2 * n + nf if nf else n)  # the box rows
        if self._nominal_feasible(qp):
            w, F = qp["w_nom"], qp["F_nom"]
        else:
            res = self._solve(qp)
            solved, solver_time = 1.0, res.solve_time
            if res.ok and np.all(np.isfinite(res.x)):
                w, F = res.x[:n], res.x[n : n + nf]
            else:
                # The nominal command clipped into its bounds: bounded, and what the actuator
                # would make of the nominal command anyway.
                status, fallback = res.status, 1.0
                w, F = np.clip(qp["w_nom"], l[box], u[box]), qp["F_nom"]
        if nf:
            # The solver meets the bounds to its tolerance; the command meets them exactly.
            F = np.clip(F, l[n : n + nf], u[n : n + nf])
            w = qp["W"] @ F
        else:
            w = np.clip(w, l[box], u[box])
        # The slack is what the applied command relaxes the barrier's row by (N), not the
        # solver's variable (an interior point leaves it slightly positive on an idle row).
        row = self._a_s * w - u[box.stop : box.stop + n]
        signals = {
            "h": h,
            "slack": np.where(np.isfinite(row), np.maximum(row, 0.0), 0.0),
            "w_nom": qp["w_nom"],
            "fallback": fallback,
            "solved": solved,
        }
        if nf:
            return Command(F, "tension", status, solver_time, signals)
        return Command(w, "wrench", status, solver_time, signals)


def _closed_form(W: np.ndarray, w: np.ndarray, preload: float) -> np.ndarray:
    """Tensions realising ``w`` at ``W``, nearest the preload, bounds ignored:
    ``F = F_pre + W' (W W')^-1 (w - W F_pre)`` (``W^-1 w`` for a square ``W``)."""
    n, m = W.shape
    if n == m:
        return np.linalg.solve(W, w)
    pre = np.full(m, preload)
    return pre + W.T @ np.linalg.solve(W @ W.T, w - W @ pre)
