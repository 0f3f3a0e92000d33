"""The CBF-QP safety filter (controllers/cbf_qp.py): the barrier h = b^2 - e^2 stays
non-negative on the nominal plant, the QP's answer is the constrained minimiser (against a
closed-form projection, a brute-force grid and scipy's SLSQP), it is the PD without band and
limits, and it degrades without exceptions when the limits cannot hold the weight."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.optimize import minimize

from controllers import ControlContext, Observation, resolve
from controllers.cbf_qp import CBFQP
from controllers.pd import ComputedTorquePD
from plants import BoxLimit, Constant, Limits, Quintic, RefSample, TensionLimit
from plants.presets import four_cable, one_cable, two_cable
from plants.rigid_presets import HOME, make_rigid_rig
from study import check_controller, simulate
from study.loop import SimulationError

B = 0.01  # m, the band of the invariance test
X0 = np.array([0.0, 0.7, 0.2, 0.2])  # on the reference, moving away at 0.2 m/s per DOF


def _hocbf(e, de, a_d, g, m, b, a1, a2):
    """The restated constraint (docs/model-and-controller.md) on w, per DOF: a w <= c, from
    h = b^2 - e^2: h'' + (a1 + a2) h' + a1 a2 h >= 0 with e'' = w/m + g - a_d, divided by b^2."""
    h, dh = b * b - e * e, -2 * e * de
    # h'' = -2 de^2 - 2 e (w/m + g - a_d): collect the w term on the left.
    a = 2 * e / m
    c = -2 * de * de - 2 * e * (g - a_d) + (a1 + a2) * dh + a1 * a2 * h
    return a / b**2, c / b**2


def test_barrier_stays_nonnegative_on_the_nominal_plant():
    # The PD (wn = 10 rad/s, zeta = 0.5) started 0.2 m/s off the reference leaves the 1 cm
    # band; the filter, with the limits wide enough to brake, keeps it inside.
    rig, ref = two_cable(), Constant([0.0, 0.7])
    pd = simulate(rig, None, ComputedTorquePD(kp=100, kd=10), ref, 1.0, x0=X0)
    assert np.abs(pd.error).max() > 1.05 * B  # without the barrier the band is left
    box = Limits(box=BoxLimit([-20.0, 10.0], [20.0, 50.0]))
    for limits in (None, box):
        ctrl = CBFQP(kp=100, kd=10, band=B, alpha1=30, alpha2=30)
        rec = simulate(rig, limits, ctrl, ref, 1.0, x0=X0, signals="all")
        assert rec.status == "ok"
        h = B**2 - rec.error**2  # at the plant rate, from the plant's own state
        assert h.min() > 0.0, h.min() / B**2
        assert rec.signals["solved"].sum() > 10  # the QP was needed, not only the PD
        assert rec.signals["slack"].max() < 1e-3  # N: the limits allowed it, no relaxation
        k = min(len(rec.signals["h"]), len(h))  # one control step per plant step here
        np.testing.assert_allclose(rec.signals["h"][:k], h[:k], rtol=0, atol=1e-15)


def _ctx(rig, limits):
    return ControlContext(rig, limits, Constant(np.zeros(rig.n_dof)), 1e-3, 1.0)


def _obs(p, v, pd, vd, ad):
    nan = np.full(p.size, np.nan)
    return Observation(1, 0.0, p, v, RefSample(pd, vd, ad), nan, nan)


def _random_states(rng, k, band, speed=0.4):
    """States in the band moving outwards fast: the barrier binds, often with the box."""
    for _ in range(k):
        pd = np.array([0.0, 0.7]) + rng.uniform(-0.05, 0.05, 2)
        e = rng.uniform(-0.9, 0.9, 2) * band
        de = np.sign(e) * rng.uniform(0.0, speed, 2)
        yield pd + e, de, pd, np.zeros(2), rng.uniform(-1, 1, 2)


