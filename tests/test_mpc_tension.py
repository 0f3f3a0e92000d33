"""Tension-space LTV MPC and nonlinear MPC: QP cross-check, bounds, tracking, agreement."""

import numpy as np
import pytest

from controllers.base import ControlContext, Observation
from controllers.mpc_nonlinear import NonlinearMPC
from controllers.mpc_tension import TensionMPC
from plants import BoxLimit, Limits, Quintic, Schedule, Sinusoid, Stack, TensionLimit, make_rig
from study.loop import simulate

Z0 = {"two_cable": 0.78, "four_cable": 0.6}


def _ref(rig_name):
    z0 = Z0[rig_name]
    return Stack((Sinusoid(0.0, 0.05, 0.2), Quintic(z0, z0 + 0.1, 0.3, 1.3)))


def _x0(ref):
    s = ref.sample(0.0)
    return np.concatenate((s.p, s.v))


def _near_reference(ref, k: int, t: float, rng, sd_p: float, sd_v: float) -> Observation:
    """Step ``k`` at ``t`` s of a four-cable run: the reference plus Gaussian noise (sd m and
    m/s) on the position and velocity; nothing applied yet."""
    s = ref.sample(t)
    return Observation(
        k,
        t,
        s.p + rng.normal(0, sd_p, 2),
        s.v + rng.normal(0, sd_v, 2),
        s,
        np.full(2, np.nan),
        np.full(4, np.nan),
    )


class Recorder:
    """Wraps a controller and keeps every command it returns (the record keeps W F only)."""

    def __init__(self, inner):
        self.inner, self.commands = inner, []

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def step(self, obs):
        cmd = self.inner.step(obs)
        self.commands.append(np.array(cmd.value))
        return cmd


