"""The acceleration frame the saturation-handling controllers (``ppc``, ``ppc_sat``, ``funnel``,
``backstepping_aux``) share: a desired acceleration per DOF in, a wrench out, and the
saturation excess (delivered minus commanded, in acceleration units) back.

On the point mass the desired acceleration ``a`` (m/s^2, the platform's own ``p''``) needs the
wrench ``w = m (a - g)``; the excess of the last command ``w_prev`` is
``(w_applied - w_prev) / m``. On a rigid platform (``controllers/spatial.py``) the wrench is the
inverse dynamics ``T^-T (M a + C x' - G)`` and the excess the pose acceleration the wrench
difference makes, ``M^-1 T^T (w_applied - w_prev)`` (``pose_terms``' ``cable_share``), so that it
is zero exactly when the cables delivered the commanded wrench, whatever the state did between
the steps. ``docs/model-and-controller.md``, "Saturation-handling controllers", restates both.

A dead zone ``tol`` (m/s^2) makes the excess exactly zero when the actuator delivered the command
to rounding: the tension distribution returns ``W F = w`` to ~1e-14 N, not bit for bit, and an
auxiliary state that integrates rounding would not be zero when nothing saturates.
"""

from __future__ import annotations

import numpy as np

from .base import ControlContext, Observation, Signal
from .spatial import is_rigid, pose_terms

__all__ = ["AccelerationFrame", "EXCESS_SIGNAL", "dead_zone"]

#: The excess as these controllers record it (on request: no figure or metric reads it).
EXCESS_SIGNAL = Signal(
    "excess",
    "dof",
    "m/s^2",
    "delivered minus commanded acceleration, last step",
    record="on_request",
)


def dead_zone(x: np.ndarray, tol: float) -> np.ndarray:
    """``sign(x) max(|x| - tol, 0)``: zero inside ``[-tol, tol]``, continuous outside."""
    return np.sign(x) * np.maximum(np.abs(x) - tol, 0.0)


class AccelerationFrame:
    """Maps a desired acceleration to the wrench and reports the delivered-minus-asked excess.

    Parameters
    ----------
    ctx : ControlContext
        The run's context; its ``model`` gives the mass, gravity or the rigid dynamics.
    tol : float, m/s^2
        Dead zone of the excess (see the module docstring).
    """

    def __init__(self, ctx: ControlContext, tol: float):
        rig = ctx.model
        self.rigid = rig if is_rigid(rig) else None
        self.m = float(rig.mass)
        self.g = np.asarray(rig.g_vec, float)
        self.tol = float(tol)
        self.w_prev: np.ndarray | None = None

    def excess(self, obs: Observation) -> np.ndarray:
        """Delivered minus commanded acceleration of the last command, (n_dof,) m/s^2 (0 at the
        first step, when nothing was delivered yet), with the dead zone applied."""
        n = obs.p.shape[0]
        if self.w_prev is None or not np.all(np.isfinite(obs.w_applied)):
            return np.zeros(n)
        dw = obs.w_applied - self.w_prev
        if self.rigid is None:
            raw = dw / self.m
        else:
            x = np.concatenate((obs.p, obs.v))
            raw = pose_terms(self.rigid, x, w=dw, drift=False).cable_share
        return dead_zone(raw, self.tol)

    def wrench(self, obs: Observation, a: np.ndarray) -> np.ndarray:
        """The wrench (n_dof,) N (N m) that gives the platform the acceleration ``a`` (m/s^2,
        rad/s^2), remembered as the command whose excess the next step reports."""
        if self.rigid is None:
            w = self.m * (a - self.g)
        else:
            w = self.rigid.inverse_dynamics(np.concatenate((obs.p, obs.v)), a)
        self.w_prev = np.array(w, dtype=float)
        return w
