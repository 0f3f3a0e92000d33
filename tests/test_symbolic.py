"""The CasADi model (plants/symbolic.py) agrees with the numpy plant and with finite differences."""

import numpy as np
import pytest

from plants import make_rig
from plants.symbolic import dynamics, linearization, rk4, wrench

RIGS = ["one_cable", "two_cable", "four_cable"]


def _random_state(rig, rng):
    lo, hi = rig.frame_lower, rig.frame_upper
    p = lo + (hi - lo) * rng.uniform(0.2, 0.8, rig.n_dof)
    v = rng.normal(0, 0.3, rig.n_dof)
    return np.concatenate((p, v)), rng.uniform(1.0, 40.0, rig.n_cables)


@pytest.mark.parametrize("name", RIGS)
def test_dynamics_matches_rig(name):
    rig = make_rig(name)
    f = dynamics(rig)
    rng = np.random.default_rng(1)
    for _ in range(20):
        x, F = _random_state(rig, rng)
        np.testing.assert_allclose(
            np.asarray(f(x, F)).ravel(), rig.dynamics(0.0, x, F), rtol=1e-12, atol=1e-12
        )


@pytest.mark.parametrize("name", RIGS)
def test_rk4_matches_plant_integrator(name):
    rig = make_rig(name)
    phi = rk4(rig, 0.01, steps=10)
    rng = np.random.default_rng(2)
    for _ in range(5):
        x, F = _random_state(rig, rng)
        xn = x.copy()
        for _ in range(10):
            xn = rig.rk4_step(xn, F, 1e-3)
        np.testing.assert_allclose(np.asarray(phi(x, F)).ravel(), xn, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", ["two_cable", "four_cable"])
def test_linearization_matches_finite_differences(name):
    rig = make_rig(name)
    lin = linearization(rig, 0.01)
    phi = rk4(rig, 0.01)
    rng = np.random.default_rng(3)
    x, F = _random_state(rig, rng)
    xn, A, B, w, W, dw = (np.asarray(o) for o in lin(x, F))
    np.testing.assert_allclose(xn.ravel(), np.asarray(phi(x, F)).ravel(), rtol=1e-14)
    eps = 1e-6
    for i in range(x.size):
        dx = np.zeros_like(x)
        dx[i] = eps
        fd = (np.asarray(phi(x + dx, F)) - np.asarray(phi(x - dx, F))).ravel() / (2 * eps)
        np.testing.assert_allclose(A[:, i], fd, rtol=1e-6, atol=1e-8)
    for j in range(F.size):
        dF = np.zeros_like(F)
        dF[j] = eps
        fd = (np.asarray(phi(x, F + dF)) - np.asarray(phi(x, F - dF))).ravel() / (2 * eps)
        np.testing.assert_allclose(B[:, j], fd, rtol=1e-6, atol=1e-10)
    p = x[: rig.n_dof]
    np.testing.assert_allclose(W, rig.wrench_matrix(p), rtol=1e-13)
    np.testing.assert_allclose(w.ravel(), rig.wrench_matrix(p) @ F, rtol=1e-13)
    for i in range(rig.n_dof):
        dp = np.zeros_like(p)
        dp[i] = eps
        fd = (rig.wrench_matrix(p + dp) @ F - rig.wrench_matrix(p - dp) @ F) / (2 * eps)
        np.testing.assert_allclose(dw[:, i], fd, rtol=1e-6, atol=1e-6)


def test_wrench_function_shapes():
    rig = make_rig("four_cable")
    w, W, dw = wrench(rig)(np.array([0.0, 0.6]), np.ones(4))
    assert W.shape == (2, 4) and dw.shape == (2, 2) and w.shape == (2, 1)
