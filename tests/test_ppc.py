"""Prescribed performance control (controllers/ppc.py): the transformation, the bound it keeps,
and the saturation-tolerant variant's widening (docs/model-and-controller.md,
"Saturation-handling controllers")."""

import numpy as np
import pytest
from saturation_cases import BELOW_WEIGHT, LIFT, PRINTED_BOX, X0, assert_excess_is_undelivered
from saturation_cases import decaying_bound as rho_of

from controllers.ppc import (
    PrescribedPerformance,
    SaturationTolerantPPC,
    performance_function,
    transform,
    transform_slopes,
    untransform,
)
from controllers.registry import make_controller
from plants import Limits, presets
from plants.limits import BoxLimit
from plants.references import Quintic
from plants.rigid_presets import HOME, make_rigid_rig
from study import simulate


def ratio(rec, **bound):
    """max over the run of |e| / rho per DOF, e from the plant's state and the reference."""
    A = rec.arrays
    e = A["x"] - A["xd"]
    return (np.abs(e) / rho_of(A["t"], **bound)[:, None]).max(0)


# ---------------------------------------------------------------------------- closed forms
def test_the_transformation_and_its_inverse_agree():
    rng = np.random.default_rng(0)
    for dlo, dhi in ((1.0, 1.0), (0.3, 1.0), (1.0, 0.2)):
        xi = rng.uniform(-dlo, dhi, 1000) * (1 - 1e-9)
        np.testing.assert_allclose(untransform(transform(xi, dlo, dhi), dlo, dhi), xi, atol=1e-12)
        eps = np.linspace(-40.0, 40.0, 801)
        back = untransform(eps, dlo, dhi)
        # S maps the whole line into (-delta_lo, delta_hi), increasing, and back again.
        mid = np.abs(eps) < 20  # beyond, S is within rounding of its limits
        assert np.all(back >= -dlo) and np.all(back <= dhi) and np.all(np.diff(back) >= 0)
        assert np.all(np.diff(back[mid]) > 0)
        np.testing.assert_allclose(transform(back[mid], dlo, dhi), eps[mid], atol=1e-7)
    # The symmetric form is 2 artanh(xi).
    xi = np.linspace(-0.99, 0.99, 99)
    np.testing.assert_allclose(transform(xi, 1.0, 1.0), 2 * np.arctanh(xi), rtol=1e-13)


def test_the_slopes_of_the_transformation_are_its_derivatives():
    xi, h = np.linspace(-0.25, 0.9, 47), 1e-6
    for dlo, dhi in ((1.0, 1.0), (0.3, 1.0)):
        r, dr = transform_slopes(xi, dlo, dhi)
        fd = (transform(xi + h, dlo, dhi) - transform(xi - h, dlo, dhi)) / (2 * h)
        np.testing.assert_allclose(r, fd, rtol=1e-6)
        fd2 = (transform_slopes(xi + h, dlo, dhi)[0] - transform_slopes(xi - h, dlo, dhi)[0]) / (
            2 * h
        )
        np.testing.assert_allclose(dr, fd2, rtol=1e-5, atol=1e-6)
        assert np.all(r > 0)


def test_the_performance_function_starts_at_rho0_and_decays_to_rho_inf():
    t, h = np.linspace(0.0, 3.0, 31), 1e-5
    rho, drho, ddrho = performance_function(t, 0.05, 0.01, 2.0)
    np.testing.assert_allclose(rho, rho_of(t), rtol=1e-14)
    np.testing.assert_allclose(drho, (rho_of(t + h) - rho_of(t - h)) / (2 * h), rtol=1e-7)
    fd2 = (rho_of(t + h) - 2 * rho_of(t) + rho_of(t - h)) / h**2
    np.testing.assert_allclose(ddrho, fd2, rtol=1e-4)
    assert performance_function(50.0, 0.05, 0.01, 2.0)[0] == pytest.approx(0.01)


# ---------------------------------------------------------------------------- the bound
def test_the_error_stays_inside_its_bound_on_the_nominal_plant():
    rec = simulate(
        presets.two_cable(), None, PrescribedPerformance(), LIFT, 2.0, x0=X0, signals="all"
    )
    assert rec.status == "ok", rec.message
    worst = ratio(rec)
    assert np.all(worst < 1.0), worst
    assert worst[1] > 0.5  # the start really was near the bound (0.6 rho0)
    # the second level's bound too, from the recorded e2 and rho2
    assert np.abs(rec.arrays["sig_e2"] / rec.arrays["sig_rho2"]).max() < 1.0
    assert not rec.arrays["sig_violation"].any()


def test_the_bound_holds_against_a_model_error_that_pd_cannot_hold():
    """The plant twice as heavy as the model: half the asked-for acceleration and a 4.9 m/s^2
    sag. The transformed errors grow without bound near the bound (the barrier), so the error
    stays inside; PD with the same linearisation leaves it (planted bug: eps = 2 xi, the
    transformation's linear part, leaves it by 12 times)."""
    plant, model = presets.two_cable(mass=6.0), presets.two_cable()
    pd = simulate(plant, None, make_controller("pd"), LIFT, 2.0, x0=X0, model=model)
    assert ratio(pd)[1] > 2.0  # the case is demanding: PD ends 2.3 rho_inf off
    rec = simulate(
        plant, None, PrescribedPerformance(), LIFT, 2.0, x0=X0, model=model, signals="all"
    )
    assert rec.status == "ok", rec.message
    assert np.all(ratio(rec) < 1.0), ratio(rec)


