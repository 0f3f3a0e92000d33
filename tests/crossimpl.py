"""How two implementations of one computation are compared (tests marked ``cross_impl``).

Two implementations of the same arithmetic (the readable numpy loop and the compiled numba
loop, a kernel and its Python source, old code and new) do not agree bit for bit on every
machine: numpy picks its transcendental and reduction kernels by the CPU's SIMD level at run
time (``numpy.show_runtime()``; AVX-512 kernels differ from libm in the last bit), and numba
calls libm. So where two implementations meet, every float array agrees to :data:`RTOL` of its
own scale (the largest finite magnitude of either array), NaN where NaN, and infinities equal;
integers, booleans, text and statuses agree exactly. The one floor: no array's scale is taken
below :data:`SCALE_FLOOR` of its SI unit. An array that stays at rounding noise (an envelope
state driven by ``[u - v]+`` of a command that is never limited sits near 1e-17 and its digits
are the residue of a cancellation of forces of tens of newtons) has no digits of its own to
agree in; at the floor it is still held to 1e-15 of its unit, far below anything the study
reports. Reruns of one implementation on one machine stay bit identical (``array_equal``).

``.ci/run`` runs the ``cross_impl`` tests a second time with numpy's highest SIMD level turned
off, so a difference of path shows on whatever CPU CI has.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

#: Relative tolerance between two implementations, of each array's own scale.
RTOL = 1e-12

#: Smallest scale an array is compared at, in its SI unit (m, N, s, ...): the study reports
#: millimetres and millinewtons, so 1e-3; times RTOL it is an absolute 1e-15.
SCALE_FLOOR = 1e-3

#: Arrays that are wall-clock times, never compared.
WALL_TIMES = ("step_time", "solve_time", "solver_time", "sig_qp_solver_time")


def assert_close(actual, desired, rtol: float = RTOL, err_msg: str = "") -> None:
    """``actual`` equals ``desired`` to ``rtol`` of their scale (floats) or exactly (others).

    Parameters
    ----------
    actual, desired : array_like
        The two implementations' results, of one shape.
    rtol : float
        Tolerance relative to ``max(|actual|, |desired|, SCALE_FLOOR)`` over their finite
        values; 0 asks for bit identity of the values.
    err_msg : str
        Named in the failure (e.g. the array's key).
    """
    x = np.asarray(actual)
    y = np.asarray(desired)
    assert x.shape == y.shape, f"{err_msg}: shape {x.shape} != {y.shape}"
    if x.dtype.kind not in "fc" and y.dtype.kind not in "fc":
        np.testing.assert_array_equal(x, y, err_msg=err_msg)
        return
    fin = np.isfinite(y)
    np.testing.assert_array_equal(np.isfinite(x), fin, err_msg=f"{err_msg}: finite pattern")
    # NaN where NaN, and each infinity of the same sign.
    np.testing.assert_array_equal(x[~fin], y[~fin], err_msg=f"{err_msg}: non-finite values")
    if not fin.any():
        return
    scale = max(float(np.abs(x[fin]).max()), float(np.abs(y[fin]).max()), SCALE_FLOOR)
    np.testing.assert_allclose(x[fin], y[fin], rtol=0, atol=rtol * scale, err_msg=err_msg)


def assert_same_run(
    a,
    b,
    rtol: float = RTOL,
    *,
    keys: Iterable[str] | None = None,
    skip: Iterable[str] = WALL_TIMES,
) -> None:
    """Records ``a`` and ``b`` of two implementations: one status, message and array set,
    every array by :func:`assert_close`.

    Parameters
    ----------
    a, b : Record
        The reference implementation's record and the other's.
    rtol : float
        See :func:`assert_close`.
    keys : iterable of str, optional
        Compare only these arrays (default: all, and the two records hold the same names).
    skip : iterable of str
        Arrays not compared (wall times).
    """
    assert (a.status, a.message) == (b.status, b.message)
    if keys is None:
        assert set(a.arrays) == set(b.arrays), set(a.arrays) ^ set(b.arrays)
        keys = a.arrays
    skip = set(skip)
    for key in keys:
        if key not in skip:
            assert_close(b.arrays[key], a.arrays[key], rtol, err_msg=key)
