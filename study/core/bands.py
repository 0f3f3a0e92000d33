"""The error band of each DOF for the recovery and settle metrics: metres or radians.

A point-mass rig's DOF are positions (m); a rigid platform's (``plants.rigid.RigidRig``) are
three positions and three Z-Y-X Euler angles (rad). Which DOF is an angle is read from the
rig, as the record carries it (``meta["rig"]["dof_units"]``, ``"rad"`` for an angle), never
from a DOF's index: one band in metres (``metrics.band``) serves the positions, one in radians
(``metrics.band_angle``) the angles.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["BAND", "BAND_ANGLE", "rotational", "dof_bands", "band_words"]

#: Default band for a position DOF, m.
BAND = 0.01
#: Default band for an angle DOF, rad: a 0.02 rad turn moves a point 0.5 m from the platform's
#: centre (the half-width of CoGiRo's 1 m platform, ``plants/rigid_presets.py``) by 1 cm, the
#: position band.
BAND_ANGLE = 0.02


def rotational(meta: Mapping[str, Any] | None, n_dof: int) -> np.ndarray:
    """(n_dof,) bool: which DOF are angles, from a record's metadata.

    Parameters
    ----------
    meta : mapping or None
        A record's ``meta``; its ``["rig"]["dof_units"]`` names each DOF's unit (``"rad"``
        for an angle). A record without units (a point-mass rig's) has no angles.
    n_dof : int
        Number of DOF of the record (the units are ignored if their count differs).
    """
    units = ((meta or {}).get("rig") or {}).get("dof_units")
    if not units or len(units) != n_dof:
        return np.zeros(n_dof, bool)
    return np.array([str(u) == "rad" for u in units], bool)


def dof_bands(
    meta: Mapping[str, Any] | None, n_dof: int, band: float = BAND, band_angle: float = BAND_ANGLE
) -> np.ndarray:
    """(n_dof,) array: each DOF's band, ``band`` (m) for a position, ``band_angle`` (rad) for
    an angle (see :func:`rotational`)."""
    return np.where(rotational(meta, n_dof), float(band_angle), float(band))


def band_words(band: float, band_angle: float, angles: bool) -> str:
    """The band in words for a caption: ``"0.01 m"``, or ``"0.01 m (0.02 rad for an angle)"``
    when some DOF is an angle."""
    return f"{band:g} m ({band_angle:g} rad for an angle)" if angles else f"{band:g} m"
