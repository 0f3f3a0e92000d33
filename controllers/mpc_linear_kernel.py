"""The linear MPC's per-step QP vectors as numba kernels.

Each control step :class:`controllers.mpc_linear.LinearMPC` changes only the vectors of its QP
(``min 1/2 z'Pz + q'z  s.t.  l <= A z <= u``, ``P`` and ``A`` fixed at reset):
:func:`qp_vectors` writes the linear cost ``q``, the bounds ``l``, ``u`` and returns the cost's
constant, from the measured state, the reference window over the horizon (a slice of the table
sampled once per run, or extrapolated from the present sample) and the box at the horizon's
times (the box's :class:`~plants.limits.Schedule` evaluated with its own arithmetic). The
arrays are the controller's, allocated once at reset; nothing is allocated per step.
:func:`shift_and_clip` does the work after the solve: the warm start (the solution shifted by
one stage) and the command clipped into the box.

The QP is the one of ``docs/model-and-controller.md`` ("MPC formulations"), in the two forms of
:mod:`controllers.mpc_linear`:

* condensed (inputs only): ``e0 = Phi x0 + psi - r`` (the free response's error over
  ``x_1..x_N``), ``q = M e0 - Rbar u_ref`` with ``M = Gam' Qbar``; ``l``, ``u`` the box;
* sparse (states and inputs): ``q = [0, -Q r_1, ..., -Q r_{N-1}, -Q_N r_N, -R u_ref]``; the
  equality rows ``-x_0 = -x(t)`` and ``A x_k + B w_k - x_{k+1} = -c`` as
  ``l = u = [-x(t), -c, ..., -c]``, then the box.

The matrix products go through ``np.dot`` (BLAS, as numpy's ``@``), so the vectors are those
numpy computes from the same matrices.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "entry_point",
    "qp_vectors",
    "shift_and_clip",
    "REF_TABLE",
    "REF_WINDOW",
    "REF_ACCELERATION",
    "REF_VELOCITY",
    "REF_HOLD",
    "UR_FEEDFORWARD",
    "UR_HOVER",
    "UR_ZERO",
]

#: Where the reference window comes from: rows ``j..j+N`` of the run's table (``t = j h``),
#: rows ``0..N`` of a window sampled for this step, or the present sample extrapolated with
#: constant acceleration, constant velocity, or held.
REF_TABLE, REF_WINDOW, REF_ACCELERATION, REF_VELOCITY, REF_HOLD = range(5)
#: The input reference: ``m (a_d - g)``, the hover force, or zero.
UR_FEEDFORWARD, UR_HOVER, UR_ZERO = range(3)


def entry_point(dispatcher, *args):
    """The compiled entry point of ``dispatcher`` for these arguments' types (compiled or
    loaded from the cache by a first call with them): calling it skips numba's type dispatch,
    a few microseconds a call. Only for arguments whose types never change (arrays the caller
    allocated itself, scalars of fixed type): the entry point does not check them."""
    from numba import typeof

    dispatcher(*args)
    cres = dispatcher.overloads.get(tuple(typeof(a) for a in args))
    return dispatcher if cres is None else cres.entry_point


@njit(cache=True, error_model="numpy", inline="always")
def _schedule_at(S: np.ndarray, t: float, i: int) -> float:
    """Entry ``i`` of a piecewise-linear schedule at ``t`` s, as ``Schedule.__call__`` computes
    it: ``S`` (k, 1 + n) holds the knot times in column 0 and the values after them."""
    k = S.shape[0]
    if k == 1 or t <= S[0, 0]:
        return S[0, 1 + i]
    if t >= S[k - 1, 0]:
        return S[k - 1, 1 + i]
    j = 0  # the last knot at or before t (searchsorted "right" - 1)
    while S[j + 1, 0] <= t:
        j += 1
    lo, hi = S[j, 1 + i], S[j + 1, 1 + i]
    if lo == hi or not (math.isfinite(lo) and math.isfinite(hi)):
        return lo  # a step (or an infinite knot): held at the left value
    s = (t - S[j, 0]) / (S[j + 1, 0] - S[j, 0])
    return lo + s * (hi - lo)


@njit(cache=True, error_model="numpy", inline="always")
def _window(mode, t, h, times, rp, rv, ra, rows, win) -> int:
    """The reference over the horizon into ``win`` (N + 1, 3 n): ``[p, v, a]`` per stage for
    the extrapolated modes, ``[p, v, u_ref]`` rows copied for the table and window modes.
    Returns the first row taken (0 but for the table), or -1 when the table has no row for
    ``t`` (off its grid or past its end)."""
    n, K = rp.shape[0], win.shape[0]
    if mode == REF_TABLE or mode == REF_WINDOW:
        j = 0
        if mode == REF_TABLE:  # as ReferenceTable.index
            jf = np.rint(t / h)
            if abs(jf * h - t) > 1e-9 * max(1.0, abs(t)) or jf < 0 or jf + K - 1 >= rows.shape[0]:
                return -1
            j = int(jf)
        win[:, :] = rows[j : j + K]
        return j
    for k in range(K):
        tau = times[k]
        for i in range(n):
            if mode == REF_ACCELERATION:  # p + v tau + a tau^2 / 2, v + a tau, a
                win[k, i] = rp[i] + rv[i] * tau + 0.5 * ra[i] * (tau * tau)
                win[k, n + i] = rv[i] + ra[i] * tau
                win[k, 2 * n + i] = ra[i]
            elif mode == REF_VELOCITY:
                win[k, i] = rp[i] + rv[i] * tau
                win[k, n + i] = rv[i]
                win[k, 2 * n + i] = 0.0
            else:
                win[k, i] = rp[i]
                win[k, n + i] = 0.0
                win[k, 2 * n + i] = 0.0
    return 0


@njit(cache=True, error_model="numpy", inline="always")
def _input_reference(mode, ur_mode, win, ur_fix, mass, g, ur) -> None:
    """``u_ref`` (N n,) stage by stage: copied from the table's rows, or from the window's
    accelerations (``m (a - g)``, the hover force ``ur_fix``, or zero)."""
    n = g.shape[0]
    N = ur.shape[0] // n
    for k in range(N):
        for i in range(n):
            if mode == REF_TABLE or mode == REF_WINDOW:
                ur[k * n + i] = win[k, 2 * n + i]
            elif ur_mode == UR_FEEDFORWARD:
                ur[k * n + i] = mass * (win[k, 2 * n + i] - g[i])
            elif ur_mode == UR_HOVER:
                ur[k * n + i] = ur_fix[i]
            else:
                ur[k * n + i] = 0.0


@njit(cache=True, error_model="numpy")
def qp_vectors(
    mode: int,
    sparse: bool,
    t: float,
    ref0: np.ndarray,
    rows: np.ndarray,
    box: np.ndarray,
    model: tuple,
    weights: tuple,
    work: tuple,
    q: np.ndarray,
    l: np.ndarray,
    u: np.ndarray,
) -> float:
    """This step's ``q``, ``l``, ``u`` (written in place) and the cost's constant.

    Parameters
    ----------
    mode : int
        ``REF_*``: where the reference window comes from.
    sparse : bool
        The sparse form (states and inputs) or the condensed one (inputs only).
    t : float, s
        The step's time.
    ref0 : (3, n) array
        The present reference sample's ``p``, ``v``, ``a`` (m, m/s, m/s^2; read by the
        extrapolated modes only).
    rows : (R, 3 n) array
        ``[p, v, u_ref]`` per control step: the run's table, or this step's window.
    box : tuple
        ``(lower, upper, varies)``: the box's schedules, (k, 1 + n) arrays of the knot times
        and the values after them (N), and whether it varies in time (if not, its rows of
        ``l``, ``u`` were written at reset and are left as they are).
    model : tuple
        ``(times, h, Phi, psi, M, c, ur_fix, mass, g, ur_mode, MPhi, qref)``: ``times``
        (N + 1,) s, the stages' offsets ``k h``; the condensed form's ``Phi`` (N 2n, 2n),
        ``psi`` (N 2n,), ``M`` (N n, N 2n); the model's offset ``c`` (2n,); the hover force
        (n,) N, mass kg and gravity (n,) m/s^2 for the input reference ``UR_*``; and, for the
        condensed form, ``M Phi`` (N n, 2n) and ``qref``: on a table (R - N, N n), row ``j``
        the reference's share of ``q`` for the window at table row ``j``,
        ``M (psi - r_j) - Rbar u_ref,j``; extrapolated (1 + 3n, N n), that share's value for
        a zero sample, then its change per unit of each entry of ``ref0`` (it is affine in
        it); no rows: ``q`` from ``M e0`` every step.
    weights : tuple
        ``(qd, rd, QN)``: the stage state weights (2n,), input weights (n,), terminal (2n, 2n).
    work : tuple
        ``(x0, win, ur, e0)``: the measured state ``[p, p']`` (2n,) (m, m/s), and scratch
        (N + 1, 3n), (N n,) and (N 2n,).
    q, l, u : arrays
        The QP's vectors, written in place.

    Returns
    -------
    float
        The cost's constant (the cost of the plan is ``1/2 z'Pz + q'z`` plus it), or NaN when
        ``mode`` is ``REF_TABLE`` and the table has no row for ``t`` (nothing written then).
    """
    times, h, Phi, psi, M, c, ur_fix, mass, g, ur_mode, MPhi, qref = model
    qd, rd, QN = weights
    x0, win, ur, e0 = work
    n, nx = ref0.shape[1], x0.shape[0]
    N = ur.shape[0] // n
    j = _window(mode, t, h, times, ref0[0], ref0[1], ref0[2], rows, win)
    if j < 0:
        return np.nan
    _input_reference(mode, ur_mode, win, ur_fix, mass, g, ur)
    const = 0.0
    for s in range(N * n):
        const += rd[s % n] * ur[s] * ur[s]
    const *= 0.5
    _box_rows(box, t, times, nx * (N + 1) if sparse else 0, n, N, l, u)
    if sparse:
        return const + _sparse_rest(x0, win, c, qd, rd, QN, ur, q, l, u)
    tabled = qref.shape[0] > 0 and mode != REF_WINDOW  # q's reference share tabled/affine
    if tabled:
        _tabled_q(mode, j, x0, ref0, MPhi, qref, q)
    return const + _condensed_rest(x0, win, Phi, psi, M, qd, rd, QN, ur, e0, q, not tabled)


@njit(cache=True, error_model="numpy", inline="always")
def _tabled_q(mode, j, x0, ref0, MPhi, qref, q) -> None:
    """The condensed ``q = M Phi x0 +`` the reference's share: row ``j`` of the table, or,
    extrapolated, affine in the present sample ``ref0``."""
    n = ref0.shape[1]
    _matvec(MPhi, x0, q)
    if mode == REF_TABLE:
        for s in range(q.shape[0]):
            q[s] += qref[j, s]
        return
    for s in range(q.shape[0]):
        acc = qref[0, s]
        for k in range(3 * n):
            acc += ref0[k // n, k % n] * qref[1 + k, s]
        q[s] += acc


@njit(cache=True, error_model="numpy", inline="always")
def _box_rows(box, t, times, off, n, N, l, u) -> None:
    """The box at ``t + k h``, k = 0..N-1, into ``l``, ``u`` from row ``off`` on; a box
    constant in time was written once, at reset, and is left as it is."""
    lo, hi, varies = box
    for k in range(N if varies else 0):
        tk = t + times[k]
        for i in range(n):
            l[off + k * n + i] = _schedule_at(lo, tk, i)
            u[off + k * n + i] = _schedule_at(hi, tk, i)


@njit(cache=True, error_model="numpy", inline="always")
def _matvec(A, x, out) -> None:
    """``out = A x`` by loops (a small product: no BLAS call, no allocation)."""
    for i in range(A.shape[0]):
        acc = 0.0
        for k in range(A.shape[1]):
            acc += A[i, k] * x[k]
        out[i] = acc


@njit(cache=True, error_model="numpy", inline="always")
def _condensed_rest(x0, win, Phi, psi, M, qd, rd, QN, ur, e0, q, with_q) -> float:
    """The condensed form's share of the constant, ``1/2 e0' Qbar e0``, and (``with_q``) its
    ``q = M e0 - Rbar u_ref``."""
    nx = x0.shape[0]
    n = rd.shape[0]
    N = ur.shape[0] // n
    # The free response over x_1..x_N (less the model's offsets), in e0 first. With q from
    # M e0 both products are numpy's (BLAS), so q is what numpy computes from these arrays.
    if with_q:
        e0[:] = np.dot(Phi, x0)
    else:
        _matvec(Phi, x0, e0)
    for k in range(N):
        for i in range(nx):
            s = k * nx + i
            e0[s] = e0[s] + psi[s] - win[k + 1, i]  # win's p, v columns are x's layout
    if with_q:
        mq = np.dot(M, e0)
        for s in range(N * n):
            q[s] = mq[s] - rd[s % n] * ur[s]
    acc = 0.0
    for s in range((N - 1) * nx):
        acc += qd[s % nx] * (e0[s] * e0[s])
    b = (N - 1) * nx
    for i in range(nx):  # the terminal stage's dense weight
        for k in range(nx):
            acc += e0[b + i] * QN[i, k] * e0[b + k]
    return 0.5 * acc


@njit(cache=True, error_model="numpy", inline="always")
def _sparse_rest(x0, win, c, qd, rd, QN, ur, q, l, u) -> float:
    """The sparse form's ``q``, equality rows and its share of the constant."""
    nx = x0.shape[0]
    n = rd.shape[0]
    N = ur.shape[0] // n
    acc = 0.0
    for i in range(nx):
        q[i] = 0.0  # x_0 is not weighted
        l[i] = u[i] = -x0[i]
    for k in range(1, N):  # x_k, k = 1..N-1: stage weight on the target r_k (window row k)
        for i in range(nx):
            r = win[k, i]
            q[k * nx + i] = -(qd[i] * r)
            acc += qd[i] * (r * r)
            l[k * nx + i] = u[k * nx + i] = -c[i]
    rN = np.ascontiguousarray(win[N, :nx])
    qN = np.dot(QN, rN)
    for i in range(nx):
        q[N * nx + i] = -qN[i]
        l[N * nx + i] = u[N * nx + i] = -c[i]
    acc += np.dot(rN, qN)
    base = nx * (N + 1)
    for s in range(N * n):
        q[base + s] = -(rd[s % n] * ur[s])
    return 0.5 * acc


@njit(cache=True, error_model="numpy")
def shift_and_clip(
    x: np.ndarray, shift: np.ndarray, warm: np.ndarray, u0: int, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """After a solve: the warm start ``warm[i] = x[shift[i]]`` (the solution one stage on, the
    last stage repeated) and the first input ``x[u0 : u0 + n]`` clipped into ``[lo, hi]``
    (the solver meets the bounds to its tolerance, the command exactly); returns the latter
    as a new (n,) array."""
    for i in range(shift.shape[0]):
        warm[i] = x[shift[i]]
    n = lo.shape[0]
    w = np.empty(n)
    for i in range(n):
        w[i] = min(max(x[u0 + i], lo[i]), hi[i])
    return w
