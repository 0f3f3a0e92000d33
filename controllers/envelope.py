"""Tracking control with an adjustable trajectory envelope (the paper's Section III).

Per DOF ``k``, in acceleration units (``docs/model-and-controller.md``, section "Envelope
controller", restates every symbol and equation; the names below follow it)::

    x1' = x2,   x2' = v + f,   v = what the actuator delivers for the desired control u

* inherent envelope (13): ``rho = bA exp(-xi t) + bB``;
* variable envelopes (14)-(16), n = 2: ``g1m, g2m`` widen the lower bound while the actuator
  delivers less than asked (``u > v``), ``g1p, g2p`` the upper bound while it delivers more;
* error bounds (18): ``-Lm < phi < Lp`` with ``Lm = rho + g1m``, ``Lp = rho + g1p``;
* transformation (17) and its inverse ``z1 = tan(theta)``, ``theta = pi (2 phi - Lp + Lm) / 2D``;
* virtual control ``ubar``, first-order filter ``eps w_f' + w_f = ubar`` (A.8), ``z2`` (A.10) and
  the control law (19), with the known drift ``-f`` (gravity) compensated unless
  ``compensate_gravity=False`` (the printed form).

The commanded generalised force is ``w = m u`` (N). All DOF are handled at once with numpy; the
controller needs only the desired ``u`` and the delivered ``v = w_applied / m`` per DOF, so it
works the same under a per-DOF box and under tension limits.

If the error reaches a bound, ``tan`` wraps and the law turns destabilising. That is detected,
``theta`` is clamped just inside ``(-pi/2, pi/2)`` so the run goes on, and it is recorded: per-step
signals ``violation``/``excess``, ``Command.status == "violation"`` and a
:class:`ViolationSummary` on the controller (:attr:`EnvelopeController.violations`) or from a
record (:func:`violation_summary`). A run that finishes with violations gets the status
``envelope_violation`` from :meth:`EnvelopeController.run_status`.

The law also exists as a compiled kernel (:mod:`controllers.envelope_kernel`), which the loop
runs for the whole run; this numpy code is the readable reference it is tested against.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import ConfigDict, Field, model_validator

from ._params import per_dof
from .base import (
    Command,
    CompiledLaw,
    ControlContext,
    Controller,
    ControllerParams,
    Observation,
    Signal,
)
from .envelope_presets import PAPER_PARAMS
from .spatial import is_rigid, pose_terms, wrench_for_acceleration

__all__ = [
    "EnvelopeParams",
    "EnvelopeController",
    "ViolationSummary",
    "violation_summary",
    "inherent_envelope",
    "z1_of_error",
    "error_of_z1",
    "partials",
]

HALF_PI = 0.5 * np.pi

Pos = Annotated[float, Field(gt=0)]
NonNeg = Annotated[float, Field(ge=0)]
Gamma = Annotated[float, Field(gt=0, le=1)]
PosVec = Pos | Annotated[list[Pos], Field(min_length=1)]
NonNegVec = NonNeg | Annotated[list[NonNeg], Field(min_length=1)]
GammaVec = Gamma | Annotated[list[Gamma], Field(min_length=1)]

#: The per-DOF parameters, in the order of the paper's table.
PER_DOF = (
    "bA",
    "bB",
    "xi",
    "lam1_plus",
    "lam1_minus",
    "lam2_plus",
    "lam2_minus",
    "gam",
    "d1",
    "s1",
    "d2",
    "s2",
    "eps",
)


# ---------------------------------------------------------------------------- closed forms
def inherent_envelope(t: float | np.ndarray, bA, bB, xi) -> tuple[np.ndarray, np.ndarray]:
    """Inherent envelope (13) and its time derivative.

    Parameters
    ----------
    t : float or array, s
    bA, bB : float or (n_dof,) array, m
    xi : float or (n_dof,) array, 1/s

    Returns
    -------
    rho, rho_dot : arrays, m and m/s
    """
    e = bA * np.exp(-xi * np.asarray(t, float))
    return e + bB, -xi * e


def z1_of_error(phi, Lm, Lp) -> np.ndarray:
    """The inverse of (17): ``z1 = tan(pi (2 phi - Lp + Lm) / (2 (Lp + Lm)))``.

    Parameters
    ----------
    phi : array, m
        Tracking error ``x1 - xd``, inside ``(-Lm, Lp)``.
    Lm, Lp : arrays, m
        Lower and upper bound magnitudes (both > 0).
    """
    return np.tan(np.pi * (2.0 * phi - Lp + Lm) / (2.0 * (Lp + Lm)))


def error_of_z1(z1, Lm, Lp) -> np.ndarray:
    """(17): ``phi = (Lp + Lm)/2 * (2/pi) atan(z1) + (Lp - Lm)/2``, m."""
    return (Lp + Lm) / np.pi * np.arctan(z1) + 0.5 * (Lp - Lm)


def partials(z1, phi, Lm, Lp) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Zphi, Zm, Zp)``: the partial derivatives of ``z1`` in ``phi``, ``Lm`` and ``Lp``.

    The simplified (A.1)-(A.4): all carry ``(1 + z1^2)``; ``Zphi > 0``, and inside the envelope
    ``Zm > 0``, ``Zp < 0``. Units 1/m.
    """
    D = Lp + Lm
    s = np.pi * (1.0 + z1 * z1) / D
    return s, s * (Lp - phi) / D, -s * (phi + Lm) / D


