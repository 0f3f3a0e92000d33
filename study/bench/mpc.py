"""Benchmark of the MPCs on the Section IV-B scenarios, against peers configured for speed.

``python -m study.bench.mpc [--quick]`` prints the tables; ``cdr-study bench`` includes them.

Scenarios (a documented choice; the paper prints no trajectory): two-cable rig with the paper's
box ``28.9 <= w_z <= 29.42 N``; four-cable rig with ``28.34 <= w_z <= 29.60 N`` (a feasible
variant of the printed 29.34 N, which is below the weight); reference = a 10 cm quintic lift of
z over 2 s (t = 1..3 s) plus a 5 cm, 0.1 Hz x sinusoid; plant at 1 ms with tension hold, MPC at
10 ms, horizon N = 30 (0.3 s).

**The linear MPC against its peers** (:func:`bench_linear_peers`). Every peer poses *the same
QP*: the exact ZOH model ``m p'' = w + m g`` at 10 ms, N = 30, the same weights, DARE terminal
weight, feed-forward input reference and box. Each step, the peer's first input is compared with
the exact solution of that QP for the same observation (our condensed active-set solver, a KKT
point to round-off, itself checked against Clarabel in the tests): ``dev_max_N`` /
``dev_p95_N`` are each peer's accuracy, so no row is fast by being loose. Peers:

* ``do-mpc, tuned`` - do-mpc set up as its documentation recommends for speed, plus IPOPT's
  own documented options for a problem of this kind (:data:`DOMPC_TUNED`, each with the reason);
* ``do-mpc, naive`` - the same model with do-mpc's defaults and the time-varying parameters
  filled entry by entry, as in do-mpc's FAQ example (to show what the tuning buys; no ratio is
  taken against it);
* ``CasADi Opti + qpsol`` - the route a CasADi user writes: ``Opti`` with the QP as
  expressions, a QP solver (``qrqp``, CasADi's active set, or OSQP) and ``opti.to_function``,
  called once per step with the parameters (and, for OSQP, the previous solution as warm
  start).

The ratio columns divide each peer's median step time by ours, in the same run: ``x_peer``
in the loop, ``x_peer_alone`` with both sides timed alone (below), the steadier of the two on a
loaded machine. The *floor* ratios are taken against the fastest peer of each kind only (for
CasADi that is OSQP, faster than the exact qrqp but less accurate: the harder comparison).

"step" times are the wall clock around the whole ``controller.step`` (reference, vectors,
solve, fallback logic), taken in the simulation loop. Every MPC's step is also timed *alone*
(``alone_*``): the run's observations replayed through a fresh controller ``R`` times (the same
sequence of solves and warm starts), each step's minimum over the replays - the scheduler's
noise on a shared machine removed, the algorithm's own tail kept (a step with more active-set
iterations is slower in every replay).

**The step against its solve** (:func:`bench_mpc_step`, its own bench item): the linear MPC of
``configs/section4b.yaml`` on a two-cable case, its median step in the loop against the median
of its QP solver's call alone in the same run (issue 27's gate, ``step / solve <= 1.5``).

**The tension-space MPC** (:func:`bench_tension`): per-step time, iterations, failed and
iteration-limited steps, and the first tension's deviation from an independent exact solver
(qpOASES, an active-set method, through CasADi) on the same, unscaled QP, every 10th step.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from controllers._qp import horizon_reference, solve_qpsolvers, wrench_reference
from controllers.base import Command, ControlContext, Controller, Observation
from controllers.mpc_linear import LinearMPC
from controllers.mpc_nonlinear import NonlinearMPC
from controllers.mpc_tension import TensionMPC
from plants import BoxLimit, Limits, Quintic, RefSample, Sinusoid, Stack, make_rig

from ..loop import simulate

__all__ = [
    "bench_mpc",
    "bench_linear_peers",
    "bench_tension",
    "bench_mpc_step",
    "floors",
    "SCENARIOS",
    "DOMPC_TUNED",
    "DoMPCLinear",
    "OptiLinear",
    "NaiveLinearMPC",
]

SCENARIOS = {
    "two_cable": dict(z0=0.78, box=(28.9, 29.42)),
    "four_cable": dict(z0=0.60, box=(28.34, 29.60)),
}
HORIZON = 30


def _scenario(rig_name: str):
    sc = SCENARIOS[rig_name]
    rig = make_rig(rig_name)
    z0 = sc["z0"]
    ref = Stack((Sinusoid(0.0, 0.05, 0.1), Quintic(z0, z0 + 0.1, 1.0, 3.0)))
    box = BoxLimit([-np.inf, sc["box"][0]], [np.inf, sc["box"][1]])
    return rig, Limits(box=box), ref


def _stats_ms(t: np.ndarray) -> tuple[float, float]:
    t = np.asarray(t, float) * 1e3
    return float(np.median(t)), float(np.percentile(t, 95))


# ---------------------------------------------------------------------------- peers
class NaiveLinearMPC(LinearMPC):
    """The same sparse QP, but its matrices rebuilt every step and solved through qpsolvers."""

    name = "mpc_linear_naive"

    def _solve(self, q, l, u):
        Q, R = np.diag(self._qd), np.diag(self._rd)
        self._setup_sparse(Q, R, self._QN)  # rebuild P and A from scratch
        return solve_qpsolvers(
            self._P, q, self._Aqp, l, u, "osqp",
            eps_abs=1e-6, eps_rel=1e-6, polishing=True, verbose=False,
        )  # fmt: skip


#: do-mpc's tuned configuration: every option and why it is set. do-mpc's documentation
#: (``MPCSettings``, the installation guide) names three speed levers: the HSL linear solver
#: MA27 for IPOPT ("will drastically boost the speed"; not installable from PyPI, so this bench
#: keeps MUMPS and says so in its output), ``compile_nlp`` (the NLP as C code) and silencing
#: IPOPT; its optimiser already passes the previous primal and dual solution to IPOPT, which
#: IPOPT only uses with ``warm_start_init_point``. The other options are IPOPT's documented ones
#: for a QP: constant Hessian and constraint Jacobians (evaluated once), and the warm-start
#: pushes and barrier start that let a warm start stay close to the previous solution.
DOMPC_TUNED: dict[str, tuple] = {
    "ipopt.warm_start_init_point": ("yes", "use the previous primal/dual solution do-mpc passes"),
    "ipopt.warm_start_bound_push": (1e-9, "keep the warm start where it was (IPOPT docs)"),
    "ipopt.warm_start_mult_bound_push": (1e-9, "same, for the bound multipliers"),
    "ipopt.mu_init": (1e-5, "a warm start needs no large initial barrier"),
    "ipopt.hessian_constant": ("yes", "QP: the Lagrangian's Hessian is evaluated once"),
    "ipopt.jac_c_constant": ("yes", "linear dynamics: the equality Jacobian is constant"),
    "ipopt.jac_d_constant": ("yes", "linear inequalities: their Jacobian is constant"),
    "ipopt.print_level": (0, "do-mpc's supress_ipopt_output()"),
    "ipopt.sb": ("yes", "do-mpc's supress_ipopt_output()"),
    "print_time": (0, "do-mpc's supress_ipopt_output()"),
}


class DoMPCLinear(LinearMPC):
    """The linear MPC's QP built and solved by do-mpc (IPOPT through CasADi).

    ``tuned=True``: :data:`DOMPC_TUNED`, the time-varying parameters written in one vectorised
    assignment (an index map built once), do-mpc's storage of solver statistics off, and the
    NLP compiled to C when a compiler is found (``compile_nlp``). ``tuned=False``: do-mpc's
    defaults, parameters filled entry by entry.

    Attributes
    ----------
    nlp_compiled : bool
        The NLP was compiled to C (set by :meth:`reset`; False without a compiler).
    """

    name = "mpc_linear_dompc"

    def __init__(self, params=None, tuned: bool = True, compile_nlp: bool = True, **kw):
        super().__init__(params, **kw)
        self.tuned, self.compile_nlp = tuned, compile_nlp
        # Whether do-mpc's NLP was compiled to C; not ``compiled``, which would hide
        # Controller.compiled() (the loop calls it to ask for a compiled law).
        self.nlp_compiled = False

    def reset(self, ctx):
        import casadi as ca
        import do_mpc

        super().reset(ctx)
        n, N, nx = self._n, self._N, self._nx
        model = do_mpc.model.Model("discrete")
        x = model.set_variable("_x", "x", shape=(nx, 1))
        w = model.set_variable("_u", "w", shape=(n, 1))
        r = model.set_variable("_tvp", "r", shape=(nx, 1))
        ur = model.set_variable("_tvp", "ur", shape=(n, 1))
        rN = model.set_variable("_tvp", "rN", shape=(nx, 1))
        model.set_rhs("x", ca.DM(self._A) @ x + ca.DM(self._B) @ w + ca.DM(self._c))
        model.setup()
        mpc = do_mpc.controller.MPC(model)
        mpc.settings.n_horizon = N
        mpc.settings.t_step = self._h
        mpc.settings.store_full_solution = False
        if self.tuned:
            mpc.settings.store_lagr_multiplier = False
            mpc.settings.store_solver_stats = ["success"]
            mpc.settings.nlpsol_opts = {k: v for k, (v, _) in DOMPC_TUNED.items()}
        else:
            mpc.settings.supress_ipopt_output()
        Q, R, QN = ca.DM(np.diag(self._qd)), ca.DM(np.diag(self._rd)), ca.DM(self._QN)
        ex, eu, eN = x - r, w - ur, x - rN
        # The QP's cost up to a constant: stages k = 0..N-1 on (x_k, w_k), terminal x_N (the
        # k = 0 state term is constant: x_0 is the measurement).
        mpc.set_objective(lterm=0.5 * (ex.T @ Q @ ex + eu.T @ R @ eu), mterm=0.5 * (eN.T @ QN @ eN))
        mpc.set_rterm(w=np.zeros(n))
        lo, hi = ctx.box_bounds(0.0)
        mpc.bounds["lower", "_u", "w"] = np.where(np.isfinite(lo), lo, -1e9)
        mpc.bounds["upper", "_u", "w"] = np.where(np.isfinite(hi), hi, 1e9)
        self._tvp = mpc.get_tvp_template()
        mpc.set_tvp_fun(lambda t_now: self._tvp)
        mpc.setup()
        if self.tuned:
            f = self._tvp.f
            # Where each stage's entries sit in the template's flat vector.
            self._i_r = np.concatenate([f["_tvp", k, "r"] for k in range(N + 1)])
            self._i_ur = np.concatenate([f["_tvp", k, "ur"] for k in range(N + 1)])
            self._i_rN = np.concatenate([f["_tvp", k, "rN"] for k in range(N + 1)])
            self._flat = np.zeros(self._tvp.master.shape[0])
            self._ur_rows = np.minimum(np.arange(N + 1), N - 1)
            if self.compile_nlp:
                self._compile(mpc)
        self._mpc, self._started = mpc, False

    def _compile(self, mpc) -> None:
        """do-mpc's ``compile_nlp`` (gcc), in a temporary folder; skipped without a compiler."""
        import os
        import shutil
        import tempfile

        if shutil.which("gcc") is None:
            return
        cwd = os.getcwd()
        tmp = tempfile.mkdtemp(prefix="cdr-dompc-")
        import casadi as ca

        try:
            os.chdir(tmp)
            try:
                mpc.compile_nlp(overwrite=True)
            except NameError:
                # do-mpc 5.1.2's compile_nlp writes and compiles the library, then calls an
                # unimported ``nlpsol``; its last step, done here as it intends:
                lib = os.path.join(tmp, "nlp.so")
                mpc.S = ca.nlpsol("solver_compiled", "ipopt", lib, mpc.settings.nlpsol_opts)
            self.nlp_compiled = True
        except Exception:  # experimental in do-mpc: a failure leaves the uncompiled NLP
            self.nlp_compiled = False
        finally:
            os.chdir(cwd)

    def step(self, obs):
        import casadi as ca

        prm, N = self.params, self._N
        ref = horizon_reference(self._ctx, obs, self._times, prm.preview, prm.extrapolation)
        Rx = np.hstack((ref.p, ref.v))  # (N+1, 2n), stage k at t + k h
        Ur = wrench_reference(prm.input_reference, self._ctx.rig, ref.a[:N])
        if self.tuned:
            flat = self._flat
            flat[self._i_r] = Rx.ravel()
            flat[self._i_ur] = Ur[self._ur_rows].ravel()
            flat[self._i_rN] = np.tile(Rx[N], N + 1)
            self._tvp.master = ca.DM(flat)
        else:
            for k in range(N + 1):
                self._tvp["_tvp", k, "r"] = Rx[k]
                self._tvp["_tvp", k, "ur"] = Ur[min(k, N - 1)]
                self._tvp["_tvp", k, "rN"] = Rx[N]
        x0 = np.concatenate((obs.p, obs.v)).reshape(-1, 1)
        if not self._started:
            self._mpc.x0 = x0
            self._mpc.set_initial_guess()
            self._started = True
        t0 = time.perf_counter()
        w = np.asarray(self._mpc.make_step(x0), float).reshape(-1)
        solve = time.perf_counter() - t0
        stats = self._mpc.solver_stats
        ok = stats.get("success", True)
        lo, hi = self._ctx.box_bounds(obs.t)
        w = np.minimum(np.maximum(w, lo), hi)
        return Command(
            w, "wrench", "ok" if ok else "failed", solve,
            {"iterations": float(stats.get("iter_count", np.nan))},
        )  # fmt: skip


