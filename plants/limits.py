"""Actuator limits: what the hardware lets through, possibly changing over time.

Two kinds, as in the paper:

* :class:`BoxLimit` - a per-DOF box on the generalised force ``w`` (N), as in its simulations
  (e.g. the two-cable rig's ``28.9 N <= w_z <= 29.42 N``).
* :class:`TensionLimit` - per-cable tension bounds (N), as in its experiments, where the motor
  driver caps the torque; :meth:`TensionLimit.from_torque` turns a torque limit (N m) and a
  drum radius (m) into a tension limit ``T / r``.

Either may vary over time through a :class:`Schedule` (a battery whose voltage sags from 24 V to
18 V takes the motor's torque limit down with it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Schedule", "BoxLimit", "TensionLimit", "Limits", "LimitError"]


class LimitError(ValueError):
    """A limit description that makes no sense (inverted bounds, bad schedule...)."""


@dataclass(frozen=True, eq=False)
class Schedule:
    """A piecewise-linear function of time, held constant outside its knots.

    Parameters
    ----------
    times : (k,) array, s
        Strictly increasing knot times.
    values : (k, ...) array
        Values at the knots (any trailing shape); linearly interpolated in between.
    """

    times: np.ndarray
    values: np.ndarray

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=float).reshape(-1)
        values = np.asarray(self.values, dtype=float)
        if values.ndim == 0 or values.shape[0] != times.size or times.size == 0:
            raise LimitError(f"schedule: {times.size} times for values of shape {values.shape}")
        # (one knot, a constant bound, is most limits: no differences to take)
        increasing = times.size == 1 or not np.any(np.diff(times) <= 0)
        if not increasing or not np.isfinite(times).all():
            raise LimitError("schedule: times must be finite and strictly increasing")
        if np.any(np.isnan(values)):
            raise LimitError("schedule: values must not be NaN")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)

    @classmethod
    def constant(cls, value) -> Schedule:
        """A schedule that is ``value`` at all times."""
        return cls(np.zeros(1), np.asarray(value, dtype=float)[None])

    @property
    def is_constant(self) -> bool:
        """True when the schedule never changes."""
        return self.times.size == 1 or bool(np.all(self.values == self.values[0]))

    def on_grid(self, t: np.ndarray) -> np.ndarray:
        """Values at every time of ``t`` (K,) s, as (K, ...): the arithmetic of ``__call__``."""
        t = np.asarray(t, dtype=float)
        ts, vals = self.times, self.values
        out = np.empty((t.size, *vals.shape[1:]))
        if ts.size == 1:
            out[:] = vals[0]
            return out
        first, last = t <= ts[0], t >= ts[-1]
        mid = ~(first | last)
        i = np.searchsorted(ts, t[mid], side="right") - 1
        frac = ((t[mid] - ts[i]) / (ts[i + 1] - ts[i])).reshape(-1, *([1] * (vals.ndim - 1)))
        lo, hi = vals[i], vals[i + 1]
        with np.errstate(invalid="ignore"):
            step = (lo == hi) | ~np.isfinite(lo) | ~np.isfinite(hi)
            out[mid] = np.where(step, lo, lo + frac * (hi - lo))
        out[first], out[last] = vals[0], vals[-1]
        return out

    def __call__(self, t: float) -> np.ndarray:
        """Value at time ``t`` s."""
        ts = self.times
        if ts.size == 1 or t <= ts[0]:
            return self.values[0]
        if t >= ts[-1]:
            return self.values[-1]
        i = int(np.searchsorted(ts, t, side="right")) - 1
        s = (t - ts[i]) / (ts[i + 1] - ts[i])
        lo, hi = self.values[i], self.values[i + 1]
        # A bound that is infinite at either knot cannot be interpolated: it switches at the
        # right knot (held at its left value in between) instead of turning into NaN.
        with np.errstate(invalid="ignore"):
            step = (lo == hi) | ~np.isfinite(lo) | ~np.isfinite(hi)
            return np.where(step, lo, lo + s * (hi - lo))


def _as_schedule(value, n: int | None, what: str) -> Schedule:
    if isinstance(value, Schedule):
        return value
    arr = np.asarray(value, dtype=float)
    if n is not None:
        arr = np.broadcast_to(arr, (n,)).copy()
    return Schedule.constant(arr)


def _knots(lo: Schedule, hi: Schedule) -> np.ndarray:
    """The times, s, at which two piecewise-linear bounds must be compared: their knots."""
    if lo.times.size == 1 and hi.times.size == 1 and lo.times[0] == hi.times[0]:
        return lo.times  # two constants (most limits): no union to sort
    return np.union1d(lo.times, hi.times)


class _ScheduledBounds:
    """What a box and a tension limit share: the schedules ``lower`` and ``upper`` (N) that
    their dataclass fields hold, read at a time or described."""

    @property
    def time_varying(self) -> bool:
        return not (self.lower.is_constant and self.upper.is_constant)

    def bounds(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` each (n_dof,) for a box or (n_cables,) for tensions, N, at time
        ``t`` s."""
        return self.lower(t), self.upper(t)

    def _describe_bounds(self, kind: str) -> dict:
        return {
            "kind": kind,
            "times": np.union1d(self.lower.times, self.upper.times).tolist(),
            "lower": self.lower.values.tolist(),
            "upper": self.upper.values.tolist(),
        }


