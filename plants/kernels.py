"""The plant and the actuator as numba kernels, for the compiled loop (:mod:`study.loop`).

Each kernel repeats, operation for operation, the readable numpy code it stands for, which
stays the reference it is tested against (``tests/test_kernels.py``):

=====================  ==========================================================
kernel                 reference
=====================  ==========================================================
:func:`rk4`            :meth:`plants.Rig.rk4_step`
:func:`distribute`     :meth:`plants.tension.TensionDistributor.distribute` (its
                       closed forms; :func:`distribute_qp` its QPs, by the exact
                       active-set solvers :func:`redundant_qp` and :func:`nearest_qp`,
                       which the readable distributor calls too)
:func:`from_wrench`    :meth:`plants.Actuator.from_wrench` (with :func:`from_wrench_qp`)
:func:`from_tension`   :meth:`plants.Actuator.from_tension` (with :func:`from_tension_qp`)
=====================  ==========================================================

Speed rule: numba counts references to every array a kernel receives (an atomic increment on
entry, a decrement on exit, ~15 ns each here) unless its pruning pass can prove them paired,
which it rarely can (a branch with a loop in it is enough to defeat it). The loop therefore
hands its kernels :func:`borrowed` views, which carry no reference count. The closed forms
(:func:`from_wrench`, :func:`from_tension`) and their QP completions are separate kernels, so
that the code of the common step stays small. :func:`actuate_wrench` and
:func:`actuate_tension` join them (the kernel tests call them); the loop calls the two parts
itself, because the extra call level costs about a tenth of a plant step (measured: 16.5 ms
against 18.5 ms on the 20 s two-cable run): the closed forms compiled in, the QP completions
through :mod:`study.loop.actuation` (compiled once, apart from every kernel).

Flags are float arrays (1.0 true, 0.0 false) so that one state vector carries everything.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.arrayobj import make_array

from .actuator import BOX_TOL, CHANGE_TOL
from .tension import INSIDE_TOL, NEAREST_DELTA, REACH_TOL, REACH_TOL_QP

__all__ = [
    "borrowed",
    "distribute",
    "distribute_qp",
    "from_wrench",
    "from_wrench_qp",
    "from_tension",
    "from_tension_qp",
    "actuate_wrench",
    "actuate_tension",
    "redundant_qp",
    "nearest_qp",
    "on_bound_or",
    "matvec",
]


def state_slices(sizes: list[tuple[str, int]]) -> dict[str, slice]:
    """Consecutive slices of a flat kernel state from ``(name, size)`` pairs, plus ``"size"``
    (the whole): the layouts of the loop's and the drive's state arrays."""
    out, i = {}, 0
    for name, size in sizes:
        out[name] = slice(i, i + size)
        i += size
    out["size"] = slice(0, i)
    return out


# ---------------------------------------------------------------------------- borrowing
@intrinsic
def borrowed(typingctx, arr):
    """``borrowed(a)``: a view of the array ``a`` (same data, shape and strides) that carries
    no reference count, so that passing it to a kernel costs no atomic operations.

    Only for an array whose owner outlives every use of the view: the compiled loop borrows its
    own arguments (the Python caller holds them for the whole call) and never returns a view.
    """
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        src = make_array(aryty)(context, builder, value=args[0])
        dst = make_array(aryty)(context, builder)
        # NULL meminfo: NRT_incref/NRT_decref test it and return; NULL parent: never boxed.
        dst.meminfo = cgutils.get_null_value(dst.meminfo.type)
        dst.parent = cgutils.get_null_value(dst.parent.type)
        dst.nitems = src.nitems
        dst.itemsize = src.itemsize
        dst.data = src.data
        dst.shape = src.shape
        dst.strides = src.strides
        return dst._getvalue()

    return arr(arr), codegen


# ---------------------------------------------------------------------------- actuator
@njit(cache=True, error_model="numpy", inline="always")
def matvec(W, F, out):
    n, m = W.shape
    for i in range(n):
        s = 0.0
        for j in range(m):
            s += W[i, j] * F[j]
        out[i] = s


@njit(cache=True, error_model="numpy", inline="always")
def _changed(w, w_cmd, out):
    for i in range(w.size):
        out[i] = 1.0 if abs(w[i] - w_cmd[i]) > CHANGE_TOL * (1.0 + abs(w_cmd[i])) else 0.0


@njit(cache=True, error_model="numpy", inline="always")
def gram(W):
    """``W W^T`` (n, n), summed over the cables in order."""
    n, m = W.shape
    G = np.empty((n, n))
    for a in range(n):
        for b in range(a, n):
            s = 0.0
            for j in range(m):
                s += W[a, j] * W[b, j]
            G[a, b] = s
            G[b, a] = s
    return G


@njit(cache=True, error_model="numpy")
def solve(A, b, x):
    """``x = A^-1 b`` for a small square ``A`` (n <= 6 here) by Gaussian elimination with
    partial pivoting, overwriting ``A``; a singular ``A`` gives non-finite ``x`` (which the
    loop names), not an exception. Written out rather than ``np.linalg.solve``, whose LAPACK
    binding alone costs numba about 5 s to compile in every kernel that reaches it."""
    n = b.size
    for i in range(n):
        x[i] = b[i]
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(A[i, k]) > abs(A[p, k]):
                p = i
        if p != k:
            for c in range(n):
                A[k, c], A[p, c] = A[p, c], A[k, c]
            x[k], x[p] = x[p], x[k]
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            f = A[i, k] * inv
            for c in range(k + 1, n):
                A[i, c] -= f * A[k, c]
            x[i] -= f * x[k]
    for k in range(n - 1, -1, -1):
        s = x[k]
        for c in range(k + 1, n):
            s -= A[k, c] * x[c]
        x[k] = s / A[k, k]


#: Status of :func:`distribute`, :func:`from_wrench` and :func:`from_tension`: the readable
#: code must answer, the answer is reachable / unreachable, the QP must answer (call the
#: ``*_qp`` completion; see the module docstring on why the loop calls it itself).
DIST_PYTHON, DIST_REACHABLE, DIST_UNREACHABLE, DIST_QP = 0, 1, 2, 3


@njit(cache=True, error_model="numpy")
def distribute(W, w, lo, hi, preload, F, wrench):
    """The closed form of :meth:`plants.tension.TensionDistributor.distribute`: returns
    :data:`DIST_REACHABLE` (``F`` and ``wrench`` hold the answer), :data:`DIST_QP` (a bound is
    active or ``w`` unreachable: :func:`distribute_qp` answers) or :data:`DIST_PYTHON`
    (non-finite input: the readable code answers)."""
    n, m = W.shape
    finite = True
    if n == m == 1:
        F[0] = w[0] / W[0, 0]
    elif n == m == 2:
        a, b, c, dd = W[0, 0], W[0, 1], W[1, 0], W[1, 1]
        det = a * dd - b * c
        F[0] = (dd * w[0] - b * w[1]) / det
        F[1] = (a * w[1] - c * w[0]) / det
    elif n == m:
        for i in range(n):
            finite = finite and np.isfinite(w[i])
        if finite:
            solve(W.copy(), w, F)
    elif n == 2:
        # r = w - W F_pre and G = W W^T, written out (no allocation in the hot path)
        r0, r1 = w[0], w[1]
        s0 = 0.0
        s1 = 0.0
        g00 = 0.0
        g01 = 0.0
        g11 = 0.0
        for j in range(m):
            s0 += W[0, j] * preload[j]
            s1 += W[1, j] * preload[j]
            g00 += W[0, j] * W[0, j]
            g01 += W[0, j] * W[1, j]
            g11 += W[1, j] * W[1, j]
        r0, r1 = r0 - s0, r1 - s1
        det = g00 * g11 - g01 * g01
        y0 = (g11 * r0 - g01 * r1) / det
        y1 = (g00 * r1 - g01 * r0) / det
        for j in range(m):
            F[j] = preload[j] + (W[0, j] * y0 + W[1, j] * y1)
    else:
        finite = _closed_form_n(W, w, preload, F)
    if not finite:
        return DIST_PYTHON
    inside = True
    for j in range(m):
        inside = inside and F[j] >= lo[j] - INSIDE_TOL and F[j] <= hi[j] + INSIDE_TOL
    status = DIST_QP
    if inside:
        for j in range(m):
            F[j] = min(max(F[j], lo[j]), hi[j])
        matvec(W, F, wrench)
        # exact only as far as W is well conditioned: a miss goes to the QP, a non-finite
        # answer (W singular) stays for the loop to name (as the readable distributor)
        finite_w = True
        for i in range(n):
            finite_w = finite_w and np.isfinite(wrench[i])
        if _close(wrench, w, REACH_TOL_QP) or not finite_w:
            status = DIST_REACHABLE
    return status


@njit(cache=True, error_model="numpy")
def _closed_form_n(W, w, preload, F):
    """``F_pre + W^T (W W^T)^-1 (w - W F_pre)`` for n > 2; False on non-finite input."""
    n, m = W.shape
    r = np.empty(n)
    matvec(W, preload, r)
    finite = True
    for i in range(n):
        r[i] = w[i] - r[i]
        finite = finite and np.isfinite(r[i])
    if finite:
        y = np.empty(n)
        solve(gram(W), r, y)
        for j in range(m):
            s = 0.0
            for i in range(n):
                s += W[i, j] * y[i]
            F[j] = preload[j] + s
    return finite


@njit(cache=True, error_model="numpy", inline="always")
def _close(a, b, atol):
    ok = True
    for i in range(a.size):
        ok = ok and abs(a[i] - b[i]) <= atol
    return ok


@njit(cache=True, error_model="numpy")
def distribute_qp(W, w, lo, hi, preload, F, wrench):
    """The QP part of :meth:`plants.tension.TensionDistributor.distribute` (bounds active or
    ``w`` unreachable): the exact QPs :func:`redundant_qp`, :func:`nearest_qp`. Returns
    :data:`DIST_REACHABLE` or :data:`DIST_UNREACHABLE` (``F`` and ``wrench`` hold the
    answer), or :data:`DIST_PYTHON` (non-finite input, a QP that failed: the readable code
    falls back to OSQP)."""
    n, m = W.shape
    for i in range(n):
        if not np.isfinite(w[i]):
            return DIST_PYTHON
        for j in range(m):
            if not np.isfinite(W[i, j]):
                return DIST_PYTHON
    if n < m:
        st = redundant_qp(W, w, lo, hi, preload, F)
        if st == QP_FAILED:
            return DIST_PYTHON
        if st == QP_SOLVED:
            for j in range(m):
                F[j] = min(max(F[j], lo[j]), hi[j])
            matvec(W, F, wrench)
            if _close(wrench, w, REACH_TOL_QP):
                return DIST_REACHABLE
    if not nearest_qp(W, w, lo, hi, preload, NEAREST_DELTA, F):
        return DIST_PYTHON
    for j in range(m):
        F[j] = min(max(F[j], lo[j]), hi[j])
    matvec(W, F, wrench)
    return DIST_REACHABLE if _close(wrench, w, REACH_TOL) else DIST_UNREACHABLE


@njit(cache=True, error_model="numpy", inline="always")
def from_wrench(W, w_cmd, has_box, blo, bhi, tlo, thi, preload, F, wrench, binding, w):
    """:meth:`plants.Actuator.from_wrench` on its closed form: a :func:`distribute` status
    (``DIST_QP``: :func:`from_wrench_qp` completes it). ``w`` is (n,) scratch: the boxed
    request."""
    n = w_cmd.size
    for i in range(n):
        w[i] = min(max(w_cmd[i], blo[i]), bhi[i]) if has_box else w_cmd[i]
    st = distribute(W, w, tlo, thi, preload, F, wrench)
    if st == DIST_REACHABLE:
        if has_box:
            _changed(wrench, w_cmd, binding)
        else:
            for i in range(n):
                binding[i] = 0.0
    return st


@njit(cache=True, error_model="numpy", inline="always")
def from_wrench_qp(W, w_cmd, has_box, preload, tlo, thi, F, wrench, binding, w):
    """:func:`from_wrench` after it returned :data:`DIST_QP` (``w``: the boxed request)."""
    st = distribute_qp(W, w, tlo, thi, preload, F, wrench)
    if st != DIST_PYTHON:
        if has_box or st == DIST_UNREACHABLE:
            _changed(wrench, w_cmd, binding)
        else:
            for i in range(w.size):
                binding[i] = 0.0
    return st


@njit(cache=True, error_model="numpy", inline="always")
def from_tension(W, f_cmd, has_box, blo, bhi, tlo, thi, preload, F, wrench, binding, w_f):
    """:meth:`plants.Actuator.from_tension` up to the box: a :func:`distribute` status
    (``DIST_QP``: the wrench leaves the box, :func:`from_tension_qp` completes it). ``w_f`` is
    (n,) scratch."""
    n, m = W.shape
    clipped = False
    for j in range(m):
        F[j] = min(max(f_cmd[j], tlo[j]), thi[j])
        if F[j] != f_cmd[j]:
            clipped = True
    matvec(W, F, wrench)
    if clipped:
        matvec(W, f_cmd, w_f)
        _changed(wrench, w_f, binding)
    else:
        for i in range(n):
            binding[i] = 0.0
    st = DIST_REACHABLE
    if has_box:
        finite = True
        leaves = False
        for i in range(n):
            finite = finite and np.isfinite(wrench[i])
            if wrench[i] < blo[i] - BOX_TOL or wrench[i] > bhi[i] + BOX_TOL:
                leaves = True
        if not finite:
            st = DIST_PYTHON  # overflowed: the readable actuator reports it
        elif leaves:
            st = DIST_QP
    return st


@njit(cache=True, error_model="numpy", inline="always")
def from_tension_qp(W, f_cmd, blo, bhi, tlo, thi, preload, F, wrench, binding, w_f):
    """:func:`from_tension` after it returned :data:`DIST_QP`: the clipped tensions' wrench
    leaves the box."""
    n, m = W.shape
    w_box = np.empty(n)
    for i in range(n):
        w_box[i] = min(max(wrench[i], blo[i]), bhi[i])
    # The smallest change of the tensions that brings their wrench back into the box.
    y = np.empty(n)
    solve(gram(W), w_box - wrench, y)
    F2 = np.empty(m)
    for j in range(m):
        s = F[j]
        for i in range(n):
            s += W[i, j] * y[i]
        F2[j] = s
    inside = True
    for j in range(m):
        if not (F2[j] >= tlo[j] - BOX_TOL and F2[j] <= thi[j] + BOX_TOL):
            inside = False
    matvec(W, f_cmd, w_f)
    if inside:
        for j in range(m):
            F[j] = min(max(F2[j], tlo[j]), thi[j])
        matvec(W, F, wrench)
        _changed(wrench, w_f, binding)
        st = DIST_REACHABLE
    else:
        st = distribute(W, w_box, tlo, thi, preload, F, wrench)
        if st == DIST_QP:
            st = distribute_qp(W, w_box, tlo, thi, preload, F, wrench)
        if st != DIST_PYTHON:
            _changed(wrench, w_f, binding)
    return st


@njit(cache=True, error_model="numpy")
def actuate_wrench(W, w_cmd, has_box, blo, bhi, tlo, thi, preload, F, wrench, binding, w):
    """:func:`from_wrench` and, when needed, :func:`from_wrench_qp`: the whole actuation."""
    st = from_wrench(W, w_cmd, has_box, blo, bhi, tlo, thi, preload, F, wrench, binding, w)
    if st == DIST_QP:
        st = from_wrench_qp(W, w_cmd, has_box, preload, tlo, thi, F, wrench, binding, w)
    return st


@njit(cache=True, error_model="numpy")
def actuate_tension(W, f_cmd, has_box, blo, bhi, tlo, thi, preload, F, wrench, binding, w_f):
    """:func:`from_tension` and, when needed, :func:`from_tension_qp`: the whole actuation."""
    st = from_tension(W, f_cmd, has_box, blo, bhi, tlo, thi, preload, F, wrench, binding, w_f)
    if st == DIST_QP:
        st = from_tension_qp(W, f_cmd, blo, bhi, tlo, thi, preload, F, wrench, binding, w_f)
    return st


@njit(cache=True, error_model="numpy", inline="always")
def on_bound_or(value, lo, hi, flags):
    for i in range(value.size):
        on_lo = np.isfinite(lo[i]) and abs(value[i] - lo[i]) <= CHANGE_TOL * (1.0 + abs(lo[i]))
        on_hi = np.isfinite(hi[i]) and abs(value[i] - hi[i]) <= CHANGE_TOL * (1.0 + abs(hi[i]))
        if on_lo or on_hi:
            flags[i] = 1.0


# ---------------------------------------------------------------------------- tension QPs
# Two small strictly convex QPs of the tension distribution (plants.tension), solved exactly by
# active-set methods (finitely many steps, each a dense least-squares solve): no tolerance-
# driven iterations as in a first-order solver, and the same code in the kernel and in the
# readable TensionDistributor (which calls these compiled functions), so both loops agree bit
# for bit. Plain scalar loops only (no BLAS: its summation order is not numba's).

#: Status of :func:`redundant_qp`.
QP_FAILED, QP_SOLVED, QP_INFEASIBLE = 0, 1, 2
# Iteration cap of the active-set loops (a safeguard against cycling on degenerate
# instances; a capped solve reports failure and the caller falls back to OSQP).
_QP_ITER = 200
# A bound counts as violated beyond this, relative to 1 + |bound|.
_VIOL_TOL = 1e-12
# A constraint normal counts as dependent on the active ones when its part orthogonal to them
# has squared norm below this (the normals are unit vectors).
_DEP_TOL = 1e-20
# Relative size of R's diagonal below which a least-squares matrix counts as rank deficient.
_RANK_TOL = 1e-13
# The QPs and their helpers are separate functions, each compiled once (not inline="always":
# numba copies and types an inlined function again at each call site, 2 to 6 here; the QP
# completion's cold compile, study.loop.actuation, measured 18 s inlined, 13.8 s not).


@njit(cache=True, error_model="numpy")
def _house(A, p, q, beta, diag):
    """Householder QR of ``A[:p, :q]`` (p >= q) in place: R's strict upper triangle in ``A``,
    its diagonal in ``diag``, reflector ``k`` as ``A[k:p, k]`` with factor ``beta[k]``.
    False when a column is (numerically) dependent on the ones before it."""
    big = 0.0
    for k in range(q):
        s = 0.0
        for i in range(k, p):
            s += A[i, k] * A[i, k]
        norm = math.sqrt(s)
        big = max(big, norm)
        if not norm > _RANK_TOL * big:
            return False
        alpha = -norm if A[k, k] >= 0.0 else norm
        vk = A[k, k] - alpha
        A[k, k] = vk
        vv = vk * vk
        for i in range(k + 1, p):
            vv += A[i, k] * A[i, k]
        beta[k] = 2.0 / vv
        diag[k] = alpha
        for j in range(k + 1, q):
            t = 0.0
            for i in range(k, p):
                t += A[i, k] * A[i, j]
            t *= beta[k]
            for i in range(k, p):
                A[i, j] -= t * A[i, k]
    return True


@njit(cache=True, error_model="numpy")
def _apply(A, p, q, beta, b, transposed):
    """``b[:p] <- Q^T b`` (``transposed``) or ``Q b`` for the reflectors of :func:`_house`:
    the same reflections, in the two orders."""
    for s in range(q):
        k = s if transposed else q - 1 - s
        t = 0.0
        for i in range(k, p):
            t += A[i, k] * b[i]
        t *= beta[k]
        for i in range(k, p):
            b[i] -= t * A[i, k]


@njit(cache=True, error_model="numpy")
def _back(A, q, diag, b):
    """``b[:q] <- R^-1 b`` (R of :func:`_house`)."""
    for i in range(q - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, q):
            s -= A[i, j] * b[j]
        b[i] = s / diag[i]


@njit(cache=True, error_model="numpy")
def _forward_rt(A, q, diag, b):
    """``b[:q] <- R^-T b`` (R of :func:`_house`)."""
    for i in range(q):
        s = b[i]
        for j in range(i):
            s -= A[j, i] * b[j]
        b[i] = s / diag[i]


@njit(cache=True, error_model="numpy")
def _factor_free(W, free, nf, A, beta, diag):
    """QR of ``W_f^T`` (nf x n; ``free[:nf]`` the free cables): False when rank deficient."""
    n = W.shape[0]
    for a in range(nf):
        for i in range(n):
            A[a, i] = W[i, free[a]]
    return _house(A, nf, n, beta, diag)


@njit(cache=True, error_model="numpy")
def redundant_qp(W, w, lo, hi, preload, F):
    """``min ||F - F_pre||^2  s.t.  W F = w, lo <= F <= hi`` for a redundant rig (n < m).

    The dual active-set method of Goldfarb and Idnani for a unit Hessian: it starts at the
    minimiser on ``W F = w`` alone and adds the most violated bound, stepping along the part
    of its normal orthogonal to the active constraints and dropping a bound whose multiplier
    would turn negative, until no bound is violated (optimal) or a violated bound's normal
    lies in the span of the active ones with no multiplier to trade (``w`` unreachable). The
    answer is then recomputed from the final active set (bounds held exactly, ``W F = w`` to
    rounding). Returns :data:`QP_SOLVED` (``F`` holds it), :data:`QP_INFEASIBLE` or
    :data:`QP_FAILED` (rank-deficient ``W``, iteration cap).
    """
    n, m = W.shape
    act = np.zeros(m, np.int64)  # 0 free, 1 on lo, -1 on hi (the sign of its normal)
    u = np.zeros(m)  # multipliers of the active bounds (>= 0)
    free = np.empty(m, np.int64)
    A = np.empty((m, n))
    beta = np.empty(n)
    diag = np.empty(n)
    c = np.empty(m)
    z = np.empty(m)
    r = np.empty(m)
    y = np.empty(m)
    x = F
    for it in range(_QP_ITER):
        # np.int64, not 0: a literal 0 is typed Literal[int](0) at its first use, and numba
        # compiles _factor_free (and _house) once more for that type
        nf = np.int64(0)
        for j in range(m):
            if act[j] == 0:
                free[nf] = j
                nf += 1
        if nf < n or not _factor_free(W, free, nf, A, beta, diag):
            return QP_FAILED
        if it == 0:
            # The minimiser on W F = w: F_pre + W^T (W W^T)^-1 (w - W F_pre), by the QR.
            for i in range(n):
                s = w[i]
                for j in range(m):
                    s -= W[i, j] * preload[j]
                c[i] = s
            _forward_rt(A, n, diag, c)
            for a in range(n, nf):
                c[a] = 0.0
            _apply(A, nf, n, beta, c, False)
            for a in range(nf):
                x[free[a]] = preload[free[a]] + c[a]
        # the most violated bound of a free cable
        p, side, worst = -1, 0, 0.0
        for a in range(nf):
            j = free[a]
            v = lo[j] - x[j]
            if v > _VIOL_TOL * (1.0 + abs(lo[j])) and v > worst:
                p, side, worst = j, 1, v
            v = x[j] - hi[j]
            if v > _VIOL_TOL * (1.0 + abs(hi[j])) and v > worst:
                p, side, worst = j, -1, v
        if p < 0:
            break
        up = 0.0
        added = False
        for _inner in range(m + 1):
            # position of p among the free cables
            ap = 0
            for a in range(nf):
                if free[a] == p:
                    ap = a
            # c = Q^T (s e_p): its first n entries give the dual step, the rest the primal one
            for a in range(nf):
                c[a] = 0.0
            c[ap] = float(side)
            _apply(A, nf, n, beta, c, True)
            zz = 0.0
            for a in range(n, nf):
                zz += c[a] * c[a]
            for a in range(nf):
                z[a] = c[a] if a >= n else 0.0
            _apply(A, nf, n, beta, z, False)  # z: the normal's part orthogonal to the active set
            for i in range(n):
                y[i] = c[i]
            _back(A, n, diag, y)  # the equalities' multiplier step R^-1 Q^T (s e_p)
            # the active bounds' multiplier steps: r_k = -s_k (W^T y)_k
            t1, kdrop = np.inf, -1
            for k in range(m):
                r[k] = 0.0
                if act[k] != 0:
                    s = 0.0
                    for i in range(n):
                        s += W[i, k] * y[i]
                    r[k] = -act[k] * s
                    if r[k] > 0.0 and u[k] / r[k] < t1:
                        t1, kdrop = u[k] / r[k], k
            if zz <= _DEP_TOL:
                if kdrop < 0:
                    return QP_INFEASIBLE
                t = t1
            else:
                viol = lo[p] - x[p] if side == 1 else x[p] - hi[p]
                t2 = viol / zz
                t = min(t1, t2)
                for a in range(nf):
                    x[free[a]] += t * z[a]
                if t2 <= t1:
                    added = True
            for k in range(m):
                if act[k] != 0:
                    u[k] -= t * r[k]
            up += t
            if added:
                act[p] = side
                u[p] = up
                x[p] = lo[p] if side == 1 else hi[p]
                break
            # drop the bound whose multiplier reached zero; p stays the target
            act[kdrop] = 0
            u[kdrop] = 0.0
            nf = np.int64(0)
            for j in range(m):
                if act[j] == 0:
                    free[nf] = j
                    nf += 1
            if not _factor_free(W, free, nf, A, beta, diag):
                return QP_FAILED
        if not added:
            return QP_FAILED
    else:
        return QP_FAILED
    # Recompute from the active set: bounds exact, the free cables nearest F_pre on W F = w.
    nf = np.int64(0)
    for j in range(m):
        if act[j] == 0:
            free[nf] = j
            nf += 1
        else:
            x[j] = lo[j] if act[j] == 1 else hi[j]
    if nf < n or not _factor_free(W, free, nf, A, beta, diag):
        return QP_FAILED
    for i in range(n):
        s = w[i]
        for j in range(m):
            s -= W[i, j] * (x[j] if act[j] != 0 else preload[j])
        c[i] = s
    _forward_rt(A, n, diag, c)
    for a in range(n, nf):
        c[a] = 0.0
    _apply(A, nf, n, beta, c, False)
    for a in range(nf):
        x[free[a]] = preload[free[a]] + c[a]
    return QP_SOLVED


@njit(cache=True, error_model="numpy")
def nearest_qp(W, w, lo, hi, preload, delta, F):
    """``min ||W F - w||^2 + delta ||F - F_pre||^2  s.t.  lo <= F <= hi`` (any m >= 1).

    A primal active-set method: from ``clip(F_pre)``, each step solves the least-squares
    problem of the free cables (the others held on their bounds) by a QR of
    ``[W_f; sqrt(delta) I]`` (well conditioned where the normal equations would square
    ``W``'s condition), moves towards its answer until a bound blocks (which joins the fixed
    set) and, at a free optimum, releases the fixed cable whose gradient points most into
    the box. Exact for this strictly convex problem after finitely many steps. False on the
    iteration cap (``F`` then undefined).
    """
    n, m = W.shape
    sd = math.sqrt(delta)
    fix = np.zeros(m, np.int64)  # 0 free, 1 on lo, -1 on hi
    free = np.empty(m, np.int64)
    A = np.empty((n + m, m))
    b = np.empty(n + m)
    beta = np.empty(m)
    diag = np.empty(m)
    res = np.empty(n)
    for j in range(m):
        F[j] = min(max(preload[j], lo[j]), hi[j])
        if lo[j] == hi[j]:
            fix[j] = 2  # equal bounds: fixed for good
        elif F[j] == lo[j]:
            fix[j] = 1
        elif F[j] == hi[j]:
            fix[j] = -1
    # scale of the gradient, for the optimality test
    gs = 0.0
    for i in range(n):
        gs += abs(w[i])
    for j in range(m):
        gs += delta * abs(preload[j])
    for _it in range(_QP_ITER):
        nf = np.int64(0)  # not 0: see redundant_qp
        for j in range(m):
            if fix[j] == 0:
                free[nf] = j
                nf += 1
        if nf > 0:
            # [W_f; sqrt(delta) I] y ~ [w - W_b F_b; sqrt(delta) F_pre_f]
            for i in range(n):
                s = w[i]
                for j in range(m):
                    if fix[j] != 0:
                        s -= W[i, j] * F[j]
                b[i] = s
                for a in range(nf):
                    A[i, a] = W[i, free[a]]
            for a in range(nf):
                for c in range(nf):
                    A[n + a, c] = sd if a == c else 0.0
                b[n + a] = sd * preload[free[a]]
            if not _house(A, n + nf, nf, beta, diag):
                return False
            _apply(A, n + nf, nf, beta, b, True)
            _back(A, nf, diag, b)
            # move towards b[:nf] until a bound blocks
            t, jb, sb = 1.0, -1, 0
            for a in range(nf):
                j = free[a]
                d = b[a] - F[j]
                if b[a] < lo[j] and d < 0.0:
                    ta = (lo[j] - F[j]) / d
                    if ta < t:
                        t, jb, sb = ta, j, 1
                elif b[a] > hi[j] and d > 0.0:
                    ta = (hi[j] - F[j]) / d
                    if ta < t:
                        t, jb, sb = ta, j, -1
            if jb >= 0:
                for a in range(nf):
                    j = free[a]
                    F[j] = min(max(F[j] + t * (b[a] - F[j]), lo[j]), hi[j])
                F[jb] = lo[jb] if sb == 1 else hi[jb]
                fix[jb] = sb
                continue
            for a in range(nf):
                F[free[a]] = b[a]
        # optimal on this fixed set: release the cable whose gradient points most inwards
        for i in range(n):
            s = -w[i]
            for j in range(m):
                s += W[i, j] * F[j]
            res[i] = s
        jr, worst = -1, 0.0
        for j in range(m):
            if fix[j] == 1 or fix[j] == -1:
                g = delta * (F[j] - preload[j])
                for i in range(n):
                    g += W[i, j] * res[i]
                into = -g * fix[j]  # > 0: moving off the bound lowers the objective
                if into > 1e-13 * (1.0 + gs) and into > worst:
                    jr, worst = j, into
        if jr < 0:
            return True
        fix[jr] = 0
    return False