def test_tension_qp_matches_clarabel():
    rig = make_rig("four_cable")
    ref = _ref("four_cable")
    box = BoxLimit([-np.inf, 28.34], [np.inf, 29.60])
    ctx = ControlContext(rig, Limits(box=box), ref, 0.01, 2.0)
    a = TensionMPC(horizon=15, linearize="reference")
    b = TensionMPC(
        horizon=15,
        linearize="reference",
        solver="clarabel",
        solver_options={"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11, "tol_feas": 1e-11},
    )
    a.reset(ctx)
    b.reset(ctx)
    rng = np.random.default_rng(5)
    for k in range(6):
        t = rng.uniform(0, 1.5)
        obs = _near_reference(ref, k, t, rng, 0.005, 0.03)
        ca, cb = a.step(obs), b.step(obs)
        assert ca.status == "ok" and cb.status == "ok"
        np.testing.assert_allclose(ca.value, cb.value, atol=1e-3)


@pytest.mark.parametrize("cls", [TensionMPC, NonlinearMPC])
def test_tensions_stay_in_time_varying_bounds(cls):
    rig = make_rig("two_cable")
    ref = _ref("two_cable")
    # A sagging battery: the tension cap falls from 40 N to 23.0 N (just under hover's 23.4).
    lim = TensionLimit(2.0, Schedule([0.0, 1.0], [[40.0, 40.0], [23.0, 23.0]]), n_cables=2)
    ctrl = Recorder(cls(horizon=10))
    rec = simulate(rig, Limits(tension=lim), ctrl, ref, 1.5, x0=_x0(ref))
    assert rec.status == "ok"
    F = np.array(ctrl.commands)
    lo, hi = rec.arrays["tension_lower"][::10], rec.arrays["tension_upper"][::10]
    assert np.all(F >= lo - 1e-12) and np.all(F <= hi + 1e-12)
    assert np.any(np.isclose(F, hi))  # the cap was reached


@pytest.mark.parametrize("rig_name", ["two_cable", "four_cable"])
def test_unlimited_tracking_within_1mm(rig_name):
    rig = make_rig(rig_name)
    ref = _ref(rig_name)
    rec = simulate(rig, None, TensionMPC.preset(rig_name, horizon=20), ref, 1.5, x0=_x0(ref))
    a = rec.arrays
    assert rec.status == "ok" and set(a["ctrl_status"]) == {"ok"}
    assert np.abs(a["x"] - a["xd"]).max() < 1e-3


@pytest.mark.parametrize("rig_name", ["two_cable", "four_cable"])
def test_tension_and_nonlinear_mpc_agree_unlimited(rig_name):
    rig = make_rig(rig_name)
    ref = _ref(rig_name)
    kw = dict(horizon=15)
    ra = simulate(rig, None, TensionMPC(**kw), ref, 1.5, x0=_x0(ref)).arrays
    rb = simulate(rig, None, NonlinearMPC(**kw), ref, 1.5, x0=_x0(ref)).arrays
    assert set(rb["ctrl_status"]) == {"ok"}
    assert np.abs(ra["tension"] - rb["tension"]).max() < 0.05  # N
    assert np.abs(ra["x"] - rb["x"]).max() < 1e-4  # m
    assert np.abs(rb["x"] - rb["xd"]).max() < 1e-3


def test_nonlinear_ipopt_and_sqp_agree_with_a_box():
    rig = make_rig("two_cable")
    ref = _ref("two_cable")
    box = BoxLimit([-np.inf, 28.9], [np.inf, 29.42])
    ctx = ControlContext(rig, Limits(box=box), ref, 0.01, 2.0)
    s = ref.sample(0.5)
    obs = Observation(
        0, 0.5, s.p - np.array([0.0, 0.01]), s.v, s, np.full(2, np.nan), np.full(2, np.nan)
    )
    out = []
    for solver in ("ipopt", "sqpmethod"):
        c = NonlinearMPC(horizon=10, solver=solver)
        c.reset(ctx)
        cmd = c.step(obs)
        assert cmd.status == "ok"
        w = rig.wrench_matrix(obs.p) @ cmd.value
        assert 28.9 - 1e-6 <= w[1] <= 29.42 + 1e-6
        out.append(cmd.value)
    np.testing.assert_allclose(out[0], out[1], atol=1e-4)
    assert np.isclose(w[1], 29.42, atol=1e-5)  # the 1 cm drop pushes z to the upper box


def test_nonlinear_failure_falls_back_without_crashing():
    rig = make_rig("two_cable")
    ref = _ref("two_cable")
    c = NonlinearMPC(horizon=10, max_iter=1, tol=1e-14)
    rec = simulate(rig, None, c, ref, 0.5, x0=_x0(ref))
    a = rec.arrays
    assert rec.status == "ok"
    bad = a["ctrl_status"] != "ok"
    assert bad.any() and np.all(a["sig_fallback"][bad] == 1.0)


def _exact_qp(P, q, A, l, u):
    """An independent exact solve of ``min 1/2 z'Pz + q'z, l <= Az <= u``: qpOASES (an
    active-set method, so a KKT point to round-off) through CasADi, on the *unscaled* QP."""
    import casadi as ca
    import scipy.sparse as sp

    H, Am = ca.DM(sp.csc_matrix(P)), ca.DM(sp.csc_matrix(A))
    qp = ca.conic(
        "exact",
        "qpoases",
        {"h": H.sparsity(), "a": Am.sparsity()},
        {"printLevel": "none", "sparse": True, "error_on_fail": False},
    )
    big = 1e20
    sol = qp(
        h=H, g=q, a=Am, lba=np.where(np.isfinite(l), l, -big), uba=np.where(np.isfinite(u), u, big)
    )
    assert qp.stats()["success"]
    return np.asarray(sol["x"]).ravel()


class QPChecker(Recorder):
    """Every ``every``-th step, solves the controller's own (unscaled) QP independently and
    keeps the largest difference of the first tension (N)."""

    def __init__(self, inner, every=16):
        super().__init__(inner)
        self.every, self.k, self.diffs = every, 0, []

    def step(self, obs):
        cmd = super().step(obs)
        if self.k % self.every == 0 and cmd.status == "ok":
            z = _exact_qp(*self.inner.last_qp())
            nX, m = self.inner._nX, self.inner._m
            self.diffs.append(float(np.abs(z[nX : nX + m] - cmd.value).max()))
        self.k += 1
        return cmd


@pytest.mark.parametrize("solver", ["clarabel", "osqp"])
def test_first_tension_matches_an_independent_exact_solver(solver):
    """The bench's two-cable case (printed 0.52 N box, 0.02 N headroom above the weight): the
    first tension of the scaled, deviation-form QP is within 1e-3 N of qpOASES on the same
    QP written in N, m and m/s. A scaling or shift error moves it by far more (the box alone
    is 0.52 N wide)."""
    rig = make_rig("two_cable")
    ref = Stack((Sinusoid(0.0, 0.05, 0.1), Quintic(0.78, 0.88, 0.5, 1.5)))
    box = BoxLimit([-np.inf, 28.9], [np.inf, 29.42])
    chk = QPChecker(TensionMPC(horizon=30, solver=solver))
    rec = simulate(rig, Limits(box=box), chk, ref, 2.0)
    a = rec.arrays
    assert rec.status == "ok" and set(a["ctrl_status"]) == {"ok"}
    assert np.all(a["sig_iter_limit"] == 0)
    assert len(chk.diffs) >= 12
    assert max(chk.diffs) < 1e-3
    # the box binds on some steps (the check covers the constrained case, not only hover)
    w_z = a["w_cmd"][::10, 1]
    assert np.any(np.isclose(w_z, 29.42, atol=1e-4)) or np.any(np.isclose(w_z, 28.9, atol=1e-4))


def test_iteration_limit_is_reported_and_falls_back():
    """A solve cut short by its iteration limit is a ``max_iter`` step with ``iter_limit`` = 1
    and a fallback, and the run's metrics count it."""
    from study.runs.metrics import run_metrics

    rig = make_rig("two_cable")
    ref = _ref("two_cable")
    ctrl = TensionMPC(horizon=10, solver_options={"max_iter": 3})
    rec = simulate(rig, None, ctrl, ref, 0.3, x0=_x0(ref))
    a = rec.arrays
    assert rec.status == "ok"
    assert np.all(a["ctrl_status"] == "max_iter")
    assert np.all(a["sig_iter_limit"] == 1.0) and np.all(a["sig_fallback"] == 1.0)
    assert run_metrics(rec)["ctrl_not_ok"] == a["ctrl_status"].size


def test_scaled_qp_does_not_depend_on_the_units():
    """The same rig, limits, reference and weights in mm, kg, s (forces in kg mm/s^2 = mN) give
    the same scaled QP as in m, kg, s - Hessian, constraint matrix and bounds - and tensions
    1000 times larger; the unscaled QPs' Hessians differ by orders of magnitude."""
    from plants import Rig, two_cable

    si = two_cable()
    mm = Rig(
        name="two_cable_mm",
        anchors=1e3 * si.anchors,
        mass=si.mass,
        gravity=1e3 * si.gravity,
        dof_names=si.dof_names,
        frame_lower=1e3 * si.frame_lower,
        frame_upper=1e3 * si.frame_upper,
        tension_min=1e3 * si.tension_min,
        preload=1e3 * si.preload,
    )
    out = []
    for rig, k in ((si, 1.0), (mm, 1e3)):
        ref = Stack((Sinusoid(0.0, 0.05 * k, 0.2), Quintic(0.78 * k, 0.88 * k, 0.3, 1.3)))
        box = BoxLimit([-np.inf, 28.9 * k], [np.inf, 29.42 * k])
        ctx = ControlContext(rig, Limits(box=box), ref, 0.01, 2.0)
        c = TensionMPC(horizon=10, q_pos=1e4 / k**2, q_vel=1e2 / k**2, r=1e-2 / k**2)
        c.reset(ctx)
        s = ref.sample(0.6)
        obs = Observation(0, 0.6, s.p - 0.002 * k, s.v, s, np.full(2, np.nan), np.full(2, np.nan))
        cmd = c.step(obs)
        assert cmd.status == "ok"
        out.append((c, cmd.value / k))
    (a, Fa), (b, Fb) = out
    Pa, Pb = a._Ps.toarray(), b._Ps.toarray()
    np.testing.assert_allclose(Pa, Pb, rtol=1e-7, atol=1e-9 * np.abs(Pa).max())
    for xa, xb in zip(a._last_scaled, b._last_scaled, strict=True):
        np.testing.assert_allclose(xa, xb, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(Fa, Fb, rtol=1e-7)
    pa, pb = a._P.diagonal(), b._P.diagonal()
    assert pa.max() / pb.max() > 1e3  # unscaled, the units move the Hessian by 1e6


def test_two_tmpcs_sharing_one_reference_table_keep_their_own_input_references():
    """Each TMPC caches its whole-run targets and tension reference per table on itself, not
    on the table: two controllers of different settings handed one table (one process, one
    object) must each plan as they would with a table of their own."""
    from controllers.mpc_tension import tension_reference

    rig = make_rig("four_cable")
    ref = _ref("four_cable")
    ctx = ControlContext(rig, Limits(), ref, 0.01, 2.0)
    settings = [
        dict(horizon=10, linearize="reference", input_reference="feedforward"),
        dict(horizon=10, linearize="reference", input_reference="zero"),
        dict(horizon=10, linearize="reference", input_reference="hover"),
    ]
    shared = [TensionMPC(**s) for s in settings]
    alone = [TensionMPC(**s) for s in settings]
    for c in shared + alone:
        c.reset(ctx)
    table = shared[0]._ref_table
    for c in shared[1:]:
        c._ref_table = table  # one object, as a caller sharing a table would hand it
    rng = np.random.default_rng(3)
    times = 0.01 * np.arange(11)
    for k, j in enumerate((0, 40, 41, 120)):
        t = j * 0.01
        obs = _near_reference(ref, k, t, rng, 0.003, 0.02)
        for c, own in zip(shared, alone, strict=True):  # interleaved: each sees the other's
            got, want = c.step(obs), own.step(obs)
            assert got.status == want.status == "ok"
            np.testing.assert_allclose(got.value, want.value, rtol=0, atol=1e-9)
            # ... and the reference itself is the one sampled directly, no table at all
            Rx, Fref = tension_reference(c.params, ctx, obs, times, table, c._ref_cache)
            Rx0, Fref0 = tension_reference(c.params, ctx, obs, times)
            np.testing.assert_allclose(Rx, Rx0, rtol=0, atol=1e-12)
            np.testing.assert_allclose(Fref, Fref0, rtol=0, atol=1e-9)
    assert not hasattr(table, "Rx") and not hasattr(table, "Fref")
    # The zero input reference is zero, the others are not: the cases differ in what they cache.
    zero = tension_reference(shared[1].params, ctx, obs, times, table, shared[1]._ref_cache)[1]
    ff = tension_reference(shared[0].params, ctx, obs, times, table, shared[0]._ref_cache)[1]
    assert np.all(zero == 0.0) and np.all(ff > 1.0)


@pytest.mark.parametrize("solver", ["clarabel", "osqp"])
def test_solver_time_is_wall_clock_within_the_step(solver):
    """The record's ``solver_time`` is the wall clock around the QP solver's calls (within
    the step's wall time ``step_time``); the solver's own report is the separate signal
    ``qp_solver_time`` (Clarabel's exceeded the step's wall time on 13 % of the steps)."""
    rig = make_rig("two_cable")
    ref = _ref("two_cable")
    ctrl = TensionMPC(horizon=10, iterations=2, solver=solver)  # two rounds: sums of two
    rec = simulate(rig, None, ctrl, ref, 0.2, x0=_x0(ref))
    assert rec.status == "ok", rec.message
    a = rec.arrays
    step, wall, own = a["step_time"], a["solver_time"], a["sig_qp_solver_time"]
    assert np.all(np.isfinite(step)) and np.all(wall > 0) and np.all(own > 0)
    assert np.all(wall <= step)  # s: the solver's calls are inside the step
    assert not np.array_equal(wall, own)  # two clocks, two arrays
    assert rec.meta["signals"]["qp_solver_time"]["unit"] == "s"
