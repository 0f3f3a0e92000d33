"""The compiled loop's data layout: the codes it returns, its flags, and the two buffers every
generated kernel (:mod:`study.loop.generate`) takes.

A kernel receives two arrays, an int64 ``ib`` (the flags ``cfg``, the slot table, the compiled
law's status codes) and a float64 ``fb`` (every array of :data:`SLOTS`, one after another), so
that a call unboxes two arrays, not twenty, and every configuration has the same signature.

The slots (all float64; ``n`` DOF, ``m`` cables):

* ``geo``: ``[1/mass, g (n), centre (2n), half (2n), dt]`` (the state check is
  ``|x - centre| <= half``, NaN failing it);
* ``anchors`` (m, n), ``danchors`` (m, n) the model's anchors (a wrench command is distributed
  with them when ``cfg[C_GAP]``); ``preload`` (m,);
* ``tb`` (Kt, 2m) tension bounds ``[lo | hi]`` per plant step (Kt = 1 when constant), ``bb``
  (Kb, 2n) the box likewise;
* ``refpv`` (K, 2n) the reference's position and velocity;
* ``dist`` (K, n or 6) the disturbance per plant step as the plant takes it (a point mass: an
  acceleration ``f / m``; a rigid platform: the wrench ``[f, M]``); (1, n) zeros when none;
* the plant's model ``pp`` (1-D), ``pa`` (2-D), ``ptab`` (Kp, m) its table per plant step,
  and its data ``pst`` (its state and record): :class:`study.loop.components.PlantPack`;
* the sensor's model ``sp``, its draws ``noise`` (J, c) and its data ``sst``;
* the compiled law's constants ``lawp`` (rows, n) and state ``laws``, its signals ``sig``
  (signal ``s`` of control step ``j`` at ``(s * J + j) * n``);
* ``st`` the loop's own data (:func:`layout`), ``rec`` the plant-rate record
  (:func:`rec_fields`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from plants.kernels import state_slices

# ---------------------------------------------------------------------------- codes
#: What a kernel call returns: the run is done, it diverged, it needs a command or an
#: actuation from Python, the command or the tensions are not finite, a rigid platform's step
#: reached pitch +-90 deg (recorded; the state not advanced), the step needs the QP completion
#: and ``cfg[C_QP]`` is 0 (:mod:`study.loop.actuation`: nothing of the step is kept but the
#: state check and the command; it is taken again from its wrench matrix on).
DONE, DIVERGED, NEED_COMMAND, NEED_ACTUATION, BAD_COMMAND, NONFINITE, PITCH, NEED_QP = range(8)

# cfg indices (flags and sizes: read at run time; the components are compiled in); C_QP: the
# address of the QP completion (study.loop.actuation), 0 until a run needs it
C_N, C_M, C_K, C_RATIO, C_WRENCH_HOLD, C_BOX, C_RECHECK, C_TVAR, C_BVAR, C_DIST, C_GAP = range(11)
C_QP = 11
N_CFG = 12
# modes of advance() at k0: nothing done, the command given, the actuation given
MODE_FRESH, MODE_COMMAND, MODE_ACTUATION = 0, 1, 2


def layout(n: int, m: int, n_signals: int = 0) -> dict[str, slice]:
    """Offsets of the loop's data ``st``."""
    sizes = [
        ("state", 2 * n),  # the plant state [p, v]
        ("w_cmd", n),
        ("f_hold", m),
        ("bind_hold", n),
        ("w_last", n),
        ("f_last", m),
        ("kind", 1),  # 0: wrench command, 1: tension command
        ("cmd", max(n, m)),  # the fresh command of this control step
        ("act_F", m),  # an actuation handed in (MODE_ACTUATION)
        ("act_w", n),
        ("act_reach", 1),
        ("act_bind", n),
        ("work", 2 * m + 12 * n + n_signals * n + 2 * n * m),  # the kernel's scratch
    ]
    return state_slices(sizes)


