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
tolerances), for the ratio.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from controllers._qp import solve_qpsolvers
from controllers.mpc_linear import LinearMPC
from controllers.mpc_nonlinear import NonlinearMPC
from controllers.mpc_tension import TensionMPC
from plants import BoxLimit, Limits, Quintic, Sinusoid, Stack, make_rig

from .simulate import simulate

__all__ = ["bench_mpc", "SCENARIOS", "NaiveLinearMPC"]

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


def _variants():
    return [
        ("linear sparse OSQP (N=30)", lambda: LinearMPC(horizon=30)),
        (
            "linear condensed active-set (N=30)",
            lambda: LinearMPC(horizon=30, formulation="condensed", solver="active_set"),
        ),
        ("linear naive qpsolvers rebuild (N=30)", lambda: NaiveLinearMPC(horizon=30)),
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
        for label, make in _variants():
            ctrl = make()
            t0 = time.perf_counter()
            rec = simulate(rig, limits, ctrl, ref, duration)
            wall = time.perf_counter() - t0
            a = rec.arrays
            st = a["solve_time"] * 1e3
            err = np.abs(a["x"] - a["xd"]).max(axis=0) * 1e3
            rows.append(
                {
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
            )
    return rows


def to_markdown(rows: list[dict]) -> str:
    """The rows as a Markdown table."""
    head = (
        "| scenario | controller | step median ms | step p95 ms | solver median ms | "
        "run wall s | max err x mm | max err z mm | not ok | fallbacks |"
    )
    lines = [head, "|" + "---|" * 10]
    for r in rows:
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