class OptiLinear(LinearMPC):
    """The CasADi-native route: ``Opti`` + a QP solver, wrapped with ``opti.to_function``.

    ``plugin``: ``"qrqp"`` (CasADi's own active-set QP solver) or ``"osqp"`` (warm-started
    from the previous solution, which the function takes as an input, at ``eps = 1e-9`` so that
    its first input is as accurate as the others').
    """

    name = "mpc_linear_opti"

    def __init__(self, params=None, plugin: str = "qrqp", **kw):
        super().__init__(params, **kw)
        self.plugin = plugin

    def reset(self, ctx):
        import casadi as ca

        super().reset(ctx)
        n, N, nx = self._n, self._N, self._nx
        opti = ca.Opti("conic")
        X = opti.variable(nx, N + 1)
        U = opti.variable(n, N)
        x0 = opti.parameter(nx)
        Rx = opti.parameter(nx, N)  # targets of x_1..x_N
        Ur = opti.parameter(n, N)
        lo = opti.parameter(n, N)
        hi = opti.parameter(n, N)
        A, B, c = ca.DM(self._A), ca.DM(self._B), ca.DM(self._c)
        Q, R, QN = ca.DM(np.diag(self._qd)), ca.DM(np.diag(self._rd)), ca.DM(self._QN)
        J = 0
        for k in range(N):
            e = U[:, k] - Ur[:, k]
            J += 0.5 * ca.bilin(R, e, e)
            ex = X[:, k + 1] - Rx[:, k]
            J += 0.5 * ca.bilin(QN if k == N - 1 else Q, ex, ex)
            opti.subject_to(X[:, k + 1] == A @ X[:, k] + B @ U[:, k] + c)
        opti.subject_to(X[:, 0] == x0)
        opti.subject_to(opti.bounded(lo, U, hi))
        opti.minimize(J)
        if self.plugin == "osqp":
            opts = {
                "osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 40000, "verbose": False,
                         "polish": True},
                "warm_start_primal": True,
                "warm_start_dual": True,
                "error_on_fail": False,
            }  # fmt: skip
        else:
            opts = {"print_iter": False, "print_header": False, "print_info": False,
                    "error_on_fail": False}  # fmt: skip
        opti.solver(self.plugin, opts)
        # Inputs: the parameters and, as decision variables, the initial guess (the shifted
        # previous plan: to_function takes a variable input as its initial value); outputs:
        # the plan and the states (the next step's guess).
        self._fn = opti.to_function(
            "mpc", [x0, Rx, Ur, lo, hi, X, U], [U, X], ["x0", "r", "ur", "lo", "hi", "X", "U"],
            ["U_opt", "X_opt"],
        )  # fmt: skip
        self._Xg = np.zeros((nx, N + 1))
        self._Ug = np.zeros((n, N))
        self._bounds = [np.asarray(b, float) for b in ctx.box_bounds(0.0)]

    def step(self, obs):
        prm, N = self.params, self._N
        ref = horizon_reference(self._ctx, obs, self._times, prm.preview, prm.extrapolation)
        Rx = np.hstack((ref.p[1:], ref.v[1:])).T
        Ur = wrench_reference(prm.input_reference, self._ctx.rig, ref.a[:N]).T
        lo, hi = self._ctx.box_bounds(obs.t)
        big = 1e9  # qrqp wants finite bounds
        lo_f = np.tile(np.where(np.isfinite(lo), lo, -big)[:, None], (1, N))
        hi_f = np.tile(np.where(np.isfinite(hi), hi, big)[:, None], (1, N))
        x0 = np.concatenate((obs.p, obs.v))
        t0 = time.perf_counter()
        U, X = self._fn(x0, Rx, Ur, lo_f, hi_f, self._Xg, self._Ug)
        solve = time.perf_counter() - t0
        U, X = U.full(), X.full()
        self._Xg = np.hstack((X[:, 1:], X[:, -1:]))
        self._Ug = np.hstack((U[:, 1:], U[:, -1:]))
        w = np.minimum(np.maximum(U[:, 0], lo), hi)
        ok = bool(np.all(np.isfinite(w)))
        return Command(w, "wrench", "ok" if ok else "failed", solve, {})


