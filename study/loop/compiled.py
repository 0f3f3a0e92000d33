"""The driver of the compiled loop: packs a :class:`~study.loop.run.Run` into its kernel's
buffers, calls the kernel of its configuration (:mod:`study.loop.generate`) and answers what
it hands back.

* a controller with a compiled law (:meth:`controllers.base.Controller.compiled`) runs the
  whole run inside the kernel;
* a controller written in Python is called once per control period (with the same checks of
  its answer as on the readable loop), the plant steps between in the kernel;
* the tension distribution's QPs (a redundant rig with a bound active, an unreachable wrench)
  are solved inside the kernel (:func:`plants.kernels.distribute_qp`), by a function compiled
  apart from every kernel and only once a run needs it (:mod:`study.loop.actuation`: the kernel
  stops with ``NEED_QP``, the driver binds it and the step is taken again); a step they cannot take
  (non-finite input, a failed active-set solve, which OSQP then answers) is actuated by the
  readable :class:`plants.Actuator` and handed back; ``meta["loop"]["readable_steps"]`` counts
  them.

The plant, the sensor and the law are components (:mod:`study.loop.components`): every plant
class registered there runs here. A run the kernel cannot take (:func:`compiled_unsupported`)
runs on the readable loop and ``meta["loop"]`` says why.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from controllers.base import Command, Controller
from plants import Rig
from plants.actuator import bounds_on_grid, on_bound
from plants.rig import RigGeometryError

from ..core.interrupts import is_user_interrupt
from . import actuation
from . import layout as lay
from .components import (
    PlantPack,
    SensorPack,
    law_stage,
    plant_kernel,
    sensor_unsupported,
)
from .generate import KernelConfig, kernel_for
from .run import (
    Run,
    _exc_text,
    _HeldCommand,
    _row,
    actuate_command,
    check_force,
    distribution_model,
    observation,
    singular_message,
    step_controller,
)
from .seams import TensionHold, WrenchHold
from .state import bounds_box, why_stopped
from .warmup import announce_config

__all__ = ["compiled_unsupported", "run_compiled"]


def compiled_unsupported(run: Run) -> str:
    """Why the compiled loop cannot take this run (``""`` when it can)."""
    kernel = plant_kernel(run.rig)
    if kernel is None:
        return (
            f"plant class {type(run.rig).__name__} has no compiled component "
            "(study.loop.components.register_plant)"
        )
    for hook in (kernel.refuses, kernel.unsupported):
        why = hook(run) if hook is not None else ""
        if why:
            return why
    d = run.disturbance
    if d is not None and not (
        callable(getattr(d, "table", None)) and getattr(d, "time_only", True)
    ):
        # The kernel takes a force known in advance on the plant grid (a function of time).
        return "a disturbance without a table(t) (the kernel takes a force of time only)"
    why = sensor_unsupported(run, _may_compile(run.controller) and not kernel.python_law)
    if why:
        # A compiled law observes inside the kernel (the noise sensor's table or the tracker's
        # stage); a controller called in Python observes through any sensor, called in Python.
        return why
    if type(run.hold) not in (TensionHold, WrenchHold):
        return f"hold policy {type(run.hold).__name__} is not a built-in one"
    return ""


def _may_compile(ctrl) -> bool:
    """Whether the controller may hand the kernel a compiled law (its class has one)."""
    return isinstance(ctrl, Controller) and type(ctrl).compiled is not Controller.compiled


@dataclass(eq=False)
class _Kernel:
    """A run packed for its kernel: the buffers, their views and the components' packs."""

    advance: object
    ib: np.ndarray
    fb: np.ndarray
    views: dict
    L: dict
    plant: PlantPack
    sensor: SensorPack
    gap: Rig | None
    dist: np.ndarray


def _law(run: Run):
    """The controller's compiled law (None: its Python step is called), or the message of a
    ``compiled()`` that raised."""
    ctrl = run.controller
    try:
        # Only a real Controller offers its law: a wrapper that delegates attributes to one
        # must still have its own step called. A rigid platform's controller runs its Python
        # step (the laws are the point mass's).
        if isinstance(ctrl, Controller) and not plant_kernel(run.rig).python_law:
            return ctrl.compiled(), ""
        return None, ""
    except BaseException as exc:
        if is_user_interrupt(exc):
            raise
        return None, f"{type(ctrl).__name__}.compiled raised: {_exc_text(exc)}"


