"""The compiled closed loop: one loop body (:func:`advance`) as a numba kernel.

It runs plant steps from ``k0`` until it needs Python: a control step of a controller written
in Python (``NEED_COMMAND``), a step whose tension distribution needs the readable actuator
(``NEED_ACTUATION``: non-finite input, a failed active-set QP), the end of the run or a stop.
The driver (:mod:`study.loop.compiled`) answers and calls it again from that step, so a
Python controller at a 10 ms period costs one call per period and a compiled law (the envelope
controller's) one call per run. It is the readable loop (:func:`study.loop.run.run_readable`)
step for step, built from the plant's kernels (:mod:`plants.kernels`) and the compiled laws
(:data:`LAWS`, chosen by an integer: numba caches a kernel on disk only when it takes no
function arguments).

Arrays (all float64 unless said; ``n`` DOF, ``m`` cables), each a slot of the two buffers
the kernel takes (:func:`pack_args`: ``cfg`` and ``code`` in the int one, the rest in the
float one):

* ``cfg`` (int64): see the ``C_*`` indices;
* ``geo``: ``[1/mass, g (n), centre (2n), half (2n), dt, p_std, v_std]`` (the state check is
  ``|x - centre| <= half``, NaN failing it);
* ``anchors`` (m, n); ``preload`` (m,);
* ``tb`` (Kt, 2m) tension bounds ``[lo | hi]`` per plant step (Kt = 1 when constant), ``bb``
  (Kb, 2n) the box likewise;
* ``refpv`` (K, 2n) reference position and velocity; ``noise`` (J, 2n) the sensor's draws;
* ``dist`` (K, n) a disturbance's acceleration ``f_ext / mass`` per plant step (read only
  when ``cfg[C_DIST]``; (1, n) otherwise);
* ``lawp`` (rows, n), ``laws`` (s,): a compiled law's constants and state;
* ``st``: the loop state, offsets in :func:`layout`;
* ``rec`` (K, 5n + m + 1): per plant step ``x, xdot, w_cmd, w_applied, tension, limit_active,
  unreachable``; ``sig`` (J, S) a compiled law's signals, ``code`` (J,) int64 its statuses;
* the plant's pieces, by ``cfg[C_PLANT]`` (:mod:`study.loop.plant_pack` packs them): the point
  mass (``PLANT_POINT``, none), a driven rig (``PLANT_DRIVEN``: winches and elastic cables,
  :func:`plants.winch_kernel.loop_step`; ``pp`` its numbers, ``ptab`` (Kt, m) the torque
  limit per plant step, ``pst`` its state and record) or a rigid platform (``PLANT_RIGID``:
  :func:`plants.rigid_kernels.rk4_euler`; ``pp = [1/m, g (3)]``, ``pa`` (m + 6, 3) the
  attachments, inertia and its inverse, ``pst`` scratch; ``dist`` is then the external wrench
  ``[f, M]`` per plant step, not divided by the mass);
* the sensor a compiled law observes through, by ``cfg[C_SENSOR]``: the noise sensor's table
  ``noise`` (``SENSOR_NOISE``) or a laser tracker (``SENSOR_TRACKER``,
  :func:`plants.sensing_kernel.tracker_observe`: ``noise`` (J, n) its draws, ``sp`` its
  numbers, ``sst`` its state and what it handed out).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from controllers.envelope_kernel import envelope_law
from plants.kernels import (
    DIST_PYTHON,
    DIST_QP,
    DIST_REACHABLE,
    borrowed,
    from_tension,
    from_tension_qp,
    from_wrench,
    from_wrench_qp,
    matvec,
    on_bound_or,
    rk4,
    state_slices,
)
from plants.rig import MIN_CABLE_LENGTH
from plants.rigid import MIN_COS_PITCH
from plants.rigid_kernels import rk4_euler
from plants.rigid_kernels import wrench_matrix as rigid_wrench
from plants.sensing_kernel import tracker_observe
from plants.winch_kernel import loop_step as driven_step

# ---------------------------------------------------------------------------- codes
DONE, DIVERGED, NEED_COMMAND, NEED_ACTUATION, BAD_COMMAND, NONFINITE = range(6)
PITCH = 6  # a rigid platform's step reached pitch +-90 deg (recorded; the state not advanced)
#: Compiled laws by the name a controller's CompiledLaw gives (0: called in Python).
LAW_PYTHON, LAW_ENVELOPE = 0, 1
LAWS = {"envelope": LAW_ENVELOPE}

# cfg indices
C_N, C_M, C_K, C_RATIO, C_LAW, C_WRENCH_HOLD, C_BOX, C_RECHECK, C_NOISE, C_TVAR, C_BVAR = range(11)
C_DIST = 11  # a disturbance table is given
C_GAP = 12  # wrench commands distributed with the model's anchors ``danchors``
C_PLANT = 13  # the plant's kind (PLANT_*)
C_SENSOR = 14  # the sensor a compiled law observes through (SENSOR_*)
N_CFG = 15
#: Plant kinds (as the compiled law, an integer: numba caches only kernels without function
#: arguments on disk).
PLANT_POINT, PLANT_DRIVEN, PLANT_RIGID = range(3)
SENSOR_NOISE, SENSOR_TRACKER = range(2)
# modes of advance() at k0
MODE_FRESH, MODE_COMMAND, MODE_ACTUATION = 0, 1, 2


def layout(n: int, m: int, n_signals: int = 0) -> dict[str, slice]:
    """Offsets of the loop state ``st`` (see :func:`advance`)."""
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


# ---------------------------------------------------------------------------- the loop
def rec_fields(n: int, m: int) -> list[tuple[str, int]]:
    """The plant-rate record block: ``(name, width)`` in order; field ``f`` of step ``k`` is at
    ``K * (sum of the widths before f) + k * width + i`` (each field a C-ordered (K, width))."""
    return [
        ("x", n), ("xdot", n), ("w_cmd", n), ("w_applied", n), ("tension", m),
        ("limit_active", n), ("unreachable", 1),
    ]  # fmt: skip


#: advance()'s arrays, ``(name, ndim)`` in slot order: each is a view of one float64 buffer
#: ``fb`` (see :func:`pack_args`), so that a call unboxes two arrays, not twenty.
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
    """advance()'s two arrays: ``ib`` (int64: ``cfg``, the slot table, ``code``) and ``fb``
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


