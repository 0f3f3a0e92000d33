"""The compiled closed loop's step, written once: the template of every generated kernel.

:func:`advance` runs plant steps from ``k0`` until it needs Python: a control step of a
controller written in Python (``NEED_COMMAND``), a step whose tension distribution needs the
readable actuator (``NEED_ACTUATION``: non-finite input, a failed active-set QP), the end of
the run or a stop. The driver (:mod:`study.loop.compiled`) answers and calls it again from that
step, so a Python controller at a 10 ms period costs one call per period and a compiled law one
call per run.

Each plant step: state check -> the plant's wrench matrix -> (at a control step) the sensor
and the law -> the actuator (limits, tension distribution, hold) -> record -> the plant's step.
The plant, the sensor and the law are *stages* of their components, imported in the block
between the ``stages`` markers below; :mod:`study.loop.generate` writes a copy of this file
per configuration with that block replaced, so that a kernel holds only the components its
runs use (and compiles only those). This file's own block (the point mass, exact sensing, a
Python controller) is the default configuration's. Stage signatures:
:mod:`study.loop.components`. The buffers: :mod:`study.loop.layout`. The actuation's QP
completions, the same in every configuration, are not compiled in: the kernel calls them by
their address (:mod:`study.loop.actuation`), and asks for it (``NEED_QP``) when it has none.
"""

# isort: skip_file
# (the stages block below is replaced as a whole: study.loop.generate)
from __future__ import annotations

import numpy as np
from numba import njit

from plants.kernels import (
    DIST_PYTHON,
    DIST_QP,
    DIST_REACHABLE,
    borrowed,
    from_tension,
    from_wrench,
    matvec,
    on_bound_or,
)
from plants.rig import MIN_CABLE_LENGTH
from study.loop.actuation import call_qp
from study.loop.layout import (
    BAD_COMMAND,
    C_BOX,
    C_BVAR,
    C_DIST,
    C_GAP,
    C_K,
    C_M,
    C_N,
    C_QP,
    C_RATIO,
    C_RECHECK,
    C_TVAR,
    C_WRENCH_HOLD,
    DIVERGED,
    DONE,
    MODE_ACTUATION,
    MODE_FRESH,
    NEED_ACTUATION,
    NEED_COMMAND,
    NEED_QP,
    NONFINITE,
    PITCH,
    O_CODE,
    S_ANCHORS,
    S_BB,
    S_DANCHORS,
    S_DIST,
    S_GEO,
    S_LAWP,
    S_LAWS,
    S_NOISE,
    S_PA,
    S_PP,
    S_PRELOAD,
    S_PST,
    S_PTAB,
    S_REC,
    S_REFPV,
    S_SIG,
    S_SP,
    S_SST,
    S_ST,
    S_TB,
    slot1,
    slot2,
)

# ---- stages: study.loop.generate replaces the lines from here to the end marker
from plants.point_kernel import step as plant_step
from plants.point_kernel import wrench as plant_wrench
from study.loop.stages import exact_observe as observe
from study.loop.stages import no_law as law

COMPILED_LAW = False
# ---- end of stages


@njit(cache=True, error_model="numpy", inline="always")
def _actuate(ctrl, cfg, st, o, W, Wd, blo, bhi, tlo, thi, preload, F, wa, binding, scratch):
    """The actuation of one plant step into ``F``, ``wa``, ``binding``: a fresh command at a
    control step (``ctrl``), else the held one. Returns a DIST_* status (DIST_PYTHON: the
    readable actuator must answer; DIST_QP: the QP completion is needed and not bound, nothing
    of the loop's data changed but what the step takes again). Each actuation kernel is called
    from one place (a call site is compiled code: numba compiles a kernel into every caller);
    the QP completions are not compiled in but called by their address (study.loop.actuation).
    """
    n, m, gap, has_box = cfg[C_N], cfg[C_M], cfg[C_GAP], cfg[C_BOX]
    o_wc, o_fh, o_bh, o_kind, o_cmd = o[0], o[1], o[2], o[3], o[4]
    wc_v, fh_v, bh_v = st[o_wc : o_wc + n], st[o_fh : o_fh + m], st[o_bh : o_bh + n]
    wrench = st[o_kind] == 0.0
    # a wrench distributed (a fresh one, or the held one each step under a wrench hold), the
    # tensions clipped (fresh ones, or the held ones against bounds that may have moved), or
    # the tensions held as they are
    distribute = wrench and (ctrl or cfg[C_WRENCH_HOLD] != 0)
    clip = not distribute and (ctrl or cfg[C_RECHECK] != 0)
    if ctrl:
        if wrench:
            for i in range(n):
                wc_v[i] = st[o_cmd + i]
        else:
            for j in range(m):
                fh_v[j] = st[o_cmd + j]
            matvec(W, fh_v, wc_v)
    ds = DIST_REACHABLE
    if distribute:
        ds = from_wrench(Wd, wc_v, has_box, blo, bhi, tlo, thi, preload, F, wa, binding, scratch)
        if ds == DIST_QP:  # completed here: see plants.kernels' speed rule
            if cfg[C_QP] == 0:
                return DIST_QP
            ds = call_qp(cfg[C_QP], 0, n, m, has_box, Wd, wc_v, blo, bhi, tlo, thi, preload, F, wa,
                         binding, scratch)  # fmt: skip
        if gap and ds != DIST_PYTHON:
            matvec(W, F, wa)  # what the platform gets
    elif clip:
        ds = from_tension(W, fh_v, has_box, blo, bhi, tlo, thi, preload, F, wa, binding, scratch)
        if ds == DIST_QP:
            if cfg[C_QP] == 0:
                return DIST_QP
            ds = call_qp(cfg[C_QP], 1, n, m, has_box, W, fh_v, blo, bhi, tlo, thi, preload, F, wa,
                         binding, scratch)  # fmt: skip
    else:
        for j in range(m):
            F[j] = fh_v[j]
        matvec(W, F, wa)
        for i in range(n):
            binding[i] = bh_v[i]
    if ctrl:
        if wrench:
            for j in range(m):
                fh_v[j] = F[j]
        for i in range(n):
            bh_v[i] = binding[i]
        if has_box and cfg[C_RATIO] > 1:
            # A command on the box bound stays limited while it is held, even when the held
            # tensions' wrench drifts off the bound as the pose changes.
            on_bound_or(wa, blo, bhi, bh_v)
    elif clip:
        for i in range(n):
            if bh_v[i] != 0.0:
                binding[i] = 1.0
    return ds