def _bounds(run: Run) -> tuple[np.ndarray, np.ndarray, bool, bool]:
    """The tension bounds ``[lo | hi]`` and the box likewise on the plant grid (one row when
    constant), and whether each varies."""
    lims, rig, t_grid = run.limits, run.rig, run.A["t"]
    t_varies = lims.tension is not None and lims.tension.time_varying
    b_varies = lims.box is not None and lims.box.time_varying
    tlo, thi, blo, bhi = bounds_on_grid(lims, rig, t_grid if (t_varies or b_varies) else t_grid[:1])
    tb = np.hstack((tlo, thi)) if t_varies else np.hstack((tlo, thi))[:1]
    bb = np.hstack((blo, bhi)) if b_varies else np.hstack((blo, bhi))[:1]
    return np.ascontiguousarray(tb), np.ascontiguousarray(bb), t_varies, b_varies


def _pack(run: Run, law) -> _Kernel:
    """Pack ``run`` into its kernel's buffers (see :mod:`study.loop.layout`)."""
    rig = run.rig
    n, m, K, J = rig.n_dof, rig.n_cables, run.K, run.J
    kernel = plant_kernel(rig)
    tb, bb, t_varies, b_varies = _bounds(run)
    sensor, plant = SensorPack.of(run, law), kernel.pack(run)
    gap = distribution_model(rig, run.model)
    cfg = np.zeros(lay.N_CFG, np.int64)
    cfg[lay.C_N], cfg[lay.C_M], cfg[lay.C_K], cfg[lay.C_RATIO] = n, m, K, run.ratio
    cfg[lay.C_WRENCH_HOLD] = run.hold.name == "wrench"
    cfg[lay.C_BOX] = run.limits.box is not None
    cfg[lay.C_RECHECK] = t_varies or run.limits.box is not None
    cfg[lay.C_TVAR], cfg[lay.C_BVAR], cfg[lay.C_GAP] = t_varies, b_varies, gap is not None
    # the QP completion's address once this process has it (else the kernel asks: _drive)
    cfg[lay.C_QP] = actuation.address() if actuation.is_bound() else 0
    dist = np.zeros((1, n))
    if run.disturbance is not None:
        forces = np.asarray(run.disturbance.table(run.A["t"]), float)
        per_mass = kernel.disturbance == "acceleration"
        check_force(forces[:1], n if per_mass else 6, run.disturbance)
        dist = np.ascontiguousarray(forces / rig.mass if per_mass else forces)
        cfg[lay.C_DIST] = 1
    centre, half = bounds_box(rig)
    geo = np.concatenate(([1.0 / rig.mass], rig.g_vec, centre, half, [run.dt]))
    preload = np.empty(m)
    preload[:] = np.asarray(rig.preload, float)  # a number or one per cable
    n_sig = 0 if law is None else len(law.signals)
    L = lay.layout(n, m, n_sig)
    st = np.full(L["size"].stop, np.nan)
    st[L["state"]] = run.state0
    st[L["kind"]] = 0.0
    n_rec = K * sum(w for _, w in lay.rec_fields(n, m))
    if law is None:
        # no law, no signals: an empty slot (one float would read as a signal when J n = 1)
        lawp, laws, sig, n_code = np.zeros((1, n)), np.zeros(1), np.zeros(0), 1
    else:
        lawp, laws = np.ascontiguousarray(law.params, float), law.state
        sig, n_code = (n_sig * J * n,), J
    danchors = rig.anchors if gap is None else np.ascontiguousarray(gap.anchors, float)
    arrays = {
        "geo": geo, "anchors": rig.anchors, "preload": preload, "tb": tb, "bb": bb,
        "refpv": (K, 2 * n), "noise": sensor.noise, "lawp": lawp, "laws": laws, "st": st,
        "rec": (n_rec,), "sig": sig, "dist": dist, "danchors": danchors, "pp": plant.pp,
        "pa": plant.pa, "ptab": plant.ptab, "pst": plant.pst, "sp": sensor.sp, "sst": sensor.sst,
    }  # fmt: skip
    ib, fb, views = lay.pack_args(cfg, arrays, n_code)
    refpv = views["refpv"]  # [p, v] of the reference: filled a column at a time (an hstack of
    for i in range(n):  # two (K, n) arrays copies n values per call, K calls)
        refpv[:, i] = run.ref.p[:, i]
        refpv[:, n + i] = run.ref.v[:, i]
    plant.pst, sensor.sst = views["pst"], views["sst"]
    config = KernelConfig(kernel.stages, sensor.stage, None if law is None else law_stage(law.law))
    advance = kernel_for(config, announce_config)
    return _Kernel(advance, ib, fb, views, L, plant, sensor, gap, dist)


def run_compiled(run: Run) -> tuple[tuple[int, str, str], dict]:
    """Run on the compiled loop; returns ``((k_done, status, message), loop_info)``."""
    law, message = _law(run)
    if message:
        return (0, "controller_error", message), {"path": "compiled", "why": "compiled() failed"}
    kn = _pack(run, law)
    k_done, status, message, readable_steps, t_kernel = _drive(run, kn)
    _unpack(run, kn.views["rec"], lay.rec_fields(run.rig.n_dof, run.rig.n_cables), run.K)
    run.plant_pack = kn.plant  # the plant's data: finish() reads what it recorded
    kn.sensor.finish(run)
    info = {"path": "compiled", "controller": "python" if law is None else "compiled"}
    if readable_steps:
        info["readable_steps"] = readable_steps
    if law is not None:
        _law_record(run, kn, law, k_done, t_kernel)
    return (k_done, status, message), info


