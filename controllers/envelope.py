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

The commanded generalised force is ``w = m u`` (N). The controller needs only the desired ``u``
and the delivered ``v = w_applied / m`` per DOF, so it works the same under a per-DOF box and
under tension limits. On a rigid platform ``u`` is the cables' share of the pose acceleration
and the wrench comes from the pose's model (:mod:`controllers.spatial`).

If the error reaches a bound, ``tan`` wraps and the law turns destabilising. That is detected,
``theta`` is clamped just inside ``(-pi/2, pi/2)`` so the run goes on, and it is recorded: per-step
signals ``violation``/``excess``, ``Command.status == "violation"`` and a
:class:`ViolationSummary` on the controller (:attr:`EnvelopeController.violations`) or from a
record (:func:`violation_summary`). A run that finishes with violations gets the status
``envelope_violation`` from :meth:`EnvelopeController.run_status`.

The law itself, one control step for all DOF, is :func:`controllers.envelope_kernel.envelope_law`
(numba): :meth:`EnvelopeController.step` calls it, and the compiled loop runs it for the whole
run on the arrays :meth:`EnvelopeController.reset` packs. The closed forms below (numpy) serve
the tests and the analysis.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import ConfigDict, Field, model_validator

from ._params import per_dof, with_preset
from ._status import violation_status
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
        return with_preset(data, PAPER_PARAMS)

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
    ``theta_margin`` of a bound or beyond it). A record keeps ``env_lower``, ``env_upper`` and
    ``violation`` (what the figures and the metrics read); the others are computed every step
    and recorded on request (``signals: all`` or their names; ``docs/controller-api.md``).
    """

    name = "envelope"
    output = "wrench"
    Params = EnvelopeParams
    signals = (
        Signal("env_lower", "dof", "m", "lower bound -Lm on the error x - xd", plant_rate=True),
        Signal("env_upper", "dof", "m", "upper bound Lp on the error x - xd", plant_rate=True),
        Signal("rho", "dof", "m", "inherent envelope (13)", record="on_request"),
        Signal("g1m", "dof", "m", "lower variable envelope, stage 1 (14)", record="on_request"),
        Signal("g2m", "dof", "m/s", "lower variable envelope, stage 2 (15)", record="on_request"),
        Signal("g1p", "dof", "m", "upper variable envelope, stage 1 (14)", record="on_request"),
        Signal("g2p", "dof", "m/s", "upper variable envelope, stage 2 (15)", record="on_request"),
        Signal("w_f", "dof", "m/s", "filtered virtual control (A.8)", record="on_request"),
        Signal("ubar", "dof", "m/s", "virtual control", record="on_request"),
        Signal("z1", "dof", "-", "transformed error tan(theta)", record="on_request"),
        Signal("z2", "dof", "m/s", "second error variable (A.10)", record="on_request"),
        Signal("u", "dof", "m/s^2", "desired control (19)", record="on_request"),
        Signal("violation", "dof", "0/1", "the error reached or left a bound"),
        Signal(
            "excess",
            "dof",
            "m",
            "distance of the error beyond a bound (0 inside)",
            record="on_request",
        ),
        Signal(
            "clamped",
            "dof",
            "0/1",
            "theta was clamped just inside (-pi/2, pi/2)",
            record="on_request",
        ),
    )
    statuses = ("envelope_violation",)

    def reset(self, ctx: ControlContext) -> None:
        rig = ctx.rig
        n = rig.n_dof
        P = self.params.per_dof(n)
        self._names = list(rig.dof_names)
        # A rigid platform: u is the cables' share M^-1 J^T F of the pose acceleration (the
        # paper's Eq. (9)) and the drift f = M^-1 (G - C x') changes with the state.
        self._rigid = rig if is_rigid(rig) else None
        h = float(ctx.period)
        # The law is continuous-time; its states are integrated at the control period h.
        # Explicit Euler is used for the filter and g2: their rates 1/eps and lam2 are constant
        # (100/s and 2/s with the paper's values, so h*rate <= 0.1 at 1 ms: accurate, stable,
        # and g2 stays >= 0 as Remark 2 needs), and Euler keeps the filter's step equal to
        # the w_f' that u uses. g1's rate lam1 D/(Lp - phi) is state dependent and unbounded as
        # the error nears the opposite bound, where Euler could step g1 below zero; there the
        # exact solution for frozen coefficients (exponential Euler, equal to Euler to first
        # order in h) is used, which keeps g1 >= 0 for any step.
        worst = h * np.maximum(1.0 / P["eps"], np.maximum(P["lam2_plus"], P["lam2_minus"]))
        if np.any(worst > 1.0):
            raise ValueError(
                f"control period {h} s is too long for the envelope "
                f"controller's explicit Euler: need period <= eps and period <= "
                f"1/lam2 (eps={P['eps'].tolist()})"
            )
        from . import envelope_kernel as ek  # numba loads here, at the first run, not on import

        self._P = self._pack(P, rig, h)
        self._S = np.zeros(ek.ES_BLOCKS * n + 1)  # g1, g2, the filter: all zero, no step yet
        # Contiguous float buffers of fixed type for the kernel's arguments (one compiled
        # signature whatever arrays the observation carries), and its scratch.
        self._refpv = np.empty((1, 2 * n))
        self._in = np.empty((3, n))  # p, v, delivered
        self._tmp = np.empty(3 * n)
        self.violations = ViolationSummary(per_dof=np.zeros(n, int))

    def _pack(self, P: dict[str, np.ndarray], rig, h: float) -> np.ndarray:
        """The law's constants (E_ROWS, n_dof), laid out as ``envelope_law`` reads them.

        Parameters
        ----------
        P : dict of (n_dof,) arrays
            :meth:`EnvelopeParams.per_dof`.
        rig : Rig or RigidRig
        h : float
            Control period, s.
        """
        from . import envelope_kernel as ek

        out = np.empty((ek.E_ROWS, rig.n_dof))
        for row, key in (
            (ek.E_LAM1M, "lam1_minus"), (ek.E_LAM1P, "lam1_plus"), (ek.E_LAM2M, "lam2_minus"),
            (ek.E_LAM2P, "lam2_plus"), (ek.E_BA, "bA"), (ek.E_BB, "bB"), (ek.E_XI, "xi"),
            (ek.E_GAM, "gam"), (ek.E_D1, "d1"), (ek.E_S1, "s1"), (ek.E_D2, "d2"), (ek.E_S2, "s2"),
        ):  # fmt: skip
            out[row] = P[key]
        out[ek.E_DEC2M] = 1.0 - h * P["lam2_minus"]  # explicit Euler factors of g2
        out[ek.E_DEC2P] = 1.0 - h * P["lam2_plus"]
        out[ek.E_HL1M] = -h * P["lam1_minus"]  # exponents of g1's exponential Euler, per rate
        out[ek.E_HL1P] = -h * P["lam1_plus"]
        out[ek.E_INV_EPS] = 1.0 / P["eps"]
        # -f: gravity on the point mass; a rigid platform's drift is set at every step.
        out[ek.E_MINUS_F] = -rig.g_vec if self.params.compensate_gravity else 0.0
        # The law's output is w = m u. A rigid platform's law works in accelerations (mass 1:
        # u out, the cables' share of the acceleration in) and step() maps u to a wrench.
        out[ek.E_MASS] = 1.0 if self._rigid is not None else float(rig.mass)
        out[ek.E_H] = h
        out[ek.E_TMAX] = HALF_PI * (1.0 - self.params.theta_margin)
        return out

    def run_status(self, ctrl_status, signals):
        """``envelope_violation`` when any control step reported a violation."""
        return violation_status(
            ctrl_status, "envelope_violation", "the controller reported an envelope violation"
        )

    def compiled(self) -> CompiledLaw | None:
        """The law as :func:`controllers.envelope_kernel.envelope_law` on this controller's own
        constants and state (the kernel updates the state in place, as :meth:`step` does).

        None for a subclass that changes the law, and for a rigid platform: there the drift and
        the wrench come from the pose's model at each step, in Python (:meth:`step`).
        """
        if type(self).step is not EnvelopeController.step or self._rigid is not None:
            return None
        from . import envelope_kernel as ek

        return CompiledLaw(
            "envelope", self._P, self._S, ek.ENVELOPE_SIGNALS, ("ok", "violation"),
            self._finish_compiled,
        )  # fmt: skip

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

    def step(self, obs: Observation) -> Command:
        """One step of :func:`controllers.envelope_kernel.envelope_law`, the one implementation
        of the law; on a rigid platform with the pose's model around it (:meth:`_pose_terms`)."""
        from . import envelope_kernel as ek

        n = self._tmp.size // 3
        started = self._S[ek.ES_BLOCKS * n] != 0.0
        p, v, delivered = self._in
        p[:], v[:] = obs.p, obs.v
        self._refpv[0, :n], self._refpv[0, n:] = obs.ref.p, obs.ref.v
        terms = None
        if self._rigid is not None:
            terms = self._pose_terms(obs, started)
            delivered[:] = terms.cable_share if started else np.nan
        else:
            delivered[:] = obs.w_applied  # N: the law divides by m
        sig, w = np.empty(len(ek.ENVELOPE_SIGNALS) * n), np.empty(n)
        code = ek.envelope_law(
            self._P, self._S, float(obs.t), p, v, self._refpv, 0, delivered, sig, w, self._tmp
        )
        signals = {name: sig[q * n : (q + 1) * n] for q, name in enumerate(ek.ENVELOPE_SIGNALS)}
        status = "ok"
        if code:
            status = "violation"
            self._note_violation(obs.t, signals["violation"] > 0.5, signals["excess"])
        if terms is not None:  # w = T^-T M u = inverse dynamics of u + f
            w = wrench_for_acceleration(terms, signals["u"])
        return Command(w, "wrench", status, signals=signals)

    def _pose_terms(self, obs: Observation, started: bool):
        """A rigid platform's model at the observed state: ``M(x)``, ``T(x)`` once per step for
        the drift (written into the law's ``-f`` row), the delivered share and the wrench."""
        from . import envelope_kernel as ek

        terms = pose_terms(
            self._rigid,
            np.concatenate((obs.p, obs.v)),
            obs.w_applied if started else None,
            drift=self.params.compensate_gravity,
        )
        if terms.drift is not None:
            self._P[ek.E_MINUS_F] = -terms.drift
        return terms

    def _note_violation(self, t: float, violation: np.ndarray, excess: np.ndarray) -> None:
        s = self.violations
        s.count += 1
        s.per_dof += violation
        if s.first_time is None:
            s.first_time, s.first_dof = float(t), self._names[int(np.argmax(violation))]
        i = int(np.argmax(excess))
        if excess[i] > s.worst_excess or s.worst_time is None:
            s.worst_excess, s.worst_time, s.worst_dof = float(excess[i]), float(t), self._names[i]
