"""Controller parameters given as one number or one value per DOF (or per cable): the one
place that expands them to arrays and says what is wrong with a list of the wrong length."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["per_dof"]


def per_dof(
    value: float | Sequence[float] | np.ndarray,
    n: int,
    key: str,
    *,
    of: str = "DOF",
    owner: str = "",
) -> np.ndarray:
    """A parameter given as one number or ``n`` numbers, as a new ``(n,)`` float array.

    Parameters
    ----------
    value : float or sequence of float
        One number (every DOF gets it) or one per DOF, in the parameter's own unit.
    n : int
        How many entries the rig needs (its DOF, or its cables with ``of="cables"``).
    key : str
        The parameter's name, as the config spells it (named in the error).
    of : str
        What the ``n`` entries are of, for the error: ``"DOF"`` or ``"cables"``.
    owner : str
        Optional words before the key in the error, e.g. ``"envelope parameter"``.

    Returns
    -------
    (n,) ndarray
        A fresh, writable array: the caller may change it without touching ``value``.

    Raises
    ------
    ValueError
        ``"'kp' has 3 values for a rig with 2 DOF (give one number or 2)"``.
    """
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size not in (1, n):
        name = f"{owner} {key!r}" if owner else repr(key)
        raise ValueError(
            f"{name} has {arr.size} values for a rig with {n} {of} (give one number or {n})"
        )
    # A fresh array either way (np.full is a tenth of broadcast_to(...).copy() at this size).
    return np.full(n, arr[0]) if arr.size == 1 else arr.copy()