# ---------------------------------------------------------------------------- helpers
class _Wrapped(Controller):
    """A controller around ``inner`` (its name, output, parameters and period) that keeps
    the step times (s) and deviations a benchmark reports."""

    def __init__(self, inner: Controller):
        self.inner = inner
        self.name, self.output, self.params = inner.name, inner.output, inner.params
        self.times: list[float] = []
        self.devs: list[float] = []

    @property
    def period(self):
        return self.inner.period

    def reset(self, ctx):
        self.inner.reset(ctx)


class _Timed(_Wrapped):
    """Times ``inner.step`` itself and, outside that time, solves the same step's QP exactly
    (for each peer's deviation). The loop's own timing of this wrapper is not used."""

    def __init__(self, inner: Controller, exact: LinearMPC | None):
        super().__init__(inner)
        self.exact = exact

    def reset(self, ctx):
        super().reset(ctx)
        if self.exact is not None:
            self.exact.reset(ctx)

    def step(self, obs):
        t0 = time.perf_counter()
        cmd = self.inner.step(obs)
        self.times.append(time.perf_counter() - t0)
        if self.exact is not None:
            we = np.asarray(self.exact.step(obs).value)
            self.devs.append(float(np.abs(np.asarray(cmd.value) - we).max()))
        return cmd


