"""Backstepping with an auxiliary saturation-compensation system (the anti-windup of Chen, Ge
and Ren: an auxiliary state driven by the difference between delivered and commanded input).

Per DOF, in acceleration units (``docs/model-and-controller.md``, "Saturation-handling
controllers"), with ``e = p - p_d`` and the saturation excess ``Delta`` (delivered minus
commanded acceleration of the last command)::

    lam1' = -c1 lam1 + lam2,    lam2' = -c2 lam2 + Delta       auxiliary system (m, m/s)
    z1    = e - lam1                                            compensated error, m
    z2    = e' + c1 e - lam2                                    second error, m/s
    a     = a_d - c1 e' - c2 lam2 - c2 z2 - z1                  desired acceleration, m/s^2

so that ``z1' = -c1 z1 + z2`` and ``z2' = -z1 - c2 z2`` hold whatever the actuator delivers: the
excess drives the auxiliary states, not the compensated errors, so nothing winds up; the true
error is ``e = z1 + lam1`` and returns as ``lam`` decays once the actuator delivers again. With
nothing saturating the auxiliary states are exactly zero and the law is the computed-torque PD
``a = a_d - (c1 + c2) e' - (1 + c1 c2) e``. The wrench is ``w = m (a - g)`` (point mass) or the
inverse dynamics (rigid platform, pose DOF one by one).

The auxiliary system is linear with ``Delta`` held over a control period, so it is advanced by
its exact zero-order-hold solution.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field
from scipy.linalg import expm

from ._excess import EXCESS_SIGNAL, AccelerationFrame
from ._params import per_dof
from .base import Command, ControlContext, Controller, ControllerParams, Observation, Signal
from .ppc import NonNeg, PosVec

__all__ = ["BacksteppingAuxParams", "BacksteppingAux", "aux_zoh"]


def aux_zoh(c1: float, c2: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The auxiliary system's exact step over ``h`` s with ``Delta`` held: ``lam+ = Ad lam + Bd
    Delta``, ``Ad`` (2, 2), ``Bd`` (2,), from the exponential of the augmented matrix."""
    M = np.zeros((3, 3))
    M[:2, :2] = [[-c1, 1.0], [0.0, -c2]]
    M[1, 2] = 1.0
    E = expm(M * h)
    return E[:2, :2], E[:2, 2]


class BacksteppingAuxParams(ControllerParams):
    """Per-DOF gains (a scalar applies to every DOF); the defaults give the PD of ``pd``'s
    defaults to 0.25 %: ``kd = c1 + c2 = 40`` 1/s, ``kp = 1 + c1 c2 = 401`` 1/s^2."""

    c1: PosVec = Field(20.0, description="first backstepping gain (and decay of lam1), 1/s")
    c2: PosVec = Field(20.0, description="second backstepping gain (and decay of lam2), 1/s")
    excess_tol: NonNeg = Field(
        1e-6, description="dead zone of the saturation excess (rounding is not saturation), m/s^2"
    )


class BacksteppingAux(Controller):
    """Backstepping tracking whose errors are corrected by an auxiliary anti-windup system."""

    name = "backstepping_aux"
    output = "wrench"
    Params = BacksteppingAuxParams
    signals = (
        Signal(
            "lam1",
            "dof",
            "m",
            "auxiliary state lam1 (the error the saturation accounts for)",
            record="on_request",
        ),
        Signal("lam2", "dof", "m/s", "auxiliary state lam2", record="on_request"),
        Signal("z1", "dof", "m", "compensated error e - lam1", record="on_request"),
        Signal("z2", "dof", "m/s", "second error e' + c1 e - lam2", record="on_request"),
        EXCESS_SIGNAL,
    )

    def reset(self, ctx: ControlContext) -> None:
        n = ctx.model.n_dof
        owner = f"{self.name} parameter"
        self._c1 = per_dof(self.params.c1, n, "c1", owner=owner)
        self._c2 = per_dof(self.params.c2, n, "c2", owner=owner)
        self._frame = AccelerationFrame(ctx, self.params.excess_tol)
        zoh = [aux_zoh(self._c1[i], self._c2[i], ctx.period) for i in range(n)]
        self._Ad = np.array([z[0] for z in zoh])  # (n, 2, 2)
        self._Bd = np.array([z[1] for z in zoh])  # (n, 2)
        self._lam = np.zeros((n, 2))  # [lam1, lam2] per DOF
        self._started = False

    def step(self, obs: Observation) -> Command:
        excess = self._frame.excess(obs)
        if self._started:  # advance lam over the last period, Delta held (0 at the first step)
            self._lam = np.einsum("nij,nj->ni", self._Ad, self._lam) + self._Bd * excess[:, None]
        self._started = True
        lam1, lam2 = self._lam[:, 0], self._lam[:, 1]
        c1, c2 = self._c1, self._c2
        e, de = obs.p - obs.ref.p, obs.v - obs.ref.v
        z1 = e - lam1
        z2 = de + c1 * e - lam2
        a = obs.ref.a - c1 * de - c2 * lam2 - c2 * z2 - z1
        signals = {
            "lam1": lam1.copy(),
            "lam2": lam2.copy(),
            "z1": z1,
            "z2": z2,
            "excess": excess,
        }
        return Command(self._frame.wrench(obs, a), "wrench", signals=signals)
