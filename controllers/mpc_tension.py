"""Tension-space MPC: the cable tensions are the decision variables (the real CDR problem).

The model is the rig's own ``m p'' = W(p) F + m g`` (:mod:`plants.symbolic`), discretised with
RK4 over the control period with the tensions held, as the winch holds them (so with the
plant's ``hold: tension`` and ``rk4_steps = period / dt`` the model is the plant's integrator).
``W(p)`` depends on the pose, so the MPC linearises the step along a trajectory (LTV)
``x_{k+1} ~ A_k x_k + B_k F_k + c_k`` - the previous plan shifted by one step
(``linearize: predicted``, the default) or the reference with its feed-forward tensions
(``reference``) - and solves

    min  1/2 sum_{k=1..N} (x_k - r_k)' Q_k (x_k - r_k) + 1/2 sum_{k=0..N-1} (F_k - F_ref,k)' R (...)
    s.t. x_0 = x(t),  x_{k+1} = A_k x_k + B_k F_k + c_k,
         F_lo(t_k) <= F_k <= F_hi(t_k)                        (motor limits, time-varying allowed)
         box_lo(t_k) <= W(p_k) F_k <= box_hi(t_k)  (linearised; only when a box limit is set)

``F_ref`` is the tension distribution (closed form, nearest the preload) of the wrench
reference (feed-forward, hover or zero). ``iterations > 1`` re-linearises about the new plan and
solves again (sequential QP; 1 is the real-time-iteration scheme).

**Conditioning.** Written in N, m and m/s the QP is badly scaled (``Q = 1e4`` on positions
against ``R = 1e-2`` on tensions, ``B ~ h^2 / 2m = 1.7e-5``), and its objective is a large
constant minus a small tracking cost, so a relative duality gap means nothing: OSQP needed
~1500 iterations a step (some hit 20000) and an interior-point solver at its default tolerance
was 0.02 N off, the two-cable rig's whole headroom. The QP is therefore solved for the
*deviation from the targets*, ``z = z_r + D z~`` (``z_r`` = measured state, reference states,
reference tensions), with ``D`` the rig's natural scales (tension ``s_F``, acceleration
``s_F / m``, velocity and position over one step ``h``), each row divided by the scale of its
quantity and the cost by ``R``'s scale (:meth:`TensionMPC._setup_scaling`). The scaled QP has
no linear term, its objective is the tracking cost itself, and it is the same QP whatever the
units; :meth:`TensionMPC.last_qp` returns the unscaled one, which the tests solve with an
independent exact solver.

**Solvers.** ``clarabel`` (the default, chosen by measurement: docs/benchmarks.md): interior
point, set up once (fixed sparsity pattern, the symbolic factorisation kept) and updated in
place each step (``update(A=, b=)``); ~8-15 iterations whatever the previous step did, so no
warm start is needed (an interior-point method cannot use one). ``osqp``: set up once, updated
in place (``update(Ax=, l=, u=)``) and warm-started from the shifted previous primal and dual
solution; on the scaled QP ~300 iterations and accurate, but slower. Any other name goes
through ``qpsolvers`` (matrices converted every call: for cross-checks). A step whose solver
stops at its iteration limit is reported (status ``max_iter``, signal ``iter_limit`` = 1) and
applies the shifted previous plan (``fallback`` = 1).
"""

from __future__ import annotations

import time
from typing import Literal

import casadi as ca
import numpy as np
import osqp
import scipy.linalg as sla
import scipy.sparse as sp
from pydantic import Field, model_validator

from ._params import per_dof
from ._qp import (
    OSQP_ACCURATE,
    BlockPattern,
    ClarabelQP,
    MPCParams,
    PlanMemory,
    PresetMixin,
    ReferenceTable,
    bounds_over,
    distribute,
    horizon_reference,
    osqp_result,
    solve_qpsolvers,
    wrench_reference,
)
from .base import Command, ControlContext, Controller, Observation, Signal
from .spatial import symbolic_model

__all__ = [
    "TensionMPC",
    "TensionMPCParams",
    "TensionCostParams",
    "stage_weights",
    "tension_reference",
]


