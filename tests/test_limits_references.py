"""Limits are never exceeded in what is applied; references' derivatives are right."""

import numpy as np
import pytest

from controllers.pd import ComputedTorquePD
from plants import (
    BoxLimit,
    Constant,
    LimitError,
    Limits,
    Quintic,
    Schedule,
    Sinusoid,
    Stack,
    Sum,
    TensionLimit,
    Waypoints,
    four_cable,
    one_cable,
    two_cable,
)
from study import simulate


def test_schedule_interpolates_and_holds():
    s = Schedule([0.0, 10.0], [[24.0], [18.0]])
    assert s(-1.0)[0] == 24.0 and s(5.0)[0] == pytest.approx(21.0) and s(20.0)[0] == 18.0
    inf = Schedule([0.0, 1.0], [[np.inf, 1.0], [np.inf, 2.0]])
    assert np.isinf(inf(0.5)[0]) and inf(0.5)[1] == pytest.approx(1.5)
    with pytest.raises(LimitError):
        Schedule([1.0, 0.0], [1.0, 2.0])
    # A bound that switches on (inf -> finite) holds its left value until the knot.
    on = Schedule([0.0, 1.0], [[np.inf], [5.0]])
    assert np.isinf(on(0.5)[0]) and on(1.0)[0] == 5.0


def test_inverted_limits_are_errors():
    with pytest.raises(LimitError, match="exceeds"):
        BoxLimit([0.0, 30.0], [0.0, 29.0])
    with pytest.raises(LimitError, match="exceeds"):
        TensionLimit([5.0, 5.0], [4.0, 6.0])
    with pytest.raises(LimitError, match="pull"):
        TensionLimit([-1.0], [4.0])


def test_torque_limit_is_tension_over_radius():
    lim = TensionLimit.from_torque(0.36 * 1.01, drum_radius=0.016, n_cables=2)
    np.testing.assert_allclose(lim.bounds(0.0)[1], 0.36 * 1.01 / 0.016)
    np.testing.assert_allclose(lim.torque_index(lim.bounds(0.0)[1]), 36.0)


def _aggressive_ref(rig):
    if rig.n_dof == 1:
        return Sinusoid([1.2], [0.4], [0.8])
    return Stack((Sinusoid([0.0], [0.15], [0.7]), Sinusoid([0.7], [0.2], [0.9])))


@pytest.mark.parametrize("rig", [one_cable(), two_cable(), four_cable()], ids=lambda r: r.name)
@pytest.mark.parametrize("hold", ["tension", "wrench"])
def test_box_limit_never_exceeded(rig, hold):
    hw = rig.hover_wrench
    lo, hi = hw - 0.3 * rig.weight, hw + 0.15 * rig.weight
    if rig.n_dof == 2:
        lo[0], hi[0] = -2.0, 2.0
    box = BoxLimit(lo, hi)
    rec = simulate(
        rig, Limits(box=box), ComputedTorquePD(period=0.005), _aggressive_ref(rig), 2.0, hold=hold
    )
    assert rec.status == "ok", rec.message
    w = rec.w_applied[~rec.unreachable]
    assert np.all(w >= lo - 1e-7) and np.all(w <= hi + 1e-7)
    assert rec.limit_active.any(), "the test should make the limit bind"
    assert np.all(rec.tension >= rig.tension_min - 1e-9)


@pytest.mark.parametrize("rig", [two_cable(), four_cable()], ids=lambda r: r.name)
def test_time_varying_tension_limit_never_exceeded(rig):
    # A battery sagging from 24 V to 18 V takes the torque cap (and the tension cap) with it.
    torque = Schedule([0.0, 2.0], np.array([[24.0], [18.0]]) / 24.0 * 0.7 * np.ones(rig.n_cables))
    lim = TensionLimit.from_torque(
        torque, drum_radius=0.02, lower=rig.tension_min, n_cables=rig.n_cables
    )
    rec = simulate(rig, Limits(tension=lim), ComputedTorquePD(), _aggressive_ref(rig), 2.0)
    assert rec.status in ("ok", "diverged")
    assert np.all(rec.tension <= rec.tension_upper + 1e-9)
    assert np.all(rec.tension >= rec.tension_lower - 1e-9)
    assert rec.tension_upper[-1, 0] < rec.tension_upper[0, 0]
    assert rec.limit_active.any()


REFS = [
    Constant([0.1, 0.5]),
    Sinusoid([0.0, 0.7], [0.1, 0.05], [0.5, 1.3], [0.2, 1.0]),
    Quintic([0.0, 0.6], [0.2, 0.9], 0.5, 2.5),
    Waypoints([0.0, 1.0, 2.5, 4.0], [[0, 0.6], [0.1, 0.8], [-0.1, 0.7], [0, 0.6]]),
    Stack((Sinusoid([0.0], [0.1], [0.5]), Quintic([0.6], [0.9], 0.0, 2.0))),
    Sum((Quintic([0.0, 0.6], [0.2, 0.9], 0.5, 2.5), Sinusoid([0.0, 0.0], [0.01, 0.02], [2.0]))),
]


