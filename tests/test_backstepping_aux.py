"""Backstepping with an auxiliary saturation-compensation system
(controllers/backstepping_aux.py): the auxiliary state is zero when nothing saturates (and the
law is then PD), non-zero when a box binds, and it carries the saturation so that the compensated
errors keep their nominal dynamics (docs/model-and-controller.md, "Saturation-handling
controllers")."""

import numpy as np
import pytest
from saturation_cases import BELOW_WEIGHT, LIFT, PRINTED_BOX, X0, assert_excess_is_undelivered
from scipy.integrate import solve_ivp

from controllers.backstepping_aux import BacksteppingAux, aux_zoh
from controllers.pd import ComputedTorquePD
from plants import Limits, presets
from plants.limits import BoxLimit
from plants.references import Quintic
from plants.rigid_presets import HOME, make_rigid_rig
from study import simulate


@pytest.mark.parametrize("c1,c2", [(20.0, 20.0), (5.0, 30.0)])
def test_the_auxiliary_step_is_the_exact_solution_with_the_excess_held(c1, c2):
    h, lam0, delta = 0.01, np.array([0.003, -0.02]), 1.7
    Ad, Bd = aux_zoh(c1, c2, h)

    def rhs(t, lam):
        return [-c1 * lam[0] + lam[1], -c2 * lam[1] + delta]

    ref = solve_ivp(rhs, (0, h), lam0, method="DOP853", rtol=1e-12, atol=1e-15).y[:, -1]
    np.testing.assert_allclose(Ad @ lam0 + Bd * delta, ref, rtol=1e-9, atol=1e-15)


def test_without_limits_the_auxiliary_state_is_zero_and_the_law_is_pd():
    rec = simulate(presets.two_cable(), None, BacksteppingAux(), LIFT, 1.0, x0=X0, signals="all")
    A = rec.arrays
    assert not A["sig_lam1"].any() and not A["sig_lam2"].any() and not A["sig_excess"].any()
    # a = a_d - (c1 + c2) e' - (1 + c1 c2) e: the computed-torque PD of controllers/pd.py
    pd = simulate(presets.two_cable(), None, ComputedTorquePD(kp=401.0, kd=40.0), LIFT, 1.0, x0=X0)
    np.testing.assert_allclose(A["w_cmd"], pd.arrays["w_cmd"], rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(A["x"], pd.arrays["x"], rtol=0, atol=1e-12)


def test_the_auxiliary_state_carries_the_saturation_and_the_compensated_error_stays_small():
    """Under the printed box the lift saturates for about a second and the error reaches 9 cm;
    the auxiliary system absorbs it (e = z1 + lam1), the compensated error z1 keeps its nominal
    dynamics (z' = [[-c1, 1], [-1, -c2]] z from z(0) = 0: it stays ~0). Planted bug: the excess
    entering lam2 with the wrong sign makes z1 as large as e."""
    rec = simulate(presets.two_cable(), PRINTED_BOX, BacksteppingAux(), LIFT, 3.0, signals="all")
    A = rec.arrays
    e = (A["x"] - A["xd"])[:, 1]
    lam1, z1 = A["sig_lam1"][:, 1], A["sig_z1"][:, 1]
    assert np.abs(e).max() > 0.05 and np.abs(lam1).max() > 0.05
    assert np.abs(A["sig_excess"][:, 1]).max() > 1.0
    # x is never limited: its auxiliary state stays exactly zero
    assert not A["sig_lam1"][:, 0].any()
    # z1 = e - lam1, recomputed from the plant's state
    np.testing.assert_allclose(z1, e - lam1, atol=1e-12)
    assert np.abs(z1).max() < 0.01 * np.abs(e).max(), np.abs(z1).max()
    # V = (z1^2 + z2^2) / 2 has V' = -c1 z1^2 - c2 z2^2 <= 0 from V(0) = 0: what it reaches
    # is the one-period lag of the excess (measured 4e-4 of e's own e^2 / 2)
    V = 0.5 * (z1**2 + A["sig_z2"][:, 1] ** 2)
    assert V.max() < 2e-3 * 0.5 * np.abs(e).max() ** 2


def test_the_excess_is_what_the_actuator_did_not_deliver():
    rec = simulate(presets.two_cable(), PRINTED_BOX, BacksteppingAux(), LIFT, 1.5, signals="all")
    assert_excess_is_undelivered(rec)


def test_on_the_rigid_platform_without_limits_it_is_pd_too():
    rig, home = make_rigid_rig("cogiro"), HOME["cogiro"]
    ref = Quintic(home, home + np.array([0.1, -0.06, 0.08, 0.05, -0.04, 0.1]), 0.1, 0.5)
    rec = simulate(rig, None, BacksteppingAux(), ref, 0.6, signals="all")
    pd = simulate(rig, None, ComputedTorquePD(kp=401.0, kd=40.0), ref, 0.6)
    assert rec.status == "ok" and not rec.arrays["sig_lam1"].any()
    np.testing.assert_allclose(rec.arrays["x"], pd.arrays["x"], rtol=0, atol=1e-10)


@pytest.mark.parametrize("rig,box,ref", BELOW_WEIGHT, ids=["one_cable", "four_cable"])
def test_a_box_below_the_weight_is_absorbed_by_the_auxiliary_state(rig, box, ref):
    rec = simulate(rig, Limits(box=BoxLimit(*box)), BacksteppingAux(), ref, 1.0, signals="all")
    assert rec.status == "ok", (rec.status, rec.message)
    A = rec.arrays
    assert np.all(np.isfinite(A["w_cmd"]))
    e = (A["x"] - A["xd"])[:, -1]
    np.testing.assert_allclose(A["sig_z1"][:, -1], e - A["sig_lam1"][:, -1], atol=1e-12)
    assert np.abs(A["sig_lam1"][:, -1]).max() > 0.5 * np.abs(e).max()


def test_bad_parameters_are_refused_naming_the_controller():
    with pytest.raises(ValueError, match="backstepping_aux parameter 'c1' has 3 values"):
        simulate(presets.two_cable(), None, BacksteppingAux(c1=[1.0, 2.0, 3.0]), LIFT, 0.01)