def _observations(rec) -> list[Observation]:
    """The control steps' observations of a recorded run, as the loop made them."""
    a, ratio = rec.arrays, int(round(rec.meta["period"] / rec.meta["dt"]))
    out, w_last, f_last = (
        [],
        np.full(a["x"].shape[1], np.nan),
        np.full(a["tension"].shape[1], np.nan),
    )
    for j, k in enumerate(range(0, a["t"].size, ratio)):
        r = RefSample(a["xd"][k], a["xd_dot"][k], a["xd_ddot"][k])
        out.append(Observation(j, a["t"][k], a["x"][k], a["xdot"][k], r, w_last, f_last))
        last = min(k + ratio, a["t"].size) - 1
        w_last, f_last = a["w_applied"][last], a["tension"][last]
    return out


def _step_alone(make, rig, limits, ref, rec, replays: int) -> np.ndarray:
    """Per-step time of ``step`` alone: each step's minimum over ``replays`` replays (s)."""
    ctx = ControlContext(rig, limits, ref, rec.meta["period"], rec.meta["duration"])
    obs = _observations(rec)
    best = np.full(len(obs), np.inf)
    for _ in range(replays):
        c = make()
        c.reset(ctx)
        for i, o in enumerate(obs):
            t0 = time.perf_counter()
            c.step(o)
            best[i] = min(best[i], time.perf_counter() - t0)
    return best


