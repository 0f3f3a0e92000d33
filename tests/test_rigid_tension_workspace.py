"""Tension distribution, both kinds of limit and the wrench-feasible workspace on 6-DOF rigs."""

import numpy as np
import pytest
from qpsolvers import solve_qp
from scipy.optimize import linprog, lsq_linear

from plants import Actuator, BoxLimit, Limits, TensionDistributor, TensionLimit, two_cable
from plants.actuator import at_limit
from plants.rigid_presets import HOME, TENSION_MAX, cogiro, ipanema3
from plants.workspace import (
    box_vertices,
    feasible_poses,
    outside_workspace,
    reference_warnings,
    workspace_grid,
)

RIGS = {"cogiro": cogiro(), "ipanema3": ipanema3()}


def _lp_feasible(W, w, lo, hi) -> bool:
    """Independent check: is there F in [lo, hi] with W F = w? (HiGHS LP)."""
    res = linprog(np.zeros(W.shape[1]), A_eq=W, b_eq=w, bounds=list(zip(lo, hi, strict=True)),
                  method="highs")  # fmt: skip
    return res.status == 0


# ---------------------------------------------------------------- distribution, 6 x 8
@pytest.mark.parametrize("name", RIGS)
def test_distribution_exact_qp_and_nearest_against_independent_solvers(name):
    rig = RIGS[name]
    m = rig.n_cables
    dist = TensionDistributor(6, m, rig.preload)
    lo, hi = np.full(m, rig.tension_min), np.full(m, TENSION_MAX[name])
    pose = HOME[name] + np.array([0.5, -0.4, 0.3, 0.1, -0.05, 0.2])
    W = rig.wrench_matrix(pose)
    rng = np.random.default_rng(0)
    seen = set()
    for scale in (0.0, 0.3, 1.0, 3.0, 30.0):
        for _ in range(4):
            w = rig.hover_wrench + scale * rng.normal(size=6) * np.array(
                [100, 100, 100, 50, 50, 50]
            )
            d = dist.distribute(W, w, lo, hi)
            seen.add(d.method)
            assert np.all(d.tension >= lo - 1e-9) and np.all(d.tension <= hi + 1e-9)
            np.testing.assert_allclose(d.wrench, W @ d.tension, atol=1e-9)
            assert d.reachable == _lp_feasible(W, w, lo, hi)
            if d.reachable:
                np.testing.assert_allclose(d.wrench, w, atol=1e-6)
                # the tensions nearest the preload on W F = w (Clarabel, an interior-point QP)
                ref = solve_qp(np.eye(m), -np.full(m, rig.preload), A=W, b=w, lb=lo, ub=hi,
                               solver="clarabel")  # fmt: skip
                np.testing.assert_allclose(d.tension, ref, atol=1e-4 * rig.preload)
            else:
                # the nearest reachable wrench (bounded least squares)
                ref = lsq_linear(W, w, bounds=(lo, hi), method="bvls")
                assert np.linalg.norm(d.wrench - w) <= np.linalg.norm(W @ ref.x - w) * (1 + 1e-4)
    # tensions on their bounds make a reachable wrench whose preload-nearest answer is on them
    F_t = np.where(np.arange(m) % 2 == 0, lo, np.minimum(hi, 4 * rig.preload))
    d = dist.distribute(W, W @ F_t, lo, hi)
    seen.add(d.method)
    ref = solve_qp(np.eye(m), -np.full(m, rig.preload), A=W, b=W @ F_t, lb=lo, ub=hi,
                   solver="clarabel")  # fmt: skip
    np.testing.assert_allclose(d.tension, ref, atol=1e-4 * rig.preload)
    assert {"exact", "qp", "nearest"} <= seen


def test_distribution_square_six_cables_is_the_inverse():
    rig = RIGS["ipanema3"]
    W = rig.wrench_matrix(HOME["ipanema3"])[:, :6]
    assert np.linalg.matrix_rank(W) == 6
    w = np.array([10.0, -20.0, 300.0, 5.0, -3.0, 1.0])
    d = TensionDistributor(6, 6).distribute(W, w, np.full(6, -np.inf), np.full(6, np.inf))
    np.testing.assert_allclose(d.tension, np.linalg.solve(W, w), rtol=1e-12)
    assert d.method == "exact" and d.reachable


