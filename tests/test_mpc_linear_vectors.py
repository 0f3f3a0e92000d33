"""The linear MPC's per-step QP vectors (the compiled assembly) against the QP written out here.

The QP of ``docs/model-and-controller.md`` ("MPC formulations") is built independently in this
file: the zero-order-hold model from its closed form, the predictions by stepping it, the cost
summed stage by stage from its definition, the reference sampled directly (or extrapolated by
its closed form), the box by its own piecewise-linear interpolation. The controller's
``q``, ``l``, ``u`` and constant must give, for random plans, the cost and the constraints of
that QP; its first command must be the solution of that QP by a second solver (Clarabel).
"""

from __future__ import annotations

import numpy as np
import pytest
import qpsolvers

from controllers.base import ControlContext, Observation
from controllers.mpc_linear import LinearMPC
from plants import BoxLimit, Limits, Quintic, Schedule, Sinusoid, Stack, make_rig

H = 0.01  # s, control period and model step
N = 12  # a short horizon keeps the dense QP small
REF = Stack((Sinusoid(0.0, 0.1, 0.2), Quintic(0.78, 0.88, 0.2, 1.2)))
# A box that varies in time: ramps, a step, and an infinite knot (held at its left value).
KNOTS = [0.0, 0.3, 0.55, 0.9]
LOWER = [[-np.inf, 28.9], [-4.0, 28.95], [-2.0, 28.95], [-2.5, 28.8]]
UPPER = [[np.inf, 29.8], [4.0, 29.42], [3.0, 29.6], [3.0, 29.5]]


def _box_at(t: float, values: list[list[float]]) -> np.ndarray:
    """The schedule's value at ``t``, by hand: held outside the knots, linear between them,
    and held at the left knot when either end is infinite."""
    ts, vs = np.array(KNOTS), np.array(values)
    if t <= ts[0]:
        return vs[0]
    if t >= ts[-1]:
        return vs[-1]
    i = int(np.flatnonzero(ts <= t)[-1])
    a, b = vs[i], vs[i + 1]
    s = (t - ts[i]) / (ts[i + 1] - ts[i])
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(a) & np.isfinite(b), a + s * (b - a), a)


def _targets(mpc: LinearMPC, t: float, present) -> tuple[np.ndarray, np.ndarray]:
    """Stage targets ``r_0..r_N`` (N + 1, 4) and accelerations (N + 1, 2) the MPC should see:
    the reference at ``t + k h`` with preview, the present sample extrapolated without."""
    tau = H * np.arange(N + 1)[:, None]
    prm = mpc.params
    if prm.preview:
        s = REF.sample(t + tau[:, 0])
        return np.hstack((s.p, s.v)), s.a
    p, v, a = present
    if prm.extrapolation == "acceleration":
        return np.hstack((p + v * tau + a * tau**2 / 2, v + a * tau)), np.tile(a, (N + 1, 1))
    if prm.extrapolation == "velocity":
        return np.hstack((p + v * tau, np.tile(v, (N + 1, 1)))), np.zeros((N + 1, 2))
    return np.hstack((np.tile(p, (N + 1, 1)), np.zeros((N + 1, 2)))), np.zeros((N + 1, 2))


def _cost(mpc: LinearMPC, rig, x0, t, present):
    """The cost ``J(U)`` of a plan ``U`` (N, 2) N from ``x0``, summed from its definition."""
    m, g = rig.mass, rig.g_vec
    eye = np.eye(2)
    A = np.block([[eye, H * eye], [np.zeros((2, 2)), eye]])
    B = np.vstack((H * H / (2 * m) * eye, H / m * eye))
    c = np.concatenate((H * H / 2 * g, H * g))
    prm = mpc.params
    Q = np.diag([prm.q_pos] * 2 + [prm.q_vel] * 2)
    R = prm.r * eye
    QN = mpc._QN  # the DARE solution: checked against scipy in tests/test_guards_mpc.py
    r, acc = _targets(mpc, t, present)
    ur = {"feedforward": m * (acc[:N] - g), "hover": np.tile(-m * g, (N, 1))}.get(
        prm.input_reference, np.zeros((N, 2))
    )

    def J(U):
        x, total = x0, 0.0
        for k in range(N):
            du = U[k] - ur[k]
            total += 0.5 * du @ R @ du
            x = A @ x + B @ U[k] + c
            e = x - r[k + 1]
            total += 0.5 * e @ (QN if k == N - 1 else Q) @ e
        return total

    return J


def _dense_qp(J) -> tuple[np.ndarray, np.ndarray]:
    """``H``, ``f`` of ``J(U) = 1/2 U'HU + f'U + J(0)`` (the condensed QP, written out)."""
    # J is quadratic in U: its Hessian, gradient at 0 and value at 0 by exact differences.
    n_u = 2 * N
    J0 = J(np.zeros((N, 2)))
    basis = np.eye(n_u).reshape(n_u, N, 2)
    Jp = np.array([J(b) for b in basis])
    Jm = np.array([J(-b) for b in basis])
    f = (Jp - Jm) / 2
    Hm = np.empty((n_u, n_u))
    for i in range(n_u):
        for j in range(n_u):
            Hm[i, j] = J(basis[i] + basis[j]) - Jp[i] - Jp[j] + J0
    return 0.5 * (Hm + Hm.T), f


def _mpc(rig, limits, **params) -> LinearMPC:
    mpc = LinearMPC(horizon=N, period=H, q_pos=1e3, q_vel=10.0, r=0.01, **params)
    mpc.reset(ControlContext(rig, limits, REF, H, 1.0))
    return mpc


