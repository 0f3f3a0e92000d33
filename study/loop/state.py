"""The state checks of the loop: where the model stops holding, with a reason.

A run stops when its state leaves the set where the point-mass model holds:

* ``hit_floor`` - the platform went through the frame's floor (the lowest position of the
  vertical DOF) by more than :data:`FRAME_TOL`;
* ``diverged`` - any other way out: the state is not finite, the platform left the frame
  elsewhere, a cable reached zero length (:data:`plants.rig.MIN_CABLE_LENGTH`) or the speed
  exceeds :data:`MAX_SPEED`.

Positions within :data:`FRAME_TOL` outside the frame are rounding (a lift that starts on the
floor dips by ~1e-9 m in its first steps) and do not stop a run.
"""

from __future__ import annotations

import numpy as np

from plants import Rig
from plants.rig import MIN_CABLE_LENGTH

__all__ = ["FRAME_TOL", "MAX_SPEED", "bounds_box", "why_stopped"]

#: How far (m) the platform may be outside its frame before the run stops: far above
#: rounding, far below any motion the study is about.
FRAME_TOL = 1e-6
#: The largest speed (m/s) the loop integrates (only to stop runaway states with a reason).
MAX_SPEED = 1e300


def bounds_box(rig: Rig) -> tuple[np.ndarray, np.ndarray]:
    """``(centre, half)`` (2 n_dof,): the state is acceptable when ``|x - centre| <= half``
    (NaN compares False) and no cable is shorter than ``MIN_CABLE_LENGTH``."""
    n = rig.n_dof
    # A rigid platform's frame boxes its position x[:3] only: its angles are not boxed.
    free = n - len(rig.frame_lower)
    centre = np.concatenate(((rig.frame_lower + rig.frame_upper) / 2, np.zeros(free + n)))
    half = np.concatenate(
        (
            (rig.frame_upper - rig.frame_lower) / 2 + FRAME_TOL,
            np.full(free, np.inf),
            np.full(n, MAX_SPEED),
        )
    )
    return centre, half


def why_stopped(rig: Rig, state: np.ndarray) -> tuple[str, str]:
    """``(status, reason)`` for a state ``[p, v]`` that failed the check (see the module
    docstring)."""
    n = rig.n_dof
    p, v = state[:n], state[n:]
    if not np.all(np.isfinite(state)):
        return "diverged", (
            f"state is not finite (position {p.tolist()} m, velocity {v.tolist()} m/s)"
        )
    iz = len(rig.frame_lower) - 1  # the vertical DOF (z of a rigid platform's [p, theta])
    floor = rig.frame_lower[iz]
    if p[iz] < floor - FRAME_TOL:
        name = rig.dof_names[iz]
        return "hit_floor", (
            f"platform reached the floor {name}={floor:g} m ({name}={p[iz]:.6g} m, "
            f"tolerance {FRAME_TOL:g} m)"
        )
    if not rig.inside_frame(p, margin=FRAME_TOL):
        return "diverged", (
            f"platform left the frame at {np.round(p, 6).tolist()} "
            f"(frame {rig.frame_lower.tolist()} .. {rig.frame_upper.tolist()} m)"
        )
    _, length = rig.cable_vectors(p)
    if length.min() < MIN_CABLE_LENGTH:
        return "diverged", f"cable {int(length.argmin())} reached zero length"
    speed = float(np.abs(v).max())
    return "diverged", f"speed {speed:.3g} m/s exceeds {MAX_SPEED:g} m/s"
