"""A saturation-aware controller written outside the package: PD on a time-scaled reference.

When the actuator cannot deliver what is asked, the reference's own clock slows down, so the
target waits for the platform instead of running away from it; when the actuator keeps up, the
clock catches up again. The PD part is the usual computed-torque law on the time-scaled target.
"""

import numpy as np
from pydantic import Field

from controllers import Command, ControlContext, Controller, ControllerParams, Observation


class TimeScalingParams(ControllerParams):
    kp: float = Field(400.0, gt=0, description="position gain, 1/s^2")
    kd: float = Field(40.0, gt=0, description="velocity gain, 1/s")
    slow_down: float = Field(5.0, gt=0, description="how fast the clock slows when saturated, 1/s")
    catch_up: float = Field(1.0, gt=0, description="how fast the clock recovers, 1/s")
    min_rate: float = Field(0.05, gt=0, le=1, description="slowest clock rate (1 = real time)")


class TimeScalingPD(Controller):
    """Computed-torque PD tracking the reference at a virtual time that slows under saturation."""

    name = "time_scaling_pd"
    output = "wrench"
    Params = TimeScalingParams

    def reset(self, ctx: ControlContext) -> None:
        self.ctx = ctx
        self.m, self.g = ctx.rig.mass, ctx.rig.g_vec
        self.tau, self.rate = 0.0, 1.0  # virtual time (s) and its rate
        self.w_prev = None

    def step(self, obs: Observation) -> Command:
        p = self.params
        saturated = self.w_prev is not None and np.any(
            np.abs(obs.w_applied - self.w_prev) > 1e-6 * (1.0 + np.abs(self.w_prev))
        )
        # The clock rate relaxes towards min_rate while saturated and towards 1 otherwise.
        target, speed = (p.min_rate, p.slow_down) if saturated else (1.0, p.catch_up)
        self.rate += self.ctx.period * speed * (target - self.rate)
        self.tau += self.ctx.period * self.rate
        ref = self.ctx.reference.sample(self.tau)
        e, de = ref.p - obs.p, self.rate * ref.v - obs.v
        w = self.m * (self.rate**2 * ref.a + p.kp * e + p.kd * de - self.g)
        self.w_prev = w
        return Command(w, signals={"tau": self.tau, "rate": self.rate})