@njit(cache=True, error_model="numpy")
def _slot1(fb, ib, s):
    o = ib[O_SLOTS + 3 * s]
    return fb[o : o + ib[O_SLOTS + 3 * s + 1]]


@njit(cache=True, error_model="numpy")
def _slot2(fb, ib, s):
    o, r, c = ib[O_SLOTS + 3 * s], ib[O_SLOTS + 3 * s + 1], ib[O_SLOTS + 3 * s + 2]
    return fb[o : o + r * c].reshape((r, c))


@njit(cache=True, error_model="numpy")
def advance(k0, mode, ib, fb):
    """Plant steps from ``k0`` until Python is needed; returns ``(k, code)``.

    ``ib`` and ``fb`` are :func:`pack_args`'s buffers: ``cfg`` at the head of ``ib`` and the
    arrays of :data:`SLOTS` in ``fb`` (named as in the module docstring). ``mode`` says what
    is already done at ``k0``: nothing (``MODE_FRESH``), the state check and the command
    (``MODE_COMMAND``, the command in ``st``), or also the actuation (``MODE_ACTUATION``, the
    actuation in ``st``). ``rec`` is the record block of :func:`rec_fields` (flat), ``sig`` a
    compiled law's signals, flat, signal ``s`` of control step ``j`` at ``(s * J + j) * n``.
    With ``cfg[C_GAP]`` a wrench command is distributed with the wrench matrix of
    ``danchors`` (the controller's model) and delivered through the plant's
    (``study.loop.run.distribution_model``). The plant's kind picks the wrench matrix, the
    plant step and what it records (see the module docstring), the sensor's how a compiled
    law observes; the loop body is the same for all.
    """
    # Borrowed views (no reference counting in the calls below: see plants.kernels.borrowed);
    # the caller holds the buffers for the whole call.
    ib, fb = borrowed(ib), borrowed(fb)
    cfg, code = ib, ib[O_CODE:]
    geo, anchors, preload = (
        _slot1(fb, ib, S_GEO),
        _slot2(fb, ib, S_ANCHORS),
        _slot1(fb, ib, S_PRELOAD),
    )
    tb, bb, refpv = _slot2(fb, ib, S_TB), _slot2(fb, ib, S_BB), _slot2(fb, ib, S_REFPV)
    noise, lawp, laws = _slot2(fb, ib, S_NOISE), _slot2(fb, ib, S_LAWP), _slot1(fb, ib, S_LAWS)
    st, rec, sig = _slot1(fb, ib, S_ST), _slot1(fb, ib, S_REC), _slot1(fb, ib, S_SIG)
    dist, danchors = _slot2(fb, ib, S_DIST), _slot2(fb, ib, S_DANCHORS)
    pp, pa, ptab = _slot1(fb, ib, S_PP), _slot2(fb, ib, S_PA), _slot2(fb, ib, S_PTAB)
    pst, sp, sst = _slot1(fb, ib, S_PST), _slot1(fb, ib, S_SP), _slot1(fb, ib, S_SST)
    n, m, K, ratio = cfg[C_N], cfg[C_M], cfg[C_K], cfg[C_RATIO]
    law, wrench_hold, has_box, recheck = cfg[C_LAW], cfg[C_WRENCH_HOLD], cfg[C_BOX], cfg[C_RECHECK]
    inv_m = geo[0]
    g = geo[1 : 1 + n]
    centre = geo[1 + n : 1 + 3 * n]
    half = geo[1 + 3 * n : 1 + 5 * n]
    dt = geo[1 + 5 * n]
    p_std, v_std = geo[2 + 5 * n], geo[3 + 5 * n]
    J = (K + ratio - 1) // ratio
    # the offsets of layout()
    o_s, o_wc, o_fh, o_bh = 0, 2 * n, 3 * n, 3 * n + m
    o_wl, o_fl, o_kind, o_cmd = 4 * n + m, 5 * n + m, 5 * n + 2 * m, 5 * n + 2 * m + 1
    o_aF = o_cmd + max(n, m)
    o_aw, o_ar, o_ab = o_aF + m, o_aF + m + n, o_aF + m + n + 1
    o_wk = o_ab + n  # scratch from here on
    # the record block's fields
    r_x, r_v, r_wc, r_wa = 0, K * n, 2 * K * n, 3 * K * n
    r_F, r_la, r_un = 4 * K * n, 4 * K * n + K * m, 5 * K * n + K * m
    gap = cfg[C_GAP]
    wk = st[o_wk:]
    F = wk[:m]
    fj = wk[m : 2 * m]
    wa = wk[2 * m : 2 * m + n]
    binding = wk[2 * m + n : 2 * m + 2 * n]
    xn = wk[2 * m + 2 * n : 2 * m + 4 * n]
    p_obs = wk[2 * m + 4 * n : 2 * m + 5 * n]
    v_obs = wk[2 * m + 5 * n : 2 * m + 6 * n]
    tmp = wk[2 * m + 6 * n : 2 * m + 9 * n]
    scratch = wk[2 * m + 9 * n : 2 * m + 10 * n]
    n_sig = sig.size // max(1, J * n)
    o_sr = 2 * m + 10 * n + n_sig * n
    sigrow = wk[2 * m + 10 * n : o_sr]
    # the wrench matrices, the disturbed gravity and a zero force, in the state's scratch (an
    # array allocated here would be reference counted)
    W = wk[o_sr : o_sr + n * m].reshape((n, m))
    Wd = wk[o_sr + n * m : o_sr + 2 * n * m].reshape((n, m)) if gap else W  # the distribution's
    gk = wk[o_sr + 2 * n * m : o_sr + 2 * n * m + n]
    zn = wk[o_sr + 2 * n * m + n : o_sr + 2 * n * m + 2 * n]
    zn[:] = 0.0
    # Views taken once (a slice per step costs reference counting in the hot loop).
    tvar, bvar = cfg[C_TVAR], cfg[C_BVAR]
    has_dist = cfg[C_DIST]
    tlo, thi = tb[0, :m], tb[0, m:]
    blo, bhi = bb[0, :n], bb[0, n:]
    state_v = st[o_s : o_s + 2 * n]
    wc_v = st[o_wc : o_wc + n]
    fh_v = st[o_fh : o_fh + m]
    bh_v = st[o_bh : o_bh + n]
    wl_v = st[o_wl : o_wl + n]
    cmd_v = st[o_cmd : o_cmd + n]
    # the plant's and the sensor's kinds
    pkind, skind = cfg[C_PLANT], cfg[C_SENSOR]
    rigid = pkind == PLANT_RIGID
    attach, inertia, inertia_inv = pa[:m], pa[m : m + 3], pa[m + 3 : m + 6]
    tau_varies = ptab.shape[0] > 1
    k = k0
    while k < K:
        given = k == k0 and mode != MODE_FRESH
        # ---- state check (NaN compares False)
        if not given:
            ok = True
            for i in range(2 * n):
                if not abs(st[o_s + i] - centre[i]) <= half[i]:
                    ok = False
            if not ok:
                return k, DIVERGED
        if rigid:  # cables from the attachment points p + R b_j (no model gap: refused)
            lmin = rigid_wrench(state_v, anchors, attach, W)
        else:
            lmin = np.inf
            for j in range(m):
                ss = 0.0
                for i in range(n):
                    d = anchors[j, i] - st[o_s + i]
                    ss += d * d
                length = math.sqrt(ss)
                lmin = min(lmin, length)
                for i in range(n):
                    W[i, j] = (anchors[j, i] - st[o_s + i]) / length
                if gap:
                    ss = 0.0
                    for i in range(n):
                        d = danchors[j, i] - st[o_s + i]
                        ss += d * d
                    length = math.sqrt(ss)
                    for i in range(n):
                        Wd[i, j] = (danchors[j, i] - st[o_s + i]) / length
        if not given and not lmin >= MIN_CABLE_LENGTH:
            return k, DIVERGED
        if tvar:
            tlo, thi = tb[k, :m], tb[k, m:]
        if bvar:
            blo, bhi = bb[k, :n], bb[k, n:]
        ctrl = k % ratio == 0
        # ---- the command, at a control step
        if ctrl and not given:
            if law == LAW_PYTHON:
                return k, NEED_COMMAND
            jc = k // ratio
            if skind == SENSOR_TRACKER:
                tracker_observe(jc, k * dt, state_v, n, J, sp, noise, sst, p_obs, v_obs)
            else:
                for i in range(n):
                    p_obs[i] = st[o_s + i]
                    v_obs[i] = st[o_s + n + i]
                if cfg[C_NOISE]:
                    for i in range(n):
                        p_obs[i] += p_std * noise[jc, i]
                        v_obs[i] += v_std * noise[jc, n + i]
            code[jc] = envelope_law(
                lawp, laws, k * dt, p_obs, v_obs, refpv, k, wl_v, sigrow, cmd_v, tmp
            )
            for q in range(n_sig):
                for i in range(n):
                    sig[(q * J + jc) * n + i] = sigrow[q * n + i]
            st[o_kind] = 0.0
            for i in range(n):
                if not np.isfinite(st[o_cmd + i]):
                    return k, BAD_COMMAND
        # ---- the actuation
        if given and mode == MODE_ACTUATION:
            for j in range(m):
                F[j] = st[o_aF + j]
            for i in range(n):
                wa[i] = st[o_aw + i]
                binding[i] = st[o_ab + i]
            reach = st[o_ar] != 0.0
        elif ctrl:
            if st[o_kind] == 0.0:
                for i in range(n):
                    st[o_wc + i] = st[o_cmd + i]
                ds = from_wrench(Wd, wc_v, has_box, blo, bhi, tlo, thi,
                                 preload, F, wa, binding, scratch)  # fmt: skip
                if ds == DIST_QP:  # completed here: see plants.kernels' speed rule
                    ds = from_wrench_qp(Wd, wc_v, has_box, preload, tlo, thi,
                                        F, wa, binding, scratch)  # fmt: skip
                if ds == DIST_PYTHON:
                    return k, NEED_ACTUATION
                reach = ds == DIST_REACHABLE
                if gap:
                    matvec(W, F, wa)  # what the platform gets
                for j in range(m):
                    st[o_fh + j] = F[j]
            else:
                for j in range(m):
                    st[o_fh + j] = st[o_cmd + j]
                matvec(W, fh_v, wc_v)
                ds = from_tension(W, fh_v, has_box, blo, bhi, tlo, thi,
                                  preload, F, wa, binding, scratch)  # fmt: skip
                if ds == DIST_QP:
                    ds = from_tension_qp(W, fh_v, blo, bhi, tlo, thi, preload,
                                         F, wa, binding, scratch)  # fmt: skip
                if ds == DIST_PYTHON:
                    return k, NEED_ACTUATION
                reach = ds == DIST_REACHABLE
            for i in range(n):
                st[o_bh + i] = binding[i]
            if has_box and ratio > 1:
                on_bound_or(wa, blo, bhi, bh_v)
        else:
            reach = True
            if wrench_hold and st[o_kind] == 0.0:
                ds = from_wrench(Wd, wc_v, has_box, blo, bhi, tlo, thi,
                                 preload, F, wa, binding, scratch)  # fmt: skip
                if ds == DIST_QP:  # completed here: see plants.kernels' speed rule
                    ds = from_wrench_qp(Wd, wc_v, has_box, preload, tlo, thi,
                                        F, wa, binding, scratch)  # fmt: skip
                if ds == DIST_PYTHON:
                    return k, NEED_ACTUATION
                reach = ds == DIST_REACHABLE
                if gap:
                    matvec(W, F, wa)
            elif recheck:
                ds = from_tension(W, fh_v, has_box, blo, bhi, tlo, thi,
                                  preload, F, wa, binding, scratch)  # fmt: skip
                if ds == DIST_QP:
                    ds = from_tension_qp(W, fh_v, blo, bhi, tlo, thi, preload,
                                         F, wa, binding, scratch)  # fmt: skip
                if ds == DIST_PYTHON:
                    return k, NEED_ACTUATION
                reach = ds == DIST_REACHABLE
                for i in range(n):
                    if st[o_bh + i] != 0.0:
                        binding[i] = 1.0
            else:
                for j in range(m):
                    F[j] = st[o_fh + j]
                matvec(W, F, wa)
                for i in range(n):
                    binding[i] = st[o_bh + i]
        for j in range(m):
            if not np.isfinite(F[j]):
                return k, NONFINITE
        # ---- record, integrate
        for i in range(n):
            rec[r_x + k * n + i] = st[o_s + i]
            rec[r_v + k * n + i] = st[o_s + n + i]
            rec[r_wc + k * n + i] = st[o_wc + i]
            rec[r_wa + k * n + i] = wa[i]
            rec[r_la + k * n + i] = binding[i]
            st[o_wl + i] = wa[i]
        for j in range(m):
            rec[r_F + k * m + j] = F[j]
            st[o_fl + j] = F[j]
        rec[r_un + k] = 0.0 if reach else 1.0
        if rigid:
            # the disturbance as a wrench [f, M] held over the step (RigidRig.rk4_step)
            cosp = rk4_euler(state_v, F, dt, anchors, attach, inertia, inertia_inv, pp,
                             dist[k] if has_dist else zn, pst, xn)  # fmt: skip
            if abs(cosp) < MIN_COS_PITCH:
                return k, PITCH
        elif pkind == PLANT_DRIVEN:
            # the winches and elastic cables deliver the commanded tensions F
            driven_step(k, K, state_v, F, pp, anchors, g, dist[k] if has_dist else zn,
                        ptab[k] if tau_varies else ptab[0], dt, pst, xn)  # fmt: skip
        elif has_dist:
            # An external force held over the step is a constant acceleration added to g
            # (the arithmetic of Rig.rk4_step with f_ext).
            for i in range(n):
                gk[i] = g[i] + dist[k, i]
            rk4(state_v, F, anchors, inv_m, gk, dt, xn, fj)
        else:
            rk4(state_v, F, anchors, inv_m, g, dt, xn, fj)
        for i in range(2 * n):
            st[o_s + i] = xn[i]
        k += 1
    return k, DONE


# ---------------------------------------------------------------------------- the disk cache
def _refresh_cache() -> None:
    """Drop :func:`advance`'s cached machine code when a kernel it calls has changed.

    numba invalidates a cached function when *its own* source file changes, not when a function
    it calls (and compiles into itself) does: after an edit of ``plants/kernels.py`` (or another
    kernel module it calls) the stale code would run. The cache is therefore keyed, in a stamp
    beside it, by a digest of all their sources.
    """
    import hashlib
    import sys
    from pathlib import Path

    digest = hashlib.sha256()
    for mod in (
        "plants.kernels",
        "plants.rigid_kernels",
        "plants.sensing_kernel",
        "plants.winch_kernel",
        "controllers.envelope_kernel",
        __name__,
    ):
        digest.update(Path(sys.modules[mod].__file__).read_bytes())
    try:
        stamp = Path(advance._cache._cache_path) / "study_loop_kernels.deps"
        if not stamp.is_file() or stamp.read_text() != digest.hexdigest():
            advance._cache.flush()
            stamp.write_text(digest.hexdigest())
    except (AttributeError, OSError):  # no cache (read-only install, numba internals moved)
        pass


_refresh_cache()
