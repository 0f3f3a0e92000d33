"""Prescribed performance control (Bechlioulis and Rovithakis) and a saturation-tolerant variant.

Per DOF, in acceleration units (``docs/model-and-controller.md``, "Saturation-handling
controllers", restates every equation and where it comes from)::

    e     = p - p_d                                        tracking error, m
    rho   = (rho0 - rho_inf) exp(-l t) + rho_inf           performance function, m
    -delta_lo rho < e < delta_hi rho                       the prescribed bound
    T^-1(xi) = ln((delta_lo + xi) / (delta_hi - xi))       transformation of xi = e / rho

and, the plant being of relative degree two, the two-level law of the low-complexity design
(the transformed error of each level drives the next)::

    eps  = T^-1(e / rho)                  e2 = e' + k1 eps          velocity error, m/s
    eps2 = T^-1(e2 / rho2)                a  = a_d - k2 eps2        desired acceleration

``eps`` and ``eps2`` grow without bound as their error nears its bound, so a bounded disturbance
(a model error) cannot push the error out while the actuator delivers ``a``. The commanded
wrench is ``w = m (a - g)`` (point mass) or the inverse dynamics (rigid platform, each pose DOF
its own bounds).

``ppc_sat`` (:class:`SaturationTolerantPPC`) widens both bounds through an auxiliary signal
driven by the saturation excess ``Delta`` (delivered minus commanded acceleration)::

    rho_s = (1 + gamma) rho,   rho2_s = (1 + gamma) rho2,   gamma' = -lam gamma + kappa |Delta|

so the bounds grow only while the actuator does not deliver what was asked and shrink back to
the prescribed ones after; with nothing saturating ``gamma`` is exactly zero and ``ppc_sat`` is
``ppc``.

If the error reaches a bound anyway (the actuator cannot hold it), ``xi`` is clamped just inside
so that the run goes on, the step's status is ``violation`` and the run's ``ppc_violation``.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike
from pydantic import Field, model_validator

from ._excess import EXCESS_SIGNAL, AccelerationFrame
from ._params import per_dof
from ._status import violation_status
from .base import Command, ControlContext, Controller, ControllerParams, Observation, Signal

__all__ = [
    "PPCParams",
    "PrescribedPerformance",
    "SaturationTolerantPPC",
    "SaturationTolerantParams",
    "performance_function",
    "transform",
    "untransform",
    "transform_slopes",
]

Pos = Annotated[float, Field(gt=0)]
NonNeg = Annotated[float, Field(ge=0)]
PosVec = Pos | Annotated[list[Pos], Field(min_length=1)]
NonNegVec = NonNeg | Annotated[list[NonNeg], Field(min_length=1)]


# ---------------------------------------------------------------------------- closed forms
def performance_function(
    t: float, rho0: ArrayLike, rho_inf: ArrayLike, rate: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``rho = (rho0 - rho_inf) exp(-l t) + rho_inf`` (m) and its first two time derivatives
    (m/s, m/s^2), for ``t`` s and per-DOF ``rho0``, ``rho_inf`` (m), ``rate = l`` (1/s)."""
    d = (rho0 - rho_inf) * np.exp(-rate * t)
    return d + rho_inf, -rate * d, rate * rate * d


def transform(xi: ArrayLike, delta_lo: ArrayLike, delta_hi: ArrayLike) -> np.ndarray:
    """The transformed error ``eps = ln((delta_lo + xi) / (delta_hi - xi))`` of the normalised
    error ``xi = e / rho`` in ``(-delta_lo, delta_hi)`` (dimensionless)."""
    return np.log((delta_lo + xi) / (delta_hi - xi))


def untransform(eps: ArrayLike, delta_lo: ArrayLike, delta_hi: ArrayLike) -> np.ndarray:
    """The inverse of :func:`transform`: ``xi = (delta_hi exp(eps) - delta_lo) / (exp(eps) + 1)``,
    which is the transformation ``e = rho S(eps)`` with ``S`` increasing from ``-delta_lo`` to
    ``delta_hi``."""
    # Written with exp(-|eps|) so that a large |eps| neither overflows nor loses xi's sign.
    a = np.exp(-np.abs(eps))
    pos = (delta_hi - delta_lo * a) / (1.0 + a)
    neg = (delta_hi * a - delta_lo) / (a + 1.0)
    return np.where(eps >= 0, pos, neg)