def _row(label, rec, times, devs=None) -> dict:
    a = rec.arrays
    med, p95 = _stats_ms(times)
    row = {
        "controller": label,
        "steps": len(times),
        "step_median_ms": med,
        "step_p95_ms": p95,
        "not_ok": int(np.sum(a["ctrl_status"] != "ok")),
        "status": rec.status,
    }
    it = a.get("sig_iterations")
    if it is not None and np.isfinite(it).any():
        row["iter_median"] = float(np.nanmedian(it))
    if devs:
        row["dev_max_N"] = float(np.max(devs))
        row["dev_p95_N"] = float(np.percentile(devs, 95))
    return row


def _peer_variants():
    """(label, factory, kind) of each linear-MPC peer; ``kind`` groups the best-configured."""
    kw = dict(horizon=HORIZON)
    return [
        ("do-mpc, tuned (IPOPT)", lambda: DoMPCLinear(tuned=True, **kw), "do-mpc"),
        ("do-mpc, naive (IPOPT)", lambda: DoMPCLinear(tuned=False, **kw), "do-mpc naive"),
        ("CasADi Opti + qpsol qrqp", lambda: OptiLinear(plugin="qrqp", **kw), "casadi"),
        ("CasADi Opti + qpsol osqp", lambda: OptiLinear(plugin="osqp", **kw), "casadi"),
        ("naive: qpsolvers rebuild", lambda: NaiveLinearMPC(formulation="sparse", solver="osqp",
                                                            **kw), "naive"),
    ]  # fmt: skip