@njit(cache=True, error_model="numpy", inline="always")
def _record(k, K, n, m, st, o_s, o_wc, o_wl, o_fl, F, wa, binding, reach, rec):
    """Plant step ``k`` into the record block (see layout.rec_fields); the delivered force
    and tensions into the loop's data (the next observation's)."""
    r_x, r_v, r_wc, r_wa = 0, K * n, 2 * K * n, 3 * K * n
    r_F, r_la, r_un = 4 * K * n, 4 * K * n + K * m, 5 * K * n + K * m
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


@njit(cache=True, error_model="numpy", inline="always")
def _command(k, jc, J, n, dt, st, o_s, o_cmd, o_kind, o_wl, views, sp, noise, sst, p_obs, v_obs,
             sigrow, sig, code, tmp):  # fmt: skip
    """The compiled law's command of control step ``jc`` (through the sensor) into ``st``;
    False when it is not finite."""
    lawp, laws, refpv = views
    state_v = st[o_s : o_s + 2 * n]
    observe(jc, k * dt, state_v, n, J, sp, noise, sst, p_obs, v_obs)
    code[jc] = law(lawp, laws, k * dt, p_obs, v_obs, refpv, k, st[o_wl : o_wl + n], sigrow,
                   st[o_cmd : o_cmd + n], tmp)  # fmt: skip
    n_sig = sigrow.size // n
    for q in range(n_sig):
        for i in range(n):
            sig[(q * J + jc) * n + i] = sigrow[q * n + i]
    st[o_kind] = 0.0
    for i in range(n):
        if not np.isfinite(st[o_cmd + i]):
            return False
    return True