# ---------------------------------------------------------------------------- parameters
class EnvelopeParams(ControllerParams):
    """Every parameter of the paper, each a scalar (all DOF) or a list (one per DOF).

    The defaults are the paper's one-cable values. ``preset: two_cable`` (or ``one_cable``,
    ``four_cable``) fills every parameter not given explicitly with the paper's values for that
    rig (:data:`controllers.envelope_presets.PAPER_PARAMS`). The paper asks for positive values;
    zero is accepted where the law stays well defined (``bA``, ``xi``, ``s1``, ``s2``).
    """

    model_config = ConfigDict(allow_inf_nan=False)

    preset: Literal["one_cable", "two_cable", "four_cable"] | None = Field(
        None, description="fill unset parameters with the paper's values for this rig"
    )
    bA: NonNegVec = Field(0.32, description="inherent envelope amplitude, m")
    bB: PosVec = Field(0.04, description="inherent envelope bias (final half-width), m")
    xi: NonNegVec = Field(1.0, description="inherent envelope decay rate, 1/s")
    lam1_plus: PosVec = Field(2.0, description="upper variable envelope, stage 1, 1/s")
    lam1_minus: PosVec = Field(2.0, description="lower variable envelope, stage 1, 1/s")
    lam2_plus: PosVec = Field(2.0, description="upper variable envelope, stage 2, 1/s")
    lam2_minus: PosVec = Field(2.0, description="lower variable envelope, stage 2, 1/s")
    gam: GammaVec = Field(0.75, description="exponent of the finite-time terms, 0 < gam <= 1")
    d1: PosVec = Field(10.0, description="linear gain on z1")
    s1: NonNegVec = Field(1.0, description="finite-time gain on z1")
    d2: PosVec = Field(3.0, description="linear gain on z2, 1/s")
    s2: NonNegVec = Field(1.0, description="finite-time gain on z2")
    eps: PosVec = Field(0.01, description="time constant of the first-order filter (A.8), s")
    compensate_gravity: bool = Field(
        True, description="add -f (gravity) to u; False is the printed (19)"
    )
    theta_margin: Annotated[float, Field(gt=0, lt=0.5)] = Field(
        1e-3, description="on a violation theta is clamped to +-(pi/2)(1 - theta_margin)"
    )

    @model_validator(mode="before")
    @classmethod
    def _fill_from_preset(cls, data: Any) -> Any:
        if isinstance(data, dict) and data.get("preset") in PAPER_PARAMS:
            return {**PAPER_PARAMS[data["preset"]], **data}
        return data

    @model_validator(mode="after")
    def _same_lengths(self):
        sizes = {k: len(v) for k in PER_DOF if isinstance(v := getattr(self, k), list)}
        if len(set(sizes.values())) > 1:
            raise ValueError(f"per-DOF lists of different lengths: {sizes}")
        return self

    def per_dof(self, n_dof: int) -> dict[str, np.ndarray]:
        """Every per-DOF parameter as an ``(n_dof,)`` array; a clear error on a wrong length."""
        return {k: per_dof(getattr(self, k), n_dof, k, owner="envelope parameter") for k in PER_DOF}


# ---------------------------------------------------------------------------- violations
@dataclass
class ViolationSummary:
    """Envelope violations of one run (the error reaching or leaving a bound).

    Attributes
    ----------
    count : int
        Control steps on which at least one DOF violated its envelope.
    per_dof : (n_dof,) int array
        Violating steps per DOF.
    first_time : float or None, s
    first_dof : str or None
    worst_excess : float, m
        Largest distance of the error beyond a bound (0 if none).
    worst_time : float or None, s
    worst_dof : str or None
    """

    count: int = 0
    per_dof: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    first_time: float | None = None
    first_dof: str | None = None
    worst_excess: float = 0.0
    worst_time: float | None = None
    worst_dof: str | None = None


