"""The closed loop: plant integrated at ``dt``, controller called at its own period.

Reads like the block diagram: reference -> controller -> actuator (limits) -> rig -> state.
The loop knows nothing about any particular controller; it times every controller the same
way, records what the actuator delivered, and stops cleanly (with a status) when the
controller fails or the state diverges.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Mapping

import numpy as np

from controllers.base import Command, ControlContext, Controller, Observation
from plants import Actuator, Limits, Reference, Rig
from plants.actuator import at_limit, on_bound

from .record import CTRL_FIELDS, PLANT_FIELDS, Record

__all__ = ["simulate", "SimulationError"]

HOLDS = ("tension", "wrench")


class SimulationError(ValueError):
    """Arguments to :func:`simulate` that cannot make a run."""


def check_timing(duration: float, dt: float, hold: str) -> None:
    """Raise :class:`SimulationError` unless ``duration`` and ``dt`` (s) are > 0 and ``hold``
    is one of :data:`HOLDS`."""
    if not (np.isfinite(duration) and duration > 0):
        raise SimulationError(f"duration must be > 0 s, got {duration}")
    if not (np.isfinite(dt) and dt > 0):
        raise SimulationError(f"dt must be > 0 s, got {dt}")
    if hold not in HOLDS:
        raise SimulationError(f"hold must be one of {HOLDS}, got {hold!r}")


def _control_ratio(period: float, dt: float) -> int:
    ratio = period / dt
    r = int(round(ratio))
    if r < 1 or abs(ratio - r) > 1e-9 * max(1.0, ratio):
        raise SimulationError(f"control period {period} s is not a whole multiple of dt {dt} s")
    return r


def simulate(
    rig: Rig,
    limits: Limits | None,
    controller: Controller,
    reference: Reference,
    duration: float,
    dt: float = 1e-3,
    *,
    period: float | None = None,
    hold: str = "tension",
    x0: np.ndarray | None = None,
    noise: tuple[float, float] = (0.0, 0.0),
    seed: int = 0,
    meta: Mapping | None = None,
) -> Record:
    """Run one closed-loop simulation.

    Parameters
    ----------
    rig : plants.Rig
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
    hold : {"tension", "wrench"}
        What is held between control steps: the tensions (as a winch holds them; the default)
        or the generalised force (re-distributed into tensions every plant step).
    x0 : (2 n_dof,) array, optional
        Initial state ``[p, p']``; default the reference's position at rest.
    noise : (float, float)
        Standard deviations of Gaussian measurement noise on the position (m) and velocity
        (m/s) the controller observes; the plant is not affected.
    seed : int
        Seed of the noise generator: the same seed gives bit-identical runs.

    Returns
    -------
    Record
        ``status`` is ``"ok"`` for a run that finished, ``"diverged"`` or
        ``"controller_error"`` for one that stopped (its arrays are cut at that step).
    """
    check_timing(duration, dt, hold)
    if reference.n_dof != rig.n_dof:
        raise SimulationError(
            f"reference has {reference.n_dof} DOF, rig {rig.name!r} has {rig.n_dof}"
        )
    limits = limits or Limits()
    period = period or controller.period or dt
    ratio = _control_ratio(period, dt)
    n, m = rig.n_dof, rig.n_cables
    K = int(round(duration / dt))
    t_grid = np.arange(K) * dt
    ref = reference.sample(t_grid)
    for arr in ref:
        # Observations hand out rows of these arrays: a controller must not be able to
        # rewrite the recorded reference.
        arr.setflags(write=False)
    if x0 is None:
        x0 = np.concatenate((ref.p[0], np.zeros(n)))
    x = np.asarray(x0, dtype=float).copy()
    if x.shape != (2 * n,):
        raise SimulationError(f"x0 must have shape ({2 * n},), got {x.shape}")
    rig.check_position(x[:n])  # a clear error before anything runs

    actuator = Actuator(rig, limits)
    ctx = ControlContext(rig, limits, reference, period, dt, duration, hold)
    try:
        controller.reset(ctx)
    except ValueError as exc:
        # A controller refusing these settings (e.g. a period too long for its filter) is bad
        # input, reported as such before anything runs.
        name = controller.name or type(controller).__name__
        raise SimulationError(f"controller {name!r} cannot run this scenario: {exc}") from exc

    J = (K + ratio - 1) // ratio
    nan = np.nan
    A = {
        "t": t_grid,
        "x": np.full((K, n), nan),
        "xdot": np.full((K, n), nan),
        "xd": ref.p,
        "xd_dot": ref.v,
        "xd_ddot": ref.a,
        "w_cmd": np.full((K, n), nan),
        "w_applied": np.full((K, n), nan),
        "tension": np.full((K, m), nan),
        "tension_lower": np.full((K, m), nan),
        "tension_upper": np.full((K, m), nan),
        "box_lower": np.full((K, n), nan),
        "box_upper": np.full((K, n), nan),
        "limit_active": np.zeros((K, n), bool),
        "unreachable": np.zeros(K, bool),
        "env_lower": np.full((K, n), nan),
        "env_upper": np.full((K, n), nan),
        "t_ctrl": t_grid[::ratio].copy(),
        "solve_time": np.full(J, nan),
        "solver_time": np.full(J, nan),
        "ctrl_status": np.full(J, "", dtype="<U24"),
    }
    signals: dict[str, np.ndarray] = {}
    status, message = "ok", ""
    w_last = np.full(n, nan)
    f_last = np.full(m, nan)
    w_cmd = f_hold = None
    env_lo = env_hi = np.full(n, nan)
    wrench_hold = hold == "wrench"
    tension_varies = limits.tension is not None and limits.tension.time_varying
    k_done = 0
    rng = np.random.default_rng(seed)
    p_std, v_std = (float(s) for s in noise)
    noisy = p_std > 0 or v_std > 0

    anchors = rig.anchors
    # The state is inside the frame with finite velocity exactly when |x - centre| <= half
    # (NaN compares False): one reduction instead of three per step.
    centre = np.concatenate(((rig.frame_lower + rig.frame_upper) / 2, np.zeros(n)))
    half = np.concatenate(((rig.frame_upper - rig.frame_lower) / 2 + 1e-9, np.full(n, 1e300)))
    for k in range(K):
        t = t_grid[k]
        p, v = x[:n], x[n:]
        d = anchors - p
        length = np.sqrt((d * d).sum(axis=1))
        # One cheap test per step; the reason is worked out only when it fails.
        if not ((np.abs(x - centre) <= half).all() and length.min() >= 1e-6):
            status, message = "diverged", f"t={t:.6g} s: {_divergence(rig, x)}"
            break
        W = (d / length[:, None]).T
        act = None
        if k % ratio == 0:
            j = k // ratio
            p_obs, v_obs = p.copy(), v.copy()
            if noisy:
                p_obs += p_std * rng.standard_normal(n)
                v_obs += v_std * rng.standard_normal(n)
            obs = Observation(j, t, p_obs, v_obs, _row(ref, k), w_last, f_last)
            t0 = time.perf_counter()
            try:
                cmd = controller.step(obs)
            except Exception as exc:  # a user's controller may raise anything
                status = "controller_error"
                message = (
                    f"{type(controller).__name__} raised at control step {j} "
                    f"(t={t:.6g} s): {type(exc).__name__}: {exc}\n" + traceback.format_exc(limit=-3)
                )
                break
            A["solve_time"][j] = time.perf_counter() - t0
            # Everything taken from the controller's answer is checked here, so that a
            # malformed answer ends the run with a status instead of escaping as a traceback.
            try:
                cmd = _as_command(cmd, controller)
                problem = _check_command(cmd, n, m)
                if not problem:
                    A["solver_time"][j] = float(cmd.solve_time)
                    A["ctrl_status"][j] = str(cmd.status)[:24]
                    problem = _store_signals(signals, cmd.signals, j, J)
                if not problem:
                    env_lo = np.asarray(cmd.signals.get("env_lower", env_lo), float)
                    env_hi = np.asarray(cmd.signals.get("env_upper", env_hi), float)
            except (TypeError, ValueError) as exc:
                problem = f"malformed command: {type(exc).__name__}: {exc}"
            if problem:
                status = "controller_error"
                message = (
                    f"{type(controller).__name__} at control step {j} (t={t:.6g} s): {problem}"
                )
                break
            try:
                if cmd.kind == "wrench":
                    w_cmd = np.asarray(cmd.value, float)
                    act = actuator.from_wrench(t, W, w_cmd)
                    f_hold = act.tension
                else:
                    f_hold = np.asarray(cmd.value, float)
                    w_cmd = W @ f_hold
                    act = actuator.from_tension(t, W, f_hold)
            except RuntimeError as exc:  # the tension distribution's solver failed
                status, message = "solver_failed", f"t={t:.6g} s: {exc}"
                break
            binding = bind_hold = act.binding
            if limits.box is not None and ratio > 1:
                # A command on the box bound stays limited while it is held, even when the
                # held tensions' wrench drifts off the bound as the pose changes.
                bind_hold = binding | on_bound(act.w_applied, *actuator.box_bounds(t))
        if act is None:
            try:
                if wrench_hold and cmd.kind == "wrench":
                    act = actuator.from_wrench(t, W, w_cmd)
                    binding = act.binding
                elif tension_varies or limits.box is not None:
                    # The held tensions are re-checked against the bounds in force now; a limit
                    # that bound at the control step still binds while its result is held.
                    act = actuator.from_tension(t, W, f_hold)
                    binding = bind_hold | act.binding
                else:
                    # Held tensions stay inside constant bounds: no need to re-apply them.
                    act = _Held(f_hold, W @ f_hold)
                    binding = bind_hold
            except RuntimeError as exc:
                status, message = "solver_failed", f"t={t:.6g} s: {exc}"
                break
        A["x"][k], A["xdot"][k] = p, v
        A["w_cmd"][k], A["w_applied"][k], A["tension"][k] = w_cmd, act.w_applied, act.tension
        A["limit_active"][k] = binding
        if not act.reachable:
            A["unreachable"][k] = True
        A["env_lower"][k], A["env_upper"][k] = env_lo, env_hi
        w_last, f_last = act.w_applied, act.tension
        x = rig.rk4_step(x, act.tension, dt)
        k_done = k + 1

    if status == "ok":
        n_viol = int(
            np.count_nonzero(A["ctrl_status"][: (k_done + ratio - 1) // ratio] == "violation")
        )
        if n_viol:
            status = "envelope_violation"
            message = f"the controller reported an envelope violation at {n_viol} control step(s)"
    _fill_bounds(A, actuator, k_done)
    _mark_limits(A, rig, k_done)
    if k_done < K:
        for key in PLANT_FIELDS:
            A[key] = A[key][:k_done]
        j_done = (k_done + ratio - 1) // ratio
        for key in CTRL_FIELDS:
            A[key] = A[key][:j_done]
        signals = {s: a[:j_done] for s, a in signals.items()}
    A.update({f"sig_{s}": a for s, a in signals.items()})
    info = {
        "rig": rig.describe(),
        "limits": limits.describe(),
        "controller": {
            "name": controller.name or type(controller).__name__,
            "class": f"{type(controller).__module__}:{type(controller).__qualname__}",
            "params": controller.params.model_dump(mode="json"),
        },
        "dt": dt,
        "period": period,
        "duration": duration,
        "hold": hold,
        "noise": [p_std, v_std],
        "seed": seed,
    }
    info.update(meta or {})
    return Record(A, status, message, info)


class _Held:
    __slots__ = ("tension", "w_applied", "reachable")

    def __init__(self, tension, w_applied):
        self.tension, self.w_applied, self.reachable = tension, w_applied, True


def _row(ref, k):
    return type(ref)(ref.p[k], ref.v[k], ref.a[k])


def _as_command(cmd, controller) -> Command:
    if isinstance(cmd, Command):
        return cmd
    return Command(np.asarray(cmd, dtype=float), controller.output)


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
    if not np.isfinite(value).all():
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


def _divergence(rig: Rig, x: np.ndarray) -> str:
    if not np.all(np.isfinite(x)):
        return "state is not finite"
    p = x[: rig.n_dof]
    if not rig.inside_frame(p, margin=1e-9):
        return f"platform left the frame at {np.round(p, 6).tolist()}"
    _, length = rig.cable_vectors(p)
    if length.min() < 1e-6:
        return f"cable {int(length.argmin())} reached zero length"
    return ""


def _mark_limits(A: dict, rig: Rig, k_done: int) -> None:
    """Add "delivered force on a limit" to the per-step "command changed" flags."""
    sl = slice(0, k_done)
    A["limit_active"][sl] |= at_limit(
        rig,
        A["x"][sl],
        A["w_applied"][sl],
        A["box_lower"][sl],
        A["box_upper"][sl],
        A["tension"][sl],
        A["tension_lower"][sl],
        A["tension_upper"][sl],
    )


def _fill_bounds(A: dict, actuator: Actuator, k_done: int) -> None:
    # The bounds are functions of time only: evaluate them once at the end, not in the loop.
    lims = actuator.limits
    t = A["t"][:k_done]
    if (lims.tension is None or not lims.tension.time_varying) and k_done:
        lo, hi = actuator.tension_bounds(0.0)
        A["tension_lower"][:k_done], A["tension_upper"][:k_done] = lo, hi
    else:
        for k, tk in enumerate(t):
            A["tension_lower"][k], A["tension_upper"][k] = actuator.tension_bounds(tk)
    if (lims.box is None or not lims.box.time_varying) and k_done:
        lo, hi = actuator.box_bounds(0.0)
        A["box_lower"][:k_done], A["box_upper"][:k_done] = lo, hi
    else:
        for k, tk in enumerate(t):
            A["box_lower"][k], A["box_upper"][k] = actuator.box_bounds(tk)
