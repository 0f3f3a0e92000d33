"""Computed-torque PID with anti-windup: the baseline a practitioner tries first.

Per DOF, in acceleration units (the generalised force is ``w = m u``)::

    e = p_d - p
    u = a_d + kp e + kd e' + ki I - g
    I' = e                                     while the actuator delivers what was asked

Anti-windup, using what the actuator *delivered* (``Observation.w_applied``), so it works with a
box limit and with tension limits alike:

* ``back_calculation``: ``I' = e + kb (v - u_prev) / ki`` with ``v = w_applied / m``, bleeding
  the integrator while the command saturates (``1 / kb`` is the tracking time constant, s);
* ``conditional``: the integrator is frozen on the DOF whose command was not delivered;
* ``none``: plain PID (winds up, for comparison).

Built only on the public controller API (controllers.base), as a user's controller would be.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from ._params import per_dof
from .base import Command, ControlContext, Controller, ControllerParams, Observation
from .pd import Gain as PerDof
from .spatial import is_rigid


class PIDParams(ControllerParams):
    kp: PerDof = Field(400.0, description="1/s^2")
    kd: PerDof = Field(40.0, description="1/s")
    ki: PerDof = Field(1000.0, description="1/s^3")
    anti_windup: Literal["back_calculation", "conditional", "none"] = "back_calculation"
    kb: PerDof = Field(20.0, description="back-calculation gain 1/T_t, 1/s")


class PID(Controller):
    """Computed-torque PID with gravity compensation, feed-forward and anti-windup."""

    name = "pid"
    output = "wrench"
    Params = PIDParams

    def reset(self, ctx: ControlContext) -> None:
        n = ctx.rig.n_dof
        p = self.params
        self._kp, self._kd = per_dof(p.kp, n, "kp"), per_dof(p.kd, n, "kd")
        self._ki, self._kb = per_dof(p.ki, n, "ki"), per_dof(p.kb, n, "kb")
        self._m, self._g, self._T = ctx.rig.mass, ctx.rig.g_vec, ctx.period
        # A rigid platform: u is the pose acceleration and the wrench its inverse dynamics.
        self._rigid = ctx.rig if is_rigid(ctx.rig) else None
        self._I = np.zeros(n)
        self._u_prev = None

    def step(self, obs: Observation) -> Command:
        e, de = obs.ref.p - obs.p, obs.ref.v - obs.v
        dI = e
        if self._rigid is not None:
            x = np.concatenate((obs.p, obs.v))
        if self._u_prev is not None and np.all(np.isfinite(obs.w_applied)):
            if self._rigid is not None:  # delivered pose acceleration - asked
                shortfall = self._rigid.acceleration(x, obs.w_applied) - self._u_prev
            else:
                shortfall = obs.w_applied / self._m - self._u_prev  # delivered - asked, m/s^2
            if self.params.anti_windup == "back_calculation":
                # Divided by ki so that kb is a rate (1/s): the integral term ki I is pulled
                # towards what the actuator can deliver with time constant 1/kb.
                ki = np.where(self._ki > 0, self._ki, np.inf)
                dI = e + self._kb * shortfall / ki
            elif self.params.anti_windup == "conditional":
                dI = np.where(np.abs(shortfall) > 1e-9, 0.0, e)
        self._I = self._I + self._T * dI
        u = obs.ref.a + self._kp * e + self._kd * de + self._ki * self._I
        if self._rigid is not None:
            self._u_prev = u
            w = self._rigid.inverse_dynamics(x, u)
            return Command(w, signals={"integral": self._I.copy()})
        u_net = u - self._g
        self._u_prev = u_net
        return Command(self._m * u_net, signals={"integral": self._I.copy()})
