"""Linear MPC in generalised-force space: the fast default MPC.

For a point-mass rig the dynamics in the generalised force ``w = W(p) F`` are exactly linear,
``m p'' = w + m g``, so with ``w`` held over the control period ``h`` the exact zero-order-hold
model is ``x+ = A x + B w + c`` (:func:`controllers._qp.zoh_point_mass`). The MPC solves, each
control step,

    min  1/2 sum_{k=1..N} (x_k - r_k)' Q_k (x_k - r_k) + 1/2 sum_{k=0..N-1} (w_k - u_ref,k)' R (...)
    s.t. x_0 = x(t),  x_{k+1} = A x_k + B w_k + c,  box_lo(t_k) <= w_k <= box_hi(t_k)

with ``Q_N`` the DARE solution (``terminal: dare``), ``Q`` (``stage``) or 0 (``none``), and
``u_ref`` the reference's feed-forward ``m (a_d - g)``, the hover force ``-m g`` or 0
(``input_reference``). The box is the one the plant's actuator applies, time-varying allowed.

Two formulations of the same QP, both set up once in :meth:`LinearMPC.reset`:

* ``sparse`` (states and inputs as variables): OSQP's own API, and each step only
  ``update(q=, l=, u=)`` and a warm start from the shifted previous primal and dual solution;
* ``condensed`` (inputs only, states eliminated): a dense ``N n_dof`` box-constrained QP whose
  Hessian is constant; solved by the exact primal active-set method
  :class:`controllers._qp.BoxQP` (``solver: active_set``) warm-started from the shifted plan,
  or by OSQP.

Any formulation can instead be handed to a solver of ``qpsolvers`` (``solver: clarabel``...),
which converts the matrices on every call (for cross-checks, not speed).

Per step only the QP's vectors change: ``q``, ``l``, ``u`` and the cost's constant are
assembled by one compiled kernel (:func:`controllers.mpc_linear_kernel.qp_vectors`) into arrays
allocated at reset, from the state, the reference window (a slice of a table sampled once per
run, or the present sample extrapolated) and the box at the horizon's times. On a reference
table the condensed ``q``'s share of the reference, ``M (psi - r_j) - Rbar u_ref,j``, is itself
tabled once per run (:data:`Q_TABLE_BYTES` bounds it), so a step adds ``M Phi x0``; without
preview that share is affine in the present sample, its slopes taken once at reset. A box
constant in time is written into ``l``, ``u`` once, and OSQP is then sent ``q`` alone. What is
left around the solve is the warm start's shift and the command (``docs/benchmarks.md``, "MPC
step against its QP solve", measures the step against the solve).

The default is ``condensed`` with ``active_set``: exact (a KKT solution, not a tolerance) and
the fastest here (the active set carries its factorisation across steps, see
:class:`~controllers._qp.BoxQP`). OSQP on the *sparse* form at ``eps = 1e-6``
misses its polish on this badly scaled problem (Q = 1e4 against R = 1e-2) and returns first
inputs up to ~0.1 N off, which is five times the two-cable rig's 0.02 N headroom above its
weight; its settings (:data:`OSQP_SPARSE`) are therefore tightened to ``eps = 1e-9``, which
makes it accurate to ~1e-5 N at two to five times the cost. OSQP on the condensed form (box
constraints only) polishes reliably.

Exactness: the ZOH model is exact for the plant when the generalised force is held
(``hold: wrench``). Under the default ``hold: tension`` the actuator holds the tensions it
computed at the start of the period while ``W(p)`` turns with the platform, so the delivered
``w`` drifts slightly within the period: the model is then a close approximation.
"""

from __future__ import annotations

import time
from typing import Literal

import numpy as np
import osqp
import scipy.linalg as sla
import scipy.sparse as sp
from pydantic import Field, model_validator

from plants.compile_note import announce_kernels