class TensionCostParams(MPCParams):
    """Cost and model settings shared by the tension-space and the nonlinear MPC.

    Here ``r`` weighs each cable's tension deviation (1/N^2 per cable).
    """

    r: float | list[float] = Field(1e-2, description="weight on F - F_ref, 1/N^2 per cable")
    terminal: Literal["dare", "stage", "none"] = Field(
        "dare",
        description="terminal weight: DARE of the model linearised at hover at the "
        "reference's start, the stage Q, or none",
    )
    rk4_steps: int = Field(1, ge=1, le=100, description="RK4 sub-steps per model step")


class TensionMPCParams(TensionCostParams):
    """Parameters of :class:`TensionMPC`."""

    linearize: Literal["predicted", "reference"] = "predicted"
    iterations: int = Field(1, ge=1, le=20, description="linearise-and-solve rounds per step")
    solver: str = Field(
        "clarabel",
        description="clarabel (own API, the default: interior point, exact to its tolerance "
        "in ~10 iterations), osqp (own API, warm-started), or any other qpsolvers solver name",
    )

    @model_validator(mode="after")
    def _solver_known(self):
        from ._qp import check_qp_solver  # a solver or options that cannot work: at load

        check_qp_solver(self.solver, self.solver_options, own=("osqp",))
        return self


#: OSQP on the scaled QP. Tighter than the linear MPC's: the redundant rig's internal force is
#: weighted only by R, so a first-order method converges slowly along it (see the module
#: docstring); ``max_iter`` bounds the worst step, which is then reported, never hidden.
_OSQP_TENSION = dict(eps_abs=1e-8, eps_rel=1e-8, max_iter=20000)

#: Clarabel on the scaled QP: its default tolerances (gap and feasibility 1e-8, relative to the
#: scaled problem's O(1) data) put the first tension within ~1e-4 N (p95 ~1e-7 N) of an exact
#: active-set solution. Iterative refinement of the KKT solves is off: the scaled KKT system is
#: well conditioned, and on the study's TMPC cases refinement changed no trajectory by more
#: than 2e-6 mm while costing a quarter of the solve time (measured, docs/benchmarks.md).
_CLARABEL_TENSION: dict = dict(max_iter=100, iterative_refinement_enable=False)


def stage_weights(prm: TensionCostParams, ctx: ControlContext, lin) -> tuple:
    """``Q`` (2n, 2n), ``R`` (m, m) and the terminal ``Q_N`` for a tension-space MPC."""
    rig = ctx.rig
    n, m = rig.n_dof, rig.n_cables
    Q = np.diag(np.concatenate((per_dof(prm.q_pos, n, "q_pos"), per_dof(prm.q_vel, n, "q_vel"))))
    R = np.diag(per_dof(prm.r, m, "r", of="cables"))
    if np.any(np.diag(Q) < 0) or np.any(np.diag(R) <= 0):
        raise ValueError("MPC weights: need Q >= 0 and R > 0")
    if prm.terminal == "dare":
        p = ctx.reference.sample(0.0).p
        F = distribute(rig, p[None], rig.hover_wrench[None])[0]
        _, A, B, *_ = (np.asarray(o) for o in lin(np.concatenate((p, np.zeros(n))), F))
        QN = sla.solve_discrete_are(A, B, Q, R)
        QN = 0.5 * (QN + QN.T)
    else:
        QN = Q if prm.terminal == "stage" else np.zeros_like(Q)
    return Q, R, QN


def tension_reference(
    prm: MPCParams,
    ctx: ControlContext,
    obs: Observation,
    times: np.ndarray,
    table: ReferenceTable | None = None,
    cache: dict | None = None,
):
    """The state targets and the input reference over the horizon.

    Returns ``Rx`` (N+1, 2n) (rows 1..N are the targets), ``Fref`` (N, m) N. With a
    ``table`` (preview on, ``times`` its grid) the state targets are slices of it; with a
    ``cache`` too (a dict the calling controller owns) ``Rx`` and ``Fref`` over the whole
    table are computed once and each step's are slices of them. The cache is the caller's,
    never the table's: a table may be shared by controllers whose input references differ.
    """
    N = times.size - 1
    if table is not None and prm.preview and cache is not None:
        j = table.index(obs.t)
        if j is not None:
            Rx, Fref = _table_reference(prm, ctx, table, cache)
            return Rx[j : j + N + 1], Fref[j : j + N]
    ref = horizon_reference(ctx, obs, times, prm.preview, prm.extrapolation, table)
    Rx = np.hstack((ref.p, ref.v))
    w = wrench_reference(prm.input_reference, ctx.rig, ref.a[:N], ref.p[:N], ref.v[:N])
    if prm.input_reference == "zero":
        return Rx, np.zeros((N, ctx.rig.n_cables))
    return Rx, distribute(ctx.rig, ref.p[:N], w)


