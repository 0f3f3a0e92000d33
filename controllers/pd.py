"""Computed-torque PD: the simplest controller that exercises the interface.

``w = m (a_d + kp e + kd e' - g)`` with ``e = p_d - p``. It knows nothing of the limits: the
actuator saturates what it asks for.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from ._params import per_dof
from .base import Command, ControlContext, Controller, ControllerParams, Observation
from .spatial import is_rigid

NonNegative = Annotated[float, Field(ge=0)]
#: A gain: one number for every DOF, or one per DOF; never negative (that would be unstable).
Gain = NonNegative | list[NonNegative]


class PDParams(ControllerParams):
    """Gains per DOF (a scalar applies to every DOF)."""

    kp: Gain = Field(400.0, description="position gain, 1/s^2")
    kd: Gain = Field(40.0, description="velocity gain, 1/s")


class ComputedTorquePD(Controller):
    """Computed-torque PD with gravity compensation and reference feed-forward."""

    name = "pd"
    output = "wrench"
    Params = PDParams

    def reset(self, ctx: ControlContext) -> None:
        n = ctx.rig.n_dof
        # A rigid platform's wrench comes from its inverse dynamics, not m (a - g).
        self._rigid = ctx.rig if is_rigid(ctx.rig) else None
        self._m = ctx.rig.mass
        self._g = ctx.rig.g_vec
        self._kp = per_dof(self.params.kp, n, "kp")
        self._kd = per_dof(self.params.kd, n, "kd")

    def step(self, obs: Observation) -> Command:
        e, de = obs.ref.p - obs.p, obs.ref.v - obs.v
        if self._rigid is not None:
            a = obs.ref.a + self._kp * e + self._kd * de
            return Command(self._rigid.inverse_dynamics(np.concatenate((obs.p, obs.v)), a))
        w = self._m * (obs.ref.a + self._kp * e + self._kd * de - self._g)
        return Command(w, "wrench")