@njit(cache=True, error_model="numpy")
def advance(k0, mode, ib, fb):
    """Plant steps from ``k0`` until Python is needed; returns ``(k, code)``.

    ``ib`` and ``fb`` are :func:`study.loop.layout.pack_args`'s buffers. ``mode`` says what
    is already done at ``k0``: nothing (``MODE_FRESH``), the state check and the command
    (``MODE_COMMAND``, the command in ``st``), or also the actuation (``MODE_ACTUATION``, the
    actuation in ``st``).
    """
    # Borrowed views (no reference counting in the calls below: see plants.kernels.borrowed);
    # the caller holds the buffers for the whole call.
    ib, fb = borrowed(ib), borrowed(fb)
    cfg, code = ib, ib[O_CODE:]
    geo, anchors, preload = slot1(fb, ib, S_GEO), slot2(fb, ib, S_ANCHORS), slot1(fb, ib, S_PRELOAD)
    tb, bb, refpv = slot2(fb, ib, S_TB), slot2(fb, ib, S_BB), slot2(fb, ib, S_REFPV)
    noise, lawp, laws = slot2(fb, ib, S_NOISE), slot2(fb, ib, S_LAWP), slot1(fb, ib, S_LAWS)
    st, rec, sig = slot1(fb, ib, S_ST), slot1(fb, ib, S_REC), slot1(fb, ib, S_SIG)
    dist, danchors = slot2(fb, ib, S_DIST), slot2(fb, ib, S_DANCHORS)
    pp, pa, ptab = slot1(fb, ib, S_PP), slot2(fb, ib, S_PA), slot2(fb, ib, S_PTAB)
    pst, sp, sst = slot1(fb, ib, S_PST), slot1(fb, ib, S_SP), slot1(fb, ib, S_SST)
    n, m, K, ratio = cfg[C_N], cfg[C_M], cfg[C_K], cfg[C_RATIO]
    inv_m, g, dt = geo[0], geo[1 : 1 + n], geo[1 + 5 * n]
    centre, half = geo[1 + n : 1 + 3 * n], geo[1 + 3 * n : 1 + 5 * n]
    J = (K + ratio - 1) // ratio
    # the offsets of layout()
    o_s, o_wc, o_fh, o_bh = 0, 2 * n, 3 * n, 3 * n + m
    o_wl, o_fl, o_kind, o_cmd = 4 * n + m, 5 * n + m, 5 * n + 2 * m, 5 * n + 2 * m + 1
    o_aF = o_cmd + max(n, m)
    o_aw, o_ar, o_ab = o_aF + m, o_aF + m + n, o_aF + m + n + 1
    wk = st[o_ab + n :]  # the kernel's scratch: arrays allocated here would be counted
    F, fj, wa, binding = wk[:m], wk[m : 2 * m], wk[2 * m : 2 * m + n], wk[2 * m + n : 2 * m + 2 * n]
    xn, p_obs = wk[2 * m + 2 * n : 2 * m + 4 * n], wk[2 * m + 4 * n : 2 * m + 5 * n]
    v_obs, tmp = wk[2 * m + 5 * n : 2 * m + 6 * n], wk[2 * m + 6 * n : 2 * m + 9 * n]
    scratch = wk[2 * m + 9 * n : 2 * m + 10 * n]
    o_sr = 2 * m + 10 * n + (sig.size // max(1, J * n)) * n
    sigrow = wk[2 * m + 10 * n : o_sr]
    W = wk[o_sr : o_sr + n * m].reshape((n, m))
    Wd = wk[o_sr + n * m : o_sr + 2 * n * m].reshape((n, m)) if cfg[C_GAP] else W
    gk = wk[o_sr + 2 * n * m : o_sr + 2 * n * m + n]
    zn = wk[o_sr + 2 * n * m + n : o_sr + 2 * n * m + 2 * n]
    zn[:] = 0.0
    tvar, bvar, has_dist = cfg[C_TVAR], cfg[C_BVAR], cfg[C_DIST]
    tlo, thi, blo, bhi = tb[0, :m], tb[0, m:], bb[0, :n], bb[0, n:]
    state_v = st[o_s : o_s + 2 * n]
    offs = np.array((o_wc, o_fh, o_bh, o_kind, o_cmd))  # (a small array, once per call)
    tau_varies = ptab.shape[0] > 1
    k = k0
    while k < K:
        given = k == k0 and mode != MODE_FRESH
        if not given:  # the state check (NaN compares False)
            for i in range(2 * n):
                if not abs(st[o_s + i] - centre[i]) <= half[i]:
                    return k, DIVERGED
        lmin = plant_wrench(state_v, anchors, danchors, cfg[C_GAP], pa, W, Wd)
        if not given and not lmin >= MIN_CABLE_LENGTH:
            return k, DIVERGED
        if tvar:
            tlo, thi = tb[k, :m], tb[k, m:]
        if bvar:
            blo, bhi = bb[k, :n], bb[k, n:]
        ctrl = k % ratio == 0
        if ctrl and not given:
            if not COMPILED_LAW:
                return k, NEED_COMMAND
            if not _command(k, k // ratio, J, n, dt, st, o_s, o_cmd, o_kind, o_wl,
                            (lawp, laws, refpv), sp, noise, sst, p_obs, v_obs, sigrow, sig,
                            code, tmp):  # fmt: skip
                return k, BAD_COMMAND
        if given and mode == MODE_ACTUATION:
            for j in range(m):
                F[j] = st[o_aF + j]
            for i in range(n):
                wa[i] = st[o_aw + i]
                binding[i] = st[o_ab + i]
            reach = st[o_ar] != 0.0
        else:
            ds = _actuate(ctrl, cfg, st, offs, W, Wd, blo, bhi, tlo, thi, preload, F, wa,
                          binding, scratch)  # fmt: skip
            if ds == DIST_PYTHON:
                return k, NEED_ACTUATION
            if ds == DIST_QP:
                return k, NEED_QP
            reach = ds == DIST_REACHABLE
        for j in range(m):
            if not np.isfinite(F[j]):
                return k, NONFINITE
        _record(k, K, n, m, st, o_s, o_wc, o_wl, o_fl, F, wa, binding, reach, rec)
        dist_k = dist[k] if has_dist else zn
        code_k = plant_step(k, K, state_v, F, dt, anchors, inv_m, g, dist_k, has_dist, pp, pa,
                            ptab[k] if tau_varies else ptab[0], pst, xn, fj, gk)  # fmt: skip
        if code_k != DONE:  # the plant's stop (a rigid platform's pitch at +-90 deg)
            return k, PITCH
        for i in range(2 * n):
            st[o_s + i] = xn[i]
        k += 1
    return k, DONE
