"""Benchmark of the MPCs on the Section IV-B scenarios: per-step solve time and run wall time.

``python -m study.bench_mpc [--quick]`` prints a Markdown table. Scenarios (a documented
choice; the paper prints no trajectory): two-cable rig with the paper's box
``28.9 <= w_z <= 29.42 N``; four-cable rig with ``28.34 <= w_z <= 29.60 N`` (a feasible variant
of the printed 29.34 N, which is below the weight); reference = a 10 cm quintic lift of z over
2 s (t = 1..3 s) plus a 5 cm, 0.1 Hz x sinusoid; 10 s runs (2 s with ``quick``), plant at 1 ms
with tension hold, MPC at 10 ms.

"step" times are the wall clock around the whole ``controller.step`` (reference sampling,
vector updates, solve, fallback logic); "solver" is the solver's own timing. The naive variant
rebuilds the linear MPC's sparse matrices every step and solves through qpsolvers (OSQP, same
tolerances); the do-mpc variant (when do-mpc is installed: ``pip install 'cdr-study[bench]'``)
poses the same problem to do-mpc (same discrete ZOH model ``m p'' = w + m g`` at 10 ms,
horizon 30, weights, terminal DARE weight, feed-forward input reference and box) and solves it
with do-mpc's IPOPT. ``x_naive`` and ``x_dompc`` are the ratios of their median step time to
the default linear MPC's (condensed, exact active set) on the same scenario, in the same run.
``acc_max_N`` / ``acc_p95_N`` are the largest and 95th-percentile per-step difference (N)
between the sparse OSQP MPC's command and the exact QP solution (the condensed active-set
solver, replaying the same observations): the solver's accuracy.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from controllers._qp import solve_qpsolvers
from controllers.base import Command
from controllers.mpc_linear import LinearMPC
from controllers.mpc_nonlinear import NonlinearMPC
from controllers.mpc_tension import TensionMPC
from plants import BoxLimit, Limits, Quintic, Sinusoid, Stack, make_rig

from .simulate import simulate

__all__ = ["bench_mpc", "SCENARIOS", "NaiveLinearMPC", "DoMPCLinear"]

SCENARIOS = {
    "two_cable": dict(z0=0.78, box=(28.9, 29.42)),
    "four_cable": dict(z0=0.60, box=(28.34, 29.60)),
}


class NaiveLinearMPC(LinearMPC):
    """The same sparse QP, but its matrices rebuilt every step and solved through qpsolvers."""

    name = "mpc_linear_naive"

    def _solve(self, q, l, u):
        Q, R = np.diag(self._qd), np.diag(self._rd)
        self._setup_sparse(Q, R, self._QN)  # rebuild P and A from scratch
        return solve_qpsolvers(
            self._P,
            q,
            self._Aqp,
            l,
            u,
            "osqp",
            eps_abs=1e-6,
            eps_rel=1e-6,
            polishing=True,
            verbose=False,
        )


class DoMPCLinear(LinearMPC):
    """The linear MPC's problem built and solved by do-mpc (IPOPT through CasADi)."""

    name = "mpc_linear_dompc"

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
        mpc.settings.nlpsol_opts = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": 0,
        }
        Q, R, QN = ca.DM(np.diag(self._qd)), ca.DM(np.diag(self._rd)), ca.DM(self._QN)
        ex, eu, eN = x - r, w - ur, x - rN
        # Same cost as the QP (up to a constant): stages k = 0..N-1 on (x_k, w_k), terminal
        # x_N; the k = 0 state term is constant (x_0 is the measurement).
        mpc.set_objective(lterm=0.5 * (ex.T @ Q @ ex + eu.T @ R @ eu), mterm=0.5 * (eN.T @ QN @ eN))
        mpc.set_rterm(w=np.zeros(n))
        lo, hi = ctx.box_bounds(0.0)
        lo_f, hi_f = np.where(np.isfinite(lo), lo, -1e9), np.where(np.isfinite(hi), hi, 1e9)
        mpc.bounds["lower", "_u", "w"] = lo_f
        mpc.bounds["upper", "_u", "w"] = hi_f
        self._tvp = mpc.get_tvp_template()
        mpc.set_tvp_fun(lambda t_now: self._tvp)
        mpc.setup()
        self._mpc, self._started = mpc, False

    def step(self, obs):
        from controllers._qp import horizon_reference, wrench_reference

        prm, N = self.params, self._N
        ref = horizon_reference(self._ctx, obs, self._times, prm.preview, prm.extrapolation)
        Rx = np.hstack((ref.p, ref.v))  # (N+1, 2n), stage k at t + k h
        Ur = wrench_reference(prm.input_reference, self._ctx.rig, ref.a[:N])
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
        ok = self._mpc.solver_stats.get("success", True)
        lo, hi = self._ctx.box_bounds(obs.t)
        w = np.minimum(np.maximum(w, lo), hi)
        return Command(w, "wrench", "ok" if ok else "failed", solve, {"fallback": 0.0})


