"""Tension distribution against an independent QP solver (qpsolvers + Clarabel)."""

import numpy as np
import pytest
import qpsolvers

from plants import TensionDistributor, four_cable, two_cable


def _reference_eq(W, w, lo, hi, pre):
    m = W.shape[1]
    return qpsolvers.solve_qp(
        np.eye(m),
        -pre,
        A=W,
        b=w,
        lb=lo,
        ub=hi,
        solver="clarabel",
        tol_gap_abs=1e-12,
        tol_gap_rel=1e-12,
        tol_feas=1e-12,
    )


def test_square_rig_is_exact_inverse():
    rig = two_cable()
    W = rig.wrench_matrix(np.array([0.1, 0.7]))
    d = TensionDistributor(2, 2).distribute(
        W, np.array([2.0, 29.4]), np.zeros(2), np.full(2, np.inf)
    )
    assert d.reachable and d.method == "exact"
    np.testing.assert_allclose(W @ d.tension, [2.0, 29.4], atol=1e-12)
    np.testing.assert_allclose(d.tension, np.linalg.solve(W, [2.0, 29.4]))


def test_redundant_distribution_matches_second_solver():
    rig = four_cable()
    dist = TensionDistributor(2, 4, rig.preload)
    rng = np.random.default_rng(0)
    lo, hi = np.full(4, 1.0), np.full(4, 45.0)
    n_qp = 0
    for _ in range(40):
        p = np.array([rng.uniform(-0.35, 0.35), rng.uniform(0.2, 1.0)])
        W = rig.wrench_matrix(p)
        w = rig.hover_wrench + rng.normal(0, 15, 2)
        ref = _reference_eq(W, w, lo, hi, dist.preload)
        d = dist.distribute(W, w, lo, hi)
        if ref is None:  # infeasible: must be reported as unreachable
            assert not d.reachable
            continue
        assert d.reachable
        n_qp += d.method == "qp"
        np.testing.assert_allclose(d.tension, ref, atol=1e-5)
        np.testing.assert_allclose(W @ d.tension, w, atol=1e-6)
        assert np.all(d.tension >= lo - 1e-9) and np.all(d.tension <= hi + 1e-9)
    assert n_qp > 0, "the bounds should be active in some cases"


def test_unreachable_wrench_is_reported_with_nearest():
    rig = four_cable()
    dist = TensionDistributor(2, 4, rig.preload)
    W = rig.wrench_matrix(np.array([0.0, 0.6]))
    lo, hi = np.full(4, 1.0), np.full(4, 20.0)
    w = np.array([0.0, 200.0])  # far more lift than 20 N cables can give
    d = dist.distribute(W, w, lo, hi)
    assert not d.reachable and d.method == "nearest"
    assert np.all(d.tension <= hi + 1e-9) and np.all(d.tension >= lo - 1e-9)
    # The nearest reachable wrench: min ||W F - w|| over the box, by a second solver.
    P = W.T @ W
    ref = qpsolvers.solve_qp(P, -W.T @ w, lb=lo, ub=hi, solver="clarabel")
    np.testing.assert_allclose(d.wrench, W @ ref, atol=1e-4)
    assert np.linalg.norm(d.wrench - w) == pytest.approx(np.linalg.norm(W @ ref - w), abs=1e-4)


def test_square_rig_unreachable_when_cable_would_push():
    rig = two_cable()
    W = rig.wrench_matrix(np.array([0.0, 0.78]))
    d = TensionDistributor(2, 2).distribute(
        W, np.array([0.0, -5.0]), np.zeros(2), np.full(2, np.inf)
    )
    assert not d.reachable
    np.testing.assert_allclose(d.tension, 0.0, atol=1e-6)
