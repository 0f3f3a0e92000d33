"""The actuator: applies the limits to whatever a controller commands.

A controller commands either a generalised force ``w`` (n_dof,) N or cable tensions ``F``
(n_cables,) N. The actuator turns that into the tensions the cables really carry:

* a commanded ``w`` is boxed by the :class:`~plants.limits.BoxLimit` (if any), then distributed
  into tensions within the tension bounds; when that is impossible, the nearest reachable
  wrench is applied and the step is flagged ``reachable=False``;
* commanded tensions are clipped to the tension bounds (the motor driver's hard limit); if a box
  limit is set and their wrench leaves the box, the boxed wrench is redistributed.

The tension bounds are the rig's ``tension_min`` (cables only pull) intersected with the
:class:`~plants.limits.TensionLimit` (if any), both possibly time varying.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .limits import Limits  # re-exported: its old home
from .rig import Rig
from .tension import TensionDistributor

__all__ = [
    "Actuator",
    "Actuation",
    "at_limit",
    "on_bound",
    "tension_bounds",
    "box_bounds",
    "bounds_on_grid",
    "BOX_TOL",
]

#: Slack (N) by which held tensions' wrench may leave the box before it is boxed again.
BOX_TOL = 1e-9
#: Relative change (to 1 + |command|) above which a delivered force counts as changed, and
#: distance to a bound within which a value counts as on it.
CHANGE_TOL = 1e-6


@dataclass(frozen=True)
class Actuation:
    """What the actuator delivered for one command.

    Attributes
    ----------
    tension : (n_cables,) array, N
        Applied tensions, inside the bounds.
    w_applied : (n_dof,) array, N
        Their generalised force, ``W(p) @ tension``.
    reachable : bool
        False when the (boxed) command could not be realised within the tension bounds.
    binding : (n_dof,) bool array
        The DOF on which a limit changed the command (the box clipped it, or the tension
        bounds kept it from being realised).
    """

    tension: np.ndarray
    w_applied: np.ndarray
    reachable: bool
    binding: np.ndarray


def tension_bounds(limits: Limits, rig: Rig, t: float) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` tension bounds in force at ``t`` s, each (n_cables,) N: the rig's
    ``tension_min`` intersected with the tension limit (if any). The one home of this rule."""
    if limits.tension is None:
        return np.full(rig.n_cables, rig.tension_min), np.full(rig.n_cables, np.inf)
    lo, hi = limits.tension.bounds(t)
    return np.maximum(lo, rig.tension_min), hi  # a scalar floor: no array per call