from ._params import per_dof
from ._qp import (
    OSQP_ACCURATE,
    BoxQP,
    MPCParams,
    PlanMemory,
    PresetMixin,
    QPResult,
    ReferenceTable,
    osqp_result,
    solve_qpsolvers,
    wrench_reference,
    zoh_point_mass,
)
from .base import Command, ControlContext, Controller, Observation
from .spatial import require_point_mass

__all__ = ["LinearMPC", "LinearMPCParams"]


class LinearMPCParams(MPCParams):
    """Parameters of :class:`LinearMPC` (see :class:`controllers._qp.MPCParams` for the rest)."""

    terminal: Literal["dare", "stage", "none"] = Field(
        "dare", description="terminal weight: DARE solution, the stage Q, or none"
    )
    formulation: Literal["sparse", "condensed"] = "condensed"
    solver: str = Field(
        "active_set",
        description="active_set (condensed only; exact, the default), osqp (own API), or any "
        "qpsolvers solver name",
    )

    @model_validator(mode="after")
    def _solver_fits(self):
        if self.solver == "active_set" and self.formulation != "condensed":
            raise ValueError("solver 'active_set' needs formulation 'condensed'")
        from ._qp import check_qp_solver  # a solver or options that cannot work: at load

        check_qp_solver(self.solver, self.solver_options, own=("osqp", "active_set"))
        return self


#: OSQP settings for the sparse form (see the module docstring for why eps is this tight).
OSQP_SPARSE: dict = {
    **OSQP_ACCURATE,
    "eps_abs": 1e-9,
    "eps_rel": 1e-9,
    "max_iter": 40000,
    "polish_refine_iter": 10,
}


#: Largest table of the reference's share of the condensed ``q`` kept per run (bytes): above
#: it (a long run with a long horizon), ``q`` is computed from ``M e0`` every step.
Q_TABLE_BYTES = 32 * 2**20