def _accuracy(rig, limits, ref, rec, horizon: int = 30) -> tuple[float, float]:
    """Largest and 95th-percentile per-step |w| difference (N), sparse OSQP MPC vs exact QP.

    Replays the run's observations (its recorded states and delivered forces) through a fresh
    sparse OSQP MPC (the same sequence of solves and warm starts as in the run) and through the
    condensed active-set MPC (an exact solver of the same QP).
    """
    from controllers.base import ControlContext, Observation
    from plants import RefSample

    fast = LinearMPC(horizon=horizon, formulation="sparse", solver="osqp")
    exact = LinearMPC(horizon=horizon, formulation="condensed", solver="active_set")
    h = rec.meta["period"]
    ctx = ControlContext(rig, limits, ref, h, rec.meta["dt"], rec.meta["duration"], "tension")
    fast.reset(ctx)
    exact.reset(ctx)
    a = rec.arrays
    ratio = int(round(h / rec.meta["dt"]))
    diffs = []
    w_last = np.full(rig.n_dof, np.nan)
    f_last = np.full(rig.n_cables, np.nan)
    for j, k in enumerate(range(0, a["t"].size, ratio)):
        r = RefSample(a["xd"][k], a["xd_dot"][k], a["xd_ddot"][k])
        obs = Observation(j, a["t"][k], a["x"][k], a["xdot"][k], r, w_last, f_last)
        wf = np.asarray(fast.step(obs).value)
        we = np.asarray(exact.step(obs).value)
        diffs.append(float(np.abs(wf - we).max()))
        w_last, f_last = a["w_applied"][k], a["tension"][k]
    return float(np.max(diffs)), float(np.percentile(diffs, 95))


def _variants():
    return [
        (  # the default: the reference of the ratio columns
            "linear condensed active-set (N=30)",
            lambda: LinearMPC(horizon=30, formulation="condensed", solver="active_set"),
        ),
        (
            "linear sparse OSQP (N=30)",
            lambda: LinearMPC(horizon=30, formulation="sparse", solver="osqp"),
        ),
        (
            "linear condensed OSQP (N=30)",
            lambda: LinearMPC(horizon=30, formulation="condensed", solver="osqp"),
        ),
        (
            "linear naive qpsolvers rebuild (N=30)",
            lambda: NaiveLinearMPC(horizon=30, formulation="sparse", solver="osqp"),
        ),
        ("linear do-mpc IPOPT (N=30)", lambda: DoMPCLinear(horizon=30)),
        ("tension LTV OSQP (N=30)", lambda: TensionMPC(horizon=30)),
        ("nonlinear sqpmethod+qrqp (N=20)", lambda: NonlinearMPC(horizon=20)),
        ("nonlinear IPOPT (N=20)", lambda: NonlinearMPC(horizon=20, solver="ipopt")),
    ]


def _scenario(rig_name: str):
    sc = SCENARIOS[rig_name]
    rig = make_rig(rig_name)
    z0 = sc["z0"]
    ref = Stack((Sinusoid(0.0, 0.05, 0.1), Quintic(z0, z0 + 0.1, 1.0, 3.0)))
    box = BoxLimit([-np.inf, sc["box"][0]], [np.inf, sc["box"][1]])
    return rig, Limits(box=box), ref