def _table_reference(
    prm: MPCParams, ctx: ControlContext, table: ReferenceTable, cache: dict
) -> tuple[np.ndarray, np.ndarray]:
    """``Rx`` (J, 2n) and ``Fref`` (J, m) over the whole ``table``, from ``cache`` (keyed by
    the table's identity; the entry keeps the table itself, so a new table that happens to
    reuse a freed one's id is not taken for it). Read-only: the steps get views into them."""
    hit = cache.get(id(table))
    if hit is not None and hit[0] is table:
        return hit[1], hit[2]
    Rx = np.hstack((table.p, table.v))
    if prm.input_reference == "zero":
        Fref = np.zeros((len(table.p), ctx.rig.n_cables))
    else:
        w = wrench_reference(prm.input_reference, ctx.rig, table.a, table.p, table.v)
        Fref = distribute(ctx.rig, table.p, w)
    for arr in (Rx, Fref):
        arr.flags.writeable = False
    cache[id(table)] = (table, Rx, Fref)
    return Rx, Fref


def _flat_map(fun: ca.Function, N: int) -> tuple[ca.Function, list]:
    """``fun.map(N)`` with all its outputs stacked into one column (one conversion per call).

    Returns the function and, per output, its ``(start, stop)`` in the column and its mapped
    shape ``(rows, N * cols)`` (column-major, as CasADi stores it).
    """
    mapped = fun.map(N)
    ins = [ca.MX.sym(f"i{k}", *mapped.size_in(k)) for k in range(mapped.n_in())]
    outs = mapped(*ins)
    outs = outs if isinstance(outs, (list, tuple)) else [outs]
    slices, a = [], 0
    for k in range(mapped.n_out()):
        shape = mapped.size_out(k)
        b = a + shape[0] * shape[1]
        slices.append(((a, b), shape))
        a = b
    flat = ca.Function("flat", ins, [ca.vertcat(*[ca.vec(o) for o in outs])])
    return flat, slices


def set_horizon(ctrl: Controller, ctx: ControlContext) -> tuple[int, int, int, float, int]:
    """Set a horizon controller's sizes from its rig and parameters: ``_ctx``, ``_n`` (DOF),
    ``_m`` (cables), ``_N`` (steps), ``_nx`` (states) and ``_times`` (s, the horizon's
    instants); returns (n, m, N, h, nx), ``h`` the control period (s)."""
    rig = ctx.rig
    n, m, N, h = rig.n_dof, rig.n_cables, ctrl.params.horizon, ctx.period
    nx = 2 * n
    ctrl._ctx, ctrl._n, ctrl._m, ctrl._N, ctrl._nx = ctx, n, m, N, nx
    ctrl._times = h * np.arange(N + 1)
    return n, m, N, h, nx


def set_limit_flags(ctrl: Controller, ctx: ControlContext) -> None:
    """Set whether the box applies and whether it or the tension bounds vary in time, and
    empty the caches of their values over the horizon."""
    ctrl._box = ctx.limits.box is not None
    ctrl._box_varies = ctrl._box and ctx.limits.box.time_varying
    tl = ctx.limits.tension
    ctrl._ten_varies = tl is not None and tl.time_varying
    ctrl._box_cache = []
    ctrl._ten_cache = []