def box_bounds(limits: Limits, n_dof: int, t: float) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` box on the generalised force at ``t`` s, each (n_dof,) N (+-inf if
    there is no box)."""
    if limits.box is None:
        inf = np.full(n_dof, np.inf)
        return -inf, inf
    return limits.box.bounds(t)


def _rows(v: np.ndarray, K: int, width: int) -> np.ndarray:
    """``v`` as every row of a (K, width) array: a read-only broadcast view (no copy; a
    bound constant in time is one row of data)."""
    return np.broadcast_to(v, (K, width))


def bounds_on_grid(limits: Limits, rig: Rig, t: np.ndarray) -> tuple[np.ndarray, ...]:
    """The bounds of :func:`tension_bounds` and :func:`box_bounds` at every time of ``t``.

    Returns ``(tension_lower, tension_upper, box_lower, box_upper)``, each (K, n_cables) or
    (K, n_dof) N, with the arithmetic of the per-time functions. A bound constant in time is
    evaluated once and given as a read-only broadcast view of that row (stride 0 along K).
    """
    K, n, m = len(t), rig.n_dof, rig.n_cables
    tmin = np.full(m, rig.tension_min)
    tens, box = limits.tension, limits.box
    if tens is None or not tens.time_varying:
        lo, hi = tension_bounds(limits, rig, 0.0)
        tlo, thi = _rows(lo, K, m), _rows(hi, K, m)
    else:
        tlo = np.maximum(tens.lower.on_grid(t).reshape(K, -1), tmin) * np.ones((1, m))
        thi = tens.upper.on_grid(t).reshape(K, -1) * np.ones((1, m))
    if box is None or not box.time_varying:
        lo, hi = box_bounds(limits, n, 0.0)
        blo, bhi = _rows(lo, K, n), _rows(hi, K, n)
    else:
        blo = box.lower.on_grid(t).reshape(K, -1) * np.ones((1, n))
        bhi = box.upper.on_grid(t).reshape(K, -1) * np.ones((1, n))
    return tlo, thi, blo, bhi


class Actuator:
    """Applies :class:`Limits` to commands on one rig.

    Parameters
    ----------
    rig : Rig
    limits : Limits
    """

    def __init__(self, rig: Rig, limits: Limits | None = None) -> None:
        self.rig = rig
        self.limits = limits or Limits()
        n, m = rig.n_dof, rig.n_cables
        if self.limits.box is not None:
            lo, hi = self.limits.box.bounds(0.0)
            if lo.shape != (n,) or hi.shape != (n,):
                raise ValueError(f"box limit has shape {lo.shape}, rig {rig.name!r} has {n} DOF")
        if self.limits.tension is not None:
            lo, hi = self.limits.tension.bounds(0.0)
            if lo.shape != (m,) or hi.shape != (m,):
                raise ValueError(
                    f"tension limit has shape {lo.shape}, rig {rig.name!r} has {m} cables"
                )
        # A rig with fewer cables than DOF (a planar rigid configuration) takes tension
        # commands only; the loop refuses a wrench command on it before anything runs.
        self.distributor = TensionDistributor(n, m, rig.preload) if m >= n else None
        self._tmin = np.full(m, rig.tension_min)
        self._tinf = np.full(m, np.inf)
        self._ninf = np.full(n, np.inf)
        self._free = np.zeros(n, bool)
        self._free.setflags(write=False)

    def tension_bounds(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` tension bounds in force at ``t`` s (:func:`tension_bounds`)."""
        if self.limits.tension is None:
            return self._tmin, self._tinf  # the hot path: no new arrays
        return tension_bounds(self.limits, self.rig, t)

    def box_bounds(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` box on the generalised force at ``t`` s (:func:`box_bounds`)."""
        if self.limits.box is None:
            return -self._ninf, self._ninf
        return self.limits.box.bounds(t)

    def from_wrench(
        self, t: float, W: np.ndarray, w_cmd: np.ndarray, W_dist: np.ndarray | None = None
    ) -> Actuation:
        """Realise a commanded generalised force ``w_cmd`` (n_dof,) N at wrench matrix ``W``.

        ``W_dist`` (n_dof, n_cables), optional, is the wrench matrix the tensions are
        distributed with when it is not the plant's: on a real rig that step runs on the
        controller's computer, with its model of the geometry (the paper's Fig. 3). The
        limits act on what that computer knows (the box on the command, ``binding`` and
        ``reachable`` on its distribution ``W_dist f``); the platform gets ``W f``.
        """
        w = w_cmd
        if self.limits.box is not None:
            lo, hi = self.box_bounds(t)
            w = np.minimum(np.maximum(w_cmd, lo), hi)
        tlo, thi = self.tension_bounds(t)
        d = self.distributor.distribute(W if W_dist is None else W_dist, w, tlo, thi)
        binding = (
            _changed(d.wrench, w_cmd)
            if (self.limits.box is not None or not d.reachable)
            else self._free
        )
        w_applied = d.wrench if W_dist is None else W @ d.tension
        return Actuation(d.tension, w_applied, d.reachable, binding)

    def from_tension(self, t: float, W: np.ndarray, f_cmd: np.ndarray) -> Actuation:
        """Realise commanded tensions ``f_cmd`` (n_cables,) N at wrench matrix ``W``."""
        tlo, thi = self.tension_bounds(t)
        F = np.minimum(np.maximum(f_cmd, tlo), thi)
        w = W @ F
        binding = _changed(w, W @ f_cmd) if np.any(F != f_cmd) else self._free
        if self.limits.box is not None:
            lo, hi = self.box_bounds(t)
            if np.any(w < lo - BOX_TOL) or np.any(w > hi + BOX_TOL):
                w_box = np.minimum(np.maximum(w, lo), hi)
                # The smallest change of the tensions that brings their wrench back into the
                # box keeps the controller's internal force; distributing w_box afresh (nearest
                # the preload) would throw it away and make the tensions jump by newtons.
                F2 = F + W.T @ np.linalg.solve(W @ W.T, w_box - w)
                if np.all(F2 >= tlo - BOX_TOL) and np.all(F2 <= thi + BOX_TOL):
                    F2 = np.minimum(np.maximum(F2, tlo), thi)
                    w2 = W @ F2
                    return Actuation(F2, w2, True, _changed(w2, W @ f_cmd))
                d = self.distributor.distribute(W, w_box, tlo, thi)
                return Actuation(d.tension, d.wrench, d.reachable, _changed(d.wrench, W @ f_cmd))
        return Actuation(F, w, True, binding)