def _drive(run: Run, kn: _Kernel) -> tuple[int, str, str, int, float]:
    """Call the kernel until the run ends, answering what it hands back (a command, an
    actuation); returns ``(k_done, status, message, readable_steps, kernel seconds)``."""
    rig, ctrl, L, st = run.rig, run.controller, kn.L, kn.views["st"]
    n, t_grid, ratio = rig.n_dof, run.A["t"], run.ratio
    advance = _entry_point(kn.advance)
    k, mode, status, message = 0, lay.MODE_FRESH, "ok", ""
    # the state's slices, looked up once (a Python controller is called every period)
    s_wl, s_fl = L["w_last"], L["f_last"]
    s_p = slice(L["state"].start, L["state"].start + n)  # the position p and velocity v
    s_v = slice(L["state"].start + n, L["state"].start + 2 * n)
    s_kind, c0 = L["kind"].start, L["cmd"].start
    readable_steps, t_kernel = 0, 0.0
    while True:
        t0 = time.perf_counter()
        k, rc = advance(k, mode, kn.ib, kn.fb)
        t_kernel += time.perf_counter() - t0
        if rc == lay.DONE:
            break
        if rc == lay.PITCH:  # step k is recorded; the readable step says why it stops
            k, status, message = k + 1, "diverged", _pitch_message(run, st, L, k, kn.dist)
            break
        t, j = t_grid[k], k // ratio
        if rc == lay.DIVERGED:
            status, why = why_stopped(rig, st[L["state"]].copy())
            message = f"t={t:.6g} s: {why}"
            break
        if rc == lay.NEED_QP:  # the step needs the QPs: bind them and take the step again
            addr = _bind_qp()
            if addr:
                kn.ib[lay.C_QP] = addr
                mode = lay.MODE_COMMAND
                continue
            rc = lay.NEED_ACTUATION  # none in this process: the readable actuator answers
        if rc == lay.NEED_COMMAND:
            p_obs, v_obs = run.sensor.observe(j, t, st[s_p], st[s_v])
            obs = observation(
                j, t, p_obs, v_obs, _row(run.ref, k), st[s_wl].copy(), st[s_fl].copy()
            )
            cmd, message = step_controller(run, obs, j, t)
            if cmd is None:
                status = "controller_error"
                break
            wrench = cmd.kind == "wrench"
            st[s_kind] = 0.0 if wrench else 1.0
            st[c0 : c0 + (n if wrench else rig.n_cables)] = cmd.value
            mode = lay.MODE_COMMAND
            continue
        if rc == lay.BAD_COMMAND:
            status = "controller_error"
            message = (
                f"{type(ctrl).__name__} at control step {j} (t={t:.6g} s): "
                f"wrench command is not finite: {st[L['cmd']][:n].tolist()}"
            )
            break
        if rc == lay.NONFINITE:
            p = st[L["state"]][:n].copy()
            W = rig.wrench_matrix(p, check=False)
            status, message = "solver_failed", f"t={t:.6g} s: {singular_message(rig, p, W)}"
            break
        # NEED_ACTUATION: this step's tension distribution needs the readable actuator.
        try:
            _actuate_readable(run, st, L, k, kn.gap)
        except RuntimeError as exc:  # the tension distribution's solver failed
            status, message = "solver_failed", f"t={t:.6g} s: {exc}"
            break
        readable_steps += 1
        mode = lay.MODE_ACTUATION
    return k, status, message, readable_steps, t_kernel


def warm_qp() -> None:
    """Compile (said first) or load the QP completion in this process before any run needs it
    (a runner's warm-up: its forked workers then have it; see :func:`_bind_qp`)."""
    _bind_qp()


def _bind_qp() -> int:
    """The QP completion's address, compiled (said first, timed as a kernel compile) or loaded
    on this process's first need; 0 when it cannot be compiled (said once: the readable
    actuator then answers the steps that need the QPs, as for a failed QP)."""
    from .generate import add_compiled
    from .warmup import announce_qp

    if actuation.failed():
        return 0
    cold = not actuation.is_cached()
    if cold:
        announce_qp()
    t0 = time.perf_counter()
    try:
        addr = actuation.address()
    except Exception as exc:  # a compile error: the run goes on, slower, on the readable one
        actuation.fail(exc)
        return 0
    finally:
        if cold:
            add_compiled(time.perf_counter() - t0)
    return addr