def bench_linear_peers(quick: bool = False, rig_name: str = "two_cable") -> list[dict]:
    """The linear MPC and its peers on one scenario, in one run (see the module docstring).

    Rows: ``controller``, ``steps``, ``step_median_ms``, ``step_p95_ms``, ``not_ok``,
    ``dev_max_N`` / ``dev_p95_N`` (first input vs the exact QP), ``x_peer`` (peer's median step
    over ours), ``kind`` and, for ours, ``alone_median_ms`` / ``alone_p95_ms``.
    """
    duration = 3.0 if quick else 10.0
    peer_duration = 2.0 if quick else 4.0  # the peers take milliseconds a step
    rig, limits, ref = _scenario(rig_name)
    rows = []
    ours = LinearMPC(horizon=HORIZON)
    rec = simulate(rig, limits, ours, ref, duration)
    row = _row("ours: linear condensed active set", rec, rec.step_time)
    row["kind"] = "ours"
    alone = _step_alone(
        lambda: LinearMPC(horizon=HORIZON), rig, limits, ref, rec, 3 if quick else 5
    )
    row["alone_median_ms"], row["alone_p95_ms"] = _stats_ms(alone)
    row["iter_max"] = int(np.nanmax(rec.arrays["sig_iterations"]))
    rows.append(row)
    base, base_alone = row["step_median_ms"], row["alone_median_ms"]
    for label, make, kind in _peer_variants():
        try:
            inner = make()
            timed = _Timed(inner, LinearMPC(horizon=HORIZON))
            prec = simulate(rig, limits, timed, ref, peer_duration)
        except ImportError as exc:  # do-mpc is an optional bench dependency
            rows.append({"controller": label, "status": f"not available: {exc}"})
            continue
        if not timed.times:
            rows.append({"controller": label, "status": f"{prec.status}: {prec.message[:80]}"})
            continue
        r = _row(label, prec, np.array(timed.times), timed.devs)
        r["kind"] = kind
        alone = _step_alone(make, rig, limits, ref, prec, 2 if quick else 3)
        r["alone_median_ms"], r["alone_p95_ms"] = _stats_ms(alone)
        r["x_peer"] = r["step_median_ms"] / base
        r["x_peer_alone"] = r["alone_median_ms"] / base_alone
        if isinstance(inner, DoMPCLinear):
            r["note"] = "compiled NLP" if inner.nlp_compiled else "NLP not compiled"
        rows.append(r)
    return rows


def _exact_first(ctrl: TensionMPC) -> np.ndarray:
    """First tension of the controller's last QP, solved independently (qpOASES)."""
    import casadi as ca
    import scipy.sparse as sp

    P, q, A, l, u = ctrl.last_qp()
    H, Am = ca.DM(sp.csc_matrix(P)), ca.DM(sp.csc_matrix(A))
    key = (H.sparsity().hash(), Am.sparsity().hash())
    cache = _exact_first.__dict__.setdefault("solvers", {})
    if key not in cache:
        cache[key] = ca.conic(
            "exact", "qpoases", {"h": H.sparsity(), "a": Am.sparsity()},
            {"printLevel": "none", "sparse": True, "error_on_fail": False},
        )  # fmt: skip
    S = cache[key]
    big = 1e20
    sol = S(
        h=H, g=q, a=Am, lba=np.where(np.isfinite(l), l, -big), uba=np.where(np.isfinite(u), u, big)
    )
    if not S.stats()["success"]:
        return np.full(ctrl._m, np.nan)
    z = np.asarray(sol["x"]).ravel()
    return z[ctrl._nX : ctrl._nX + ctrl._m]


class _TensionChecked(_Wrapped):
    """Times the tension MPC's step; every ``every``-th step checks its first tension."""

    def __init__(self, inner: TensionMPC, every: int = 10):
        super().__init__(inner)
        self.every = every

    def step(self, obs):
        t0 = time.perf_counter()
        cmd = self.inner.step(obs)
        self.times.append(time.perf_counter() - t0)
        if len(self.times) % self.every == 1 and cmd.status == "ok":
            self.devs.append(float(np.abs(_exact_first(self.inner) - cmd.value).max()))
        return cmd


def bench_tension(quick: bool = False, rig_name: str = "two_cable") -> list[dict]:
    """The tension-space MPC with each QP solver (Clarabel, the default, and OSQP).

    Rows: ``controller``, ``steps``, ``step_median_ms``, ``step_p95_ms``, ``not_ok``,
    ``iter_limit`` (steps that hit the solver's iteration limit), ``iter_median`` /
    ``iter_max``, ``dev_max_N`` / ``dev_p95_N`` (first tension vs qpOASES on the same QP).
    """
    duration = 3.0 if quick else 10.0
    rig, limits, ref = _scenario(rig_name)
    rows = []
    for label, solver in (("tension LTV, Clarabel (default)", "clarabel"),
                          ("tension LTV, OSQP", "osqp")):  # fmt: skip
        chk = _TensionChecked(TensionMPC(horizon=HORIZON, solver=solver))
        rec = simulate(rig, limits, chk, ref, duration)
        a = rec.arrays
        row = _row(label, rec, np.array(chk.times), chk.devs)
        it = a["sig_iterations"]
        alone = _step_alone(
            lambda s=solver: TensionMPC(horizon=HORIZON, solver=s), rig, limits, ref, rec,
            2 if quick else 3,
        )  # fmt: skip
        row["alone_median_ms"], row["alone_p95_ms"] = _stats_ms(alone)
        row["iter_limit"] = int(np.nansum(a["sig_iter_limit"]))
        row["iter_median"] = float(np.median(it))
        row["iter_max"] = int(np.max(it))
        rows.append(row)
    return rows