def test_generalized_and_cartesian_wrench_give_the_same_tensions():
    # J^T F = tau  <=>  W F = T^-T tau: distributing either gives the same tensions.
    rig = RIGS["cogiro"]
    pose = HOME["cogiro"] + np.array([0.3, 0.2, -0.2, 0.1, 0.2, -0.3])
    W, JT = rig.wrench_matrix(pose), rig.generalized_matrix(pose)
    w = rig.hover_wrench + np.array([20, -10, 30, 15, -8, 4.0])
    tau = rig.euler_map(pose).T @ w
    lo, hi = np.full(8, rig.tension_min), np.full(8, 5000.0)
    a = TensionDistributor(6, 8, rig.preload).distribute(W, w, lo, hi)
    b = TensionDistributor(6, 8, rig.preload).distribute(JT, tau, lo, hi)
    np.testing.assert_allclose(a.tension, b.tension, atol=1e-6)


# ---------------------------------------------------------------- actuator, both limits
def test_actuator_applies_box_and_tension_limits_on_the_rigid_rig():
    rig = RIGS["ipanema3"]
    box = BoxLimit(lower=[-50, -50, 200, -20, -20, -20], upper=[50, 50, 400, 20, 20, 20])
    tens = TensionLimit(lower=np.full(8, 60.0), upper=np.full(8, 900.0))
    act = Actuator(rig, Limits(box=box, tension=tens))
    pose = HOME["ipanema3"]
    W = rig.wrench_matrix(pose)
    # inside both: delivered as asked
    w_ok = rig.hover_wrench + np.array([5, -5, 10, 1, -1, 0.5])
    a = act.from_wrench(0.0, W, w_ok)
    assert a.reachable and not a.binding.any()
    np.testing.assert_allclose(a.w_applied, w_ok, atol=1e-6)
    assert np.all(a.tension >= 60 - 1e-9) and np.all(a.tension <= 900 + 1e-9)
    # the box clips z and the roll moment
    w_big = rig.hover_wrench + np.array([0, 0, 500, 80, 0, 0])
    a = act.from_wrench(0.0, W, w_big)
    np.testing.assert_allclose(a.w_applied[[2, 3]], [400, 20], atol=1e-6)
    assert a.binding[2] and a.binding[3] and not a.binding[[0, 1, 4, 5]].any()
    # commanded tensions are clipped to the cable bounds
    f = np.full(8, 1000.0)
    f[0] = 10.0
    a = Actuator(rig, Limits(tension=tens)).from_tension(0.0, W, f)
    assert a.tension[0] == pytest.approx(60.0) and np.all(a.tension[1:] <= 900.0 + 1e-9)
    # at_limit on a square rig (6 cables) attributes a cable on its bound to the DOF its wrench
    # column acts on: cable 0 pulls along +x through the centre of mass (column e_x), the
    # others are IPAnema 3's cables 1..5
    sq = ipanema3(anchors=np.vstack(([5.0, 0.0, 1.3], rig.anchors[1:6])),
                  attachments=np.vstack(([0.0, 0.0, 0.0], rig.attachments[1:6])))  # fmt: skip
    np.testing.assert_allclose(sq.wrench_matrix(pose)[:, 0], [1, 0, 0, 0, 0, 0], atol=1e-15)
    for j, expect in ((0, [1, 0, 0, 0, 0, 0]), (3, np.abs(sq.wrench_matrix(pose)[:, 3]) > 1e-3)):
        tension = np.full((1, 6), 100.0)
        tension[0, j] = 60.0
        flags = at_limit(sq, np.array([pose]), np.zeros((1, 6)), np.full((1, 6), -np.inf),
                         np.full((1, 6), np.inf), tension, np.full((1, 6), 60.0),
                         np.full((1, 6), np.inf))  # fmt: skip
        np.testing.assert_array_equal(flags[0], np.asarray(expect, bool))


# ---------------------------------------------------------------- workspace
@pytest.mark.parametrize("name", RIGS)
def test_feasible_poses_match_an_independent_lp(name):
    rig = RIGS[name]
    rng = np.random.default_rng(1)
    lo, hi = rig.frame_lower, rig.frame_upper
    poses = np.hstack((rng.uniform(lo, hi, (30, 3)), rng.uniform(-0.3, 0.3, (30, 3))))
    ok = feasible_poses(rig, poses, upper=TENSION_MAX[name])
    tl, th = np.full(8, rig.tension_min), np.full(8, TENSION_MAX[name])
    ref = [_lp_feasible(rig.wrench_matrix(p), rig.hover_wrench, tl, th) for p in poses]
    np.testing.assert_array_equal(ok, ref)
    assert 0 < ok.sum() < len(ok)  # the sample sees both sides of the boundary