def transform_slopes(
    xi: ArrayLike, delta_lo: ArrayLike, delta_hi: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """``r = d eps / d xi = 1/(delta_lo + xi) + 1/(delta_hi - xi)`` (> 0 inside the bound) and
    ``r' = d r / d xi = 1/(delta_hi - xi)^2 - 1/(delta_lo + xi)^2``."""
    lo, hi = 1.0 / (delta_lo + xi), 1.0 / (delta_hi - xi)
    return lo + hi, hi * hi - lo * lo


# ---------------------------------------------------------------------------- parameters
class PPCParams(ControllerParams):
    """Per-DOF parameters (a scalar applies to every DOF). Defaults: a 5 cm bound shrinking to
    1 cm at 2/s on the error, 0.5 m/s on the velocity error; near zero error the law is PD with
    ``kd = 2 k2 / rho2 = 40`` 1/s and ``kp = kd 2 k1 / rho`` (160 .. 800 1/s^2 as rho shrinks)."""

    rho0: PosVec = Field(0.05, description="initial half-width of the bound rho(0), m")
    rho_inf: PosVec = Field(0.01, description="final half-width of the bound, m")
    rate: NonNegVec = Field(2.0, description="decay rate l of the performance function, 1/s")
    delta_lo: PosVec = Field(1.0, description="lower bound -delta_lo rho (1 = symmetric), -")
    delta_hi: PosVec = Field(1.0, description="upper bound delta_hi rho (1 = symmetric), -")
    rho2: PosVec = Field(0.5, description="half-width of the bound on the velocity error, m/s")
    k1: PosVec = Field(0.1, description="gain of the desired velocity error -k1 eps1, m/s")
    k2: PosVec = Field(10.0, description="gain of the acceleration -k2 eps2, m/s^2")
    margin: Annotated[float, Field(gt=0, lt=0.5)] = Field(
        1e-3, description="on a violation xi is clamped to (1 - margin) times the bound, -"
    )
    excess_tol: NonNeg = Field(
        1e-6, description="dead zone of the saturation excess (rounding is not saturation), m/s^2"
    )

    @model_validator(mode="after")
    def _bound_shrinks(self):
        lo, hi = np.atleast_1d(self.rho0), np.atleast_1d(self.rho_inf)
        if lo.size == hi.size and np.any(lo < hi):
            raise ValueError("rho0 must be >= rho_inf (the bound shrinks from rho0 to rho_inf)")
        return self


class PrescribedPerformance(Controller):
    """Prescribed performance control, two levels: position error, then velocity error."""

    name = "ppc"
    output = "wrench"
    Params = PPCParams
    signals = (
        Signal(
            "rho",
            "dof",
            "m",
            "half-width of the bound on e (rho, or rho_s for ppc_sat)",
            record="on_request",
        ),
        Signal(
            "xi",
            "dof",
            "-",
            "normalised error e / rho, inside (-delta_lo, delta_hi)",
            record="on_request",
        ),
        Signal(
            "eps",
            "dof",
            "-",
            "transformed error ln((delta_lo + xi) / (delta_hi - xi))",
            record="on_request",
        ),
        Signal(
            "rho2",
            "dof",
            "m/s",
            "half-width of the bound on the velocity error e2",
            record="on_request",
        ),
        Signal("e2", "dof", "m/s", "velocity error e' + k1 eps", record="on_request"),
        Signal("eps2", "dof", "-", "transformed velocity error", record="on_request"),
        EXCESS_SIGNAL,
        Signal("violation", "dof", "0/1", "e or e2 reached or left its bound"),
    )
    statuses = ("ppc_violation",)

    def reset(self, ctx: ControlContext) -> None:
        n, p = ctx.model.n_dof, self.params
        owner = f"{self.name} parameter"
        keys = ("rho0", "rho_inf", "rate", "delta_lo", "delta_hi", "rho2", "k1", "k2")
        self._P = {k: per_dof(getattr(p, k), n, k, owner=owner) for k in keys}
        if np.any(self._P["rho0"] < self._P["rho_inf"]):
            raise ValueError(f"{self.name}: rho0 must be >= rho_inf on every DOF")
        self._frame = AccelerationFrame(ctx, p.excess_tol)

    def _widening(self, t: float, excess: np.ndarray) -> np.ndarray | float:
        """The factor the bounds are multiplied by (1: the prescribed bounds themselves)."""
        return 1.0

    def _transformed(self, err, bound) -> tuple[np.ndarray, np.ndarray]:
        """``eps = T^-1(err / bound)`` and whether ``err`` was inside ``(-delta_lo, delta_hi)``
        times ``bound`` (outside, ``xi`` is clamped just inside)."""
        dlo, dhi = self._P["delta_lo"], self._P["delta_hi"]
        xi = err / bound
        inside = (xi > -dlo) & (xi < dhi)
        if not np.all(inside):
            # T^-1 is undefined on and beyond the bound: clamp just inside, so that the law
            # pulls back as hard as it can, and say so.
            keep = 1.0 - self.params.margin
            xi = np.clip(xi, -keep * dlo, keep * dhi)
        return transform(xi, dlo, dhi), inside

    def step(self, obs: Observation) -> Command:
        P = self._P
        excess = self._frame.excess(obs)
        widen = self._widening(obs.t, excess)
        rho = performance_function(obs.t, P["rho0"], P["rho_inf"], P["rate"])[0] * widen
        rho2 = P["rho2"] * widen
        e, de = obs.p - obs.ref.p, obs.v - obs.ref.v
        eps, in1 = self._transformed(e, rho)
        # Level 1 asks for the velocity error -k1 eps; level 2 drives e2 = e' + k1 eps, kept
        # inside its own bound, with the acceleration -k2 eps2 (plus the feed-forward a_d).
        e2 = de + P["k1"] * eps
        eps2, in2 = self._transformed(e2, rho2)
        a = obs.ref.a - P["k2"] * eps2
        inside = in1 & in2
        signals = {
            "rho": rho,
            "xi": e / rho,
            "eps": eps,
            "rho2": rho2,
            "e2": e2,
            "eps2": eps2,
            "excess": excess,
            "violation": (~inside).astype(float),
        }
        signals.update(self._extra_signals())
        status = "ok" if np.all(inside) else "violation"
        return Command(self._frame.wrench(obs, a), "wrench", status, signals=signals)

    def _extra_signals(self) -> dict:
        return {}

    def run_status(self, ctrl_status, signals):
        """``ppc_violation`` when any control step had an error on or beyond its bound."""
        return violation_status(
            ctrl_status, "ppc_violation", "a tracking error reached its prescribed bound"
        )


# ---------------------------------------------------------------------------- saturation-tolerant
class SaturationTolerantParams(PPCParams):
    """:class:`PPCParams` plus the auxiliary signal that widens the bounds under saturation."""

    lam: Pos = Field(1.0, description="decay rate of the widening gamma, 1/s")
    kappa: NonNeg = Field(
        5.0, description="widening rate per unit saturation excess, gamma' = kappa |Delta|, s/m"
    )


class SaturationTolerantPPC(PrescribedPerformance):
    """Prescribed performance whose bounds widen by ``1 + gamma`` while the input saturates."""

    name = "ppc_sat"
    Params = SaturationTolerantParams
    signals = PrescribedPerformance.signals + (
        Signal(
            "gamma",
            "dof",
            "-",
            "relative widening of the bounds, driven by the excess",
            record="on_request",
        ),
    )

    def reset(self, ctx: ControlContext) -> None:
        super().reset(ctx)
        self._gamma = np.zeros(ctx.model.n_dof)
        self._t_prev: float | None = None

    def _widening(self, t: float, excess: np.ndarray) -> np.ndarray:
        lam, kappa = self.params.lam, self.params.kappa
        # gamma' = -lam gamma + kappa |Delta|, Delta held over the last period: its exact
        # solution (exponential Euler) keeps gamma >= 0 and lets it grow only when |Delta| > 0.
        if self._t_prev is not None:
            decay = np.exp(-lam * (t - self._t_prev))
            self._gamma = decay * self._gamma + kappa * np.abs(excess) * (1.0 - decay) / lam
        self._t_prev = t
        return 1.0 + self._gamma

    def _extra_signals(self) -> dict:
        return {"gamma": self._gamma.copy()}