class LinearMPC(PresetMixin, Controller):
    """Constrained linear MPC on the generalised force; commands ``w`` (n_dof,) N.

    Signals recorded every step: ``iterations`` (solver iterations), ``iter_limit`` (1 when the
    solver stopped at its iteration limit), ``fallback`` (1 when the
    solve failed and the shifted previous plan or the input reference was applied), ``cost``
    (the predicted cost J of the plan).
    """

    name = "mpc_linear"
    output = "wrench"
    Params = LinearMPCParams

    # ------------------------------------------------------------------ set-up (once)
    def reset(self, ctx: ControlContext) -> None:
        prm = self.params
        rig = ctx.rig
        require_point_mass(
            rig,
            "the linear MPC's model is the point mass's m p'' = w + m g",
            "whose M(x) and C(x, x') depend on the pose: use mpc_tension (its LTV model) or "
            "mpc_nonlinear",
        )
        n, N, h = rig.n_dof, prm.horizon, ctx.period
        self._ctx, self._n, self._N, self._h = ctx, n, N, h
        self._nx = 2 * n
        self._times = h * np.arange(N + 1)
        self._ref_table = ReferenceTable(ctx, N) if prm.preview else None
        self._A, self._B, self._c = A, B, c = zoh_point_mass(n, rig.mass, rig.g_vec, h)
        qd = np.concatenate((per_dof(prm.q_pos, n, "q_pos"), per_dof(prm.q_vel, n, "q_vel")))
        rd = per_dof(prm.r, n, "r")
        if np.any(qd < 0) or np.any(rd <= 0):
            raise ValueError("MPC weights: need Q >= 0 and R > 0")
        Q, R = np.diag(qd), np.diag(rd)
        if prm.terminal == "dare":
            QN = sla.solve_discrete_are(A, B, Q, R)
            QN = 0.5 * (QN + QN.T)
        else:
            QN = Q if prm.terminal == "stage" else np.zeros_like(Q)
        self._qd, self._rd, self._QN = qd, rd, QN
        self._plan = PlanMemory()
        self._warm_U: np.ndarray | None = None
        self._warm_y: np.ndarray | None = None
        # Block-diagonal state weights over x_1..x_N (dense: the terminal block may be full).
        self._Qbar = sp.block_diag([Q] * (N - 1) + [QN], format="csr")
        if prm.formulation == "sparse":
            self._setup_sparse(Q, R, QN)
        else:
            self._setup_condensed(R)
        self._setup_kernel()
        self._osqp = None
        if prm.solver == "osqp":
            self._osqp = osqp.OSQP()
            base = OSQP_SPARSE if prm.formulation == "sparse" else OSQP_ACCURATE
            settings = {**base, **prm.solver_options}
            inf = np.full(self._Aqp.shape[0], np.inf)
            self._osqp.setup(
                sp.triu(self._P, format="csc"),
                np.zeros(self._P.shape[0]),
                self._Aqp,
                -inf,
                inf,
                **settings,
            )

    def _setup_sparse(self, Q, R, QN) -> None:
        n, N, nx = self._n, self._N, self._nx
        A, B = self._A, self._B
        nz = nx * (N + 1) + n * N
        self._P = sp.block_diag([np.zeros((nx, nx))] + [Q] * (N - 1) + [QN] + [R] * N, format="csc")
        Ax = sp.kron(sp.eye(N + 1), -sp.eye(nx)) + sp.kron(sp.eye(N + 1, k=-1), A)
        Bu = sp.kron(sp.vstack([sp.csc_matrix((1, N)), sp.eye(N)]), B)
        Aeq = sp.hstack([Ax, Bu])
        Ain = sp.hstack([sp.csc_matrix((n * N, nx * (N + 1))), sp.eye(n * N)])
        self._Aqp = sp.vstack([Aeq, Ain], format="csc")
        self._neq = nx * (N + 1)
        self._u0 = nx * (N + 1)  # index of w_0 in z
        # Shift maps for the warm start: variable/row i takes the value of the next stage's.
        xs = np.arange(nx * (N + 1)).reshape(N + 1, nx)
        us = self._u0 + np.arange(n * N).reshape(N, n)
        self._zshift = np.concatenate(
            (xs[np.r_[1 : N + 1, N]].ravel(), us[np.r_[1:N, N - 1]].ravel())
        )
        ys_eq = np.arange(self._neq).reshape(N + 1, nx)
        ys_in = self._neq + np.arange(n * N).reshape(N, n)
        self._yshift = np.concatenate(
            (ys_eq[np.r_[1 : N + 1, N]].ravel(), ys_in[np.r_[1:N, N - 1]].ravel())
        )
        assert self._Aqp.shape[1] == nz

    def _setup_condensed(self, R) -> None:
        n, N, nx = self._n, self._N, self._nx
        A, B, c = self._A, self._B, self._c
        Phi = np.zeros((N * nx, nx))
        Gam = np.zeros((N * nx, N * n))
        psi = np.zeros(N * nx)
        Ak, s = np.eye(nx), np.zeros(nx)
        powers = [np.eye(nx)]
        for k in range(N):
            Ak = A @ Ak
            powers.append(Ak)
            s = A @ s + c
            Phi[k * nx : (k + 1) * nx] = Ak
            psi[k * nx : (k + 1) * nx] = s
        for k in range(1, N + 1):  # block row of x_k
            for j in range(k):
                Gam[(k - 1) * nx : k * nx, j * n : (j + 1) * n] = powers[k - 1 - j] @ B
        M = (self._Qbar.T @ Gam).T  # Gam' Qbar, (N n, N nx)
        Rbar = np.kron(np.eye(N), R)
        H = M @ Gam + Rbar
        self._H = 0.5 * (H + H.T)
        self._P = sp.csc_matrix(self._H)
        self._boxqp = BoxQP(self._H)
        self._Aqp = sp.eye(N * n, format="csc")
        self._Phi, self._psi, self._M = Phi, psi, M
        self._u0 = 0

    def _setup_kernel(self) -> None:
        """The arrays :func:`controllers.mpc_linear_kernel.qp_vectors` reads and writes each
        step, allocated once: the reference table with its input reference, the box's
        schedules, the model and weights, scratch, and the QP's ``q``, ``l``, ``u``."""
        from . import mpc_linear_kernel as mk  # numba loads here, at the first run

        prm, ctx, rig = self.params, self._ctx, self._ctx.rig
        n, N, nx = self._n, self._N, self._nx
        sparse = prm.formulation == "sparse"
        ur_mode = ("feedforward", "hover", "zero").index(prm.input_reference)
        if prm.preview:
            tab = self._ref_table
            ur = wrench_reference(prm.input_reference, rig, tab.a)
            self._rows = np.ascontiguousarray(np.hstack((tab.p, tab.v, ur)))
            self._mode, self._off_grid = mk.REF_TABLE, mk.REF_WINDOW
        else:
            self._off_grid = None
            self._rows = np.zeros((1, 3 * n))
            modes = (mk.REF_ACCELERATION, mk.REF_VELOCITY, mk.REF_HOLD)
            self._mode = modes[("acceleration", "velocity", "hold").index(prm.extrapolation)]
        box = ctx.limits.box
        varies = box is not None and box.time_varying
        self._box = (_schedule_rows(box, "lower", n), _schedule_rows(box, "upper", n), varies)
        if sparse:
            mats = (np.zeros((1, 1)), np.zeros(1), np.zeros((1, 1)))
        else:
            mats = (self._Phi, self._psi, self._M)  # M as numpy holds it: its @ sums alike
        h = float(self._ref_table.h) if prm.preview else float(self._h)
        hover = np.array(rig.hover_wrench, float)
        g = np.array(rig.g_vec, float)
        MPhi, qref = (np.zeros((1, 1)), np.zeros((0, 1)))
        if prm.preview and not sparse:
            MPhi, qref = self._q_table()
        elif not sparse:
            MPhi, qref = np.ascontiguousarray(self._M @ self._Phi), np.zeros((0, N * n))
        self._model = (
            self._times, h, *mats, self._c, hover, float(rig.mass), g, ur_mode, MPhi, qref
        )  # fmt: skip
        self._weights = (self._qd, self._rd, np.ascontiguousarray(self._QN))
        self._ur = np.zeros(N * n)
        self._work = (np.zeros(nx), np.zeros((N + 1, 3 * n)), self._ur, np.zeros(N * nx))
        self._sparse = sparse
        # l, u change from step to step in the sparse form (x_0's rows) or with a box that
        # varies in time; otherwise they are sent to OSQP once.
        self._bounds_vary = sparse or varies
        self._bounds_sent = False
        nz, m = self._P.shape[0], self._Aqp.shape[0]
        self._q, self._l, self._u = np.zeros(nz), np.zeros(m), np.zeros(m)
        box0 = self._neq if sparse else 0  # the box's rows in l, u: (N, n) views
        self._lo = self._l[box0:].reshape(N, n)
        self._hi = self._u[box0:].reshape(N, n)
        if not varies:  # the box's rows, once: the kernel leaves them
            self._lo[:], self._hi[:] = ctx.box_bounds(0.0)
        if not sparse:  # the shift maps of the warm start (the sparse ones are set up there)
            self._zshift = np.r_[n : N * n, N * n - n : N * n]
            self._yshift = self._zshift
        self._warm_x = np.zeros(self._zshift.size)
        self._warm_yb = np.zeros(self._yshift.size)
        self._lo0, self._hi0 = self._lo[0], self._hi[0]
        self._x0, self._ref0 = self._work[0], np.zeros((3, n))
        self._kargs = (self._box, self._model, self._weights, self._work, self._q, self._l, self._u)
        # Every array argument is the controller's own, allocated above: their types are
        # fixed, so the kernels' compiled entry points can be called directly.
        announce_kernels((mk.qp_vectors, mk.shift_and_clip), "the linear MPC's kernels", 15.0)
        self._vectors = mk.entry_point(
            mk.qp_vectors, mk.REF_HOLD, sparse, 0.0, self._ref0, self._rows, *self._kargs
        )
        self._finish = mk.entry_point(
            mk.shift_and_clip, self._warm_x, self._zshift, self._warm_x, self._u0, self._lo0,
            self._hi0,
        )  # fmt: skip
        self._window_vectors = mk.qp_vectors  # a window of the step's own: the dispatcher
        if not (sparse or prm.preview):
            self._affine_q()

    def _affine_q(self) -> None:
        """Extrapolated from the present sample, the condensed ``q`` is affine in it: its
        value for a zero sample and its change per unit of each of the sample's entries,
        taken from the kernel itself (``q`` from ``M e0``), become ``qref``'s rows; a step
        then costs ``M Phi x0`` and that small product instead of ``M e0``."""
        n, N, q, r0 = self._n, self._N, self._q, self._ref0
        self._x0[:] = 0.0
        r0[:] = 0.0
        self._vectors(self._mode, False, 0.0, r0, self._rows, *self._kargs)
        rows = [q.copy()]
        for k in range(3 * n):
            r0[:] = 0.0
            r0[k // n, k % n] = 1.0
            self._vectors(self._mode, False, 0.0, r0, self._rows, *self._kargs)
            rows.append(q - rows[0])
        r0[:] = 0.0
        model = (*self._model[:-1], np.ascontiguousarray(rows).reshape(1 + 3 * n, N * n))
        self._model = model
        self._kargs = (self._box, model, self._weights, self._work, self._q, self._l, self._u)

    def _q_table(self) -> tuple[np.ndarray, np.ndarray]:
        """The condensed form's ``q = M Phi x0 + M (psi - r_j) - Rbar u_ref,j`` split: ``M Phi``
        (N n, 2n) and, per row ``j`` of the reference table, the reference's share (one matrix
        product for the whole run), so that a step costs ``M Phi x0`` and a row instead of
        ``M e0``; none (zero rows) when that table would exceed :data:`Q_TABLE_BYTES`."""
        n, N, nx, rows = self._n, self._N, self._nx, self._rows
        J = rows.shape[0] - N  # the rows whose window fits in the table
        M = self._M
        if J <= 0 or J * N * n * 8 > Q_TABLE_BYTES:
            return M @ self._Phi, np.zeros((0, N * n))
        win = np.lib.stride_tricks.sliding_window_view
        r = win(rows[1:, :nx], (N, nx))[:, 0].reshape(J, N * nx)  # x_1..x_N's targets
        ur = win(rows[:-1, nx:], (N, n))[:, 0].reshape(J, N * n)  # u_0..u_{N-1}'s
        qref = (self._psi - r) @ M.T - np.tile(self._rd, N) * ur
        return np.ascontiguousarray(M @ self._Phi), np.ascontiguousarray(qref)

    # ------------------------------------------------------------------ per step
    def _assemble(self, obs: Observation) -> float:
        """This step's ``q``, ``l``, ``u`` into the controller's arrays; returns the cost's
        constant. Off the reference table's grid the window is sampled for the step."""
        n, x0 = self._n, self._x0
        x0[:n], x0[n:] = obs.p, obs.v
        if self._off_grid is None:  # extrapolated from the present sample
            ref, r0 = obs.ref, self._ref0
            r0[0], r0[1], r0[2] = ref.p, ref.v, ref.a
        t = float(obs.t)
        const = self._vectors(self._mode, self._sparse, t, self._ref0, self._rows, *self._kargs)
        if const != const and self._off_grid is not None:  # NaN: the table has no row for t
            prm, ctx = self.params, self._ctx
            s = ctx.reference.sample(t + self._times)
            ur = wrench_reference(prm.input_reference, ctx.rig, s.a)
            rows = np.ascontiguousarray(np.hstack((s.p, s.v, ur)), dtype=float)
            const = self._window_vectors(
                self._off_grid, self._sparse, t, self._ref0, rows, *self._kargs
            )
        return const

    def _solve(self, q, l, u) -> QPResult:
        prm = self.params
        if prm.solver == "osqp":
            if self._warm_U is not None:
                self._osqp.warm_start(x=self._warm_U, y=self._warm_y)
            if self._bounds_sent and not self._bounds_vary:
                self._osqp.update(q=q)  # l, u as the last step's: the same numbers
            else:
                self._osqp.update(q=q, l=l, u=u)
                self._bounds_sent = True
            return osqp_result(self._osqp.solve(raise_error=False))
        if prm.solver == "active_set":
            t0 = time.perf_counter()
            x, it, ok, obj = self._boxqp.solve(q, l, u, self._warm_U, **prm.solver_options)
            wall = time.perf_counter() - t0
            return QPResult(x, None, "ok" if ok else "max_iter", ok, it, wall, obj)
        return solve_qpsolvers(self._P, q, self._Aqp, l, u, prm.solver, **prm.solver_options)

    def solve_qp(self, obs: Observation) -> tuple[QPResult, float, np.ndarray, np.ndarray]:
        """Build this step's QP vectors and solve it.

        Returns the :class:`QPResult`, the cost's constant, and the box bounds ``lo``, ``hi``
        over the horizon ((N, n_dof) N each): views of the controller's arrays, overwritten by
        the next step (copy them to keep them).
        """
        const = self._assemble(obs)
        return self._solve(self._q, self._l, self._u), const, self._lo, self._hi

    def step(self, obs: Observation) -> Command:
        N, n, u0 = self._N, self._n, self._u0
        res, const, lo, hi = self.solve_qp(obs)
        if res.ok:
            x = np.ascontiguousarray(res.x, dtype=float)  # as the entry point reads it
            self._plan.store(x[u0 : u0 + N * n].reshape(N, n))
            # The warm start of the next step (the solution shifted by one stage) and the
            # first input, clipped into the box: the solver meets the bounds to its
            # tolerance, the command meets them exactly.
            w = self._finish(x, self._zshift, self._warm_x, u0, self._lo0, self._hi0)
            self._warm_U, fallback = self._warm_x, 0.0
            self._warm_y = None
            if res.y is not None:
                self._warm_y = np.take(res.y, self._yshift, out=self._warm_yb)
        else:
            w = self._plan.next_input()
            if w is None:
                w = self._ur[:n]  # the input reference: a safe, bounded fallback
            w = np.minimum(np.maximum(w, lo[0]), hi[0])
            fallback = 1.0
            self._warm_U = self._warm_y = None
        return Command(
            w,
            "wrench",
            res.status,
            res.solve_time,
            {
                "iterations": float(res.iterations),
                "iter_limit": 1.0 if res.status in ("max_iter", "max_time") else 0.0,
                "fallback": fallback,
                "cost": res.obj + const,
            },
        )


def _schedule_rows(box, side: str, n: int) -> np.ndarray:
    """A box's ``lower`` or ``upper`` schedule as (k, 1 + n) rows ``[t, values]`` (s, N), as
    :func:`controllers.mpc_linear_kernel.qp_vectors` reads it; no box is one row of +-inf."""
    if box is None:
        return np.array([[0.0] + [-np.inf if side == "lower" else np.inf] * n])
    sched = getattr(box, side)
    vals = np.broadcast_to(sched.values.reshape(sched.times.size, -1), (sched.times.size, n))
    return np.ascontiguousarray(np.column_stack((sched.times, vals)))