def test_extra_wrench_box_shrinks_the_workspace():
    rig = RIGS["ipanema3"]
    g0 = workspace_grid(rig, n=(5, 5, 3), upper=TENSION_MAX["ipanema3"])
    extra = box_vertices([200.0, 200.0, 200.0, 40.0, 40.0, 40.0])
    assert extra.shape == (64, 6)
    g1 = workspace_grid(rig, n=(5, 5, 3), upper=TENSION_MAX["ipanema3"], wrenches=extra)
    assert g0.feasible.shape == (5, 5, 3) and g0.feasible.dtype == bool
    assert not np.any(g1.feasible & ~g0.feasible)  # a subset
    assert g1.feasible.sum() < g0.feasible.sum()
    assert len(g0.points()) == g0.feasible.sum() and g0.points().shape[1] == 3


def test_reference_leaving_the_workspace_is_flagged():
    # CoGiRo is suspended: low down near a corner the cables to the far anchors are nearly
    # horizontal and the 5000 N cap is exceeded. A straight path from the home pose there.
    rig = RIGS["cogiro"]
    t = np.linspace(0.0, 4.0, 41)
    start, end = HOME["cogiro"], np.array([6.5, 4.5, 1.0, 0.0, 0.0, 0.0])
    s = np.clip((t - 1.0) / 2.0, 0.0, 1.0)
    poses = start + s[:, None] * (end - start)
    out = outside_workspace(rig, poses, upper=TENSION_MAX["cogiro"])
    assert not out[0] and out[-1]
    msgs = reference_warnings(rig, t, poses, upper=TENSION_MAX["cogiro"])
    assert len(msgs) == 1 and "leaves the wrench-feasible workspace" in msgs[0]
    first = t[np.argmax(out)]
    assert f"t = {first:.3f} .. 4.000 s" in msgs[0]
    # the same path inside (home and back) is not flagged
    assert reference_warnings(rig, t, np.broadcast_to(start, poses.shape),
                              upper=TENSION_MAX["cogiro"]) == []  # fmt: skip
    # a reference's acceleration counts: every anchor is above the platform, so the cables
    # cannot pull it down faster than gravity (-12 m/s^2); a slower drop (-2) is fine
    acc = np.zeros((2, 6))
    acc[:, 2] = [-12.0, -2.0]
    out = outside_workspace(rig, np.vstack((start, start)), upper=5000.0, accelerations=acc)
    np.testing.assert_array_equal(out, [True, False])


def test_workspace_works_on_the_point_mass_rig():
    rig = two_cable()
    g = workspace_grid(rig, n=(7, 7), upper=40.0)
    assert g.feasible.shape == (7, 7) and g.orientation is None
    # on the two-cable rig the hover tension grows as the platform nears the anchors' height
    top = feasible_poses(rig, np.array([[0.0, 1.2]]), upper=40.0)
    low = feasible_poses(rig, np.array([[0.0, 0.5]]), upper=40.0)
    assert low[0] and not top[0]
    # a reference in free fall needs no tension at all, even where hovering is impossible
    fall = feasible_poses(rig, np.array([[0.0, 1.2]]), upper=40.0, accelerations=[[0.0, -9.8]])
    assert fall[0]


# ---------------------------------------------------------------------------- point-mass warnings
def test_a_point_mass_limit_below_the_weight_is_flagged_from_when_it_bites():
    """The two-cable platform (3 kg, 29.4 N) hanging at (0, 0.8) needs ~23 N a cable: a cap
    of 12 N is flagged over the whole run; a cap that sags from 40 N to 12 N between 1 s and
    2 s only from the time the cap falls below the need (closed form: W F = m g, symmetric)."""
    from plants import Constant, Limits, Schedule, TensionLimit, two_cable
    from plants.workspace import limits_warnings

    rig = two_cable()
    ref = Constant([0.0, 0.8])
    W = rig.wrench_matrix(np.array([0.0, 0.8]))
    need = rig.mass * rig.gravity / W[1].sum()  # each cable's share of the weight, N
    assert 12.0 < need < 40.0
    low = Limits(tension=TensionLimit([0.0, 0.0], [12.0, 12.0]))
    [msg] = limits_warnings(rig, low, ref, 3.0)
    assert "t = 0.000 .. 3.000 s" in msg
    ok = Limits(tension=TensionLimit([0.0, 0.0], [40.0, 40.0]))
    assert limits_warnings(rig, ok, ref, 3.0) == []
    sag = Schedule([0.0, 1.0, 2.0, 3.0], [[40.0, 40.0], [40.0, 40.0], [12.0, 12.0], [12.0, 12.0]])
    [msg] = limits_warnings(rig, Limits(tension=TensionLimit([0.0, 0.0], sag)), ref, 3.0)
    t_bite = 1.0 + (40.0 - need) / 28.0  # the linear sag meets the need
    first = float(msg.split("t = ")[1].split(" ..")[0])
    assert t_bite <= first <= t_bite + 3.0 / 200 + 1e-9 and msg.split(".. ")[1].startswith("3.000")