def violation_summary(rec) -> ViolationSummary:
    """The :class:`ViolationSummary` of a recorded run of the envelope controller.

    Parameters
    ----------
    rec : study.core.record.Record
        Needs the signals ``sig_violation`` and ``sig_excess`` ((J, n_dof)) and ``t_ctrl``.
    """
    viol = np.asarray(rec.arrays["sig_violation"]) > 0.5
    excess = np.asarray(rec.arrays["sig_excess"], float)
    t = np.asarray(rec.arrays["t_ctrl"], float)
    names = list(rec.meta.get("rig", {}).get("dof_names", [str(i) for i in range(viol.shape[1])]))
    out = ViolationSummary(per_dof=viol.sum(0).astype(int))
    steps = np.flatnonzero(viol.any(1))
    out.count = int(steps.size)
    if steps.size:
        j = int(steps[0])
        out.first_time, out.first_dof = float(t[j]), names[int(np.argmax(viol[j]))]
        j, i = np.unravel_index(int(np.nanargmax(excess)), excess.shape)
        out.worst_excess = float(excess[j, i])
        out.worst_time, out.worst_dof = float(t[j]), names[int(i)]
    return out


# ---------------------------------------------------------------------------- controller
class EnvelopeController(Controller):
    """The paper's tracking controller with an adjustable trajectory envelope.

    Outputs the generalised force ``w = m u`` (N). Recorded signals, each (n_dof,) per control
    step: ``env_lower = -Lm`` and ``env_upper = Lp`` (m, bounds on the error ``x - xd``), ``rho``
    (m), ``g1m, g1p`` (m), ``g2m, g2p`` (m/s), ``w_f``, ``ubar`` (m/s), ``z1`` (-), ``z2``
    (m/s), ``u`` (m/s^2, the desired control), ``violation`` (0/1), ``excess`` (m beyond a
    bound, 0 inside) and ``clamped`` (0/1: theta was clamped, i.e. the error was within
    ``theta_margin`` of a bound or beyond it).
    """

    name = "envelope"
    output = "wrench"
    Params = EnvelopeParams
    signals = (
        Signal("env_lower", "dof", "m", "lower bound -Lm on the error x - xd", plant_rate=True),
        Signal("env_upper", "dof", "m", "upper bound Lp on the error x - xd", plant_rate=True),
        Signal("rho", "dof", "m", "inherent envelope (13)"),
        Signal("g1m", "dof", "m", "lower variable envelope, stage 1 (14)"),
        Signal("g2m", "dof", "m/s", "lower variable envelope, stage 2 (15)"),
        Signal("g1p", "dof", "m", "upper variable envelope, stage 1 (14)"),
        Signal("g2p", "dof", "m/s", "upper variable envelope, stage 2 (15)"),
        Signal("w_f", "dof", "m/s", "filtered virtual control (A.8)"),
        Signal("ubar", "dof", "m/s", "virtual control"),
        Signal("z1", "dof", "-", "transformed error tan(theta)"),
        Signal("z2", "dof", "m/s", "second error variable (A.10)"),
        Signal("u", "dof", "m/s^2", "desired control (19)"),
        Signal("violation", "dof", "0/1", "the error reached or left a bound"),
        Signal("excess", "dof", "m", "distance of the error beyond a bound (0 inside)"),
        Signal("clamped", "dof", "0/1", "theta was clamped just inside (-pi/2, pi/2)"),
    )
    statuses = ("envelope_violation",)

    def reset(self, ctx: ControlContext) -> None:
        rig = ctx.rig
        n = rig.n_dof
        P = self.params.per_dof(n)
        self._names = list(rig.dof_names)
        self._m = float(rig.mass)
        self._minus_f = -rig.g_vec if self.params.compensate_gravity else np.zeros(n)
        # A rigid platform: u is the cables' share M^-1 J^T F of the pose acceleration (the
        # paper's Eq. (9)) and the drift f = M^-1 (G - C x') changes with the state.
        self._rigid = rig if is_rigid(rig) else None
        self._h = float(ctx.period)
        # The law is continuous-time; its states are integrated at the control period h.
        # Explicit Euler is used for the filter and g2: their rates 1/eps and lam2 are constant
        # (100/s and 2/s with the paper's values, so h*rate <= 0.1 at 1 ms: accurate, stable,
        # and g2 stays >= 0 as Remark 2 needs), and Euler keeps the filter's step equal to
        # the w_f' that u uses. g1's rate lam1 D/(Lp - phi) is state dependent and unbounded as
        # the error nears the opposite bound, where Euler could step g1 below zero; there the
        # exact solution for frozen coefficients (exponential Euler, equal to Euler to first
        # order in h) is used, which keeps g1 >= 0 for any step.
        worst = self._h * np.maximum(1.0 / P["eps"], np.maximum(P["lam2_plus"], P["lam2_minus"]))
        if np.any(worst > 1.0):
            raise ValueError(
                f"control period {self._h} s is too long for the envelope "
                f"controller's explicit Euler: need period <= eps and period <= "
                f"1/lam2 (eps={P['eps'].tolist()})"
            )
        self._tmax = HALF_PI * (1.0 - self.params.theta_margin)
        # The two sides are stacked, row 0 = lower ("minus"), row 1 = upper ("plus"), so that
        # each update is one numpy operation for both sides and all DOF.
        self._lam1 = np.vstack((P["lam1_minus"], P["lam1_plus"]))
        self._lam2 = np.vstack((P["lam2_minus"], P["lam2_plus"]))
        self._decay2 = 1.0 - self._h * self._lam2  # explicit Euler factor of g2
        self._h_lam1 = -self._h * self._lam1
        self._bA, self._bB, self._xi, self._gam = P["bA"], P["bB"], P["xi"], P["gam"]
        self._d1, self._s1, self._d2, self._s2 = P["d1"], P["s1"], P["d2"], P["s2"]
        self._inv_eps = 1.0 / P["eps"]
        self._g1 = np.zeros((2, n))  # g1m, g1p (m)
        self._g2 = np.zeros((2, n))  # g2m, g2p (m/s)
        self._wf = np.zeros(n)
        self._prev: tuple | None = None  # what the next step needs to finish the integration
        self.violations = ViolationSummary(per_dof=np.zeros(n, int))

    def run_status(self, ctrl_status, signals):
        """``envelope_violation`` when any control step reported a violation."""
        n_viol = int(np.count_nonzero(np.asarray(ctrl_status) == "violation"))
        if n_viol:
            return (
                "envelope_violation",
                f"the controller reported an envelope violation at {n_viol} control step(s)",
            )
        return None

    def compiled(self) -> CompiledLaw | None:
        """The law as :func:`controllers.envelope_kernel.envelope_law` (None for a subclass
        that changes the law)."""
        cls = type(self)
        if cls.step is not EnvelopeController.step or cls._advance is not (
            EnvelopeController._advance
        ):
            return None
        from . import envelope_kernel as ek

        n = self._wf.size
        P = np.empty((ek.E_ROWS, n))
        P[ek.E_LAM1M], P[ek.E_LAM1P] = self._lam1
        P[ek.E_LAM2M], P[ek.E_LAM2P] = self._lam2
        P[ek.E_DEC2M], P[ek.E_DEC2P] = self._decay2
        P[ek.E_HL1M], P[ek.E_HL1P] = self._h_lam1
        P[ek.E_BA], P[ek.E_BB], P[ek.E_XI], P[ek.E_GAM] = self._bA, self._bB, self._xi, self._gam
        P[ek.E_D1], P[ek.E_S1], P[ek.E_D2], P[ek.E_S2] = self._d1, self._s1, self._d2, self._s2
        P[ek.E_INV_EPS], P[ek.E_MINUS_F] = self._inv_eps, self._minus_f
        P[ek.E_MASS], P[ek.E_H], P[ek.E_TMAX] = self._m, self._h, self._tmax
        S = np.zeros(ek.ES_BLOCKS * n + 1)  # the states reset() sets: all zero, no step yet
        return CompiledLaw(
            "envelope", P, S, ek.ENVELOPE_SIGNALS, ("ok", "violation"), self._finish_compiled
        )

    def _finish_compiled(self, signals: dict, t_ctrl: np.ndarray) -> None:
        # What step() keeps about a run, from the compiled run's signals.
        viol = signals["violation"] > 0.5
        if not viol.any():  # no violation (most runs): nothing to look at step by step
            self.violations = ViolationSummary(per_dof=np.zeros(viol.shape[1], int))
            return
        excess = signals["excess"]
        s = ViolationSummary(per_dof=viol.sum(0).astype(int))
        for j in np.flatnonzero(viol.any(1)):
            if s.count == 0:
                s.first_time, s.first_dof = float(t_ctrl[j]), self._names[int(np.argmax(viol[j]))]
            s.count += 1
            i = int(np.argmax(excess[j]))
            if excess[j, i] > s.worst_excess or s.worst_time is None:
                s.worst_excess, s.worst_time = float(excess[j, i]), float(t_ctrl[j])
                s.worst_dof = self._names[i]
        self.violations = s

    def _advance(self, v: np.ndarray) -> None:
        """Integrate the states over the last control period, given the delivered ``v``."""
        u, wfd, a = self._prev
        g3 = np.empty_like(a)  # (16): [u - v]+ and [v - u]+
        g3[0] = u - v
        g3[1] = -g3[0]
        np.maximum(g3, 0.0, out=g3)
        g2 = self._g2
        # g1' = a (g2 - lam1 g1) with a = D/(Lp - phi), D/(phi + Lm): exact for frozen a, g2.
        target = g2 / self._lam1
        self._g1 = target + (self._g1 - target) * np.exp(self._h_lam1 * a)
        self._g2 = self._decay2 * g2 + self._h * g3
        self._wf = self._wf + self._h * wfd

    def step(self, obs: Observation) -> Command:
        rigid = self._rigid
        if rigid is not None:
            # M(x), T(x) once per step: the drift, the delivered share and the wrench use them.
            terms = pose_terms(
                rigid,
                np.concatenate((obs.p, obs.v)),
                obs.w_applied if self._prev is not None else None,
                drift=self.params.compensate_gravity,
            )
            if terms.drift is not None:
                self._minus_f = -terms.drift
        if self._prev is not None:
            if rigid is not None:
                self._advance(terms.cable_share)
            else:
                self._advance(obs.w_applied / self._m)
        phi = obs.p - obs.ref.p
        e = self._bA * np.exp(-self._xi * obs.t)
        rho, rho_d = e + self._bB, -self._xi * e
        g1, g2 = self._g1, self._g2
        Lm, Lp = rho + g1[0], rho + g1[1]
        D = Lm + Lp
        theta = np.pi * (2.0 * phi - Lp + Lm) / (2.0 * D)
        # Envelope check: outside (or on) a bound, tan would wrap. Clamp theta just inside and
        # use the error that the clamped theta stands for, so every term stays consistent.
        excess = np.maximum(np.maximum(-Lm - phi, phi - Lp), 0.0)
        violation = (phi <= -Lm) | (phi >= Lp)
        clamped = np.abs(theta) > self._tmax
        if clamped.any():
            theta = np.clip(theta, -self._tmax, self._tmax)
            phi = 0.5 * (Lp - Lm) + D * theta / np.pi
        z1 = np.tan(theta)
        s = 1.0 + z1 * z1
        Zphi = np.pi * s / D
        gam = self._gam
        lg1 = self._lam1 * g1
        ubar = (
            obs.ref.v
            - (lg1[1] - lg1[0])
            - ((Lp - phi) - (phi + Lm)) * rho_d / D
            - (self._d1 * z1 + self._s1 * np.copysign(np.abs(z1) ** gam, z1)) / Zphi
        )
        if self._prev is None:
            self._wf = ubar.copy()  # the filter starts at the first virtual control
        wf = self._wf
        wfd = (ubar - wf) * self._inv_eps
        z2 = obs.v + g2[0] - g2[1] - wf
        lg2 = self._lam2 * g2
        u = (
            self._minus_f
            + lg2[0]
            - lg2[1]
            + wfd
            - Zphi * z1
            - self._d2 * z2
            - self._s2 * np.copysign(np.abs(z2) ** gam, z2)
        )
        a = np.empty((2, D.size))
        a[0] = D / (Lp - phi)
        a[1] = D / (phi + Lm)
        self._prev = (u, wfd, a)
        status = "ok"
        if violation.any():
            status = "violation"
            self._note_violation(obs.t, violation, excess)
        signals = {
            "env_lower": -Lm,
            "env_upper": Lp,
            "rho": rho,
            "g1m": g1[0],
            "g2m": g2[0],
            "g1p": g1[1],
            "g2p": g2[1],
            "w_f": wf,
            "ubar": ubar,
            "z1": z1,
            "z2": z2,
            "u": u,
            "violation": violation.astype(float),
            "excess": excess,
            "clamped": clamped.astype(float),
        }
        if rigid is not None:  # w = T^-T M u = inverse dynamics of u + f
            return Command(wrench_for_acceleration(terms, u), "wrench", status, signals=signals)
        return Command(self._m * u, "wrench", status, signals=signals)

    def _note_violation(self, t: float, violation: np.ndarray, excess: np.ndarray) -> None:
        s = self.violations
        s.count += 1
        s.per_dof += violation
        if s.first_time is None:
            s.first_time, s.first_dof = float(t), self._names[int(np.argmax(violation))]
        i = int(np.argmax(excess))
        if excess[i] > s.worst_excess or s.worst_time is None:
            s.worst_excess, s.worst_time, s.worst_dof = float(excess[i]), float(t), self._names[i]