def bench_mpc(quick: bool = False) -> list[dict]:
    """Run every MPC variant on both scenarios; one dict per (scenario, variant).

    Keys: scenario, controller, steps, step_median_ms, step_p95_ms, solver_median_ms,
    run_wall_s, max_err_x_mm, max_err_z_mm, not_ok (control steps whose status was not "ok"),
    fallbacks.
    """
    duration = 2.0 if quick else 10.0
    rows = []
    for rig_name in SCENARIOS:
        rig, limits, ref = _scenario(rig_name)
        base = None
        for label, make in _variants():
            try:
                ctrl = make()
            except ImportError as exc:  # do-mpc is an optional bench dependency
                rows.append({"scenario": rig_name, "controller": label, "status": str(exc)})
                continue
            # do-mpc takes tens of ms a step: a shorter run (same scenario) keeps the bench short.
            dur = min(duration, 3.0) if isinstance(ctrl, DoMPCLinear) else duration
            try:
                t0 = time.perf_counter()
                rec = simulate(rig, limits, ctrl, ref, dur)
                wall = time.perf_counter() - t0
            except ImportError as exc:
                rows.append({"scenario": rig_name, "controller": label, "status": str(exc)})
                continue
            a = rec.arrays
            if a["t"].size == 0:  # stopped at its first step: nothing to time
                rows.append(
                    {
                        "scenario": rig_name,
                        "controller": label,
                        "status": f"{rec.status}: {rec.message.splitlines()[0]}",
                    }
                )
                continue
            st = a["solve_time"] * 1e3
            err = np.abs(a["x"] - a["xd"]).max(axis=0) * 1e3
            row = {
                "scenario": rig_name,
                "controller": label,
                "steps": int(st.size),
                "step_median_ms": float(np.median(st)),
                "step_p95_ms": float(np.percentile(st, 95)),
                "solver_median_ms": float(np.nanmedian(a["solver_time"]) * 1e3),
                "run_wall_s": wall,
                "max_err_x_mm": float(err[0]),
                "max_err_z_mm": float(err[1]),
                "not_ok": int(np.sum(a["ctrl_status"] != "ok")),
                "fallbacks": int(np.nansum(a["sig_fallback"])),
                "status": rec.status,
            }
            if "sparse OSQP" in label:
                row["acc_max_N"], row["acc_p95_N"] = _accuracy(rig, limits, ref, rec)
            if base is None:  # the first variant, the default linear MPC, is the reference
                base = row["step_median_ms"]
            if isinstance(ctrl, NaiveLinearMPC):
                row["x_naive"] = row["step_median_ms"] / base
            if isinstance(ctrl, DoMPCLinear):
                row["x_dompc"] = row["step_median_ms"] / base
            rows.append(row)
    return rows


def to_markdown(rows: list[dict]) -> str:
    """The rows as a Markdown table."""
    head = (
        "| scenario | controller | step median ms | step p95 ms | solver median ms | "
        "run wall s | max err x mm | max err z mm | not ok | fallbacks |"
    )
    lines = [head, "|" + "---|" * 10]
    for r in rows:
        if "steps" not in r:
            lines.append(f"| {r['scenario']} | {r['controller']} | {r['status']} |")
            continue
        lines.append(
            f"| {r['scenario']} | {r['controller']} | {r['step_median_ms']:.3f} | "
            f"{r['step_p95_ms']:.3f} | {r['solver_median_ms']:.3f} | {r['run_wall_s']:.2f} | "
            f"{r['max_err_x_mm']:.2f} | {r['max_err_z_mm']:.2f} | {r['not_ok']} | "
            f"{r['fallbacks']} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 s runs instead of 10 s")
    args = ap.parse_args(argv)
    print(to_markdown(bench_mpc(quick=args.quick)))


if __name__ == "__main__":
    main()