def rec_fields(n: int, m: int) -> list[tuple[str, int]]:
    """The plant-rate record block: ``(name, width)`` in order; field ``f`` of step ``k`` is at
    ``K * (sum of the widths before f) + k * width + i`` (each field a C-ordered (K, width))."""
    return [
        ("x", n), ("xdot", n), ("w_cmd", n), ("w_applied", n), ("tension", m),
        ("limit_active", n), ("unreachable", 1),
    ]  # fmt: skip


#: The kernel's arrays, ``(name, ndim)`` in slot order: each a view of the float64 buffer.
SLOTS = (
    ("geo", 1), ("anchors", 2), ("preload", 1), ("tb", 2), ("bb", 2), ("refpv", 2),
    ("noise", 2), ("lawp", 2), ("laws", 1), ("st", 1), ("rec", 1), ("sig", 1), ("dist", 2),
    ("danchors", 2), ("pp", 1), ("pa", 2), ("ptab", 2), ("pst", 1), ("sp", 1), ("sst", 1),
)  # fmt: skip
(S_GEO, S_ANCHORS, S_PRELOAD, S_TB, S_BB, S_REFPV, S_NOISE, S_LAWP, S_LAWS, S_ST, S_REC, S_SIG,
 S_DIST, S_DANCHORS, S_PP, S_PA, S_PTAB, S_PST, S_SP, S_SST) = range(len(SLOTS))  # fmt: skip
#: Where the slot table starts in ``ib`` (after the ``C_*`` entries) and where ``code`` starts.
O_SLOTS = N_CFG
O_CODE = N_CFG + 3 * len(SLOTS)


def pack_args(
    cfg: np.ndarray, arrays: dict[str, np.ndarray | tuple[int, ...]], n_code: int
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """A kernel's two arrays: ``ib`` (int64: ``cfg``, the slot table, ``code``) and ``fb``
    (float64: every array of :data:`SLOTS`, one after another).

    ``arrays`` maps each slot's name to its contents (copied in) or to a shape (left
    uninitialised: an output). Returns ``(ib, fb, views)``, ``views`` the slots (and
    ``"code"``) as views of the buffers, to read what the kernel wrote.
    """
    shapes = {}
    for name, nd in SLOTS:
        a = arrays[name]
        shape = tuple(a) if isinstance(a, tuple) else np.shape(a)
        if len(shape) != nd:
            raise ValueError(f"kernel slot {name!r}: expected {nd} dimension(s), got {shape}")
        shapes[name] = shape
    sizes = [math.prod(shapes[name]) for name, _ in SLOTS]
    fb = np.empty(sum(sizes))
    ib = np.zeros(O_CODE + n_code, np.int64)
    ib[:N_CFG] = cfg
    views: dict[str, np.ndarray] = {}
    o = 0
    for s, (name, nd) in enumerate(SLOTS):
        shape, size = shapes[name], sizes[s]
        v = fb[o : o + size].reshape(shape)
        a = arrays[name]
        if not isinstance(a, tuple):
            v[...] = a
        ib[O_SLOTS + 3 * s : O_SLOTS + 3 * s + 3] = (o, shape[0], shape[1] if nd == 2 else 0)
        views[name] = v
        o += size
    views["code"] = ib[O_CODE:]
    return ib, fb, views


@njit(cache=True, error_model="numpy", inline="always")
def slot1(fb, ib, s):
    """Slot ``s`` of :data:`SLOTS` (1-D) as a view of ``fb``."""
    o = ib[O_SLOTS + 3 * s]
    return fb[o : o + ib[O_SLOTS + 3 * s + 1]]


@njit(cache=True, error_model="numpy", inline="always")
def slot2(fb, ib, s):
    """Slot ``s`` of :data:`SLOTS` (2-D) as a view of ``fb``."""
    o, r, c = ib[O_SLOTS + 3 * s], ib[O_SLOTS + 3 * s + 1], ib[O_SLOTS + 3 * s + 2]
    return fb[o : o + r * c].reshape((r, c))