@pytest.mark.parametrize("solver", ["clarabel", "osqp"])
def test_wrench_qp_is_the_projection_onto_box_and_barrier(solver):
    # Per DOF the hard problem is a projection of w_nom onto an interval: closed form.
    rng = np.random.default_rng(3)
    # A soft nominal PD (the barrier binds) and a box around the hover force (it binds too).
    rig, band, lo, hi = two_cable(), 0.02, np.array([-3.0, 26.0]), np.array([3.0, 33.0])
    ctrl = CBFQP(kp=25, kd=2, band=band, alpha1=10, alpha2=10, rho=1e8, solver=solver)
    ctrl.reset(_ctx(rig, Limits(box=BoxLimit(lo, hi))))
    checked = binding = boxed = 0
    for p, v, pd, vd, ad in _random_states(rng, 200, band, speed=0.15):
        w_nom = rig.mass * (ad + 25 * (pd - p) + 2 * (vd - v) - rig.g_vec)
        a, c = _hocbf(p - pd, v - vd, ad, rig.g_vec, rig.mass, band, 10, 10)
        top = np.where(a > 0, np.minimum(hi, c / np.where(a > 0, a, 1)), hi)
        bot = np.where(a < 0, np.maximum(lo, c / np.where(a < 0, a, 1)), lo)
        if np.any(bot > top):
            continue  # conflict: the next test
        cmd = ctrl.step(_obs(p, v, pd, vd, ad))
        assert cmd.status == "ok"
        np.testing.assert_allclose(cmd.value, np.clip(w_nom, bot, top), atol=1e-4)
        assert np.all(cmd.value >= lo) and np.all(cmd.value <= hi)
        scale = np.maximum(np.abs(a), 0.02 / (rig.mass * band))  # the row in N
        assert np.all((a * cmd.value - c) / scale <= 1e-5)  # to the solvers' tolerance, N
        checked += 1
        binding += np.any(np.abs(np.clip(w_nom, lo, hi) - np.clip(w_nom, bot, top)) > 1e-3)
        boxed += np.any((w_nom < lo) | (w_nom > hi))
    assert checked >= 40 and binding >= 8 and boxed >= 3, (checked, binding, boxed)


def test_wrench_qp_relaxes_the_barrier_by_the_penalised_slack_when_it_conflicts():
    # Barrier and box in conflict: the penalised problem in one DOF, min (w - wn)^2 + rho s^2,
    # s = max(0, row(w)), on a brute-force grid of w in the box.
    rig, band, rho = one_cable(), 0.05, 1e4
    lo, hi = np.array([0.0]), np.array([rig.weight - 0.3])
    ctrl = CBFQP(kp=400, kd=40, band=band, rho=rho)
    ctrl.reset(_ctx(rig, Limits(box=BoxLimit(lo, hi))))
    for e, de in ((-0.04, -0.3), (-0.06, -0.1), (-0.2, 0.0)):  # below the target, sinking
        pd = np.array([1.2])
        p, v, zero = pd + e, np.array([de]), np.zeros(1)
        a, c = _hocbf(p - pd, v, zero, rig.g_vec, rig.mass, band, 10, 10)
        scale = max(abs(a[0]), 0.02 / (rig.mass * band))  # the row in N (the doc's floor)
        w_nom = rig.mass * (400 * (pd - p) - 40 * v - rig.g_vec)
        grid = np.linspace(lo[0], hi[0], 200001)
        s = np.maximum(0.0, (a[0] * grid - c[0]) / scale)
        cost = (grid - w_nom[0]) ** 2 + rho * s * s
        j = int(np.argmin(cost))
        cmd = ctrl.step(_obs(p, v, pd, zero, zero))
        assert cmd.status == "ok"
        assert abs(cmd.value[0] - grid[j]) < 1e-3
        np.testing.assert_allclose(cmd.signals["slack"], s[j], atol=1e-3)
        assert cmd.signals["slack"][0] > 0.01  # the conflict is real


def test_tension_qp_matches_scipy_on_the_redundant_rig():
    # Tensions as the decision variables on the four-cable rig, w = W(p) F: the objective of
    # the controller's answer equals SLSQP's on the restated problem, and it is feasible.
    rng = np.random.default_rng(7)
    rig, band, rho, eps = four_cable(), 0.02, 1e4, 1e-6
    flo, fhi = np.full(4, 1.0), np.full(4, 40.0)
    lo, hi = np.array([-3.0, 26.0]), np.array([3.0, 33.0])
    limits = Limits(box=BoxLimit(lo, hi), tension=TensionLimit(flo, fhi))
    ctrl = CBFQP(kp=25, kd=2, band=band, rho=rho, eps=eps)
    ctrl.reset(_ctx(rig, limits))
    assert ctrl._nf == 4  # auto: tensions, since a tension limit is set
    active = 0
    for p, v, pd, vd, ad in _random_states(rng, 12, band, speed=0.15):
        W = rig.wrench_matrix(p)
        w_nom = rig.mass * (ad + 25 * (pd - p) + 2 * (vd - v) - rig.g_vec)
        pre = np.full(4, rig.preload)
        F_nom = pre + np.linalg.pinv(W) @ (w_nom - W @ pre)
        a, c = _hocbf(p - pd, v - vd, ad, rig.g_vec, rig.mass, band, 10, 10)
        scale = np.maximum(np.abs(a), 0.02 / (rig.mass * band))

        def cost(F, W=W, w_nom=w_nom, F_nom=F_nom, a=a, c=c, scale=scale):
            # The slack at its optimum is the row's excess, so it is eliminated (still C^1).
            w = W @ F
            s = np.maximum(0.0, (a * w - c) / scale)
            return ((w - w_nom) ** 2).sum() + eps * ((F - F_nom) ** 2).sum() + rho * s @ s

        def box_rows(F, W=W):
            return np.concatenate((W @ F - lo, hi - W @ F))

        F0 = np.clip(F_nom, flo, fhi)
        c0 = 1.0 + cost(F0)  # SLSQP's tolerance is absolute: work on an O(1) objective
        ref = minimize(lambda F, c0=c0: cost(F) / c0, F0, method="SLSQP", tol=1e-14,
                       bounds=list(zip(flo, fhi, strict=True)), options={"maxiter": 1000},
                       constraints=[{"type": "ineq", "fun": box_rows}])  # fmt: skip
        assert ref.status in (0, 8), ref.message  # 8: no further progress at round-off
        ref_fun = c0 * ref.fun
        cmd = ctrl.step(_obs(p, v, pd, vd, ad))
        assert cmd.kind == "tension" and cmd.status == "ok"
        F = cmd.value
        assert np.all(F >= flo) and np.all(F <= fhi)
        assert np.all(box_rows(F) >= -1e-6)
        s_row = np.maximum(0.0, (a * (W @ F) - c) / scale)
        np.testing.assert_allclose(cmd.signals["slack"], s_row, atol=1e-5)
        # Optimal: no worse than SLSQP's point (to the solvers' tolerances), and the same.
        assert cost(F) <= ref_fun * (1 + 1e-6) + 1e-6
        np.testing.assert_allclose(W @ F, W @ ref.x, atol=2e-3)
        active += bool(np.any(np.abs(W @ F - w_nom) > 1e-2))
    assert active >= 4  # the constraints bound in most of the cases


