"""Reference (target) trajectories with analytic velocity and acceleration.

Every reference maps time to position, velocity and acceleration per DOF. ``sample(t)`` takes a
scalar ``t`` (returns (n_dof,) arrays) or a (K,) array of times (returns (K, n_dof) arrays), so
a whole run's reference is computed once, vectorised, before the loop starts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from scipy.interpolate import CubicSpline

__all__ = ["RefSample", "Reference", "Constant", "Sinusoid", "Quintic", "Waypoints", "Stack", "Sum"]


class RefSample(NamedTuple):
    """Position (m), velocity (m/s) and acceleration (m/s^2) of a reference."""

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray


class Reference:
    """Base class: subclasses implement :meth:`_eval` on a (K, 1) column of times."""

    n_dof: int

    def sample(self, t) -> RefSample:
        """Position, velocity, acceleration at ``t`` (s): (n_dof,) or (K, n_dof) arrays.

        The samples of a grid of times are kept for the next call on the same grid (a run
        and its demand check sample the same reference on the same grid; a sweep's runs share
        their reference), read-only: a caller that must change them copies them.
        """
        t_arr = np.asarray(t, dtype=float)
        grid = t_arr.ndim == 1 and t_arr.size > 1 and hasattr(self, "__dict__")
        if grid:
            memo = self.__dict__.get("_grid_sample")
            if memo is not None and np.array_equal(memo[0], t_arr):
                return memo[1]
        col = t_arr.reshape(-1, 1)
        p, v, a = self._eval(col)
        if t_arr.ndim == 0:
            return RefSample(p[0], v[0], a[0])
        out = RefSample(p, v, a)
        if grid:
            for arr in out:
                arr.flags.writeable = False
            # the reference's own cache (frozen dataclasses set attributes this way)
            object.__setattr__(self, "_grid_sample", (t_arr.copy(), out))
        return out

    def _eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def moves_until(self) -> float | None:
        """When the last finite move ends, s (a quintic's ``t1``, a spline's last waypoint);
        None when the reference never settles (a sinusoid) or never moves (a constant)."""
        return None


def _vec(x, name: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(x, dtype=float))
    if arr.ndim != 1 or not np.all(np.isfinite(arr)):
        raise ValueError(f"reference {name} must be a finite number or list of numbers, got {x!r}")
    return arr


@dataclass(frozen=True, eq=False)
class Constant(Reference):
    """Hold ``position`` (n_dof,) m."""

    position: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "position", _vec(self.position, "position"))

    @property
    def n_dof(self) -> int:
        return self.position.size

    def _eval(self, t):
        p = np.broadcast_to(self.position, (t.shape[0], self.n_dof)).copy()
        z = np.zeros_like(p)
        return p, z, z.copy()


@dataclass(frozen=True, eq=False)
class Sinusoid(Reference):
    """``offset + amplitude * sin(2 pi frequency t + phase)`` per DOF.

    Parameters
    ----------
    offset, amplitude : (n_dof,) array, m
    frequency : (n_dof,) array, Hz
    phase : (n_dof,) array, rad
    """

    offset: np.ndarray
    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray = field(default_factory=lambda: np.zeros(1))

    def __post_init__(self):
        arrs = np.broadcast_arrays(
            *(_vec(getattr(self, k), k) for k in ("offset", "amplitude", "frequency", "phase"))
        )
        for k, a in zip(("offset", "amplitude", "frequency", "phase"), arrs, strict=True):
            object.__setattr__(self, k, a.copy())

    @property
    def n_dof(self) -> int:
        return self.offset.size

    def _eval(self, t):
        w = 2.0 * np.pi * self.frequency
        arg = w * t + self.phase
        s, c = np.sin(arg), np.cos(arg)
        return (
            self.offset + self.amplitude * s,
            self.amplitude * w * c,
            -self.amplitude * w * w * s,
        )


@dataclass(frozen=True, eq=False)
class Quintic(Reference):
    """Rest-to-rest quintic (minimum-jerk) move from ``start`` to ``end`` over ``[t0, t1]`` s.

    Zero velocity and acceleration at both ends; held at ``start`` before ``t0`` and at ``end``
    after ``t1``.
    """

    start: np.ndarray
    end: np.ndarray
    t0: float
    t1: float

    def __post_init__(self):
        s, e = np.broadcast_arrays(_vec(self.start, "start"), _vec(self.end, "end"))
        object.__setattr__(self, "start", s.copy())
        object.__setattr__(self, "end", e.copy())
        if not self.t1 > self.t0:
            raise ValueError(f"quintic reference needs t1 > t0, got t0={self.t0}, t1={self.t1}")

    @property
    def n_dof(self) -> int:
        return self.start.size

    def _eval(self, t):
        T = self.t1 - self.t0
        tau = np.clip((t - self.t0) / T, 0.0, 1.0)
        col = tau[:, 0]
        if col.size > 64 and col[0] <= col[-1] and (np.diff(col) >= 0).all():
            # A time grid (sorted): the polynomials only on the move itself, the rest of the
            # run held at tau = 0 and 1, with the values of the same arithmetic.
            i0 = np.searchsorted(col, 0.0, side="right")  # the first tau > 0
            i1 = np.searchsorted(col, 1.0, side="left")  # the first tau == 1
            ends = self._poly(np.array([[0.0], [1.0]]), T)
            out = tuple(np.empty_like(tau) for _ in range(3))
            mid = self._poly(tau[i0:i1], T)
            for o, e, m in zip(out, ends, mid, strict=True):
                o[:i0], o[i0:i1], o[i1:] = e[0], m, e[1]
            s, ds, dds = out
        else:
            s, ds, dds = self._poly(tau, T)
        d = self.end - self.start
        return self.start + d * s, d * ds, d * dds

    @staticmethod
    def _poly(tau, T):
        """The quintic's shape and its first two derivatives at ``tau`` (K, 1) in [0, 1]."""
        s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        ds = 30 * tau**2 * (1 - tau) ** 2 / T
        dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / T**2
        return s, ds, dds

    def moves_until(self) -> float | None:
        return float(self.t1)


