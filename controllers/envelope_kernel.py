"""The envelope controller's law as a numba kernel (for the compiled loop, :mod:`study.loop`).

:func:`envelope_law` is :meth:`controllers.envelope.EnvelopeController.step` (with its
``_advance``) operation for operation, per DOF in plain floats; the numpy controller stays the
readable reference it is tested against (``tests/test_kernels.py``).
:meth:`~controllers.envelope.EnvelopeController.compiled` packs the controller's constants
and state into the arrays laid out below.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["envelope_law", "ENVELOPE_SIGNALS", "E_ROWS", "ES_BLOCKS"]

# Rows of the envelope law's constants (each (n_dof,)); the lower ("minus") side first.
(
    E_LAM1M,
    E_LAM1P,
    E_LAM2M,
    E_LAM2P,
    E_DEC2M,
    E_DEC2P,
    E_HL1M,
    E_HL1P,
    E_BA,
    E_BB,
    E_XI,
    E_GAM,
    E_D1,
    E_S1,
    E_D2,
    E_S2,
    E_INV_EPS,
    E_MINUS_F,
    E_MASS,
    E_H,
    E_TMAX,
) = range(21)
E_ROWS = 21
# Blocks of its state (each (n_dof,)), then one flag "has a previous step".
ES_G1M, ES_G1P, ES_G2M, ES_G2P, ES_WF, ES_U, ES_WFD, ES_AM, ES_AP = range(9)
ES_BLOCKS = 9
#: Its signals, in column order (each (n_dof,)).
ENVELOPE_SIGNALS = (
    "env_lower", "env_upper", "rho", "g1m", "g2m", "g1p", "g2p", "w_f", "ubar", "z1", "z2",
    "u", "violation", "excess", "clamped",
)  # fmt: skip


@njit(cache=True, error_model="numpy")
def envelope_law(P, S, t, p, v, refpv, k, w_last, sig, w_out, tmp):
    """One step of :meth:`controllers.envelope.EnvelopeController.step` (same arithmetic).

    ``P`` (E_ROWS, n) constants, ``S`` (ES_BLOCKS n + 1,) state (in place), ``refpv[k]`` the
    reference position and velocity ``[p (n), v (n)]`` at this step, ``sig`` this
    step's signal row, ``w_out`` (n,) the commanded generalised force, N, ``tmp`` (3n,)
    scratch. Returns the step status: 0 ok, 1 violation.
    """
    n = p.size
    pi = np.pi
    h = P[E_H, 0]
    m = P[E_MASS, 0]
    tmax = P[E_TMAX, 0]
    if S[ES_BLOCKS * n] != 0.0:  # integrate the states over the last period
        for i in range(n):
            vi = w_last[i] / m
            u, wfd = S[ES_U * n + i], S[ES_WFD * n + i]
            g3m = u - vi
            g3p = -g3m
            g3m = max(g3m, 0.0)
            g3p = max(g3p, 0.0)
            g2m, g2p = S[ES_G2M * n + i], S[ES_G2P * n + i]
            tm = g2m / P[E_LAM1M, i]
            tp = g2p / P[E_LAM1P, i]
            S[ES_G1M * n + i] = tm + (S[ES_G1M * n + i] - tm) * math.exp(
                P[E_HL1M, i] * S[ES_AM * n + i]
            )
            S[ES_G1P * n + i] = tp + (S[ES_G1P * n + i] - tp) * math.exp(
                P[E_HL1P, i] * S[ES_AP * n + i]
            )
            S[ES_G2M * n + i] = P[E_DEC2M, i] * g2m + h * g3m
            S[ES_G2P * n + i] = P[E_DEC2P, i] * g2p + h * g3p
            S[ES_WF * n + i] = S[ES_WF * n + i] + h * wfd
    phi = tmp[:n]
    theta = tmp[n : 2 * n]
    ee = tmp[2 * n : 3 * n]
    any_clamped = False
    xi_prev, x_prev = np.nan, 0.0
    for i in range(n):
        phi[i] = p[i] - refpv[k, i]
        # exp(-xi t) once for DOF sharing xi (the usual case): the same argument gives the
        # same bits, and an exp is a tenth of a compiled step
        if P[E_XI, i] != xi_prev:
            xi_prev = P[E_XI, i]
            x_prev = math.exp(-xi_prev * t)
        e = P[E_BA, i] * x_prev
        ee[i] = e
        rho = e + P[E_BB, i]
        Lm = rho + S[ES_G1M * n + i]
        Lp = rho + S[ES_G1P * n + i]
        D = Lm + Lp
        theta[i] = pi * (2.0 * phi[i] - Lp + Lm) / (2.0 * D)
        sig[2 * n + i] = rho
        sig[13 * n + i] = max(max(-Lm - phi[i], phi[i] - Lp), 0.0)
        sig[12 * n + i] = 1.0 if (phi[i] <= -Lm or phi[i] >= Lp) else 0.0
        clamped = abs(theta[i]) > tmax
        sig[14 * n + i] = 1.0 if clamped else 0.0
        any_clamped = any_clamped or clamped
    if any_clamped:
        # As the reference: every DOF's error is recomputed from the (clamped) theta.
        for i in range(n):
            rho = sig[2 * n + i]
            Lm = rho + S[ES_G1M * n + i]
            Lp = rho + S[ES_G1P * n + i]
            D = Lm + Lp
            theta[i] = min(max(theta[i], -tmax), tmax)
            phi[i] = 0.5 * (Lp - Lm) + D * theta[i] / pi
    first = S[ES_BLOCKS * n] == 0.0
    status = 0
    for i in range(n):
        rho_d = -P[E_XI, i] * ee[i]
        rho = sig[2 * n + i]
        g1m, g1p = S[ES_G1M * n + i], S[ES_G1P * n + i]
        g2m, g2p = S[ES_G2M * n + i], S[ES_G2P * n + i]
        Lm, Lp = rho + g1m, rho + g1p
        D = Lm + Lp
        z1 = math.tan(theta[i])
        s = 1.0 + z1 * z1
        Zphi = pi * s / D
        gam = P[E_GAM, i]
        ubar = (
            refpv[k, n + i]
            - (P[E_LAM1P, i] * g1p - P[E_LAM1M, i] * g1m)
            - ((Lp - phi[i]) - (phi[i] + Lm)) * rho_d / D
            - (P[E_D1, i] * z1 + P[E_S1, i] * math.copysign(abs(z1) ** gam, z1)) / Zphi
        )
        if first:
            S[ES_WF * n + i] = ubar  # the filter starts at the first virtual control
        wf = S[ES_WF * n + i]
        wfd = (ubar - wf) * P[E_INV_EPS, i]
        z2 = v[i] + g2m - g2p - wf
        u = (
            P[E_MINUS_F, i]
            + P[E_LAM2M, i] * g2m
            - P[E_LAM2P, i] * g2p
            + wfd
            - Zphi * z1
            - P[E_D2, i] * z2
            - P[E_S2, i] * math.copysign(abs(z2) ** gam, z2)
        )
        S[ES_U * n + i] = u
        S[ES_WFD * n + i] = wfd
        S[ES_AM * n + i] = D / (Lp - phi[i])
        S[ES_AP * n + i] = D / (phi[i] + Lm)
        sig[0 * n + i] = -Lm
        sig[1 * n + i] = Lp
        sig[3 * n + i] = g1m
        sig[4 * n + i] = g2m
        sig[5 * n + i] = g1p
        sig[6 * n + i] = g2p
        sig[7 * n + i] = wf
        sig[8 * n + i] = ubar
        sig[9 * n + i] = z1
        sig[10 * n + i] = z2
        sig[11 * n + i] = u
        if sig[12 * n + i] != 0.0:
            status = 1
        w_out[i] = m * u
    S[ES_BLOCKS * n] = 1.0
    return status
