"""Funnel control for relative degree two (controllers/funnel.py): the error stays inside its
funnel, also against a model error that PD cannot hold, and the law is PD far from the funnel
(docs/model-and-controller.md, "Saturation-handling controllers")."""

import numpy as np
import pytest
from saturation_cases import BELOW_WEIGHT, LIFT, X0
from saturation_cases import decaying_bound as psi_of

from controllers.funnel import FunnelController, funnel_gain
from controllers.pd import ComputedTorquePD
from plants import Limits, presets
from plants.limits import BoxLimit
from study import simulate


def worst(rec, psi1=0.5, **funnel):
    """max |e| / psi0(t) and max |e'| / psi1 per DOF, from the plant's state and the reference."""
    A = rec.arrays
    e, de = A["x"] - A["xd"], A["xdot"] - A["xd_dot"]
    return (np.abs(e) / psi_of(A["t"], **funnel)[:, None]).max(0), np.abs(de).max(0) / psi1


def test_the_gain_is_scale_over_the_distance_to_the_boundary():
    k, inside = funnel_gain(20.0, np.array([0.0, 0.005, -0.0075, 0.01, 0.02]), 0.01, 1e-3)
    np.testing.assert_allclose(k[:3], [20.0, 40.0, 80.0])
    np.testing.assert_allclose(k[3:], 20.0 / 1e-3)  # on and beyond: clamped, finite
    assert inside.tolist() == [True, True, True, False, False]


def test_the_error_and_its_rate_stay_inside_their_funnels_on_the_nominal_plant():
    rec = simulate(presets.two_cable(), None, FunnelController(), LIFT, 2.0, x0=X0, signals="all")
    assert rec.status == "ok", rec.message
    pos, rate = worst(rec)
    assert np.all(pos < 1.0) and np.all(rate < 1.0), (pos, rate)
    assert pos[1] > 0.5  # it started near the boundary (0.6 psi0)
    np.testing.assert_allclose(rec.arrays["sig_psi0"][:, 0], psi_of(rec.arrays["t_ctrl"]))


def test_the_funnel_holds_against_a_model_error_that_pd_cannot_hold():
    """The plant twice as heavy as the model. PD with the funnel's gains near zero error
    (kp = c0^2, kd = c1) ends 2.3 psi_inf off; the funnel's gains grow as the error nears the
    boundary and keep it inside (planted bug: constant gains k0 = c0, k1 = c1 leave it)."""
    plant, model = presets.two_cable(mass=6.0), presets.two_cable()
    pd = simulate(plant, None, ComputedTorquePD(kp=400.0, kd=40.0), LIFT, 2.0, x0=X0, model=model)
    assert worst(pd)[0][1] > 2.0
    rec = simulate(plant, None, FunnelController(), LIFT, 2.0, x0=X0, model=model, signals="all")
    assert rec.status == "ok", rec.message
    pos, rate = worst(rec)
    assert np.all(pos < 1.0) and np.all(rate < 1.0), (pos, rate)
    assert rec.arrays["sig_k0"][:, 1].max() > 2 * 20.0  # the gain did the work


def test_far_from_its_boundary_the_funnel_law_is_computed_torque_pd():
    wide = {"psi0": 1e9, "psi_inf": 1e9, "psi1": 1e9}
    a = simulate(
        presets.two_cable(), None, FunnelController(wide), LIFT, 1.0, x0=X0, signals="all"
    ).arrays
    b = simulate(presets.two_cable(), None, ComputedTorquePD(kp=400.0, kd=40.0), LIFT, 1.0, x0=X0)
    np.testing.assert_allclose(a["x"], b.arrays["x"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(a["w_cmd"], b.arrays["w_cmd"], rtol=1e-7)


@pytest.mark.parametrize("rig,box,ref", BELOW_WEIGHT, ids=["one_cable", "four_cable"])
def test_a_box_below_the_weight_ends_in_a_recorded_violation_not_an_error(rig, box, ref):
    rec = simulate(rig, Limits(box=BoxLimit(*box)), FunnelController(), ref, 1.0, signals="all")
    assert rec.status == "funnel_violation", (rec.status, rec.message)
    assert np.all(np.isfinite(rec.arrays["w_cmd"])) and rec.arrays["sig_violation"].any()


def test_bad_parameters_are_refused_naming_the_controller():
    with pytest.raises(ValueError, match="funnel: psi0 must be >= psi_inf"):
        simulate(presets.two_cable(), None, FunnelController(psi0=0.01, psi_inf=0.05), LIFT, 0.01)