def _law_record(run: Run, kn: _Kernel, law, k_done: int, t_kernel: float) -> None:
    """A compiled law's signals, statuses and step times into the record."""
    J, n, ratio = run.J, run.rig.n_dof, run.ratio
    sig, code = kn.views["sig"], kn.views["code"]
    j_done = (k_done + ratio - 1) // ratio
    for i, name in enumerate(law.signals):
        run.signals[name] = sig[i * J * n : (i + 1) * J * n].reshape(J, n)
    A = run.A
    texts = A["ctrl_status"]
    # The labels in the record's text type, so that take() writes them in place.
    labels = np.asarray(law.statuses, texts.dtype)
    codes = code[:j_done]
    if j_done == J and codes.min() == codes.max():
        # One status throughout (most runs): a read-only row of it, broadcast (the texts
        # are 96 bytes a step that the record stores as one label anyway).
        A["ctrl_status"] = np.broadcast_to(labels[codes[0] : codes[0] + 1], (J,))
    elif j_done and codes.min() == codes.max():
        texts[:j_done] = labels[codes[0]]
    else:
        np.take(labels, codes, out=texts[:j_done])
    if j_done:
        # The law is not timed step by step inside the kernel: each control step gets an
        # equal share of the kernel's wall time.
        A["step_time"][:j_done] = t_kernel / j_done
    if law.finish is not None:
        law.finish({s: a[:j_done] for s, a in run.signals.items()}, A["t_ctrl"][:j_done])


def _entry_point(dispatcher):
    """The compiled entry point of a kernel's one signature: calling it skips numba's type
    dispatch (a few us a call, paid once per control period of a Python controller). The
    dispatcher itself when it holds several signatures or numba's internals differ."""
    try:
        (sig,) = dispatcher.signatures
        return dispatcher.overloads[sig].entry_point
    except Exception:
        return dispatcher


def _pitch_message(run: Run, st: np.ndarray, L: dict, k: int, dist: np.ndarray) -> str:
    """The message of a rigid platform's step ``k`` that reached pitch +-90 deg: the readable
    step (:meth:`plants.rigid.RigidRig.rk4_step`) taken again raises it."""
    f_ext = dist[k] if run.disturbance is not None else None
    try:
        run.rig.rk4_step(st[L["state"]].copy(), st[L["f_last"]].copy(), run.dt, f_ext)
    except RigGeometryError as exc:
        return f"t={run.A['t'][k]:.6g} s: {exc}"
    return f"t={run.A['t'][k]:.6g} s: pitch reached +-90 deg"  # pragma: no cover (same kernel)


def _actuate_readable(run: Run, st: np.ndarray, L: dict, k: int, gap: Rig | None) -> None:
    """Actuate plant step ``k`` with the readable actuator; the result goes into ``st``."""
    rig, actuator = run.rig, run.actuator
    n, m = rig.n_dof, rig.n_cables
    t = run.A["t"][k]
    p = st[L["state"]][:n].copy()
    W = rig.wrench_matrix(p, check=False)
    W_dist = None if gap is None else gap.wrench_matrix(p, check=False)
    if k % run.ratio == 0:
        wrench = st[L["kind"]] == 0.0
        c = L["cmd"]
        value = st[c.start : c.start + (n if wrench else m)].copy()
        act, w_cmd, f_hold = actuate_command(
            actuator, t, W, Command(value, "wrench" if wrench else "tension"), W_dist
        )
        binding = act.binding
        bind_hold = binding
        if run.limits.box is not None and run.ratio > 1:
            bind_hold = binding | on_bound(act.w_applied, *actuator.box_bounds(t))
        st[L["w_cmd"]], st[L["f_hold"]], st[L["bind_hold"]] = w_cmd, f_hold, bind_hold
    else:
        held = _HeldCommand()
        held.kind = "wrench" if st[L["kind"]] == 0.0 else "tension"
        held.w_cmd = st[L["w_cmd"]].copy()
        held.f_hold = st[L["f_hold"]].copy()
        held.bind_hold = st[L["bind_hold"]] != 0.0
        held.W_dist = W_dist
        act, binding = run.hold.between(actuator, t, W, held)
    st[L["act_F"]] = act.tension
    st[L["act_w"]] = act.w_applied
    st[L["act_reach"]] = 1.0 if act.reachable else 0.0
    st[L["act_bind"]] = binding


def _unpack(run: Run, rec: np.ndarray, fields, K: int) -> None:
    """The record's plant-rate arrays as views of the kernel's block (no copies)."""
    i = 0
    for name, width in fields:
        block = rec[i : i + K * width]
        i += K * width
        if name in ("limit_active", "unreachable"):
            block = block == 1.0
        run.A[name] = block.reshape(K, width) if name != "unreachable" else block
