"""Funnel control for relative degree two (Hackl, Hopfe, Ilchmann, Mueller and Trenn), after
the funnel controller of Ilchmann, Ryan and Sangwin.

Per DOF, in acceleration units (``docs/model-and-controller.md``, "Saturation-handling
controllers"), with the error ``e = p - p_d`` kept inside the funnel ``|e| < psi0(t)`` and its
rate inside ``|e'| < psi1``::

    psi0 = (psi0_0 - psi0_inf) exp(-l t) + psi0_inf           funnel boundary, m
    k0   = c0 / (1 - |e| / psi0),   k1 = c1 / (1 - |e'| / psi1)   gains, 1/s
    u    = -k0^2 e - k1 e'                                      the funnel law, m/s^2

The gains grow without bound as the error (or its rate) nears its boundary, which is what keeps
it inside, for any system of relative degree two with a positive high-frequency gain; the law
needs no model. Here the model's gravity and the reference's acceleration are added as
feed-forward, as for every controller of the study: ``a = a_d + u`` and ``w = m (a - g)``
(point mass) or the inverse dynamics (rigid platform, each pose DOF its own funnel).

If the error reaches a boundary anyway (the actuator cannot hold it), the distance to it is
clamped at ``margin`` times the boundary so the gain stays finite, the step's status is
``violation`` and the run's ``funnel_violation``.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike
from pydantic import Field

from ._excess import AccelerationFrame
from ._params import per_dof
from ._status import violation_status
from .base import Command, ControlContext, Controller, ControllerParams, Observation, Signal
from .ppc import NonNegVec, PosVec, performance_function

__all__ = ["FunnelParams", "FunnelController", "funnel_gain"]


def funnel_gain(
    scale: ArrayLike, distance: ArrayLike, boundary: ArrayLike, margin: float
) -> tuple[np.ndarray, np.ndarray]:
    """``scale / (1 - |distance| / boundary)`` with the ratio clamped at ``1 - margin``, and
    whether it was inside (ratio < 1)."""
    ratio = np.abs(distance) / boundary
    inside = ratio < 1.0
    return scale / (1.0 - np.minimum(ratio, 1.0 - margin)), inside


class FunnelParams(ControllerParams):
    """Per-DOF parameters (a scalar applies to every DOF). Near zero error the law is PD with
    ``kp = c0^2`` and ``kd = c1`` (the defaults: 400 1/s^2 and 40 1/s)."""

    psi0: PosVec = Field(0.05, description="funnel half-width at t = 0, m")
    psi_inf: PosVec = Field(0.01, description="final funnel half-width, m")
    rate: NonNegVec = Field(2.0, description="decay rate l of the funnel boundary, 1/s")
    psi1: PosVec = Field(0.5, description="half-width of the derivative funnel on e', m/s")
    c0: PosVec = Field(20.0, description="scale of the position gain k0, 1/s")
    c1: PosVec = Field(40.0, description="scale of the rate gain k1, 1/s")
    margin: Annotated[float, Field(gt=0, lt=0.5)] = Field(
        1e-3, description="on a violation the distance to the boundary is clamped at this share"
    )


class FunnelController(Controller):
    """Funnel control for relative degree two, ``u = -k0^2 e - k1 e'``, with feed-forward."""

    name = "funnel"
    output = "wrench"
    Params = FunnelParams
    signals = (
        Signal("psi0", "dof", "m", "funnel boundary on the error", record="on_request"),
        Signal("k0", "dof", "1/s", "position gain c0 / (1 - |e| / psi0)", record="on_request"),
        Signal("k1", "dof", "1/s", "rate gain c1 / (1 - |e'| / psi1)", record="on_request"),
        Signal("violation", "dof", "0/1", "e or e' reached or left its funnel"),
    )
    statuses = ("funnel_violation",)

    def reset(self, ctx: ControlContext) -> None:
        n = ctx.model.n_dof
        owner = f"{self.name} parameter"
        self._P = {
            k: per_dof(getattr(self.params, k), n, k, owner=owner)
            for k in ("psi0", "psi_inf", "rate", "psi1", "c0", "c1")
        }
        if np.any(self._P["psi0"] < self._P["psi_inf"]):
            raise ValueError(f"{self.name}: psi0 must be >= psi_inf on every DOF")
        # The funnel law uses no excess; the frame only maps the acceleration to the wrench.
        self._frame = AccelerationFrame(ctx, 0.0)

    def step(self, obs: Observation) -> Command:
        P, margin = self._P, self.params.margin
        psi0 = performance_function(obs.t, P["psi0"], P["psi_inf"], P["rate"])[0]
        e, de = obs.p - obs.ref.p, obs.v - obs.ref.v
        k0, in0 = funnel_gain(P["c0"], e, psi0, margin)
        k1, in1 = funnel_gain(P["c1"], de, P["psi1"], margin)
        a = obs.ref.a - k0 * k0 * e - k1 * de
        inside = in0 & in1
        signals = {"psi0": psi0, "k0": k0, "k1": k1, "violation": (~inside).astype(float)}
        status = "ok" if np.all(inside) else "violation"
        return Command(self._frame.wrench(obs, a), "wrench", status, signals=signals)

    def run_status(self, ctrl_status, signals):
        """``funnel_violation`` when any control step had the error on or beyond its funnel."""
        return violation_status(
            ctrl_status, "funnel_violation", "the error or its rate reached its funnel"
        )