def _changed(w: np.ndarray, w_cmd: np.ndarray) -> np.ndarray:
    """Per DOF: does the delivered generalised force differ from the commanded one?"""
    return np.abs(w - w_cmd) > CHANGE_TOL * (1.0 + np.abs(w_cmd))


def on_bound(value: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Elementwise: is ``value`` on a finite ``lower`` or ``upper`` bound (to 1e-6 relative)?"""
    with np.errstate(invalid="ignore"):
        lo = _near(value, lower)
        hi = _near(value, upper)
    return lo | hi


def _near(value: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """Elementwise: is ``value`` on the finite ``bound`` (to 1e-6 relative)?"""
    if (
        value.ndim == 2
        and bound.ndim == 2
        and len(bound)
        and (len(bound) == 1 or not bound.strides[0])
    ):
        return _near_row(value, bound[0])
    finite = np.isfinite(bound)
    if not finite.any():  # no finite bound (an open side of the box): skip the arithmetic
        return np.zeros(np.broadcast_shapes(np.shape(value), finite.shape), bool)
    return finite & (np.abs(value - bound) <= CHANGE_TOL * (1.0 + np.abs(bound)))


def _near_row(value: np.ndarray, row: np.ndarray) -> np.ndarray:
    """:func:`_near` of a (K, c) ``value`` and a bound constant in time, (c,): one column at a
    time (numpy broadcasts a (1, c) row over K rows c values at a time, far slower), an
    infinite bound's column left False without arithmetic."""
    out = np.zeros(value.shape, bool)
    for j, b in enumerate(row.tolist()):
        if math.isfinite(b):
            out[:, j] = np.abs(value[:, j] - b) <= CHANGE_TOL * (1.0 + abs(b))
    return out


def _any_column(flags: np.ndarray) -> np.ndarray:
    """``flags.any(axis=1)`` of a (K, c) bool array with few columns, one column at a time
    (numpy reduces a short inner axis row by row: about 20 times slower)."""
    out = flags[:, 0].copy()
    for j in range(1, flags.shape[1]):
        out |= flags[:, j]
    return out


def at_limit(
    rig: Rig,
    x: np.ndarray,
    w_applied: np.ndarray,
    box_lower: np.ndarray,
    box_upper: np.ndarray,
    tension: np.ndarray,
    tension_lower: np.ndarray,
    tension_upper: np.ndarray,
) -> np.ndarray:
    """Per plant step and DOF: is the delivered force sitting on a limit?

    A controller that plans right up to a bound (an MPC) is as limited as one whose command
    the actuator clips, so "the limit binds" cannot mean only "the command was changed". This
    gives the other half, from the record's arrays (vectorised, after the run):

    * the delivered generalised force on a finite bound of the box;
    * on a square rig (as many cables as DOF, so each cable's bound is a face of the set of
      reachable wrenches), a cable on a tension bound, attributed to the DOF its direction acts
      on. On a redundant rig a cable on a bound does not limit the wrench (the others take up
      the slack), so there only a changed command counts.

    Parameters
    ----------
    x, w_applied, box_lower, box_upper : (K, n_dof) arrays (m, N)
    tension, tension_lower, tension_upper : (K, n_cables) arrays, N

    Returns
    -------
    (K, n_dof) bool array
    """

    flags = on_bound(w_applied, box_lower, box_upper)
    if rig.n_cables == rig.n_dof and len(x):
        cable = on_bound(tension, tension_lower, tension_upper)  # (K, m)
        rows = np.flatnonzero(_any_column(cable))  # only the steps with a cable on a bound
        if rows.size:
            if hasattr(rig, "attachments"):  # rigid platform: column j of W(x) per step
                u = np.swapaxes(rig.wrench_matrix(x[rows, : rig.n_dof], check=False), 1, 2)
            else:
                d = rig.anchors[None, :, :] - x[rows, None, :]  # (R, m, n)
                u = d / np.linalg.norm(d, axis=2, keepdims=True)
            flags[rows] |= np.any(cable[rows, :, None] & (np.abs(u) > 1e-3), axis=1)
    return flags
