"""The loop gap (issue 16): with model mismatch the tension distribution of a wrench command
runs on the controller's computer with its model's geometry (the paper's Fig. 3), and the
platform gets what the true cables deliver, ``W_true(p) f``."""

from __future__ import annotations

import numpy as np
import pytest
from crossimpl import assert_close, assert_same_run

from controllers.envelope import EnvelopeController
from controllers.pd import ComputedTorquePD
from plants import Actuator, Limits, Quintic, two_cable
from plants.limits import BoxLimit
from plants.mismatch import Mismatch, mismatched_model
from plants.tension import TensionDistributor
from study import simulate

REF = Quintic([0.0, 0.6], [0.1, 0.75], 0.1, 0.5)


def _ctrl(kind):
    return EnvelopeController(preset="two_cable") if kind == "envelope" else ComputedTorquePD()


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("kind", ["envelope", "pd"])
def test_with_an_anchor_mismatch_the_plant_gets_w_true_of_the_models_tensions(kind, compiled):
    rig = two_cable()
    model = mismatched_model(rig, Mismatch(anchor_offset=[0.03, 0.0]))
    lim = Limits(box=BoxLimit([-np.inf, 28.9], [np.inf, 29.6]))
    rec = simulate(rig, lim, _ctrl(kind), REF, 0.4, model=model, compiled=compiled)
    assert rec.status == "ok"
    assert rec.meta["loop"]["path"] == ("compiled" if compiled else "python")
    dist = TensionDistributor(rig.n_dof, rig.n_cables, rig.preload)
    lo, hi = np.full(2, rig.tension_min), np.full(2, np.inf)
    for k in range(0, len(rec.t), 7):
        p = rec.x[k]
        w = np.clip(rec.w_cmd[k], [-np.inf, 28.9], [np.inf, 29.6])
        f = dist.distribute(model.wrench_matrix(p), w, lo, hi).tension
        np.testing.assert_allclose(rec.tension[k], f, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(rec.w_applied[k], rig.wrench_matrix(p) @ f, atol=1e-9)
    # The gap is real: 3 cm of anchor error moves the delivered force off the command.
    miss = np.abs(rec.w_applied - np.clip(rec.w_cmd, [-np.inf, 28.9], [np.inf, 29.6])).max()
    assert miss > 0.1


@pytest.mark.cross_impl
@pytest.mark.parametrize("kind", ["envelope", "pd"])
def test_the_compiled_loop_closes_the_gap_as_the_readable_one(kind):
    rig = two_cable()
    model = mismatched_model(rig, Mismatch(mass_fraction=0.05, anchor_offset=[0.02, -0.01]))
    a, b = (simulate(rig, None, _ctrl(kind), REF, 0.4, model=model, compiled=c) for c in (0, 1))
    assert a.meta["loop"]["path"] == "python" and b.meta["loop"]["path"] == "compiled"
    assert_same_run(a, b)  # two implementations: to 1e-12 of each array's scale


@pytest.mark.cross_impl
def test_a_wrench_hold_redistributes_with_the_model_every_plant_step():
    rig = two_cable()
    model = mismatched_model(rig, Mismatch(anchor_offset=[0.03, 0.0]))
    kw = dict(model=model, period=0.01, hold="wrench")
    a, b = (simulate(rig, None, ComputedTorquePD(), REF, 0.3, compiled=c, **kw) for c in (0, 1))
    assert_close(b.tension, a.tension)
    k = 5  # between control steps: the held command, redistributed at this pose
    dist = TensionDistributor(2, 2, rig.preload)
    lo, hi = np.full(2, rig.tension_min), np.full(2, np.inf)
    f = dist.distribute(model.wrench_matrix(a.x[k]), a.w_cmd[k], lo, hi).tension
    np.testing.assert_allclose(a.tension[k], f, rtol=1e-9)
    np.testing.assert_allclose(a.w_applied[k], rig.wrench_matrix(a.x[k]) @ f, atol=1e-9)


def test_a_model_with_the_plants_geometry_changes_nothing():
    # A mass-only mismatch: the distribution is the plant's, as before the gap was closed.
    rig = two_cable()
    model = mismatched_model(rig, Mismatch(mass_fraction=0.1))
    rec = simulate(rig, None, ComputedTorquePD(), REF, 0.3, model=model)
    np.testing.assert_allclose(rec.w_applied, rec.w_cmd, atol=1e-9)


def test_actuator_from_wrench_with_a_distribution_matrix():
    rig = two_cable()
    model = mismatched_model(rig, Mismatch(anchor_offset=[0.05, 0.0]))
    p = np.array([0.05, 0.7])
    W, Wm = rig.wrench_matrix(p), model.wrench_matrix(p)
    act = Actuator(rig, Limits())
    w_cmd = np.array([0.5, 30.0])
    a = act.from_wrench(0.0, W, w_cmd, Wm)
    f = np.linalg.solve(Wm, w_cmd)  # square rig, all taut: the model's exact tensions
    np.testing.assert_allclose(a.tension, f, rtol=1e-12)
    np.testing.assert_allclose(a.w_applied, W @ f, rtol=1e-12)
    assert not a.binding.any() and a.reachable  # the model realises the command exactly
    same = act.from_wrench(0.0, W, w_cmd)
    np.testing.assert_allclose(same.w_applied, w_cmd, rtol=1e-12)
