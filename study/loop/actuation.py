"""The QP completions of the compiled loop's actuation, compiled once, apart from every kernel.

A kernel's closed forms (:func:`plants.kernels.from_wrench`, :func:`plants.kernels.from_tension`)
answer most plant steps; a step whose tension bounds bind or whose wrench is out of reach
(``DIST_QP``) is completed by the tension distribution's active-set QPs
(:func:`plants.kernels.from_wrench_qp`, :func:`plants.kernels.from_tension_qp`). Those QPs are
the same code in every configuration and the largest part of a kernel: compiled into one they
were about half of its compile, and many runs never need them (none of section IV-A's).

So they are compiled here, once per machine (numba caches a ``cfunc`` on disk), as a C
function (:func:`compile_qp`), and only when a run first needs them: a kernel calls it through
its address, which the driver writes into ``cfg[C_QP]`` (:func:`address`). While that entry is
0 a kernel that needs the QPs stops with ``NEED_QP``; the driver then compiles or loads this
function, writes its address and resumes the step (:mod:`study.loop.compiled`). The address is
data, never code: a kernel's cached machine code stays valid in every process, and a kernel
that is not given one asks for it instead of calling it.

What is compiled is :func:`_body` of a copy of this file named by a digest of its source and of
every module it compiles in (:func:`study.loop.generate.leaf_module`), as a kernel is: numba
keys a cache by its file alone.
"""

from __future__ import annotations

import sys
from types import SimpleNamespace

from numba import carray, cfunc, types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.arrayobj import make_array

from plants.kernels import from_tension_qp, from_wrench_qp

__all__ = [
    "QP_SIGNATURE",
    "address",
    "call_qp",
    "compile_qp",
    "fail",
    "failed",
    "is_bound",
    "is_cached",
]

_P = types.CPointer(types.float64)
#: ``actuate_qp(tension, n, m, has_box, W, cmd, blo, bhi, tlo, thi, preload, F, wrench,
#: binding, w) -> status``: four integers, then eleven float64 arrays by their data pointers.
QP_SIGNATURE = types.int64(*(types.int64,) * 4, *(_P,) * 11)
_N_INT = 4


def _body(tension, n, m, has_box, W, cmd, blo, bhi, tlo, thi, preload, F, wrench, binding, w):
    """:func:`plants.kernels.from_tension_qp` (``tension``: ``cmd`` the commanded tensions,
    (m,)) or :func:`plants.kernels.from_wrench_qp` (``cmd`` the commanded wrench, (n,); ``w``
    the boxed one), on the arrays at these pointers; returns their ``DIST_*`` status."""
    Wa = carray(W, (n, m))
    lo_t, hi_t, pre, Fa = carray(tlo, m), carray(thi, m), carray(preload, m), carray(F, m)
    wa, bind, wv = carray(wrench, n), carray(binding, n), carray(w, n)
    if tension:
        fc, lo_b, hi_b = carray(cmd, m), carray(blo, n), carray(bhi, n)
        return from_tension_qp(Wa, fc, lo_b, hi_b, lo_t, hi_t, pre, Fa, wa, bind, wv)
    return from_wrench_qp(Wa, carray(cmd, n), has_box, pre, lo_t, hi_t, Fa, wa, bind, wv)


def compile_qp(body=_body):
    """``body`` (:func:`_body`) compiled as a C function, or loaded from numba's disk cache."""
    return cfunc(QP_SIGNATURE, cache=True, error_model="numpy")(body)


@intrinsic
def call_qp(typingctx, addr, tension, n, m, has_box, W, cmd, blo, bhi, tlo, thi, preload, F,
            wrench, binding, w):  # fmt: skip
    """``call_qp(addr, tension, n, m, has_box, W, cmd, ...)``: call the :data:`QP_SIGNATURE`
    function at address ``addr`` (an int64) with these integers and the data pointers of these
    C-contiguous float64 arrays. The caller checks ``addr != 0``."""
    ints = (addr, tension, n, m, has_box)
    arrays = (W, cmd, blo, bhi, tlo, thi, preload, F, wrench, binding, w)
    if not all(isinstance(t, (types.Integer, types.Boolean)) for t in ints):
        return None
    if not all(
        isinstance(a, types.Array) and a.dtype == types.float64 and a.layout == "C" for a in arrays
    ):
        return None  # a strided view would be read as if contiguous: refused at typing
    sig = types.int64(*ints, *arrays)

    def codegen(context, builder, signature, args):
        i64 = context.get_value_type(types.int64)
        dptr = context.get_value_type(_P)
        fnty = cgutils.ir.FunctionType(i64, [i64] * _N_INT + [dptr] * len(arrays))
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        vals = [
            context.cast(builder, v, t, types.int64)
            for v, t in zip(args[1 : 1 + _N_INT], signature.args[1 : 1 + _N_INT], strict=True)
        ]
        for v, t in zip(args[1 + _N_INT :], signature.args[1 + _N_INT :], strict=True):
            vals.append(make_array(t)(context, builder, value=v).data)
        return builder.call(fn, vals)

    return sig, codegen


#: The compiled completion of this process (kept alive: kernels hold its address).
_BOUND: dict = {}


def _leaf_body():
    """:func:`_body` of this module's generated copy (imported, not compiled)."""
    from .generate import leaf_module

    return leaf_module(__name__)._body


def is_bound() -> bool:
    """Whether this process has compiled or loaded the QP completion."""
    return "qp" in _BOUND


def is_cached() -> bool:
    """Whether numba's disk cache holds the QP completion for this machine and source (True
    when that cannot be told: then no compile is announced)."""
    try:
        from numba.core.caching import FunctionCache
        from numba.core.registry import cpu_target

        from plants.compile_note import is_cached as cached

        body = _leaf_body()
        return cached(
            SimpleNamespace(_cache=FunctionCache(body), targetctx=cpu_target.target_context)
        )
    except Exception:
        return True


def failed() -> bool:
    """Whether compiling the QP completion failed in this process (:func:`fail`)."""
    return "failed" in _BOUND


def fail(exc: BaseException) -> None:
    """Record that compiling the QP completion failed, and say so once on stderr: the
    kernels' QP steps are then answered by the readable actuator (slower, same QPs)."""
    _BOUND["failed"] = exc
    print(
        f"warning: the tension distribution's QP kernel did not compile ({type(exc).__name__}: "
        f"{exc}); the steps that need it run on the readable actuator",
        file=sys.stderr,
        flush=True,
    )


def address() -> int:
    """The address of the QP completion in this process, compiled or loaded on first call."""
    if "qp" not in _BOUND:
        _BOUND["qp"] = compile_qp(_leaf_body())
    return _BOUND["qp"].address