@pytest.mark.parametrize("band", [None, 10.0], ids=["no_band", "band_never_reached"])
def test_reduces_to_pd_bit_for_bit_without_band_and_limits(band):
    rig = two_cable()
    ref = Quintic([0.0, 0.7], [0.1, 0.85], 0.2, 1.0)
    a = simulate(rig, None, CBFQP(band=band), ref, 1.0, x0=X0, signals="all")
    b = simulate(rig, None, ComputedTorquePD(), ref, 1.0, x0=X0)
    assert a.status == b.status == "ok"
    assert np.array_equal(a.w_cmd, b.w_cmd)
    assert np.all(a.signals["solved"] == 0) and np.all(a.signals["slack"] == 0)


@pytest.mark.parametrize("rig", [one_cable(), four_cable()], ids=lambda r: r.name)
@pytest.mark.parametrize("decision", ["wrench", "tension"])
def test_degrades_gracefully_with_a_box_below_the_weight(rig, decision):
    n = rig.n_dof
    lo = [0.0] if n == 1 else [-5.0, 0.0]
    hi = [rig.weight - 0.3] if n == 1 else [5.0, rig.weight - 0.3]
    ref = Quintic([1.0], [1.3], 0.2, 1.0) if n == 1 else Quintic([0.0, 0.7], [0.1, 0.85], 0.2, 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ctrl = CBFQP(decision=decision, period=0.005)  # 5 ms: a short test
        rec = simulate(rig, Limits(box=BoxLimit(lo, hi)), ctrl, ref, 1.0, signals="all")
    assert rec.status == "ok", rec.message
    assert np.all(rec.w_cmd[:, -1] <= hi[-1] + 1e-6)  # the box holds even as the barrier fails
    assert rec.signals["slack"].max() > 0  # the barrier was relaxed: it conflicted
    assert (rec.signals["h"] < 0).any()  # and the error left the band (the limits forbid it)


def test_a_failed_qp_is_recorded_with_its_status_and_the_clipped_nominal_applied():
    rig = one_cable()
    box = Limits(box=BoxLimit([0.0], [rig.weight - 0.3]))
    ctrl = CBFQP(band=0.05, solver_options={"max_iter": 1}, period=0.005)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rec = simulate(rig, box, ctrl, Quintic([1.0], [1.3], 0.2, 1.0), 0.5, signals="all")
    assert rec.status == "ok"
    failed = rec.ctrl_status != "ok"
    assert failed.any() and set(rec.ctrl_status[failed]) == {"max_iter"}
    fb = rec.signals["fallback"]
    assert np.all(fb[failed] == 1) and np.all(fb[~failed] == 0)
    clip = np.clip(rec.signals["w_nom"][failed, 0], 0.0, rig.weight - 0.3)
    np.testing.assert_array_equal(rec.w_cmd[::5][failed, 0], clip)  # 5 plant steps a period


def test_refuses_the_rigid_platform_by_name():
    with pytest.raises(SimulationError, match="cbf_qp"):
        simulate(make_rigid_rig("cogiro"), None, CBFQP(), Constant(HOME["cogiro"]), 0.01)


def test_registered_and_conforms():
    assert resolve("cbf_qp") is CBFQP
    check_controller(CBFQP)
