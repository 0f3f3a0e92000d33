"""The loop's seams: small objects it calls, each off by default (giving the plain run).

=============  ==========================================  ====================================
seam           default                                     what a replacement can model
=============  ==========================================  ====================================
model          the plant's own rig (``ctx.model``)         a controller that believes another
                                                           mass, anchors or gravity
sensor         :class:`NoisySensor` (Gaussian noise of     delays, quantisation, biased or
               the scenario's ``noise``; none by default)  filtered measurements
disturbance    none                                        an external force on the platform
                                                           (wind, a payload, contact)
hold           :class:`TensionHold` or :class:`WrenchHold` what the actuator holds between
               (the scenario's ``hold``)                   control steps (a winch's own loop)
=============  ==========================================  ====================================

The loop knows these through the small interfaces below only; see ``docs/architecture.md``
for how elastic cables, winch dynamics or a 6-DOF platform fit in without touching the loop.
The compiled loop (:mod:`study.loop.compiled`) takes the defaults (and the noise sensor's
draws as a table), a time-only disturbance as a table and, for a compiled control law, the
laser tracker through its kernel twin (:mod:`plants.sensing_kernel`); any other seam object runs
on the readable loop and the record says so.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from plants import Actuator
from plants.actuator import Actuation

__all__ = [
    "Sensor",
    "NoisySensor",
    "Disturbance",
    "ConstantForce",
    "HoldPolicy",
    "TensionHold",
    "WrenchHold",
    "hold_policy",
]


# ---------------------------------------------------------------------------- sensor
@runtime_checkable
class Sensor(Protocol):
    """What the controller observes of the state."""

    def reset(self, n_dof: int, n_ctrl: int) -> None:
        """Prepare a run of ``n_ctrl`` control steps on a rig with ``n_dof`` DOF."""

    def observe(self, j: int, t: float, p: np.ndarray, v: np.ndarray):
        """The measured ``(p, v)`` at control step ``j`` (t s), each (n_dof,) m and m/s.

        Must return new arrays (the loop's own state is never handed out)."""

    # Optional: ``recorded() -> dict[str, (n_ctrl, ...) array]``, control-rate arrays the record
    # keeps under those names (cut to the steps done), e.g. what the controller saw
    # (``plants.sensing.LaserTracker``: ``obs_x``, ``obs_xdot``).


class NoisySensor:
    """Additive Gaussian measurement noise on position (m) and velocity (m/s).

    The draws are ``standard_normal(n_dof)`` for the position, then for the velocity, per
    control step, from ``numpy.random.default_rng(seed)``; the plant is not affected. With both
    standard deviations zero (the default) nothing is drawn.
    """

    def __init__(self, position_std: float = 0.0, velocity_std: float = 0.0, seed: int = 0):
        self.std = (float(position_std), float(velocity_std))
        self.seed = seed
        self.noisy = self.std[0] > 0 or self.std[1] > 0

    def reset(self, n_dof: int, n_ctrl: int) -> None:
        # A noise-free sensor draws nothing: no generator to seed (tens of microseconds a run).
        self._rng = np.random.default_rng(self.seed) if self.noisy else None
        self._n = n_dof

    def observe(self, j: int, t: float, p: np.ndarray, v: np.ndarray):
        p_obs, v_obs = p.copy(), v.copy()
        if self.noisy:
            p_obs += self.std[0] * self._rng.standard_normal(self._n)
            v_obs += self.std[1] * self._rng.standard_normal(self._n)
        return p_obs, v_obs

    def table(self, n_ctrl: int) -> np.ndarray | None:
        """Every draw of a run at once, (n_ctrl, 2, n_dof), or None when noise-free.

        A generator's stream does not depend on how its draws are grouped into calls, so this
        is what :meth:`observe` draws step by step (checked in the tests)."""
        if not self.noisy:
            return None
        rng = np.random.default_rng(self.seed)
        return rng.standard_normal(n_ctrl * 2 * self._n).reshape(n_ctrl, 2, self._n)

    def describe(self) -> list[float]:
        return list(self.std)


# ---------------------------------------------------------------------------- disturbance
@runtime_checkable
class Disturbance(Protocol):
    """An external force on the platform, held over each plant step (zero-order hold)."""

    def force(self, t: float, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The force (n_dof,) N at ``t`` s on a platform at ``p`` m moving at ``v`` m/s."""


class ConstantForce:
    """A constant external force ``f`` (n_dof,) N from ``t_start`` s on (e.g. a payload)."""

    def __init__(self, force, t_start: float = 0.0) -> None:
        self.f = np.asarray(force, dtype=float)
        self.t_start = float(t_start)
        self._zero = np.zeros_like(self.f)

    def force(self, t: float, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.f if t >= self.t_start else self._zero

    def describe(self) -> dict:
        return {"kind": "constant_force", "force": self.f.tolist(), "t_start": self.t_start}


# ---------------------------------------------------------------------------- hold
class HoldPolicy:
    """What the actuator does between two control steps with the command it holds.

    At a control step the actuator realises the new command (the same for every policy);
    :meth:`between` gives the actuation of each plant step until the next one.
    ``held`` carries ``kind`` ("wrench"/"tension"), ``w_cmd`` (n_dof,) N, ``f_hold``
    (n_cables,) N (the tensions realised at the control step) and ``bind_hold`` (n_dof,) bool.
    """

    name = ""

    def between(
        self, actuator: Actuator, t: float, W: np.ndarray, held
    ) -> tuple[Actuation | _Held, np.ndarray]:
        raise NotImplementedError


class _Held:
    __slots__ = ("tension", "w_applied", "reachable")

    def __init__(self, tension, w_applied):
        self.tension, self.w_applied, self.reachable = tension, w_applied, True


class TensionHold(HoldPolicy):
    """The tensions are held, as a winch holds them (the default)."""

    name = "tension"

    def between(self, actuator, t, W, held):
        lims = actuator.limits
        if (lims.tension is not None and lims.tension.time_varying) or lims.box is not None:
            # The held tensions are re-checked against the bounds in force now; a limit that
            # bound at the control step still binds while its result is held.
            act = actuator.from_tension(t, W, held.f_hold)
            return act, held.bind_hold | act.binding
        # Held tensions stay inside constant bounds: no need to re-apply them.
        return _Held(held.f_hold, W @ held.f_hold), held.bind_hold


class WrenchHold(TensionHold):
    """The generalised force is held and re-distributed into tensions every plant step."""

    name = "wrench"

    def between(self, actuator, t, W, held):
        if held.kind == "wrench":
            # W_dist: the controller's model's wrench matrix at this step, when it is not the
            # plant's (the loop sets it; see study.loop.run.distribution_model).
            act = actuator.from_wrench(t, W, held.w_cmd, getattr(held, "W_dist", None))
            return act, act.binding
        return super().between(actuator, t, W, held)


_HOLDS = {"tension": TensionHold, "wrench": WrenchHold}


def hold_policy(hold: str | HoldPolicy) -> HoldPolicy:
    """The policy object for a hold name of :data:`study.loop.timing.HOLDS` (or as given)."""
    if isinstance(hold, HoldPolicy):
        return hold
    return _HOLDS[hold]()