@dataclass(frozen=True, eq=False)
class BoxLimit(_ScheduledBounds):
    """A per-DOF box on the generalised force, N: ``lower(t) <= w <= upper(t)``.

    Parameters
    ----------
    lower, upper : Schedule or (n_dof,) array_like, N
        Bounds; use ``-inf`` / ``inf`` for an unlimited DOF.
    """

    lower: Schedule
    upper: Schedule

    def __init__(self, lower, upper, n_dof: int | None = None) -> None:
        lo = _as_schedule(lower, n_dof, "lower")
        hi = _as_schedule(upper, n_dof, "upper")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        for t in _knots(lo, hi):
            if np.any(lo(t) > hi(t)):
                raise LimitError(
                    f"box limit: lower {lo(t).tolist()} exceeds upper {hi(t).tolist()} at t={t} s"
                )

    def describe(self) -> dict:
        return self._describe_bounds("box")


@dataclass(frozen=True, eq=False)
class TensionLimit(_ScheduledBounds):
    """Per-cable tension bounds, N: ``lower(t) <= F <= upper(t)``.

    Parameters
    ----------
    lower, upper : Schedule or (n_cables,) array_like, N
        Bounds. ``upper`` may be ``inf`` for a cable without a cap.
    drum_radius : float or None, m
        The winch drum radius, when the limit comes from a motor torque (used to report the
        motor torque index ``F r / rated_torque``).
    rated_torque : float, N m
        The motor's rated torque (1.01 N m in the paper), for the torque index.
    """

    lower: Schedule
    upper: Schedule
    drum_radius: float | None = None
    rated_torque: float = 1.01

    def __init__(
        self,
        lower,
        upper,
        n_cables: int | None = None,
        drum_radius: float | None = None,
        rated_torque: float = 1.01,
    ) -> None:
        lo = _as_schedule(lower, n_cables, "lower")
        hi = _as_schedule(upper, n_cables, "upper")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "drum_radius", drum_radius)
        object.__setattr__(self, "rated_torque", rated_torque)
        if drum_radius is not None and not drum_radius > 0:
            raise LimitError(f"tension limit: drum_radius must be > 0 m, got {drum_radius}")
        for t in _knots(lo, hi):
            if np.any(lo(t) < 0):
                raise LimitError("tension limit: cables only pull, lower bounds must be >= 0 N")
            if np.any(lo(t) > hi(t)):
                raise LimitError(
                    f"tension limit: lower {lo(t).tolist()} exceeds upper {hi(t).tolist()} "
                    f"at t={t} s"
                )

    @classmethod
    def from_torque(
        cls,
        torque_max,
        drum_radius: float,
        lower=0.0,
        n_cables: int | None = None,
        rated_torque: float = 1.01,
    ) -> TensionLimit:
        """A tension cap from a motor torque cap.

        Parameters
        ----------
        torque_max : Schedule or (n_cables,) array_like, N m
            The torque the driver lets through (may vary with the battery voltage).
        drum_radius : float, m
            Winch drum radius; the tension cap is ``torque_max / drum_radius``.
        lower : float or (n_cables,), N
            Lower tension bound (a preload the winch keeps).
        """
        if not drum_radius > 0:
            raise LimitError(f"tension limit: drum_radius must be > 0 m, got {drum_radius}")
        torque = _as_schedule(torque_max, n_cables, "torque_max")
        upper = Schedule(torque.times, torque.values / drum_radius)
        return cls(
            lower, upper, n_cables=n_cables, drum_radius=drum_radius, rated_torque=rated_torque
        )

    def torque_index(self, tension: np.ndarray) -> np.ndarray:
        """Motor torque index, percent of the rated torque, for tensions (..., n_cables) N."""
        if self.drum_radius is None:
            raise LimitError("tension limit has no drum_radius: no torque index")
        return 100.0 * np.asarray(tension) * self.drum_radius / self.rated_torque

    def describe(self) -> dict:
        return {
            **self._describe_bounds("tension"),
            "drum_radius": self.drum_radius,
            "rated_torque": self.rated_torque,
        }


@dataclass(frozen=True)
class Limits:
    """The limits in force on a rig: either, both or none of the two kinds."""

    box: BoxLimit | None = None
    tension: TensionLimit | None = None

    def describe(self) -> dict:
        return {
            "box": None if self.box is None else self.box.describe(),
            "tension": None if self.tension is None else self.tension.describe(),
        }