def test_on_the_rigid_platform_each_pose_dof_keeps_its_bound():
    rig, home = make_rigid_rig("cogiro"), HOME["cogiro"]
    move = np.array([0.10, -0.06, 0.08, 0.05, -0.04, 0.10])
    x0 = np.concatenate((home + 0.02, np.zeros(6)))  # 2 cm / 0.02 rad off, on every DOF
    ref = Quintic(home, home + move, 0.1, 0.7)
    rec = simulate(rig, None, PrescribedPerformance(), ref, 0.8, x0=x0, signals="all")
    assert rec.status == "ok", rec.message
    worst = ratio(rec)
    assert np.all(worst < 1.0) and np.all(worst > 0.3), worst


# ---------------------------------------------------------------------------- ppc_sat
def test_ppc_sat_is_ppc_when_nothing_saturates():
    a = simulate(
        presets.two_cable(), None, PrescribedPerformance(), LIFT, 1.0, x0=X0, signals="all"
    ).arrays
    b = simulate(
        presets.two_cable(), None, SaturationTolerantPPC(), LIFT, 1.0, x0=X0, signals="all"
    ).arrays
    assert not b["sig_gamma"].any() and not b["sig_excess"].any()
    for key in ("x", "xdot", "w_cmd", "w_applied", "sig_rho", "sig_eps2"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_the_excess_is_what_the_actuator_did_not_deliver():
    rec = simulate(
        presets.two_cable(), PRINTED_BOX, SaturationTolerantPPC(), LIFT, 1.5, signals="all"
    )
    A = rec.arrays
    assert_excess_is_undelivered(rec)
    assert np.abs(A["sig_excess"][:, 1]).max() > 1.0  # the box binds hard on z


def test_the_bound_widens_only_while_the_input_saturates():
    rec = simulate(
        presets.two_cable(), PRINTED_BOX, SaturationTolerantPPC(), LIFT, 3.0, signals="all"
    )
    gamma, excess = rec.arrays["sig_gamma"], rec.arrays["sig_excess"]
    grows = np.diff(gamma, axis=0) > 0
    assert grows.any() and gamma.max() > 1.0
    assert np.all(excess[1:][grows] != 0), "gamma grew on a step the actuator delivered"
    # where the actuator delivered, gamma decays at lam = 1/s, exactly
    held = excess[1:] == 0
    np.testing.assert_allclose(gamma[1:][held], np.exp(-1e-3) * gamma[:-1][held], rtol=1e-12)
    # x is never limited: its bound never widens
    assert not gamma[:, 0].any()
    # the widened bound is what the error is measured against
    rho = rho_of(rec.arrays["t_ctrl"])[:, None] * (1 + gamma)
    np.testing.assert_allclose(rec.arrays["sig_rho"], rho, rtol=1e-12)


def test_under_the_printed_box_ppc_leaves_its_bound_and_ppc_sat_holds_its_widened_one():
    ppc = simulate(
        presets.two_cable(), PRINTED_BOX, PrescribedPerformance(), LIFT, 3.0, signals="all"
    )
    assert ppc.status == "ppc_violation"
    sat = simulate(
        presets.two_cable(), PRINTED_BOX, SaturationTolerantPPC(), LIFT, 3.0, signals="all"
    )
    assert sat.status == "ok", sat.message
    assert np.abs(sat.arrays["sig_xi"]).max() < 1.0


# ---------------------------------------------------------------------------- graceful
@pytest.mark.parametrize("cls", [PrescribedPerformance, SaturationTolerantPPC])
@pytest.mark.parametrize("rig,box,ref", BELOW_WEIGHT, ids=["one_cable", "four_cable"])
def test_a_box_below_the_weight_ends_in_a_recorded_violation_not_an_error(cls, rig, box, ref):
    rec = simulate(rig, Limits(box=BoxLimit(*box)), cls(), ref, 1.0, signals="all")
    assert rec.status in ("ok", "ppc_violation"), (rec.status, rec.message)
    assert np.all(np.isfinite(rec.arrays["w_cmd"]))
    if rec.status == "ppc_violation":
        assert "prescribed bound" in rec.message and rec.arrays["sig_violation"].any()


def test_bad_parameters_are_refused_naming_the_controller():
    with pytest.raises(ValueError, match="rho0 must be >= rho_inf"):
        PrescribedPerformance(rho0=0.01, rho_inf=0.05)
    with pytest.raises(ValueError, match="ppc parameter 'k1' has 3 values"):
        simulate(presets.two_cable(), None, PrescribedPerformance(k1=[0.1, 0.1, 0.1]), LIFT, 0.01)