def bench_other_mpcs(quick: bool = False, rig_name: str = "two_cable") -> list[dict]:
    """Our other MPC variants on the same scenario (per-step time, in the loop)."""
    duration = 3.0 if quick else 10.0
    rig, limits, ref = _scenario(rig_name)
    rows = []
    for label, make in (
        ("linear sparse OSQP (N=30)", lambda: LinearMPC(horizon=30, formulation="sparse",
                                                        solver="osqp")),
        ("linear condensed OSQP (N=30)", lambda: LinearMPC(horizon=30, formulation="condensed",
                                                           solver="osqp")),
        ("nonlinear sqpmethod+qrqp (N=20)", lambda: NonlinearMPC(horizon=20)),
        ("nonlinear IPOPT (N=20)", lambda: NonlinearMPC(horizon=20, solver="ipopt")),
    ):  # fmt: skip
        rec = simulate(rig, limits, make(), ref, duration)
        rows.append(_row(label, rec, rec.step_time))
    return rows


class _SolveClock(LinearMPC):
    """The linear MPC with its QP solve timed alone, every step: OSQP's ``solve()`` (its Python
    API's call: the solve, polish and result) or the active set's ``BoxQP.solve``; what the
    step does around it (the QP's vectors, OSQP's ``warm_start`` and ``update``, the warm
    start's shift, the command) is the step's own."""

    name = "mpc_linear_solve_clock"

    def reset(self, ctx):
        super().reset(ctx)
        self.solve_times: list[float] = []
        target = self._osqp if self._osqp is not None else self._boxqp
        inner, times, clock = target.solve, self.solve_times, time.perf_counter

        def timed(*args, **kwargs):
            t0 = clock()
            out = inner(*args, **kwargs)
            times.append(clock() - t0)
            return out

        target.solve = timed  # on this instance only


#: The linear MPC's step-against-solve gate (issue 27): the median step in the loop within
#: this multiple of the median QP solve alone, measured in the same run.
STEP_GATE = 1.5


def bench_mpc_step(quick: bool = False, case: str = "two_printed") -> list[dict]:
    """The linear MPC's step in the loop against its QP solve alone, on Section IV-B's
    two-cable case ``case`` of ``configs/section4b.yaml`` (its box, reference, 10 ms period,
    N = 30, frozen weights), the section's two rows (condensed, active set) and the same QP on
    OSQP (condensed and sparse forms).

    Rows: ``controller``, ``steps``, ``step_median_us`` (``step`` in the loop, the loop's own
    timing), ``solve_median_us`` (the solver's call alone, :class:`_SolveClock`),
    ``outside_us`` (their difference), ``step_over_solve`` (the ratio of the medians),
    ``gate`` and ``met`` (the section's rows: the controller the study runs), p95s.
    """
    from pathlib import Path

    from ..schemas.study import load_study

    path = Path(__file__).resolve().parents[2] / "configs" / "section4b.yaml"
    runs = {r.label: r for r in load_study(path, ()).runs if r.case == case}
    variants = [
        ("MPC (preview): condensed, active set", "MPC (preview)", {}, True),
        ("MPC (no preview): condensed, active set", "MPC (no preview)", {}, True),
        ("MPC (preview) on OSQP, condensed", "MPC (preview)", {"solver": "osqp"}, False),
        ("MPC (preview) on OSQP, sparse", "MPC (preview)",
         {"formulation": "sparse", "solver": "osqp"}, False),
    ]  # fmt: skip
    rows = []
    for label, row_label, over, gated in variants:
        sc = runs[row_label].spec
        rig, limits, ctrl, ref = sc.build(str(path), {}, None, checked=True)
        clock = _SolveClock(ctrl.params, **over)
        duration = min(sc.duration, 3.0) if quick else sc.duration
        rec = simulate(rig, limits, clock, ref, duration, sc.dt, period=sc.period, hold=sc.hold)
        step, solve = rec.step_time * 1e6, np.array(clock.solve_times) * 1e6
        ratio = float(np.median(step) / np.median(solve))
        rows.append(
            {
                "controller": label,
                "steps": int(step.size),
                "step_median_us": float(np.median(step)),
                "solve_median_us": float(np.median(solve)),
                "outside_us": float(np.median(step) - np.median(solve)),
                "step_over_solve": ratio,
                "gate": f"<= {STEP_GATE:g}" if gated else "",
                "met": ("yes" if ratio <= STEP_GATE else "NO") if gated else "",
                "step_p95_us": float(np.percentile(step, 95)),
                "solve_p95_us": float(np.percentile(solve, 95)),
                "status": rec.status,
            }
        )
    return rows