class TensionMPC(PresetMixin, Controller):
    """LTV MPC in tension space (Clarabel by default); commands tensions (n_cables,) N.

    Signals: ``iterations`` (solver iterations, summed over rounds), ``iter_limit`` (1 when a
    solve stopped at the solver's iteration or time limit), ``fallback``, ``cost``
    (the QP's predicted cost J), ``model_defect`` (largest ``|x_next - (A x + B F + c)|`` of the
    plan under the nonlinear model, m or m/s: how good the linearisation was),
    ``qp_solver_time`` (s, the QP solver's own report of its time, summed over rounds:
    Clarabel's ``solve_time``, OSQP's ``run_time``).

    Timing: the record's ``solver_time`` is the wall clock around the QP solver's calls
    (summed over rounds), so never more than the step's wall time ``step_time``; the solver's
    own figure, on its own clock, is the signal ``qp_solver_time`` (it exceeded ``step_time``
    on 13 % of the steps in issue 23, so it is not the step's time).
    """

    name = "mpc_tension"
    output = "tension"
    Params = TensionMPCParams
    signals = (
        Signal("iterations", "scalar", "-", "QP solver iterations, summed over rounds"),
        Signal("iter_limit", "scalar", "-", "1 when a solve stopped at its iteration/time limit"),
        Signal("fallback", "scalar", "-", "1 when the shifted previous plan was applied"),
        Signal("cost", "scalar", "-", "the QP's predicted tracking cost J", record="on_request"),
        Signal(
            "model_defect",
            "scalar",
            "m or m/s",
            "linearisation error along the plan",
            record="on_request",
        ),
        Signal("qp_solver_time", "scalar", "s", "the QP solver's own reported time (its clock)"),
    )

    def reset(self, ctx: ControlContext) -> None:
        self._setup_model(ctx)
        n, m, N, nx = self._n, self._m, self._N, self._nx
        # Variables z = [x_0..x_N, F_0..F_{N-1}]; rows: x_0, dynamics, tension bounds, box.
        nX = nx * (N + 1)
        self._nX = nX
        nz = nX + m * N
        n_rows = nX + m * N + (n * N if self._box else 0)
        self._pat = self._sparsity(n_rows, nz)
        self._negI = -np.ones(nx * (N + 1))
        self._onesF = np.ones(m * N)
        Aqp = self._hover_matrix(ctx)
        self._Aqp = Aqp
        self._P = sp.block_diag(
            [np.zeros((nx, nx))] + [self._Q] * (N - 1) + [self._QN] + [self._R] * N, format="csc"
        )
        self._setup_shifts()
        self._setup_scaling(ctx.rig, Aqp)
        self._setup_solver(ctx, Aqp, n_rows, nz)

    def _setup_model(self, ctx: ControlContext) -> None:
        """The sizes, the symbolic model and its maps over the horizon, the weights, caches."""
        prm, rig = self.params, ctx.rig
        _, _, N, h, _ = set_horizon(self, ctx)
        self._ref_table = ReferenceTable(ctx, N) if prm.preview else None
        # Rx, Fref over the table, per table: this controller's own (see tension_reference).
        self._ref_cache: dict = {}
        sym = symbolic_model(rig)  # plants.symbolic, or plants.rigid_symbolic on 6 DOF
        lin1 = sym.linearization(rig, h, prm.rk4_steps)
        self._lin, self._lin_slices = _flat_map(lin1, N)
        self._phi = sym.rk4(rig, h, prm.rk4_steps).map(N)  # the model alone, for the defect
        self._Q, self._R, self._QN = stage_weights(prm, ctx, lin1)
        set_limit_flags(self, ctx)
        self._plan = PlanMemory()
        self._prev: np.ndarray | None = None  # previous scaled solution z~, shifted
        self._prev_z: np.ndarray | None = None  # the same in N, m, m/s
        self._prev_y: np.ndarray | None = None

    def _sparsity(self, n_rows: int, nz: int) -> BlockPattern:
        """The constraint matrix's block pattern: x_0, the dynamics, tension bounds, box."""
        n, m, N, nx, nX = self._n, self._m, self._N, self._nx, self._nX
        pat = BlockPattern((n_rows, nz))
        for k in range(N + 1):
            pat.add_diag(k * nx, k * nx, nx)  # -I on x_k
        for k in range(N):
            pat.add(nx * (k + 1), k * nx, (nx, nx))  # A_k
        for k in range(N):
            pat.add(nx * (k + 1), nX + k * m, (nx, m))  # B_k
        for k in range(N):
            pat.add_diag(nX + k * m, nX + k * m, m)  # F bounds
        if self._box:
            r0 = nX + m * N
            for k in range(N):
                pat.add(r0 + k * n, k * nx, (n, n))  # dw/dp on p_k
            for k in range(N):
                pat.add(r0 + k * n, nX + k * m, (n, m))  # W(p_k) on F_k
        return pat

    def _hover_matrix(self, ctx: ControlContext):
        """A first linearisation at hover (any values; the pattern is what matters at set-up)."""
        rig, n, N = ctx.rig, self._n, self._N
        p0 = ctx.reference.sample(0.0).p
        x_hover = np.tile(np.concatenate((p0, np.zeros(n))), (N, 1))
        f_hover = np.tile(distribute(rig, p0[None], rig.hover_wrench[None])[0], (N, 1))
        return self._pat.build(self._blocks(*self._linearize_at(x_hover, f_hover)))

    def _setup_shifts(self) -> None:
        """Shift maps for warm starts (stage k takes stage k+1's values, the last is repeated)."""
        n, m, N, nx, nX = self._n, self._m, self._N, self._nx, self._nX
        xs = np.arange(nX).reshape(N + 1, nx)
        fs = nX + np.arange(m * N).reshape(N, m)
        self._zshift = np.concatenate(
            (xs[np.r_[1 : N + 1, N]].ravel(), fs[np.r_[1:N, N - 1]].ravel())
        )
        ys = [xs[np.r_[1 : N + 1, N]].ravel(), fs[np.r_[1:N, N - 1]].ravel()]
        if self._box:
            bs = nX + m * N + np.arange(n * N).reshape(N, n)
            ys.append(bs[np.r_[1:N, N - 1]].ravel())
        self._yshift = np.concatenate(ys)

    def _setup_solver(self, ctx: ControlContext, Aqp, n_rows: int, nz: int) -> None:
        """The scaled QP and its solver (OSQP, or Clarabel with the bounds at set-up)."""
        prm, nX = self.params, self._nX
        Ps = sp.csc_matrix(self._cost_scale * (self._D[:, None] * self._P.toarray() * self._D))
        self._Ps = Ps
        self._eq_rows = np.zeros(n_rows, bool)
        self._eq_rows[:nX] = True
        self._osqp = self._clarabel = None
        Aqs = Aqp.copy()
        Aqs.data = Aqp.data * self._sA
        self._Aqs = Aqs
        self._q0 = np.zeros(nz)
        opts = dict(prm.solver_options)
        if prm.solver == "osqp":
            self._osqp = osqp.OSQP()
            inf = np.full(n_rows, np.inf)
            self._osqp.setup(
                sp.triu(Ps, format="csc"),
                np.zeros(nz),
                Aqs,
                -inf,
                inf,
                **{**OSQP_ACCURATE, **_OSQP_TENSION, **opts},
            )
        elif prm.solver == "clarabel":
            N = self._N
            Flo, Fhi = bounds_over(ctx.tension_bounds, self._times[:N], self._ten_varies, [])
            lu = [np.zeros(nX), np.asarray(Flo, float).ravel()]
            uu = [np.zeros(nX), np.asarray(Fhi, float).ravel()]
            if self._box:
                blo, bhi = bounds_over(ctx.box_bounds, self._times[:N], self._box_varies, [])
                lu.append(np.asarray(blo, float).ravel())
                uu.append(np.asarray(bhi, float).ravel())
            self._clarabel = ClarabelQP(
                Ps,
                Aqs,
                self._eq_rows,
                np.concatenate(lu),
                np.concatenate(uu),
                {**_CLARABEL_TENSION, **opts},
            )

    def _setup_scaling(self, rig, Aqp) -> None:
        """Variable, row and cost scaling that makes the QP independent of the units.

        With a tension scale ``s_F`` (the mean hover tension, N) and the model step ``h`` (s),
        the natural scales of the rig are the acceleration ``a = s_F / m``, the velocity
        ``a h`` and the position ``a h^2`` (what ``s_F`` does to the platform in one step).
        The variables are ``z = D z~`` with those scales (``B`` becomes O(1), ``A`` the
        dimensionless ``[[I, I], [0, I]]``-like matrix), each row is divided by the scale of
        its quantity (state rows by the state's scale, tension and box rows by ``s_F``), and
        the cost by ``sigma = 1 / (mean(r) s_F^2)`` (the tension weight becomes 1). Every
        scale is built from the problem's own data, so expressing it in other units (mm, kN,
        ms) gives the same scaled QP: its conditioning, the solvers' iterations and the
        meaning of their tolerances do not depend on the units.
        """
        N, n, m = self._N, self._n, self._m
        h = float(self._times[1])
        p0 = self._ctx.reference.sample(0.0).p
        F_h = distribute(rig, p0[None], rig.hover_wrench[None])[0]
        s_F = float(np.mean(np.abs(F_h)))
        if not np.isfinite(s_F) or s_F <= 0:
            s_F = rig.mass * float(np.linalg.norm(rig.g_vec)) / m
        acc = s_F / rig.mass
        sx = np.concatenate((np.full(n, acc * h * h), np.full(n, acc * h)))
        self._D = np.concatenate((np.tile(sx, N + 1), np.full(m * N, s_F)))
        row = [np.tile(1.0 / sx, N + 1), np.full(m * N, 1.0 / s_F)]
        if self._box:
            row.append(np.full(n * N, 1.0 / s_F))
        self._E = np.concatenate(row)
        self._cost_scale = 1.0 / (float(np.mean(np.diag(self._R))) * s_F * s_F)
        cols = np.repeat(np.arange(Aqp.shape[1]), np.diff(Aqp.indptr))
        self._sA = self._E[Aqp.indices] * self._D[cols]  # entry-wise scale, CSC order
        self.scales = {"tension_N": s_F, "position_m": float(sx[0]), "velocity_mps": float(sx[n])}

    def last_qp(self):
        """The unscaled QP of the last solve, ``(P, q, A, l, u)`` in OSQP's form.

        For cross-checks with an independent solver: its solution's tension block is the plan.
        ``P`` (nz, nz) and ``A`` are sparse, ``q``, ``l``, ``u`` arrays (N, rad, m/s units).
        """
        zr, l, u, Ax = self._last
        A = self._Aqp.copy()
        A.data = Ax.copy()
        return self._P, -(self._P @ zr), A, l.copy(), u.copy()

    # ------------------------------------------------------------------ linearisation
    def _linearize_at(self, Xb: np.ndarray, Fb: np.ndarray):
        """Evaluate the model along ``Xb`` (N, 2n), ``Fb`` (N, m) in one CasADi call."""
        N, nx, n, m = self._N, self._nx, self._n, self._m
        flat = self._lin(Xb.T, Fb.T).full().ravel()
        # One output, sliced here: each mapped output is column-major (rows, N * cols).
        xn, A, B, _w, W, dw = (
            flat[a:b].reshape(shape, order="F") for (a, b), shape in self._lin_slices
        )
        A = A.reshape(nx, N, nx).transpose(1, 0, 2)  # (N, nx, nx)
        B = B.reshape(nx, N, m).transpose(1, 0, 2)  # (N, nx, m)
        W = W.reshape(n, N, m).transpose(1, 0, 2)  # (N, n, m)
        dw = dw.reshape(n, N, n).transpose(1, 0, 2)  # (N, n, n)
        xn = xn.T
        c = xn - np.einsum("kij,kj->ki", A, Xb) - np.einsum("kij,kj->ki", B, Fb)
        return A, B, W, dw, c, Xb

    def _blocks(self, A, B, W, dw, c, Xb):
        blocks = [self._negI, A, B, self._onesF]
        if self._box:
            blocks += [dw, W]
        return blocks

    # ------------------------------------------------------------------ per step
    def _solve_once(self, x0, Xb, Fb, Rx, Fref, Flo, Fhi, blo, bhi):
        n = self._n
        lin = self._linearize_at(Xb, Fb)
        A, B, W, dw, c, _ = lin
        Ax = self._pat.values(self._blocks(*lin))
        leq = np.concatenate((-x0, -c.ravel()))
        l = [leq, Flo.ravel()]
        u = [leq, Fhi.ravel()]
        if self._box:
            off = np.einsum("kij,kj->ki", dw, Xb[:, :n])  # J_k p_bar_k
            l.append((blo + off).ravel())
            u.append((bhi + off).ravel())
        l, u = np.concatenate(l), np.concatenate(u)
        # The QP is solved for the deviation from the targets, z = z_r + D z~ with
        # z_r = [x(t), r_1..r_N, F_ref]: the cost is then 1/2 z~' P~ z~ with no linear term
        # (q = -P z_r exactly), its value is the tracking cost J itself (not J minus a large
        # constant, which would make a relative duality gap meaningless), and only the bounds
        # move each step. Rows times E, cost times sigma (see _setup_scaling).
        zr = np.concatenate((x0, Rx[1:].ravel(), Fref.ravel()))
        self._Aqp.data = Ax
        Azr = self._Aqp @ zr
        self._last = (zr, l, u, Ax)
        E = self._E
        ls, us, Axs = E * (l - Azr), E * (u - Azr), Ax * self._sA
        self._last_scaled = (ls, us, Axs)
        t0 = time.perf_counter()
        if self._clarabel is not None:
            res = self._clarabel.solve(self._q0, ls, us, Axs)
        elif self._osqp is not None:
            if self._prev is not None:
                self._osqp.warm_start(x=self._prev, y=self._prev_y)
            self._osqp.update(l=ls, u=us, Ax=Axs)
            res = osqp_result(self._osqp.solve(raise_error=False))
        else:
            self._Aqs.data = Axs
            res = solve_qpsolvers(
                self._Ps,
                self._q0,
                self._Aqs,
                ls,
                us,
                self.params.solver,
                **self.params.solver_options,
            )
        # The wall clock around the solver's call, a part of the step's own wall time: the
        # solver's own report (Clarabel's solve_time) is on another clock, and exceeded the
        # whole step's wall time on 13 % of the steps (issue 23).
        wall = time.perf_counter() - t0
        self._scaled_x = res.x
        res.x = zr + self._D * res.x
        res.obj /= self._cost_scale
        return res, A, B, c, wall

    def step(self, obs: Observation) -> Command:
        prm, ctx = self.params, self._ctx
        N, nx, m, nX = self._N, self._nx, self._m, self._nX
        x0 = np.concatenate((obs.p, obs.v))
        Rx, Fref = tension_reference(prm, ctx, obs, self._times, self._ref_table, self._ref_cache)
        tk = obs.t + self._times[:N]
        Flo, Fhi = bounds_over(ctx.tension_bounds, tk, self._ten_varies, self._ten_cache)
        blo = bhi = None
        if self._box:
            blo, bhi = bounds_over(ctx.box_bounds, tk, self._box_varies, self._box_cache)
        if prm.linearize == "predicted" and self._prev is not None:
            zb = self._prev_z  # the shifted previous plan, in N, m and m/s
            Xb = zb[:nX].reshape(N + 1, nx)[:N].copy()
            Fb = zb[nX:].reshape(N, m)
        else:
            Xb, Fb = Rx[:N].copy(), Fref
        Xb[0] = x0
        iters, solver_wall, reported, defect, limited = 0, 0.0, 0.0, np.nan, 0.0
        for _ in range(prm.iterations):
            res, A, B, c, wall = self._solve_once(x0, Xb, Fb, Rx, Fref, Flo, Fhi, blo, bhi)
            iters += res.iterations
            solver_wall += wall
            reported += res.solve_time
            if res.status in ("max_iter", "max_time"):
                limited = 1.0
            if not res.ok:
                break
            X = res.x[:nX].reshape(N + 1, nx)
            Xb, Fb = X[:N].copy(), res.x[nX:].reshape(N, m)
            Xb[0] = x0
        if res.ok:
            F_plan = res.x[nX:].reshape(N, m)
            self._plan.store(F_plan)
            # How far the linear prediction is from the nonlinear model along the plan.
            xn = self._phi(X[:N].T, F_plan.T).full().T
            defect = float(np.abs(xn - X[1:]).max())
            self._prev = self._scaled_x[self._zshift]  # warm start, in the scaled variables
            self._prev_z = res.x[self._zshift]
            self._prev_y = None if res.y is None else res.y[self._yshift]
            F, fallback = F_plan[0], 0.0
        else:
            F = self._plan.next_input()
            if F is None:
                F = Fref[0]
            self._prev = self._prev_y = None
            fallback = 1.0
        F = np.minimum(np.maximum(F, Flo[0]), Fhi[0])
        return Command(
            F,
            "tension",
            res.status,
            solver_wall,
            {
                "iterations": float(iters),
                "iter_limit": limited,
                "fallback": fallback,
                "cost": res.obj,
                "model_defect": defect,
                "qp_solver_time": reported,
            },
        )