def _observation(rng, t: float, k: int) -> tuple[Observation, np.ndarray]:
    s = REF.sample(t)
    p, v = s.p + rng.normal(0, 0.01, 2), s.v + rng.normal(0, 0.05, 2)
    present = (s.p + rng.normal(0, 0.002, 2), s.v, s.a + rng.normal(0, 0.5, 2))
    nan = np.full(2, np.nan)
    obs = Observation(k, t, p, v, type(s)(*present), nan, nan)
    return obs, np.concatenate((p, v))


# Grid times (the table), off the grid (a window of its own), the table's last rows and past
# them (the run lasts 1 s: the horizon there reaches beyond the table).
TIMES = [0.0, 0.27, 0.55, 0.2534, 0.9, 0.99, 1.07]
CASES = [
    dict(formulation="condensed", solver="active_set"),
    dict(formulation="sparse", solver="osqp"),
    dict(formulation="condensed", solver="osqp", preview=False, input_reference="hover"),
    dict(formulation="sparse", solver="osqp", preview=False, extrapolation="velocity"),
    dict(formulation="condensed", solver="active_set", preview=False, extrapolation="hold",
         input_reference="zero"),
]  # fmt: skip


@pytest.mark.parametrize("params", CASES)
def test_vectors_give_the_qp_written_out(params):
    """For random plans ``U``: ``1/2 z'Pz + q'z + const`` is the cost ``J(U)`` summed from its
    definition (with ``z`` the plan, or the plan and its predicted states in the sparse form),
    the sparse form's equality rows hold with ``l = u`` exactly for the predicted states, and
    the box rows are the box at ``t + k h``."""
    _check_vectors(params)


def test_vectors_without_the_table_of_q(monkeypatch):
    """A run whose table of the reference's share of ``q`` would be too large computes ``q``
    from ``M e0`` every step: the same QP."""
    import controllers.mpc_linear as ml

    monkeypatch.setattr(ml, "Q_TABLE_BYTES", 0)
    _check_vectors(CASES[0])


def _check_vectors(params: dict) -> None:
    rig = make_rig("two_cable")
    limits = Limits(box=BoxLimit(Schedule(KNOTS, LOWER), Schedule(KNOTS, UPPER)))
    mpc = _mpc(rig, limits, **params)
    rng = np.random.default_rng(7)
    for k, t in enumerate(TIMES):
        obs, x0 = _observation(rng, t, k)
        const = mpc._assemble(obs)
        q, l, u, P = mpc._q, mpc._l, mpc._u, mpc._P.toarray()
        J = _cost(mpc, rig, x0, t, obs.ref)
        box0 = 0 if params["formulation"] == "condensed" else 4 * (N + 1)
        for i in range(N):
            np.testing.assert_array_equal(
                l[box0 + 2 * i : box0 + 2 * i + 2], _box_at(t + H * i, LOWER)
            )
            np.testing.assert_array_equal(
                u[box0 + 2 * i : box0 + 2 * i + 2], _box_at(t + H * i, UPPER)
            )
        for _ in range(3):
            U = rig.hover_wrench + rng.normal(0, 2.0, (N, 2))
            z = U.ravel()
            if params["formulation"] == "sparse":
                X = [x0]
                for kk in range(N):  # the plant's ZOH: x+ = x + h v + h^2/2 (w/m + g), ...
                    p, v = X[-1][:2], X[-1][2:]
                    acc = U[kk] / rig.mass + rig.g_vec
                    X.append(np.concatenate((p + H * v + H * H / 2 * acc, v + H * acc)))
                z = np.concatenate((np.ravel(X), U.ravel()))
                Az = mpc._Aqp @ z
                np.testing.assert_allclose(Az[:box0], l[:box0], rtol=0, atol=1e-12)
                assert np.array_equal(l[:box0], u[:box0])
            value = 0.5 * z @ P @ z + q @ z + const
            assert value == pytest.approx(J(U), rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("params", CASES[:3])
def test_first_command_is_clarabels_solution_of_the_qp_written_out(params):
    """The MPC's first command (the box binding on some steps) against Clarabel on the QP
    written out in this file: exact for the active set, OSQP to its tolerance."""
    rig = make_rig("two_cable")
    limits = Limits(box=BoxLimit(Schedule(KNOTS, LOWER), Schedule(KNOTS, UPPER)))
    mpc = _mpc(rig, limits, **params)
    rng = np.random.default_rng(11)
    tol = 1e-6 if params["solver"] == "active_set" else 1e-3  # N
    bound = 0
    for k, t in enumerate([0.0, 0.31, 0.42, 0.6, 0.77, 0.8]):
        obs, x0 = _observation(rng, t, k)
        cmd = mpc.step(obs)
        Hm, f = _dense_qp(_cost(mpc, rig, x0, t, obs.ref))
        lo = np.concatenate([_box_at(t + H * i, LOWER) for i in range(N)])
        hi = np.concatenate([_box_at(t + H * i, UPPER) for i in range(N)])
        big = 1e6  # Clarabel takes finite bounds only
        U = qpsolvers.solve_qp(
            Hm, f, lb=np.maximum(lo, -big), ub=np.minimum(hi, big), solver="clarabel",
            tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11,
        )  # fmt: skip
        assert cmd.status == "ok"
        np.testing.assert_allclose(cmd.value, U[:2], rtol=0, atol=tol)
        bound += int(np.any(np.isclose(U, hi, atol=1e-6) | np.isclose(U, lo, atol=1e-6)))
    assert bound >= 2  # the box binds: the test is not only the unconstrained case
