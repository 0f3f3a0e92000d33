"""The wrench-feasible workspace: the poses where the cables can hold (and move) the platform.

A pose ``x`` is *wrench feasible* for tension bounds ``lo <= F <= hi`` when every wrench the
task needs there is reachable: ``W(x) F = w`` has a solution inside the bounds. The wrenches are
the hover wrench (the weight; :attr:`hover_wrench`), optionally plus each of a set of extra
wrenches (a disturbance or manoeuvre budget), and, along a reference trajectory, the wrench its
acceleration needs (inverse dynamics). Reachability is decided by the same distributor the
actuator uses (:class:`plants.TensionDistributor`: exact, QP, nearest reachable), so "feasible"
here means exactly "the actuator will not flag the step".

The set of reachable wrenches at a pose is convex (the image of a box under ``W``), so a convex
polytope of extra wrenches is feasible when its vertices are: pass :func:`box_vertices` of a
per-DOF budget to check a whole box.

Works with both rig kinds: the point-mass :class:`plants.Rig` (poses are positions) and the
rigid :class:`plants.RigidRig` (poses ``[p, theta]``, wrenches ``[force, moment]``).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .rig import MIN_CABLE_LENGTH, Rig, RigGeometryError
from .tension import INSIDE_TOL, TensionDistributor

__all__ = [
    "WorkspaceGrid",
    "box_vertices",
    "feasible_poses",
    "workspace_grid",
    "outside_workspace",
    "reference_warnings",
]


def box_vertices(half_width: np.ndarray) -> np.ndarray:
    """The ``2^n`` vertices (2^n, n) of the box ``|w_i| <= half_width_i`` (N, N m)."""
    h = np.asarray(half_width, float)
    return np.array(list(itertools.product(*[(-a, a) for a in h])))


def _bounds(rig, lower, upper) -> tuple[np.ndarray, np.ndarray]:
    m = rig.n_cables
    lo = np.full(m, rig.tension_min) if lower is None else np.broadcast_to(lower, (m,))
    hi = np.full(m, np.inf) if upper is None else np.broadcast_to(upper, (m,))
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return np.maximum(lo, rig.tension_min), hi


def _required(rig, poses, rates, accelerations) -> np.ndarray:
    """(K, n) cable wrench each pose needs: the hover wrench, or the inverse dynamics."""
    K, n = poses.shape
    if accelerations is None:
        return np.broadcast_to(rig.hover_wrench, (K, n))
    acc = np.asarray(accelerations, float).reshape(K, n)
    rate = np.zeros((K, n)) if rates is None else np.asarray(rates, float).reshape(K, n)
    if hasattr(rig, "inverse_dynamics"):
        states = np.hstack((poses, rate))
        return np.array([rig.inverse_dynamics(s, a) for s, a in zip(states, acc, strict=True)])
    return rig.mass * (acc - rig.g_vec)


def feasible_poses(
    rig,
    poses: np.ndarray,
    lower: float | np.ndarray | None = None,
    upper: float | np.ndarray | None = None,
    wrenches: np.ndarray | None = None,
    rates: np.ndarray | None = None,
    accelerations: np.ndarray | None = None,
) -> np.ndarray:
    """Which poses are wrench feasible.

    Parameters
    ----------
    rig : plants.Rig or plants.RigidRig
    poses : (K, n_dof) array
        Poses (m, rad).
    lower, upper : float or (n_cables,) array, N
        Tension bounds; default the rig's ``tension_min`` and no upper bound. The rig's
        ``tension_min`` always applies.
    wrenches : (n_w, n_dof) array, optional
        Extra wrenches (N, N m) that must be reachable on top of the required one.
    rates, accelerations : (K, n_dof) arrays, optional
        A reference's velocity and acceleration at the poses: the required wrench is then the
        one that produces that acceleration (inverse dynamics), not just the hover wrench.

    Returns
    -------
    (K,) bool array
        False also where the pose is outside the frame or puts a cable at zero length.
    """
    poses = np.atleast_2d(np.asarray(poses, float))
    lo, hi = _bounds(rig, lower, upper)
    extra = np.zeros((1, rig.n_dof))
    if wrenches is not None:
        extra = np.vstack((extra, np.atleast_2d(np.asarray(wrenches, float))))
    need = _required(rig, poses, rates, accelerations)
    dist = TensionDistributor(rig.n_dof, rig.n_cables, rig.preload)
    ok = _exactly_feasible(rig, poses, need, extra, lo, hi)
    for k, pose in enumerate(poses):
        if ok[k]:
            continue
        try:
            rig.check_position(pose)
        except RigGeometryError:
            continue
        W = rig.wrench_matrix(pose)
        # A singular W (cables in line) makes the closed form divide by zero; the distributor
        # then falls back to its QP, so the warning says nothing here.
        with np.errstate(divide="ignore", invalid="ignore"):
            ok[k] = all(dist.distribute(W, need[k] + w, lo, hi).reachable for w in extra)
    return ok


def _exactly_feasible(rig, poses, need, extra, lo, hi) -> np.ndarray:
    """(K,) True where a pose is feasible by the distributor's exact solution, all at once.

    A shortcut for the commonest case, a point-mass rig with as many cables as DOF: the
    per-pose loop of :func:`feasible_poses` costs about 0.3 ms a pose, and a study checks
    hundreds of poses per distinct reference at load. The arithmetic is that of
    :meth:`plants.Rig.check_position`, :meth:`plants.Rig.wrench_matrix` and the closed forms
    of :meth:`plants.TensionDistributor.distribute`, element by element, so True here is
    True there; False only means "ask the distributor" (another rig, a pose outside the
    frame or on an anchor, a bound the exact solution breaks: a QP decides).
    """
    K = len(poses)
    n, m = rig.n_dof, rig.n_cables
    if type(rig) is not Rig or n != m or K == 0:
        return np.zeros(K, bool)
    margin = 1e-9  # check_position's
    ok = np.isfinite(poses).all(axis=1)
    ok &= (poses >= rig.frame_lower - margin).all(axis=1)
    ok &= (poses <= rig.frame_upper + margin).all(axis=1)
    d = rig.anchors[None, :, :] - poses[:, None, :]  # (K, m, n), as cable_vectors
    length = np.sqrt((d * d).sum(axis=2))
    ok &= length.min(axis=1) >= MIN_CABLE_LENGTH
    with np.errstate(divide="ignore", invalid="ignore"):
        W = (d / length[:, :, None]).transpose(0, 2, 1)  # (K, n, m)
        for w in extra:
            req = need + w
            if n == 1:
                F = req / W[:, 0, :]
            elif n == 2:
                a, b, c, dd = W[:, 0, 0], W[:, 0, 1], W[:, 1, 0], W[:, 1, 1]
                det = a * dd - b * c
                F = np.stack((dd * req[:, 0] - b * req[:, 1], a * req[:, 1] - c * req[:, 0]), 1)
                F = F / det[:, None]
            else:
                good = ok & np.isfinite(W).all(axis=(1, 2))
                F = np.full((K, m), np.nan)
                for k in np.flatnonzero(good):  # a singular W is the distributor's to judge
                    try:
                        F[k] = np.linalg.solve(W[k], req[k])
                    except np.linalg.LinAlgError:
                        pass
            ok &= ((F >= lo - INSIDE_TOL) & (F <= hi + INSIDE_TOL)).all(axis=1)
    return ok


def outside_workspace(rig, poses: np.ndarray, **kwargs) -> np.ndarray:
    """``~feasible_poses(rig, poses, **kwargs)``: (K,) True where a pose leaves the workspace."""
    return ~feasible_poses(rig, poses, **kwargs)


def reference_warnings(
    rig, t: np.ndarray, poses: np.ndarray, max_messages: int = 5, **kwargs
) -> list[str]:
    """One line per interval of time the reference spends outside the wrench-feasible workspace.

    Parameters
    ----------
    t : (K,) array, s
    poses : (K, n_dof) array
        The reference sampled at ``t``; ``kwargs`` go to :func:`feasible_poses` (bounds, extra
        wrenches, the reference's ``rates`` and ``accelerations``).

    Returns
    -------
    list of str
        Empty when the whole reference is feasible.
    """
    t = np.asarray(t, float)
    return interval_messages(rig, t, poses, outside_workspace(rig, poses, **kwargs), max_messages)


def interval_messages(
    rig, t: np.ndarray, poses: np.ndarray, out: np.ndarray, max_messages: int = 5
) -> list[str]:
    """The lines of :func:`reference_warnings` for a mask ``out`` (K,) of infeasible samples."""
    if not out.any():
        return []
    edges = np.flatnonzero(np.diff(np.concatenate(([0], out.astype(int), [0]))))
    msgs = []
    names = ", ".join(rig.dof_names)
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        first = np.round(np.atleast_2d(poses)[a], 4).tolist()
        msgs.append(
            f"rig {rig.name!r}: the reference leaves the wrench-feasible workspace over "
            f"t = {t[a]:.3f} .. {t[b - 1]:.3f} s (first at ({names}) = {first})"
        )
    if len(msgs) > max_messages:
        msgs = msgs[:max_messages] + [f"... and {len(msgs) - max_messages} more intervals"]
    return msgs


@dataclass(frozen=True)
class WorkspaceGrid:
    """A grid check of the wrench-feasible workspace at one orientation.

    Attributes
    ----------
    axes : tuple of (n_i,) arrays, m
        Grid coordinates of each position axis (x, y, z for a rigid rig).
    orientation : (3,) array or None, rad
        The platform's Euler angles at every grid point (rigid rigs), else None.
    feasible : (n_x, n_y, n_z) bool array
        Feasibility of each grid point (shape follows ``axes``).
    """

    axes: tuple[np.ndarray, ...]
    orientation: np.ndarray | None
    feasible: np.ndarray

    def points(self, feasible: bool = True) -> np.ndarray:
        """(K, len(axes)) grid positions (m) that are (or, with False, are not) feasible."""
        mesh = np.stack(np.meshgrid(*self.axes, indexing="ij"), axis=-1)
        return mesh[self.feasible == feasible]

    @property
    def fraction(self) -> float:
        """Share of the grid points that are feasible."""
        return float(self.feasible.mean())


def workspace_grid(
    rig,
    n: int | tuple[int, ...] = 9,
    orientation: np.ndarray | None = None,
    lower_corner: np.ndarray | None = None,
    upper_corner: np.ndarray | None = None,
    **kwargs,
) -> WorkspaceGrid:
    """Check a regular grid of positions over the frame (or a given box).

    Parameters
    ----------
    rig : plants.Rig or plants.RigidRig
    n : int or tuple of int
        Points per position axis.
    orientation : (3,) array, rad
        Euler angles held at every point (rigid rigs; default zero).
    lower_corner, upper_corner : array, m
        The box to grid; default the rig's frame.
    kwargs
        Bounds and extra wrenches, as :func:`feasible_poses`.
    """
    rigid = rig.n_dof == 6 and hasattr(rig, "attachments")
    n_pos = 3 if rigid else rig.n_dof
    counts = (n,) * n_pos if np.isscalar(n) else tuple(n)
    lo = rig.frame_lower if lower_corner is None else np.asarray(lower_corner, float)
    hi = rig.frame_upper if upper_corner is None else np.asarray(upper_corner, float)
    axes = tuple(np.linspace(lo[i], hi[i], counts[i]) for i in range(n_pos))
    pos = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, n_pos)
    theta = None
    if rigid:
        theta = np.zeros(3) if orientation is None else np.asarray(orientation, float)
        poses = np.hstack((pos, np.broadcast_to(theta, (len(pos), 3))))
    else:
        poses = pos
    ok = feasible_poses(rig, poses, **kwargs).reshape(counts)
    return WorkspaceGrid(axes, theta, ok)


def limits_warnings(rig, limits, reference, duration: float, samples: int = 201) -> list[str]:
    """:func:`reference_warnings` for a scenario: its reference (position, rate and
    acceleration, so the inverse dynamics) sampled at ``samples`` times over ``duration`` s,
    under its tension limit (each sample against the bounds at its time when they vary).

    Parameters
    ----------
    rig : plants.Rig or plants.RigidRig
    limits : plants.Limits or None
        Only the tension limit enters (a box limit bounds the wrench, not the workspace).
    reference : plants.Reference
    duration : float, s
    samples : int
        Reference samples checked (an excursion shorter than ``duration / samples`` can be
        missed).
    """
    t = np.linspace(0.0, duration, samples)
    ref = reference.sample(t)
    tl = None if limits is None else limits.tension
    if tl is not None and tl.time_varying:
        # Each sample against the bounds at its own time: a limit that sags late in the run
        # must not be reported from the start.
        out = np.zeros(t.size, bool)
        for k, s in enumerate(t):
            lo, hi = tl.bounds(float(s))
            one = slice(k, k + 1)
            out[k] = outside_workspace(
                rig, ref.p[one], lower=lo, upper=hi, rates=ref.v[one], accelerations=ref.a[one]
            )[0]
        return interval_messages(rig, t, ref.p, out)
    lower = upper = None
    if tl is not None:
        lower, upper = tl.bounds(0.0)
    return reference_warnings(
        rig, t, ref.p, lower=lower, upper=upper, rates=ref.v, accelerations=ref.a
    )
