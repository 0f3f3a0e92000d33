"""Linear (generalised-force) MPC: exact QP solutions, LQR agreement, limits, tracking."""

import numpy as np
import pytest

from controllers.base import ControlContext, Observation
from controllers.mpc_linear import LinearMPC
from controllers.registry import resolve
from plants import BoxLimit, Limits, Quintic, Schedule, Sinusoid, Stack, make_rig
from study.loop import simulate

Z0 = {"two_cable": 0.78, "four_cable": 0.6}
VARIANTS = [("sparse", "osqp"), ("condensed", "active_set"), ("condensed", "osqp")]


def _ref(rig_name, amp=0.05):
    z0 = Z0[rig_name]
    return Stack((Sinusoid(0.0, amp, 0.2), Quintic(z0, z0 + 0.1, 0.3, 1.3)))


def _obs(ref, t, rng, k=0):
    s = ref.sample(t)
    return Observation(
        k,
        t,
        s.p + rng.normal(0, 0.01, 2),
        s.v + rng.normal(0, 0.05, 2),
        s,
        np.full(2, np.nan),
        np.full(2, np.nan),
    )


def _x0(ref):
    s = ref.sample(0.0)
    return np.concatenate((s.p, s.v))


@pytest.mark.parametrize("formulation,solver", VARIANTS)
def test_qp_matches_clarabel_on_random_states(formulation, solver):
    """First input within 1e-2 N  of an interior-point
    solution of the same QP, with the tight paper box active."""
    rig = make_rig("two_cable")
    ref = _ref("two_cable")
    box = BoxLimit([-np.inf, 28.9], [np.inf, 29.42])
    ctx = ControlContext(rig, Limits(box=box), ref, 0.01, 3.0)
    mpc = LinearMPC(formulation=formulation, solver=solver)
    exact = LinearMPC(
        formulation="sparse",
        solver="clarabel",
        solver_options={"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11, "tol_feas": 1e-11},
    )
    mpc.reset(ctx)
    exact.reset(ctx)
    n_active = 0
    # Several seeds: with OSQP's tolerances at 1e-6, one seed in four had a first input off by
    # ~0.1 N (an unpolished sparse solve); a single lucky seed would not show it.
    draws = [(seed, i) for seed in range(6) for i in range(6)]
    for k, (seed, i) in enumerate(draws):
        rng = np.random.default_rng(1000 * seed + i)
        obs = _obs(ref, rng.uniform(0, 2.0), rng, k=k)
        res, const, *_ = mpc.solve_qp(obs)
        ref_res, ref_const, *_ = exact.solve_qp(obs)
        assert res.ok and ref_res.ok
        U = res.x[mpc._u0 : mpc._u0 + 60].reshape(30, 2)
        Ue = ref_res.x[exact._u0 : exact._u0 + 60].reshape(30, 2)
        assert np.abs(U[0] - Ue[0]).max() < 1e-2
        # The plan's tail is weakly determined (flat cost): OSQP's first input is accurate, its
        # tail only to ~0.1 N (cost to ~1 %); the active-set solution is exact throughout.
        J, Je = res.obj + const, ref_res.obj + ref_const
        assert abs(J - Je) <= (1e-6 if solver == "active_set" else 2e-2) * (1.0 + abs(Je))
        n_active += int(
            np.any(np.isclose(Ue[:, 1], 29.42, atol=1e-5))
            or np.any(np.isclose(Ue[:, 1], 28.9, atol=1e-5))
        )
    assert n_active >= 6  # the test exercises the constraints, not just the unconstrained case


def _riccati_first_input(A, B, c, Q, QN, R, r, ur, x0):
    """Finite-horizon LQR with affine dynamics and tracking targets, by backward recursion.

    Minimises 1/2 sum_{k=1..N} (x_k - r_k)'Q_k(x_k - r_k) + 1/2 sum_{k<N} (u_k-ur_k)'R(u_k-ur_k)
    with x+ = A x + B u + c; r is (N+1, nx) (row 0 unused), ur (N, nu).
    """
    N = ur.shape[0]
    P, s = QN.copy(), -QN @ r[N]
    for k in range(N - 1, -1, -1):
        S = R + B.T @ P @ B
        K = np.linalg.solve(S, B.T @ P @ A)
        kff = np.linalg.solve(S, R @ ur[k] - B.T @ (P @ c + s))
        Acl, d = A - B @ K, B @ kff + c
        P_new = K.T @ R @ K + Acl.T @ P @ Acl
        s_new = -K.T @ R @ (kff - ur[k]) + Acl.T @ (P @ d + s)
        if k >= 1:
            P_new, s_new = P_new + Q, s_new - Q @ r[k]
        P, s = P_new, s_new
    return -K @ x0 + kff


@pytest.mark.parametrize("formulation,solver", VARIANTS)
@pytest.mark.parametrize("input_reference", ["feedforward", "hover"])
def test_unlimited_first_input_matches_riccati(formulation, solver, input_reference):
    rig = make_rig("four_cable")
    ref = _ref("four_cable")
    ctx = ControlContext(rig, Limits(), ref, 0.01, 3.0)
    mpc = LinearMPC(
        formulation=formulation,
        solver=solver,
        horizon=25,
        input_reference=input_reference,
        q_vel=[50.0, 80.0],
    )
    mpc.reset(ctx)
    h, N, m = 0.01, 25, rig.mass
    eye, Z = np.eye(2), np.zeros((2, 2))
    A = np.block([[eye, h * eye], [Z, eye]])  # written out again, independently
    B = np.vstack((h * h / (2 * m) * eye, h / m * eye))
    c = np.concatenate((h * h / 2 * rig.g_vec, h * rig.g_vec))
    Q = np.diag([1e4, 1e4, 50.0, 80.0])
    R = 1e-2 * eye
    rng = np.random.default_rng(3)
    for i in range(5):
        obs = _obs(ref, rng.uniform(0, 1.5), rng, k=i)
        cmd = mpc.step(obs)
        tk = obs.t + h * np.arange(N + 1)
        s = ref.sample(tk)
        r = np.hstack((s.p, s.v))
        ur = (
            m * (s.a[:N] - rig.g_vec)
            if input_reference == "feedforward"
            else np.tile(-m * rig.g_vec, (N, 1))
        )
        u0 = _riccati_first_input(A, B, c, Q, mpc._QN, R, r, ur, np.concatenate((obs.p, obs.v)))
        np.testing.assert_allclose(cmd.value, u0, atol=1e-3)
        assert cmd.status == "ok"


def test_commands_never_exceed_a_time_varying_box():
    rig = make_rig("two_cable")
    ref = _ref("two_cable", amp=0.1)
    lower = Schedule([0.0, 1.0], [[-3.0, 28.9], [-1.0, 28.9]])
    upper = Schedule([0.0, 1.0], [[3.0, 29.8], [1.0, 29.42]])
    box = BoxLimit(lower, upper)

    class RawPlan(LinearMPC):
        """Keeps the QP's own first input, before the command's final clip to the box."""

        def solve_qp(self, obs):
            out = super().solve_qp(obs)
            res, _, lo, hi = out
            if res.ok:  # lo, hi are the controller's arrays, rewritten every step: copies
                first = res.x[self._u0 : self._u0 + self._n].copy()
                self.raw.append((first, lo[0].copy(), hi[0].copy()))
            return out

    for formulation, solver in VARIANTS:
        mpc = RawPlan(formulation=formulation, solver=solver)
        mpc.raw = []
        rec = simulate(rig, Limits(box=box), mpc, ref, 2.0, x0=_x0(ref))
        a = rec.arrays
        assert rec.status == "ok"
        # At each control instant (the command is held; the actuator boxes it in between).
        w, lo, hi = a["w_cmd"][::10], a["box_lower"][::10], a["box_upper"][::10]
        assert np.all(w >= lo - 1e-12) and np.all(w <= hi + 1e-12)
        assert np.any(np.isclose(w, hi))  # the limit was reached
        # The QP itself honours the time-varying box (the clip only removes solver tolerance).
        assert len(mpc.raw) > 150
        for u0, l0, h0 in mpc.raw:
            assert np.all(u0 >= l0 - 1e-5) and np.all(u0 <= h0 + 1e-5)


def test_solver_failure_falls_back_and_stays_in_bounds():
    rig = make_rig("two_cable")
    ref = _ref("two_cable")
    box = BoxLimit([-np.inf, 28.9], [np.inf, 29.42])
    mpc = LinearMPC(
        formulation="sparse", solver="osqp", solver_options={"max_iter": 3, "check_termination": 1}
    )
    rec = simulate(rig, Limits(box=box), mpc, ref, 1.0, x0=_x0(ref))
    a = rec.arrays
    assert rec.status == "ok"
    assert "max_iter" in set(a["ctrl_status"])
    assert np.all(a["sig_fallback"][a["ctrl_status"] != "ok"] == 1.0)
    assert np.all(a["w_cmd"] >= a["box_lower"] - 1e-12)
    assert np.all(a["w_cmd"] <= a["box_upper"] + 1e-12)


@pytest.mark.parametrize("rig_name", ["two_cable", "four_cable"])
def test_unlimited_tracking_within_1mm(rig_name):
    rig = make_rig(rig_name)
    ref = _ref(rig_name)
    rec = simulate(rig, None, LinearMPC.preset(rig_name), ref, 2.0, x0=_x0(ref))
    a = rec.arrays
    assert rec.status == "ok"
    assert np.abs(a["x"] - a["xd"]).max() < 1e-3
    assert set(a["ctrl_status"]) == {"ok"}
    assert np.all(np.isfinite(a["solver_time"]))


def test_preview_switch_changes_the_plan_only_through_the_reference():
    """Without preview, a constant-acceleration extrapolation of the present sample is used;
    on a reference that is itself constant-acceleration both views coincide."""
    rig = make_rig("two_cable")
    ref = Stack((Quintic(-0.1, 0.1, 0.0, 100.0), Quintic(0.7, 0.8, 0.0, 100.0)))
    ctx = ControlContext(rig, Limits(), ref, 0.01, 1.0)
    rng = np.random.default_rng(0)
    obs = _obs(ref, 50.0, rng)  # mid-move: a ~ 0, v ~ constant
    a, b, c = (
        LinearMPC(preview=p, extrapolation=e)
        for p, e in [(True, "acceleration"), (False, "acceleration"), (False, "hold")]
    )
    for mpc in (a, b, c):
        mpc.reset(ctx)
    wa, wb, wc = (m.step(obs).value for m in (a, b, c))
    np.testing.assert_allclose(wa, wb, atol=1e-4)
    assert np.abs(wa - wc).max() > 1e-3


def test_registry_params_and_presets():
    cls = resolve("mpc_linear")
    assert cls is LinearMPC
    mpc = cls(
        {"horizon": 10, "q_pos": [1e3, 2e3], "solver": "active_set", "formulation": "condensed"}
    )
    assert mpc.period == 0.01
    with pytest.raises(ValueError):
        cls({"horizon": 10, "typo": 1})
    with pytest.raises(ValueError):
        cls({"solver": "active_set", "formulation": "sparse"})  # needs the condensed form
    assert LinearMPC.preset("one_cable").params.r == 1e-1


def test_box_qp_sequence_matches_an_interior_point_solver():
    """BoxQP carries its inverse through rank-one updates and across solves; over a drifting
    sequence of box QPs (the working set changes by a few bounds each time, as in an MPC) every
    solution satisfies the KKT conditions and matches Clarabel, including after many updates."""
    import scipy.sparse as sp

    from controllers._qp import BoxQP, solve_qpsolvers

    rng = np.random.default_rng(3)
    n = 40
    M = rng.normal(size=(n, n))
    H = M @ M.T + n * np.eye(n)
    qp = BoxQP(H)
    f = rng.normal(size=n) * 20
    lo, hi = -np.ones(n), np.ones(n)
    x, iters_seen = None, 0
    for k in range(60):
        f = f + rng.normal(size=n) * 4  # drift: the active set changes a little each time
        x, it, ok, obj = qp.solve(f, lo, hi, x)
        assert ok
        iters_seen += it
        g = H @ x + f
        free = (x > lo + 1e-12) & (x < hi - 1e-12)
        assert np.all(x >= lo) and np.all(x <= hi)
        assert np.abs(g[free]).max(initial=0.0) < 1e-8 * (1 + np.abs(f).max())
        assert np.all(g[x <= lo] >= -1e-8) and np.all(g[x >= hi] <= 1e-8)
        assert abs(obj - (0.5 * x @ H @ x + f @ x)) < 1e-9 * (1 + abs(obj))
        if k % 10 == 0:
            ref = solve_qpsolvers(
                sp.csc_matrix(H),
                f,
                sp.eye(n, format="csc"),
                lo,
                hi,
                "clarabel",
                tol_gap_abs=1e-12,
                tol_gap_rel=1e-12,
                tol_feas=1e-12,
            )
            np.testing.assert_allclose(x, ref.x, atol=1e-6)
    assert iters_seen > 60  # the sequence exercised working-set changes, not just warm hits


def test_reference_table_windows_equal_direct_sampling():
    """The MPCs slice their preview from a table sampled once on the control grid; each window
    must be the reference sampled at t + k h, and a time off the grid must not use the table."""
    from controllers._qp import ReferenceTable

    rig = make_rig("two_cable")
    ref = _ref("two_cable")
    ctx = ControlContext(rig, Limits(), ref, 0.01, 2.0)
    table = ReferenceTable(ctx, 30)
    times = 0.01 * np.arange(31)
    for j in (0, 1, 57, 200):
        t = j * 0.01
        win, direct = table.window(t), ref.sample(t + times)
        for a, b in zip(win, direct, strict=True):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    assert table.window(0.5 + 1e-4) is None
