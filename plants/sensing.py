"""What a real rig measures: a laser tracker's position and an estimated velocity.

The paper's bench records the platform with a laser tracker and has no velocity sensor. A
:class:`LaserTracker` turns the true state into what the controller sees, one sample per
control step ``j`` (period ``T``)::

    y_j   = Q(p_j + b + sigma n_j)          (n_j ~ N(0, I), Q rounds to the quantum q)
    seen  = y_(j-k)                         (a measurement delay of k samples; y_0 before)
    v_hat = estimator(seen)                 (no velocity sensor)

The velocity estimators (:class:`FilteredDifference`, :class:`AlphaBeta`,
:meth:`AlphaBeta.kalman`) run on the delayed samples, as they would on the controller's
computer. :class:`ExactVelocity` passes the (delayed) true velocity, as a velocity sensor
would: with everything else off it gives the ideal measurement.

A tracker implements the loop's ``Sensor`` seam (``reset(n_dof, n_ctrl)``,
``observe(j, t, p, v)``) and keeps what it handed out: :meth:`LaserTracker.recorded` gives
``obs_x``/``obs_xdot`` (J, n_dof) for the record, beside the true ``x``/``xdot``. The plant is
never touched: ``observe`` returns new arrays. :mod:`plants.sensing_kernel` is its numba twin,
through which a compiled control law observes on the compiled loop.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "VelocityEstimator",
    "ExactVelocity",
    "FilteredDifference",
    "AlphaBeta",
    "LaserTracker",
    "kalata_gains",
]


class VelocityEstimator:
    """Turns the stream of (delayed) position samples into ``(p_hat, v_hat)``.

    ``reset(n_dof)`` before a run; ``update(t, y, v_true)`` per sample (``y`` the measured
    position (n_dof,) m at time ``t`` s of its arrival, ``v_true`` the true velocity of the same
    sample, used only by :class:`ExactVelocity`), returning new arrays.
    """

    kind = ""

    def reset(self, n_dof: int) -> None:
        raise NotImplementedError

    def update(self, t: float, y: np.ndarray, v_true: np.ndarray):
        raise NotImplementedError

    def describe(self) -> dict:
        return {"kind": self.kind}


class ExactVelocity(VelocityEstimator):
    """A velocity sensor: the true velocity of the sample (delayed with it)."""

    kind = "exact"

    def reset(self, n_dof: int) -> None:
        pass

    def update(self, t, y, v_true):
        return y.copy(), v_true.copy()


class FilteredDifference(VelocityEstimator):
    """Backward difference of the positions through a first-order low-pass filter.

    ``v_hat_j = a v_hat_(j-1) + (1 - a) (y_j - y_(j-1)) / T_j`` with ``a = exp(-2 pi f_c T_j)``
    (the exact discretisation of ``tau v_hat' = v - v_hat``, ``tau = 1 / (2 pi f_c)``);
    ``cutoff=None`` is the raw difference. ``v_hat = 0`` at the first sample (the run starts at
    rest). The position handed on is the measurement itself.

    Parameters
    ----------
    cutoff : float or None, Hz
    """

    kind = "difference"

    def __init__(self, cutoff: float | None = None) -> None:
        if cutoff is not None and not cutoff > 0:
            raise ValueError(f"cutoff must be > 0 Hz, got {cutoff}")
        self.cutoff = cutoff

    def reset(self, n_dof: int) -> None:
        self._y = None
        self._t = 0.0
        self._v = np.zeros(n_dof)

    def update(self, t, y, v_true):
        if self._y is not None:
            T = t - self._t
            raw = (y - self._y) / T
            a = 0.0 if self.cutoff is None else math.exp(-2.0 * math.pi * self.cutoff * T)
            self._v = a * self._v + (1.0 - a) * raw
        self._y, self._t = y.copy(), t
        return y.copy(), self._v.copy()

    def describe(self) -> dict:
        return {"kind": self.kind, "cutoff": self.cutoff}


def kalata_gains(accel_std: float, meas_std: float, T: float) -> tuple[float, float]:
    """Steady-state Kalman gains ``(alpha, beta)`` of the constant-velocity model.

    White acceleration of ``accel_std`` (m/s^2) held over each period ``T`` (s), position
    measured with noise ``meas_std`` (m). With the tracking index ``lam = accel_std T^2 /
    meas_std`` (Kalata, 1984): ``r = (4 + lam - sqrt(8 lam + lam^2)) / 4``, ``alpha = 1 - r^2``,
    ``beta = 2 (2 - alpha) - 4 sqrt(1 - alpha)``.
    """
    lam = accel_std * T * T / meas_std
    r = (4.0 + lam - math.sqrt(8.0 * lam + lam * lam)) / 4.0
    alpha = 1.0 - r * r
    beta = 2.0 * (2.0 - alpha) - 4.0 * math.sqrt(1.0 - alpha)
    return alpha, beta


class AlphaBeta(VelocityEstimator):
    """An alpha-beta observer of position and velocity (constant-velocity model).

    Per sample: predict ``p- = p_hat + T v_hat``; residual ``r = y - p-``; correct
    ``p_hat = p- + alpha r``, ``v_hat += beta r / T``. Starts at the first sample at rest. The
    position handed on is the observer's ``p_hat``.

    Parameters
    ----------
    alpha, beta : float
        Gains, ``0 < alpha <= 1``, ``0 < beta < 4 - 2 alpha`` (stable).
    """

    kind = "alpha_beta"

    def __init__(self, alpha: float, beta: float) -> None:
        if not (0 < alpha <= 1 and 0 < beta < 4 - 2 * alpha):
            raise ValueError(
                f"alpha-beta gains must satisfy 0 < alpha <= 1, 0 < beta < 4 - 2 alpha; got "
                f"alpha={alpha}, beta={beta}"
            )
        self.alpha, self.beta = float(alpha), float(beta)
        self._kalman: tuple[float, float] | None = None

    @classmethod
    def kalman(cls, accel_std: float, meas_std: float) -> AlphaBeta:
        """The steady-state Kalman filter (:func:`kalata_gains`); the gains are set at the
        second sample, when the period is known."""
        if not (accel_std > 0 and meas_std > 0):
            raise ValueError(
                f"kalman observer needs accel_std > 0 and meas_std > 0, got {accel_std}, {meas_std}"
            )
        obs = cls(1.0, 1.0)
        obs.kind = "kalman"
        obs._kalman = (float(accel_std), float(meas_std))
        return obs

    def reset(self, n_dof: int) -> None:
        self._p = None
        self._v = np.zeros(n_dof)
        self._t = 0.0

    def update(self, t, y, v_true):
        if self._p is None:
            self._p = y.copy()
        else:
            T = t - self._t
            if self._kalman is not None:
                self.alpha, self.beta = kalata_gains(*self._kalman, T)
            pred = self._p + T * self._v
            r = y - pred
            self._p = pred + self.alpha * r
            self._v = self._v + (self.beta / T) * r
        self._t = t
        return self._p.copy(), self._v.copy()

    def describe(self) -> dict:
        if self._kalman is not None:
            return {"kind": "kalman", "accel_std": self._kalman[0], "meas_std": self._kalman[1]}
        return {"kind": self.kind, "alpha": self.alpha, "beta": self.beta}


class LaserTracker:
    """A laser tracker's position measurement and a velocity estimate (the ``Sensor`` seam).

    Parameters
    ----------
    position_std : float, m
        Standard deviation of the white measurement noise.
    bias : float or (n_dof,) array_like, m
        A constant offset of the measurement.
    quantum : float, m
        Resolution: the measurement is rounded to a multiple of it (0: none).
    delay : int
        Measurement delay in samples (control steps): the controller sees at step ``j`` the
        sample taken at ``j - delay`` (the first sample before that).
    velocity : VelocityEstimator, optional
        Default :class:`ExactVelocity` (a velocity sensor).
    seed : int
        Seed of the noise: ``numpy.random.default_rng(seed)``, ``standard_normal(n_dof)`` per
        sample. The same seed gives the same run; nothing is drawn when ``position_std`` is 0.
    """

    def __init__(
        self,
        position_std: float = 0.0,
        bias=0.0,
        quantum: float = 0.0,
        delay: int = 0,
        velocity: VelocityEstimator | None = None,
        seed: int = 0,
    ) -> None:
        if not position_std >= 0:
            raise ValueError(f"position_std must be >= 0 m, got {position_std}")
        if not quantum >= 0:
            raise ValueError(f"quantum must be >= 0 m, got {quantum}")
        if int(delay) != delay or delay < 0:
            raise ValueError(f"delay must be a whole number of samples >= 0, got {delay}")
        self.position_std = float(position_std)
        self.bias = np.asarray(bias, dtype=float)
        self.quantum = float(quantum)
        self.delay = int(delay)
        self.velocity = velocity or ExactVelocity()
        self.seed = seed

    def reset(self, n_dof: int, n_ctrl: int) -> None:
        """Prepare a run of ``n_ctrl`` samples on ``n_dof`` DOF (a fresh noise stream)."""
        if self.bias.size not in (1, n_dof):
            raise ValueError(f"bias has {self.bias.size} entries, the rig {n_dof} DOF")
        self._bias = np.broadcast_to(self.bias.reshape(-1), (n_dof,)).copy()
        self._rng = np.random.default_rng(self.seed)
        self._n = n_dof
        self._y = np.full((n_ctrl, n_dof), np.nan)  # every sample taken (for the delay)
        self._v_true = np.full((n_ctrl, n_dof), np.nan)
        self._obs_p = np.full((n_ctrl, n_dof), np.nan)  # what the controller saw
        self._obs_v = np.full((n_ctrl, n_dof), np.nan)
        self.velocity.reset(n_dof)

    def measure(self, p: np.ndarray) -> np.ndarray:
        """One sample of the position ``p`` (n_dof,) m: noise, bias, quantisation."""
        y = p + self._bias
        if self.position_std > 0:
            y = y + self.position_std * self._rng.standard_normal(self._n)
        if self.quantum > 0:
            y = np.round(y / self.quantum) * self.quantum
        return y

    def observe(self, j: int, t: float, p: np.ndarray, v: np.ndarray):
        """The ``(p, v)`` the controller sees at control step ``j`` (t s); new arrays."""
        self._y[j] = self.measure(p)
        self._v_true[j] = v
        i = max(j - self.delay, 0)
        p_obs, v_obs = self.velocity.update(t, self._y[i].copy(), self._v_true[i].copy())
        self._obs_p[j], self._obs_v[j] = p_obs, v_obs
        return p_obs, v_obs

    def table(self, n_ctrl: int) -> np.ndarray | None:
        """Every noise draw of a run at once, (n_ctrl, n_dof), or None when noise-free.

        A generator's stream does not depend on how its draws are grouped into calls, so this
        is what :meth:`measure` draws sample by sample; the compiled loop's tracker
        (:mod:`plants.sensing_kernel`) reads it."""
        if not self.position_std > 0:
            return None
        rng = np.random.default_rng(self.seed)
        return rng.standard_normal(n_ctrl * self._n).reshape(n_ctrl, self._n)

    def recorded(self) -> dict[str, np.ndarray]:
        """What the controller saw, per control step: ``obs_x`` (J, n_dof) m and ``obs_xdot``
        (J, n_dof) m/s (NaN for steps not reached)."""
        return {"obs_x": self._obs_p, "obs_xdot": self._obs_v}

    @property
    def ideal(self) -> bool:
        """True when the tracker hands out the true state unchanged."""
        return (
            self.position_std == 0
            and not np.any(self.bias)
            and self.quantum == 0
            and self.delay == 0
            and isinstance(self.velocity, ExactVelocity)
        )

    def describe(self) -> dict:
        return {
            "kind": "laser_tracker",
            "position_std": self.position_std,
            "bias": self.bias.tolist(),
            "quantum": self.quantum,
            "delay": self.delay,
            "velocity": self.velocity.describe(),
            "seed": self.seed,
        }