def floors(linear: list[dict], tension: list[dict]) -> list[dict]:
    """The issue's floors, each with its measured value and whether it holds (in this run)."""
    ours = next(r for r in linear if r.get("kind") == "ours")

    def best(kind):
        cands = [r for r in linear if r.get("kind") == kind and "alone_median_ms" in r]
        return min(cands, key=lambda r: r["alone_median_ms"]) if cands else None

    out = []

    def add(what, value, limit, holds, note=""):
        out.append({"floor": what, "measured": value, "limit": limit,
                    "holds": "yes" if holds else "NO", "note": note})  # fmt: skip

    t = next((r for r in tension if "Clarabel" in r["controller"]), None)
    if t is not None:
        add(
            "tension MPC median step, ms", t["step_median_ms"], "<= 1.5", t["step_median_ms"] <= 1.5
        )
        add("tension MPC median step alone (min of replays), ms", t["alone_median_ms"],
            "<= 1.5", t["alone_median_ms"] <= 1.5)  # fmt: skip
        add("tension MPC p95 step in the loop, ms", t["step_p95_ms"], "<= 3",
            t["step_p95_ms"] <= 3.0, "includes this machine's scheduling noise")  # fmt: skip
        add("tension MPC p95 step alone (min of replays), ms", t["alone_p95_ms"], "<= 3",
            t["alone_p95_ms"] <= 3.0)  # fmt: skip
        add("tension MPC failed steps", t["not_ok"], "0", t["not_ok"] == 0)
        dev = t.get("dev_max_N", np.nan)
        add("tension MPC first tension vs qpOASES, N", dev, "<= 1e-3", dev <= 1e-3)
    add("linear MPC p95 step in the loop, ms", ours["step_p95_ms"], "<= 0.2",
        ours["step_p95_ms"] <= 0.2, "includes this machine's scheduling noise")  # fmt: skip
    add("linear MPC p95 step alone (min of replays), ms", ours["alone_p95_ms"], "<= 0.2",
        ours["alone_p95_ms"] <= 0.2)  # fmt: skip
    # Against the fastest peer of each kind, whatever its accuracy (the harder comparison:
    # CasADi's OSQP is faster than its exact qrqp but ~5e-3 N off).
    for kind, limit in (("do-mpc", 30.0), ("casadi", 5.0)):
        b = best(kind)
        if b is None:
            add(f"x faster than the best {kind}", np.nan, f">= {limit:g}", False, "peer missing")
            continue
        add(f"x faster than the best {kind} ({b['controller']}), step alone",
            b["x_peer_alone"], f">= {limit:g}", b["x_peer_alone"] >= limit)  # fmt: skip
        add(f"x faster than the best {kind} ({b['controller']}), in the loop",
            b["x_peer"], f">= {limit:g}", b["x_peer"] >= limit,
            "both sides in one run under the same load")  # fmt: skip
    return out


def bench_mpc(quick: bool = False) -> dict[str, list[dict]]:
    """Every MPC table of the bench, by title."""
    linear = bench_linear_peers(quick)
    tension = bench_tension(quick)
    return {
        "MPC: linear MPC against its peers (two_cable, same QP)": linear,
        "MPC: tension-space MPC (two_cable)": tension,
        "MPC: floors of issue 15 (this run)": floors(linear, tension),
        "MPC: other variants (two_cable)": bench_other_mpcs(quick),
        "MPC: do-mpc tuned options": [
            {"option": k, "value": str(v), "why": why} for k, (v, why) in DOMPC_TUNED.items()
        ]
        + [
            {
                "option": "tvp",
                "value": "one vectorised assignment",
                "why": "do-mpc's struct filled entry by entry costs ~3.5 ms a step",
            },
            {
                "option": "compile_nlp",
                "value": "when gcc is found",
                "why": "do-mpc docs: 'may accelerate the optimization'",
            },
            {
                "option": "ipopt.linear_solver",
                "value": "mumps (MA27 not installable)",
                "why": "do-mpc docs recommend HSL MA27; it is not on PyPI",
            },
            {
                "option": "store_lagr_multiplier / store_solver_stats",
                "value": "False / success",
                "why": "less do-mpc bookkeeping per step",
            },
        ],  # fmt: skip
    }


def to_markdown(tables: dict[str, list[dict]]) -> str:
    """The tables as Markdown."""
    from .suite import table_markdown

    return "\n".join(f"## {t}\n\n{table_markdown(rows)}\n" for t, rows in tables.items())


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs")
    args = ap.parse_args(argv)
    from ..runs._threads import single_threaded_blas

    single_threaded_blas()  # as `cdr-study bench` does: small matrices run fastest on one thread
    print(to_markdown(bench_mpc(quick=args.quick)))


if __name__ == "__main__":
    main()