@dataclass(frozen=True, eq=False)
class Waypoints(Reference):
    """A C2 cubic spline through ``points`` (k, n_dof) m at ``times`` (k,) s.

    Clamped: zero velocity at the first and last waypoint; held constant outside.
    """

    times: np.ndarray
    points: np.ndarray
    _spline: CubicSpline = field(init=False, repr=False)

    def __post_init__(self):
        times = _vec(self.times, "times")
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim == 1:
            pts = pts[:, None]
        if pts.shape[0] != times.size or times.size < 2:
            raise ValueError(
                f"waypoints: need >= 2 points and one time per point, got {times.size} times "
                f"and points of shape {pts.shape}"
            )
        if np.any(np.diff(times) <= 0) or not np.all(np.isfinite(pts)):
            raise ValueError("waypoints: times must increase strictly and points be finite")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "points", pts)
        from scipy.interpolate import CubicSpline  # SciPy: only the waypoints need it

        object.__setattr__(self, "_spline", CubicSpline(times, pts, bc_type="clamped", axis=0))

    @property
    def n_dof(self) -> int:
        return self.points.shape[1]

    def moves_until(self) -> float | None:
        return float(self.times[-1])

    def _eval(self, t):
        tt = np.clip(t[:, 0], self.times[0], self.times[-1])
        inside = ((t[:, 0] >= self.times[0]) & (t[:, 0] <= self.times[-1]))[:, None]
        sp = self._spline
        return sp(tt), sp(tt, 1) * inside, sp(tt, 2) * inside


@dataclass(frozen=True, eq=False)
class Stack(Reference):
    """One reference per DOF (or group of DOF), side by side: ``Stack([ref_x, ref_z])``."""

    parts: tuple[Reference, ...]

    @property
    def n_dof(self) -> int:
        return sum(r.n_dof for r in self.parts)

    def _eval(self, t):
        outs = [r._eval(t) for r in self.parts]
        return tuple(np.concatenate([o[i] for o in outs], axis=1) for i in range(3))

    def moves_until(self) -> float | None:
        return _last_move(self.parts)


@dataclass(frozen=True, eq=False)
class Sum(Reference):
    """The sum of references of the same size (e.g. a quintic move plus a small sinusoid)."""

    parts: tuple[Reference, ...]

    def __post_init__(self):
        sizes = {r.n_dof for r in self.parts}
        if len(sizes) != 1:
            raise ValueError(f"sum of references of different sizes {sorted(sizes)}")

    @property
    def n_dof(self) -> int:
        return self.parts[0].n_dof

    def _eval(self, t):
        outs = [r._eval(t) for r in self.parts]
        return tuple(sum(o[i] for o in outs) for i in range(3))

    def moves_until(self) -> float | None:
        return _last_move(self.parts)


def _last_move(parts) -> float | None:
    ends = [e for e in (r.moves_until() for r in parts) if e is not None]
    return max(ends) if ends else None