@pytest.mark.parametrize("ref", REFS, ids=lambda r: type(r).__name__)
def test_reference_derivatives_by_finite_differences(ref):
    t = np.linspace(0.05, 3.9, 97)
    h = 1e-5
    s, sp, sm = ref.sample(t), ref.sample(t + h), ref.sample(t - h)
    np.testing.assert_allclose((sp.p - sm.p) / (2 * h), s.v, atol=1e-6)
    np.testing.assert_allclose((sp.v - sm.v) / (2 * h), s.a, atol=1e-4)
    one = ref.sample(1.234)
    assert one.p.shape == (2,)
    np.testing.assert_allclose(one.p, ref.sample(np.array([1.234])).p[0])


def test_quintic_is_rest_to_rest():
    q = Quintic([0.0], [1.0], 1.0, 3.0)
    for t in (0.5, 1.0, 3.0, 4.0):
        s = q.sample(t)
        assert abs(s.v[0]) < 1e-12 and abs(s.a[0]) < 1e-9
    assert q.sample(2.0).p[0] == pytest.approx(0.5)


def test_box_correction_of_held_tensions_keeps_their_internal_force():
    # Four cables, 2 DOF: tensions that leave the box are corrected by the smallest change,
    # not redistributed from the preload (which would make them jump by newtons).
    from plants import Actuator

    rig = four_cable()
    W = rig.wrench_matrix(np.array([0.05, 0.6]))
    F = np.array([40.0, 42.0, 14.0, 16.0])  # a high internal force, well above the preload
    w = W @ F
    box = BoxLimit([-np.inf, w[1] - 0.5], [np.inf, w[1] - 0.3])  # w_z 0.3 N over the box
    act = Actuator(rig, Limits(box=box)).from_tension(0.0, W, F)
    assert act.w_applied[1] == pytest.approx(w[1] - 0.3, abs=1e-9)
    assert act.w_applied[0] == pytest.approx(w[0], abs=1e-9)
    assert np.abs(act.tension - F).max() < 0.5  # a correction, not a redistribution
    assert act.binding[1] and not act.binding[0]


def test_quintic_on_a_grid_matches_each_time_alone():
    """A sorted grid takes the move's polynomials only between t0 and t1 (the rest filled with
    the held values): every sample, signed zeros included, is what the time alone gives."""
    rng = np.random.default_rng(3)
    for _ in range(40):
        t0 = rng.uniform(-1.0, 3.0)
        q = Quintic(rng.normal(size=2), rng.normal(size=2), t0, t0 + rng.uniform(0.01, 3.0))
        grid = np.concatenate(([t0, q.t1], np.arange(rng.integers(100, 2000)) * 2e-3))
        grid.sort()
        on_grid = q.sample(grid)
        alone = [q.sample(t) for t in grid]  # a scalar: the plain formula
        for name in ("p", "v", "a"):
            want = np.array([getattr(s, name) for s in alone])
            assert getattr(on_grid, name).tobytes() == want.tobytes(), name


def test_at_limit_with_bounds_constant_in_time():
    """bounds_on_grid's constant bounds are broadcast rows: the delivered force on a bound is
    flagged in its own DOF (and an open side never), as with the bounds written out."""
    from plants.actuator import at_limit, bounds_on_grid

    rig = two_cable()
    lims = Limits(box=BoxLimit([-np.inf, 28.9], [np.inf, 29.42]))
    K = 200
    tlo, thi, blo, bhi = bounds_on_grid(lims, rig, np.arange(K) * 1e-3)
    assert blo.strides[0] == 0 and blo.shape == (K, 2)
    rng = np.random.default_rng(0)
    w = rng.uniform(-5.0, 40.0, (K, 2))
    w[::7, 1] = 29.42  # on the upper bound of z
    w[3::11, 1] = 28.9  # on its lower bound
    w[::5, 0] = 29.42  # x has no bound: never flagged
    x = np.tile([0.0, 0.7], (K, 1))
    F = rng.uniform(1.0, 50.0, (K, rig.n_cables))
    F[::13, 0] = tlo[0, 0]  # a cable on its lower bound: flags the DOF it pulls along
    got = at_limit(rig, x, w, blo, bhi, F, tlo, thi)
    full = at_limit(rig, x, w, *(np.array(b) for b in (blo, bhi)), F, np.array(tlo), np.array(thi))
    np.testing.assert_array_equal(got, full)
    want_z = np.zeros(K, bool)
    want_z[::7] = want_z[3::11] = True
    u = (rig.anchors[0] - x[0]) / np.linalg.norm(rig.anchors[0] - x[0])
    cable = np.zeros(K, bool)
    cable[::13] = True
    np.testing.assert_array_equal(got[:, 1], want_z | (cable & (abs(u[1]) > 1e-3)))
    np.testing.assert_array_equal(got[:, 0], cable & (abs(u[0]) > 1e-3))
