"""The envelope controller for B scenarios at once: every state gets a leading batch axis.

:class:`BatchedEnvelope` is :class:`~controllers.envelope.EnvelopeController` with arrays of
shape ``(B, n_dof)`` (``(B, 2, n_dof)`` for the stacked lower/upper envelope states) instead of
``(n_dof,)``. The arithmetic is the single-run controller's, term by term and in the same
order, so each case gives the same numbers as its own single run (to rounding); the batched
simulation (:mod:`study.batched`) checks that in its tests. Parameters may differ per case
(a sweep over gains or envelope sizes); rig mass and gravity may differ per case too.

Where the single-run controller makes a decision for the whole step of one case (clamping
``theta``: when any DOF is clamped, the error of every DOF of that case is recomputed from the
clamped ``theta``), the batched one makes it per case (row), never for the whole batch.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .envelope import HALF_PI, EnvelopeController, EnvelopeParams

__all__ = ["BatchedEnvelope", "SIGNALS"]

#: The signals recorded per control step, in the single-run controller's order.
SIGNALS = (
    "env_lower",
    "env_upper",
    "rho",
    "g1m",
    "g2m",
    "g1p",
    "g2p",
    "w_f",
    "ubar",
    "z1",
    "z2",
    "u",
    "violation",
    "excess",
    "clamped",
)


class BatchedEnvelope:
    """B envelope controllers stepped together.

    Parameters
    ----------
    params : sequence of EnvelopeParams, length B
        One parameter set per case.
    n_dof : int
    mass : (B,) array, kg
    g_vec : (B, n_dof) array, m/s^2
        Each case's gravity vector (``rig.g_vec``).
    period : float, s
        The control period, shared by all cases.

    Raises
    ------
    ValueError
        As :meth:`EnvelopeController.reset` does (wrong per-DOF lengths, period too long), for
        the first case that fails.
    """

    def __init__(
        self,
        params: Sequence[EnvelopeParams],
        n_dof: int,
        mass: np.ndarray,
        g_vec: np.ndarray,
        period: float,
    ) -> None:
        B, n = len(params), n_dof
        per = [p.per_dof(n) for p in params]
        P = {k: np.stack([q[k] for q in per]) for k in per[0]}  # each (B, n)
        h = float(period)
        worst = h * np.maximum(1.0 / P["eps"], np.maximum(P["lam2_plus"], P["lam2_minus"]))
        if np.any(worst > 1.0):
            b = int(np.flatnonzero((worst > 1.0).any(1))[0])
            raise ValueError(
                f"case {b}: control period {h} s is too long for the envelope controller's "
                f"explicit Euler: need period <= eps and period <= 1/lam2"
            )
        self.B, self.n = B, n
        self._m = np.asarray(mass, float).reshape(B, 1)
        comp = np.array([p.compensate_gravity for p in params])[:, None]
        self._minus_f = np.where(comp, -np.asarray(g_vec, float), 0.0)
        self._h = h
        self._tmax = np.array([HALF_PI * (1.0 - p.theta_margin) for p in params])[:, None]
        self._lam1 = np.stack((P["lam1_minus"], P["lam1_plus"]), axis=1)  # (B, 2, n)
        self._lam2 = np.stack((P["lam2_minus"], P["lam2_plus"]), axis=1)
        self._decay2 = 1.0 - h * self._lam2
        self._h_lam1 = -h * self._lam1
        self._bA, self._bB, self._xi, self._gam = P["bA"], P["bB"], P["xi"], P["gam"]
        self._d1, self._s1, self._d2, self._s2 = P["d1"], P["s1"], P["d2"], P["s2"]
        self._inv_eps = 1.0 / P["eps"]
        self._g1 = np.zeros((B, 2, n))
        self._g2 = np.zeros((B, 2, n))
        self._wf = np.zeros((B, n))
        self._prev: tuple | None = None

    @classmethod
    def supports(cls, controller) -> bool:
        """Whether ``controller`` (an instance) can be batched by this class."""
        return type(controller) is EnvelopeController

    def _advance(self, v: np.ndarray) -> None:
        u, wfd, a = self._prev
        g3 = np.empty_like(a)
        g3[:, 0] = u - v
        g3[:, 1] = -g3[:, 0]
        np.maximum(g3, 0.0, out=g3)
        g2 = self._g2
        target = g2 / self._lam1
        self._g1 = target + (self._g1 - target) * np.exp(self._h_lam1 * a)
        self._g2 = self._decay2 * g2 + self._h * g3
        self._wf = self._wf + self._h * wfd

    def step(
        self,
        t: float,
        p: np.ndarray,
        v: np.ndarray,
        ref_p: np.ndarray,
        ref_v: np.ndarray,
        w_applied: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """One control step of every case.

        Parameters
        ----------
        t : float, s
        p, v : (B, n_dof) arrays, m and m/s
            Observed positions and velocities.
        ref_p, ref_v : (B, n_dof) arrays
            The references at ``t``.
        w_applied : (B, n_dof) array, N
            Delivered generalised force over the last plant step (ignored at the first step).

        Returns
        -------
        w : (B, n_dof) array, N
            The commanded generalised forces ``m u``.
        violation_any : (B,) bool array
            Cases whose status is ``"violation"`` at this step.
        signals : dict of (B, n_dof) arrays
            The single-run controller's signals (:data:`SIGNALS`).
        """
        if self._prev is not None:
            self._advance(w_applied / self._m)
        phi = p - ref_p
        e = self._bA * np.exp(-self._xi * t)
        rho, rho_d = e + self._bB, -self._xi * e
        g1, g2 = self._g1, self._g2
        Lm, Lp = rho + g1[:, 0], rho + g1[:, 1]
        D = Lm + Lp
        theta = np.pi * (2.0 * phi - Lp + Lm) / (2.0 * D)
        excess = np.maximum(np.maximum(-Lm - phi, phi - Lp), 0.0)
        violation = (phi <= -Lm) | (phi >= Lp)
        clamped = np.abs(theta) > self._tmax
        rows = clamped.any(axis=1)
        if rows.any():
            # As the single run: a case with any DOF clamped recomputes every DOF's error.
            tc = np.clip(theta, -self._tmax, self._tmax)
            theta = np.where(rows[:, None], tc, theta)
            phi = np.where(rows[:, None], 0.5 * (Lp - Lm) + D * tc / np.pi, phi)
        z1 = np.tan(theta)
        s = 1.0 + z1 * z1
        Zphi = np.pi * s / D
        gam = self._gam
        lg1 = self._lam1 * g1
        ubar = (
            ref_v
            - (lg1[:, 1] - lg1[:, 0])
            - ((Lp - phi) - (phi + Lm)) * rho_d / D
            - (self._d1 * z1 + self._s1 * np.copysign(np.abs(z1) ** gam, z1)) / Zphi
        )
        if self._prev is None:
            self._wf = ubar.copy()
        wf = self._wf
        wfd = (ubar - wf) * self._inv_eps
        z2 = v + g2[:, 0] - g2[:, 1] - wf
        lg2 = self._lam2 * g2
        u = (
            self._minus_f
            + lg2[:, 0]
            - lg2[:, 1]
            + wfd
            - Zphi * z1
            - self._d2 * z2
            - self._s2 * np.copysign(np.abs(z2) ** gam, z2)
        )
        a = np.empty((self.B, 2, self.n))
        a[:, 0] = D / (Lp - phi)
        a[:, 1] = D / (phi + Lm)
        self._prev = (u, wfd, a)
        signals = {
            "env_lower": -Lm,
            "env_upper": Lp,
            "rho": rho,
            "g1m": g1[:, 0],
            "g2m": g2[:, 0],
            "g1p": g1[:, 1],
            "g2p": g2[:, 1],
            "w_f": wf,
            "ubar": ubar,
            "z1": z1,
            "z2": z2,
            "u": u,
            "violation": violation.astype(float),
            "excess": excess,
            "clamped": clamped.astype(float),
        }
        return self._m * u, violation.any(axis=1), signals
