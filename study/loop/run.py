"""One closed-loop run: set up, run on the compiled or the readable loop, assemble the record.

Reads like the block diagram: reference -> sensor -> controller -> actuator (limits, hold) ->
rig (+ disturbance) -> state. :func:`simulate` sets a run up once (:class:`Run`), hands it to
the compiled loop (:mod:`study.loop.compiled`) when that can take it and to the readable loop
(:func:`run_readable`) otherwise, and assembles the :class:`~study.core.record.Record` the same way
for both; ``meta["loop"]`` says which loop ran and why.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from controllers.base import (
    Command,
    ControlContext,
    Controller,
    Observation,
    Signal,
    signals_left_out,
)
from plants import Actuator, Limits, Reference, Rig
from plants.actuator import at_limit, bounds_on_grid, on_bound
from plants.references import RefSample
from plants.rig import MIN_CABLE_LENGTH as MIN_LENGTH
from plants.rig import RigGeometryError
from plants.rigid import RigidRig

from ..core.interrupts import is_user_interrupt
from ..core.record import CTRL_FIELDS, PLANT_FIELDS, Record
from .numerics import blame_inputs, notes_from_warnings
from .seams import Disturbance, HoldPolicy, NoisySensor, Sensor, hold_policy
from .state import bounds_box, why_stopped
from .timing import (
    DEFAULT_HOLD,
    SimulationError,
    check_timing,
    control_period,
    control_ratio,
    grid_steps,
)

__all__ = ["simulate", "Run", "run_readable"]


@dataclass(eq=False)
class Run:
    """Everything one run needs, set up and checked once (shared by both loops).

    ``A`` holds the preallocated record arrays (plant rate (K, ...), control rate (J, ...));
    ``signals`` the controller's signals as they are recorded.
    """

    rig: Rig
    model: Rig
    limits: Limits
    controller: Controller
    reference: Reference
    duration: float
    dt: float
    period: float
    ratio: int
    hold: HoldPolicy
    sensor: Sensor
    disturbance: Disturbance | None
    state0: np.ndarray  # the plant state [p, v] at t = 0 (simulate's x0)
    K: int
    J: int
    ref: object
    actuator: Actuator
    ctx: ControlContext
    A: dict
    declared: dict[str, Signal]
    meta: dict
    signals: dict = field(default_factory=dict)
    plant_pack: object = None  # the plant component's model and data (either loop sets it)
    left_out: tuple[str, ...] = ()  # declared signals the record leaves out (not requested)


@notes_from_warnings  # kept with the run, never printed raw with numpy's source lines
def simulate(
    rig: Rig,
    limits: Limits | None,
    controller: Controller,
    reference: Reference,
    duration: float,
    dt: float = 1e-3,
    *,
    period: float | None = None,
    hold: str | HoldPolicy = DEFAULT_HOLD,
    x0: np.ndarray | None = None,
    noise: tuple[float, float] = (0.0, 0.0),
    seed: int = 0,
    meta: Mapping | None = None,
    model: Rig | None = None,
    sensor: Sensor | None = None,
    disturbance: Disturbance | None = None,
    compiled: bool = True,
    signals: str | Sequence[str] = "default",
) -> Record:
    """Run one closed-loop simulation.

    Parameters
    ----------
    rig : plants.Rig
        The plant.
    limits : plants.Limits or None
        Applied by the actuator to every command.
    controller : controllers.Controller
    reference : plants.Reference
        Target trajectory with ``n_dof == rig.n_dof``.
    duration : float, s
    dt : float, s
        Plant integration step (fixed-step RK4), default 1 ms.
    period : float, s, optional
        Control period; default the controller's own ``period``, else ``dt``. Must be a whole
        multiple of ``dt``. The command is held between control steps (zero-order hold).
    hold : {"tension", "wrench"} or HoldPolicy
        What is held between control steps: the tensions (as a winch holds them; the default)
        or the generalised force (re-distributed into tensions every plant step).
    x0 : (2 n_dof,) array, optional
        Initial state ``[p, p']``; default the reference's position at rest.
    noise : (float, float)
        Standard deviations of Gaussian measurement noise on the position (m) and velocity
        (m/s) the controller observes (the default sensor's); the plant is not affected.
    seed : int
        Seed of the noise generator: the same seed gives bit-identical runs.
    model : plants.Rig, optional
        The controller's model of the rig (``ctx.model``); default the plant ``rig``. It must
        have the plant's numbers of DOF and cables.
    sensor : Sensor, optional
        What the controller observes; default :class:`~study.loop.seams.NoisySensor` with
        ``noise`` and ``seed``.
    disturbance : Disturbance, optional
        An external force on the platform; default none.
    compiled : bool
        Use the compiled loop where it can take the run (the default); False forces the
        readable loop (the reference the compiled one is tested against).
    signals : "default", "all" or sequence of str
        The controller's declared signals the record keeps: ``"default"`` those declared
        ``record="always"`` (every one a figure or a metric reads), ``"all"`` every one, a
        list of names the default ones and these. The run computes them all either way; the
        record names the ones it leaves out in ``meta["signals_left_out"]``.

    Returns
    -------
    Record
        ``status`` is ``"ok"`` for a run that finished (or a status the controller's
        ``run_status`` gives it), ``"diverged"``, ``"hit_floor"``, ``"controller_error"`` or
        ``"solver_failed"`` for one that stopped (its arrays are cut at that step).
    """
    # setup() takes simulate's arguments as they are (the loop's own switch aside).
    run = setup(**{k: v for k, v in locals().items() if k != "compiled"})
    if isinstance(run, Record):
        return run  # the controller failed in reset
    out, loop = _run_loop(run, compiled)
    return finish(run, *first_step_verdict(run, *out), loop)


def _run_loop(run: Run, compiled: bool) -> tuple[tuple[int, str, str], dict]:
    """Run ``run`` on the compiled loop where it can take it, else on the readable one: the
    loop's ``(k_done, status, message)`` and ``meta["loop"]``."""
    try:
        from .compiled import compiled_unsupported, run_compiled
    except ImportError as exc:  # numba is a core dependency; say so if it is missing
        why = f"the compiled loop is unavailable: {exc}"
    else:
        why = "compiled=False" if not compiled else compiled_unsupported(run)
    if why:
        return run_readable(run), {"path": "python", "controller": "python", "why": why}
    return run_compiled(run)


def first_step_verdict(run: Run, k_done: int, status: str, message: str) -> tuple[int, str, str]:
    """A state or command that is not finite at the very first step, with a number of the
    inputs beyond the physical-sanity bound, is the inputs' fault: status ``error`` and the
    parameter named (:mod:`study.loop.numerics`); anything else is as the loop found it."""
    first = (status == "diverged" and k_done <= 1) or (
        status in ("controller_error", "solver_failed") and k_done == 0
    )
    if not first:
        return k_done, status, message
    parts = {
        "rig": run.rig.describe(),
        "limits": run.limits.describe(),
        "controller.params": run.controller.params.model_dump(mode="json"),
    }
    for name in ("model", "sensor", "disturbance"):  # described in the record's meta
        if isinstance(run.meta.get(name), dict):
            parts[name] = run.meta[name]
    blame = blame_inputs(parts)
    if not blame:
        return k_done, status, message
    return k_done, "error", f"{message.splitlines()[0]}: at the first step: {blame}"


def setup(
    rig, limits, controller, reference, duration, dt, *, period, hold, x0, noise, seed, meta,
    model=None, sensor=None, disturbance=None, signals="default",
) -> Run | Record:  # fmt: skip
    """Check :func:`simulate`'s arguments and prepare a :class:`Run` (or the record of a
    failed reset)."""
    hold_name = hold.name if isinstance(hold, HoldPolicy) else hold
    check_timing(duration, dt, hold_name)
    model = _checked_model(rig, model, reference)
    limits = limits or Limits()
    period = control_period(period, controller.period, dt)
    ratio = control_ratio(period, dt)
    n = rig.n_dof
    left_out = _left_out(controller, signals)
    K = grid_steps(duration, dt)
    J = (K + ratio - 1) // ratio
    t_grid = np.arange(K) * dt
    ref = reference.sample(t_grid)
    for arr in ref:
        # Observations hand out rows of these arrays: a controller must not be able to
        # rewrite the recorded reference.
        arr.setflags(write=False)
    x0 = _checked_start(rig, ref, x0)
    if isinstance(rig, RigidRig):
        check_rigid_run(rig, ref.p, controller, hold_name)
    if sensor is None:
        sensor = NoisySensor(*noise, seed=seed)
    sensor.reset(n, J)
    ctx = ControlContext(model, limits, reference, period, duration)
    info = {
        "rig": rig.describe(),
        "limits": limits.describe(),
        "controller": _describe_controller(controller),
        "dt": dt, "period": period, "duration": duration, "hold": hold_name,
        "noise": [float(s) for s in noise], "seed": seed,
    }  # fmt: skip
    if model is not rig:
        info["model"] = model.describe()
    if not isinstance(sensor, NoisySensor):
        info["sensor"] = _describe(sensor)
    if disturbance is not None:
        info["disturbance"] = _describe(disturbance)
    info.update(meta or {})
    run = Run(
        rig, model, limits, controller, reference, duration, dt, period, ratio,
        hold_policy(hold), sensor, disturbance, x0, K, J, ref, Actuator(rig, limits), ctx,
        _record_arrays(t_grid, ref, ratio, J),
        {s.name: s for s in getattr(controller, "signals", ())}, info, left_out=left_out,
    )  # fmt: skip
    return _reset(run)


def _left_out(controller, signals) -> tuple[str, ...]:
    """The controller's declared signals that ``signals`` leaves out of the record."""
    try:
        return signals_left_out(tuple(getattr(controller, "signals", ())), signals)
    except ValueError as exc:
        name = getattr(controller, "name", "") or type(controller).__name__
        raise SimulationError(f"signals of controller {name!r}: {exc}") from None


def _checked_model(rig, model, reference):
    """The controller's model (default the plant), checked against the plant and reference."""
    if reference.n_dof != rig.n_dof:
        raise SimulationError(
            f"reference has {reference.n_dof} DOF, rig {rig.name!r} has {rig.n_dof}"
        )
    model = rig if model is None else model
    if (model.n_dof, model.n_cables) != (rig.n_dof, rig.n_cables):
        raise SimulationError(
            f"model {model.name!r} has {model.n_dof} DOF and {model.n_cables} cables, the "
            f"plant {rig.name!r} {rig.n_dof} and {rig.n_cables}"
        )
    return model


def _checked_start(rig, ref, x0) -> np.ndarray:
    """The start state ``[p, v]`` (default the reference's position at rest), checked."""
    n = rig.n_dof
    if x0 is None:
        x0 = np.concatenate((ref.p[0], np.zeros(n)))
    x0 = np.asarray(x0, dtype=float).copy()
    if x0.shape != (2 * n,):
        raise SimulationError(f"x0 must have shape ({2 * n},), got {x0.shape}")
    rig.check_position(x0[:n])  # a clear error before anything runs
    return x0


def _record_arrays(t_grid, ref, ratio: int, J: int) -> dict:
    """The record's arrays known before the run, and the control-rate ones to fill."""
    nan = np.nan
    return {
        "t": t_grid, "xd": ref.p, "xd_dot": ref.v, "xd_ddot": ref.a,
        # filled after the run (bounds are functions of time only)
        "tension_lower": None, "tension_upper": None, "box_lower": None, "box_upper": None,
        "t_ctrl": t_grid[::ratio].copy(),
        "step_time": np.full(J, nan),
        "solver_time": np.full(J, nan),
        # "" is all zero bytes: zeros() gets them from the allocator (no 24 x 4 bytes a step
        # written up front that the loops write again).
        "ctrl_status": np.zeros(J, dtype="<U24"),
    }  # fmt: skip


def _describe_controller(controller) -> dict:
    return {
        "name": controller.name or type(controller).__name__,
        "class": f"{type(controller).__module__}:{type(controller).__qualname__}",
        "params": controller.params.model_dump(mode="json"),
    }


def _reset(run: Run) -> Run | Record:
    """The controller's reset: the run, or the record of a reset that raised."""
    controller = run.controller
    try:
        controller.reset(run.ctx)
    except ValueError as exc:
        # A controller refusing these settings (e.g. a period too long for its filter) is bad
        # input, reported as such before anything runs.
        name = controller.name or type(controller).__name__
        raise SimulationError(f"controller {name!r} cannot run this scenario: {exc}") from exc
    except BaseException as exc:  # a user's controller may raise anything, even SystemExit
        if is_user_interrupt(exc):
            raise
        msg = f"{type(controller).__name__}.reset raised: {_exc_text(exc)}"
        return finish(run, 0, "controller_error", msg, {"path": "python", "why": "reset failed"})
    return run


def _describe(obj) -> object:
    d = getattr(obj, "describe", None)
    return d() if callable(d) else f"{type(obj).__module__}:{type(obj).__qualname__}"


def _exc_text(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}\n" + traceback.format_exc(limit=-3)


# ---------------------------------------------------------------------------- readable loop
class _HeldCommand:
    """The command the actuator holds between control steps (see :class:`HoldPolicy`)."""

    __slots__ = ("kind", "w_cmd", "f_hold", "bind_hold", "W_dist")


def distribution_model(rig: Rig, model: Rig) -> Rig | None:
    """The rig whose geometry distributes a wrench command into tensions, when it is not the
    plant: the controller's model, if its anchors (or attachments) differ from the plant's.

    On a real rig the tension distribution runs on the controller's computer with its model
    (the paper's Fig. 3); the platform then gets ``W_true(p) f``. None when the model's
    geometry is the plant's (the default run, a mass-only mismatch, a driven plant's plain
    rig), so that such runs are exactly as before.
    """
    if model is rig:
        return None
    same = np.array_equal(model.anchors, rig.anchors)
    a, b = getattr(model, "attachments", None), getattr(rig, "attachments", None)
    if a is not None or b is not None:
        same = same and a is not None and b is not None and np.array_equal(a, b)
    return None if same else model


def plant_arrays(run: Run) -> None:
    """Allocate the plant-rate record arrays the loop fills (the compiled loop has its own)."""
    K, n, m, nan = run.K, run.rig.n_dof, run.rig.n_cables, np.nan
    for key, width in (("x", n), ("xdot", n), ("w_cmd", n), ("w_applied", n), ("tension", m)):
        run.A[key] = np.full((K, width), nan)
    run.A["limit_active"] = np.zeros((K, n), bool)
    run.A["unreachable"] = np.zeros(K, bool)


def run_readable(run: Run) -> tuple[int, str, str]:
    """The readable loop: every seam called from Python (a sensor, a disturbance or a hold
    policy of the user's), the plant stepped by the same numba stage as the compiled loop
    (:func:`_plant_stepper`). Fills ``run.A`` and ``run.signals``; returns
    ``(k_done, status, message)``."""
    plant_arrays(run)
    rig, actuator, A = run.rig, run.actuator, run.A
    n, m, K, ratio = rig.n_dof, rig.n_cables, run.K, run.ratio
    t_grid, ref = A["t"], run.ref
    box = run.limits.box is not None
    hold, sensor, disturbance = run.hold, run.sensor, run.disturbance
    state = run.state0.copy()  # [p, v]; the record's "x" is the position p
    status, message = "ok", ""
    w_last, f_last = np.full(n, np.nan), np.full(m, np.nan)
    held = _HeldCommand()
    held.W_dist = None
    gap = distribution_model(rig, run.model)
    k_done = 0
    centre, half = bounds_box(rig)
    plant_step = _plant_stepper(run)
    for k in range(K):
        t = t_grid[k]
        p, v = state[:n], state[n:]
        _, length = rig.cable_vectors(p)  # the plant's own geometry (a rigid one's: p + R b_j)
        # One cheap test per step; the reason is worked out only when it fails.
        if not ((np.abs(state - centre) <= half).all() and length.min() >= MIN_LENGTH):
            status, why = why_stopped(rig, state)
            message = f"t={t:.6g} s: {why}"
            break
        W = rig.wrench_matrix(p, check=False)
        if gap is not None:
            held.W_dist = gap.wrench_matrix(p, check=False)
        act = None
        if k % ratio == 0:
            j = k // ratio
            p_obs, v_obs = sensor.observe(j, t, p, v)
            obs = observation(j, t, p_obs, v_obs, _row(ref, k), w_last, f_last)
            cmd, message = step_controller(run, obs, j, t)
            if cmd is None:
                status = "controller_error"
                break
            try:
                act, w_cmd, f_hold = actuate_command(actuator, t, W, cmd, held.W_dist)
            except RuntimeError as exc:  # the tension distribution's solver failed
                status, message = "solver_failed", f"t={t:.6g} s: {exc}"
                break
            held.kind, held.w_cmd, held.f_hold = cmd.kind, w_cmd, f_hold
            binding = held.bind_hold = act.binding
            if box and ratio > 1:
                # A command on the box bound stays limited while it is held, even when the
                # held tensions' wrench drifts off the bound as the pose changes.
                held.bind_hold = binding | on_bound(act.w_applied, *actuator.box_bounds(t))
        if act is None:
            try:
                act, binding = hold.between(actuator, t, W, held)
            except RuntimeError as exc:
                status, message = "solver_failed", f"t={t:.6g} s: {exc}"
                break
        if not np.isfinite(act.tension).all():
            status, message = "solver_failed", f"t={t:.6g} s: {singular_message(rig, p, W)}"
            break
        A["x"][k], A["xdot"][k] = p, v
        A["w_cmd"][k], A["w_applied"][k], A["tension"][k] = held.w_cmd, act.w_applied, act.tension
        A["limit_active"][k] = binding
        if not act.reachable:
            A["unreachable"][k] = True
        w_last, f_last = act.w_applied, act.tension
        f_ext = None if disturbance is None else disturbance.force(t, p, v)
        try:
            state = plant_step(k, state, act.tension, f_ext)
        except RigGeometryError as exc:  # pitch reached +-90 deg: Euler angles end there
            status, message = "diverged", f"t={t:.6g} s: {exc}"
            k_done = k + 1
            break
        k_done = k + 1
    return k_done, status, message


def check_force(forces: np.ndarray, width: int, disturbance) -> np.ndarray:
    """``forces`` (rows, width) as a disturbance must give them, or a clear error (numba
    checks no bounds: a force of the wrong size would read its neighbours)."""
    if forces.ndim != 2 or forces.shape[1] != width:
        name = type(disturbance).__name__
        raise SimulationError(
            f"disturbance {name} gives a force of shape {forces.shape[1:]}, the plant takes "
            f"({width},) (one number per DOF; [f, M] on a rigid platform)"
        )
    return forces


def _plant_stepper(run: Run):
    """``step(k, state, tension, f_ext) -> new state`` of the run's plant: its component's
    stage (:mod:`study.loop.components`; the same numba code the compiled loop runs, on the
    run's data ``run.plant_pack``), or the plant's own ``rk4_step`` for a plant class without
    a component. Raises :class:`~plants.rig.RigGeometryError` where the plant's step does."""
    from .components import plant_kernel

    rig, K, dt = run.rig, run.K, run.dt
    kernel = plant_kernel(rig)
    if kernel is None:
        return lambda k, state, F, f_ext: rig.rk4_step(state, F, dt, f_ext)
    from .generate import stage_module

    stage = stage_module(kernel.stages).step
    pack = run.plant_pack = kernel.pack(run)
    n, m = rig.n_dof, rig.n_cables
    g, zn, inv_m = np.ascontiguousarray(rig.g_vec, float), np.zeros(n), 1.0 / rig.mass
    per_mass = kernel.disturbance == "acceleration"
    width = n if per_mass else 6
    why = kernel.refuses(run) if kernel.refuses is not None else ""
    if why:  # the component is the plant's one implementation: it cannot take this one
        raise SimulationError(f"rig {rig.name!r}: {why}")
    fj, gk = np.empty(m), np.empty(n)
    tau_varies = pack.ptab.shape[0] > 1

    def step(k, state, F, f_ext):
        out = np.empty_like(state)
        if f_ext is None:
            dist = zn
        else:  # a point mass takes f / m (the compiled loop's table likewise)
            f = check_force(np.asarray(f_ext, float)[None], width, run.disturbance)[0]
            dist = np.ascontiguousarray(f) / (rig.mass if per_mass else 1.0)
        F = np.ascontiguousarray(F, float)
        code = stage(k, K, state, F, dt, rig.anchors, inv_m, g, dist, f_ext is not None,
                     pack.pp, pack.pa, pack.ptab[k if tau_varies else 0], pack.pst, out, fj,
                     gk)  # fmt: skip
        if code:  # a stop (a rigid platform's pitch at +-90 deg): the plant says why
            rig.rk4_step(state, F, dt, f_ext)
            raise RigGeometryError("the plant's step stopped")  # pragma: no cover
        return out

    return step


#: A reference whose pitch comes within this of +-90 deg is refused on a rigid rig: the
#: Euler-angle interface (E(theta), the controllers' M(x)^-1) is singular there.
PITCH_MARGIN_DEG = 0.5


def check_rigid_run(rig: RigidRig, poses: np.ndarray, controller, hold: str) -> None:
    """What a rigid-platform run needs beyond the point mass's checks (a clear error if not)."""
    cos_min = np.sin(np.deg2rad(PITCH_MARGIN_DEG))
    near = np.flatnonzero(np.abs(np.cos(poses[:, 4])) < cos_min)
    if near.size:
        raise SimulationError(
            f"rig {rig.name!r}: the reference's pitch comes within {PITCH_MARGIN_DEG} deg of "
            f"+-90 deg (theta={poses[near[0], 4]:.6g} rad at sample {int(near[0])}), where the "
            "Euler-angle interface is singular; keep |pitch| below 89.5 deg"
        )
    if rig.n_cables < rig.n_dof and ("wrench" in (controller.output, hold)):
        raise SimulationError(
            f"rig {rig.name!r} has {rig.n_cables} cables for {rig.n_dof} DOF: a wrench cannot be "
            "distributed into tensions; use a controller that commands tensions and hold: tension"
        )


def actuate_command(
    actuator: Actuator, t: float, W: np.ndarray, cmd: Command, W_dist: np.ndarray | None = None
):
    """Realise a fresh command at a control step: ``(actuation, w_cmd, f_hold)``; a wrench
    command is distributed with ``W_dist`` when given (:func:`distribution_model`)."""
    if cmd.kind == "wrench":
        w_cmd = np.asarray(cmd.value, float)
        act = actuator.from_wrench(t, W, w_cmd, W_dist)
        return act, w_cmd, act.tension
    f_hold = np.asarray(cmd.value, float)
    return actuator.from_tension(t, W, f_hold), W @ f_hold, f_hold


def singular_message(rig: Rig, p: np.ndarray, W: np.ndarray) -> str:
    """Why the actuator gave non-finite tensions: a (nearly) singular wrench matrix."""
    with np.errstate(all="ignore"):
        cond = np.linalg.cond(W) if np.isfinite(W).all() else np.inf
    return (
        f"the wrench matrix W(p) is singular at p={np.round(p, 6).tolist()} m "
        f"(condition number {cond:.3g}): no finite tensions realise the command "
        f"(rig {rig.name!r}: cables aligned?)"
    )


def _row(ref: RefSample, k: int) -> RefSample:
    """The reference at plant step ``k``: rows of the run's reference arrays."""
    return type(ref)(ref.p[k], ref.v[k], ref.a[k])


_new = object.__new__


def observation(j, t, p, v, ref, w_applied, tension) -> Observation:
    """``Observation(j, t, p, v, ref, w_applied, tension)``; a Python controller gets one every
    control step."""
    obs = _new(Observation)
    # The frozen dataclass's __init__ sets each field through object.__setattr__ (about 1 us a
    # control step): the fields go into the instance's dict directly, as given.
    obs.__dict__.update(k=j, t=t, p=p, v=v, ref=ref, w_applied=w_applied, tension=tension)
    return obs


def step_controller(run: Run, obs: Observation, j: int, t: float) -> tuple[Command | None, str]:
    """Call the controller for control step ``j`` at ``t`` s (both loops call it here).

    Times the call into ``step_time[j]`` and checks its answer (:func:`take_command`). Returns
    the command and ``""``, or ``(None, message)`` for a run that ends ``controller_error``
    (the controller raised, or answered something malformed)."""
    name = type(run.controller).__name__
    t0 = time.perf_counter()
    try:
        cmd = run.controller.step(obs)
    except BaseException as exc:  # a user's controller may raise anything
        if is_user_interrupt(exc):
            raise
        return None, f"{name} raised at control step {j} (t={t:.6g} s): {_exc_text(exc)}"
    run.A["step_time"][j] = time.perf_counter() - t0
    cmd, problem = take_command(run, cmd, j)
    if problem:
        return None, f"{name} at control step {j} (t={t:.6g} s): {problem}"
    return cmd, ""


def take_command(run: Run, cmd, j: int) -> tuple[Command | None, str]:
    """Check a controller's answer and record its status, solver time and signals.

    Everything taken from the controller's answer is checked here, so that a malformed
    answer ends the run with a status instead of escaping as a traceback. Returns the
    command and ``""``, or ``(None, problem)``."""
    n, m = run.rig.n_dof, run.rig.n_cables
    try:
        if not isinstance(cmd, Command):
            cmd = Command(np.asarray(cmd, dtype=float), run.controller.output)
        problem = _check_command(cmd, n, m)
        if not problem:
            run.A["solver_time"][j] = float(cmd.solver_time)
            run.A["ctrl_status"][j] = str(cmd.status)[:24]
            problem = _store_signals(run.signals, cmd.signals, j, run.J)
    except (TypeError, ValueError) as exc:
        problem = f"malformed command: {type(exc).__name__}: {exc}"
    return (None, problem) if problem else (cmd, "")


def _check_command(cmd: Command, n: int, m: int) -> str:
    if cmd.kind not in ("wrench", "tension"):
        return f"command kind must be 'wrench' or 'tension', got {cmd.kind!r}"
    want = n if cmd.kind == "wrench" else m
    value = cmd.value
    if not (type(value) is np.ndarray and value.dtype == np.float64):  # fast path: as is
        try:
            value = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            return f"command {cmd.value!r} is not numeric"
    if not isinstance(cmd.status, str):
        return f"command status must be a string, got {cmd.status!r}"
    if value.shape != (want,):
        return f"{cmd.kind} command has shape {value.shape}, expected ({want},)"
    if not all(map(math.isfinite, value.tolist())):  # (np.isfinite(value).all(): 4x the cost)
        return f"{cmd.kind} command is not finite: {value.tolist()}"
    return ""


def _store_signals(store: dict, sig: Mapping, j: int, J: int) -> str:
    """Record this step's signals; a problem (as text) if one changed shape."""
    for key, val in sig.items():
        if key not in store:
            arr = np.asarray(val, dtype=float)
            store[key] = np.full((J, *arr.shape), np.nan)
        row = store[key]
        shape = row.shape[1:]
        # Fast path (every step of a well-behaved controller): an array of the right shape,
        # or a number for a scalar signal. Anything else is checked before it is stored, so
        # that numpy's broadcasting cannot hide a change of shape.
        if not (
            (type(val) is np.ndarray and val.shape == shape) or (not shape and np.isscalar(val))
        ):
            if np.shape(val) != shape:
                return (
                    f"signal {key!r} changed shape from {shape} to {np.shape(val)} "
                    "(signals must keep their shape every step)"
                )
        row[j] = val
    return ""


# ---------------------------------------------------------------------------- the record
def _plant_unpack(run: Run):
    if run.plant_pack is None:
        return None
    from .components import plant_kernel

    return plant_kernel(run.rig).unpack


def finish(run: Run, k_done: int, status: str, message: str, loop: dict) -> Record:
    """Assemble the record of a run that did ``k_done`` plant steps (both loops)."""
    A, ratio, rig = run.A, run.ratio, run.rig
    if "x" not in A:  # no loop ran (the controller failed in reset)
        plant_arrays(run)
    j_done = (k_done + ratio - 1) // ratio
    t = A["t"][:k_done]
    A["tension_lower"], A["tension_upper"], A["box_lower"], A["box_upper"] = bounds_on_grid(
        run.limits, rig, t
    )
    if k_done < run.K:
        for key in PLANT_FIELDS:
            if A[key].shape[0] != k_done:
                A[key] = A[key][:k_done]
        for key in CTRL_FIELDS:
            A[key] = A[key][:j_done]
    signals = {s: a[:j_done] for s, a in run.signals.items()}
    # "Delivered force on a limit" added to the per-step "command changed" flags.
    A["limit_active"] |= at_limit(
        rig,
        A["x"],
        A["w_applied"],
        A["box_lower"],
        A["box_upper"],
        A["tension"],
        A["tension_lower"],
        A["tension_upper"],
    )
    if status == "ok":
        try:
            hook = getattr(run.controller, "run_status", None)  # duck-typed controllers too
            verdict = hook(A["ctrl_status"], signals) if hook is not None else None
        except BaseException as exc:
            if is_user_interrupt(exc):
                raise
            verdict = ("controller_error", f"run_status raised: {_exc_text(exc)}")
        if verdict:
            status, message = verdict
    arrays = {k: A[k] for k in (*PLANT_FIELDS, *CTRL_FIELDS)}
    info = dict(run.meta)
    unpack = _plant_unpack(run)
    if unpack is not None:  # what the plant recorded in its data (a drive's record)
        plant_arrays_, info["plant"] = unpack(run, run.plant_pack, k_done, arrays)
        arrays.update(plant_arrays_)
    # The run computed every signal (run_status and the law's finish saw them all); the record
    # keeps the ones asked for, and names the others.
    arrays.update({f"sig_{s}": a for s, a in signals.items() if s not in run.left_out})
    # A sensor may keep what it handed the controller (e.g. obs_x, obs_xdot; see Sensor).
    recorded = getattr(run.sensor, "recorded", None)
    if callable(recorded):
        arrays.update({name: np.asarray(a)[:j_done] for name, a in recorded().items()})
    for name, sig in run.declared.items():
        if sig.plant_rate and name in signals and name not in run.left_out:
            # held over each control period: row k is the signal of control step k // ratio
            src = signals[name]
            arrays[name] = src if ratio == 1 else np.repeat(src, ratio, axis=0)[:k_done]
    if run.declared:
        info["signals"] = {name: s.describe() for name, s in run.declared.items()}
        info["signals_left_out"] = list(run.left_out)
    info["loop"] = loop
    return Record(arrays, status, message, info)
