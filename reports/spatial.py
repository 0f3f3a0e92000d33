"""Figures of spatial (6-DOF) rigs: the rig in 3-D, its animation, six-DOF tracking, workspace.

Each function takes plain data (a :class:`plants.RigidRig`, arrays of poses) and returns the
figure (or the animation); nothing here writes a file except :func:`save_animation`. Artists that
tests and readers look for carry a ``gid``: ``"frame"``, ``"anchor"``, ``"cable"``,
``"platform"``, ``"attachment"``, ``"path"``, ``"target"``, ``"feasible"``.

Angles are plotted in rad (the package's unit), positions in m. A 3-D figure is one IEEE
column wide (3.5 in), its texts fitted inside it once drawn (:func:`_fit_3d`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import animation
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from .style import RC, SINGLE, TARGET_STYLE, decimate, figsize, style

__all__ = [
    "draw_rig",
    "rig_figure",
    "animate_rig",
    "save_animation",
    "pose_tracking_figure",
    "workspace_figure",
]

_CABLE = "#0072B2"
_BODY = "#E69F00"
_PATH = "#009E73"
_UNITS = ("m", "m", "m", "rad", "rad", "rad")
#: Room (pt) between a 3-D axis' tick labels and its label.
_LABELPAD = 4
#: The 3-D box's zoom (mplot3d ``set_box_aspect``) before :func:`_fit_3d` fits it, and the
#: least room (px) left between its texts and the figure's edge.
_ZOOM, _EDGE = 1.0, 2.0


def _box_edges(lo: np.ndarray, hi: np.ndarray) -> list[np.ndarray]:
    """The 12 edges (each (2, 3)) of the box [lo, hi]."""
    c = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    edges = []
    for i in range(8):
        for j in range(i + 1, 8):
            if np.sum(c[i] != c[j]) == 1:
                edges.append(c[[i, j]])
    return edges


def _hull_faces(points: np.ndarray) -> list[np.ndarray]:
    """Triangles of the convex hull of the attachment points (the platform's body)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):  # flat or a point (planar configuration)
        return []
    return [points[s] for s in hull.simplices]


def _set_equal(ax, lo: np.ndarray, hi: np.ndarray) -> None:
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    # true proportions, but never flatter than 1:4 (a 15 m x 11 m x 5 m hall stays readable)
    span = hi - lo
    ax._box_span = np.maximum(span, 0.25 * span.max())
    ax.set_box_aspect(ax._box_span, zoom=_ZOOM)


def _fit_3d(fig: Figure, ax) -> None:
    """Fit a 3-D axes' texts inside its figure (their extent is known only once drawn): a
    title wider than the figure on two lines, then, until its tick labels, axis labels, title
    and legend are all inside, each edge of the axes moved in by what sticks out past it (a
    figure without a layout engine), or the box zoomed down (a panel of a constrained layout,
    which places the axes itself and does not see a 3-D axes' z label)."""
    t = ax.title
    fig.draw_without_rendering()
    if t.get_window_extent().width > fig.bbox.width - 2 * _EDGE and " " in t.get_text():
        words = t.get_text().split(" ")
        half = [abs(2 * len(" ".join(words[:i])) - len(t.get_text())) for i in range(len(words))]
        cut = int(np.argmin(half[1:])) + 1
        t.set_text(" ".join(words[:cut]) + "\n" + " ".join(words[cut:]))
    zoom, laid_out = _ZOOM, fig.get_layout_engine() is not None
    for _ in range(8):
        fig.draw_without_rendering()
        tb, f = ax.get_tightbbox(), fig.bbox
        out = np.array(
            [f.x0 + _EDGE - tb.x0, f.y0 + _EDGE - tb.y0, tb.x1 - f.x1 + _EDGE, tb.y1 - f.y1 + _EDGE]
        ).clip(0)
        if not out.any():
            return
        if laid_out:  # the box about its centre: what sticks out on one side, off both
            zoom *= min(
                1 - 2 * max(out[0], out[2]) / tb.width, 1 - 2 * max(out[1], out[3]) / tb.height
            )
            ax.set_box_aspect(ax._box_span, zoom=max(zoom, 0.3))
            continue
        p = ax.get_position()
        x0, y0 = p.x0 + out[0] / f.width, p.y0 + out[1] / f.height
        x1, y1 = p.x1 - out[2] / f.width, p.y1 - out[3] / f.height
        ax.set_position([x0, y0, x1 - x0, y1 - y0])


def _figure_3d() -> tuple[Figure, object]:
    """A 3-D figure one IEEE column wide (a rig's drawing reads at 3.5 in)."""
    fig = Figure(figsize=(SINGLE, 0.8 * SINGLE))
    ax = fig.add_subplot(projection="3d")
    fig.subplots_adjust(left=0.0, right=0.92, bottom=0.02, top=0.93)
    return fig, ax


def _axes_3d_text(ax) -> None:
    """Axis texts of a 3-D drawing: 4 ticks an axis at 6 pt close to the box, the labels
    (m) clear of the tick labels."""
    from matplotlib.ticker import MaxNLocator

    ax.tick_params(labelsize=6, pad=0, labelfontfamily=RC["font.family"])  # drawn later
    for axis in ("x", "y", "z"):
        getattr(ax, f"{axis}axis").set_major_locator(MaxNLocator(4))
        getattr(ax, f"set_{axis}label")(f"{axis} (m)", fontsize=6.5, labelpad=_LABELPAD)


_GREEK = ("phi", "theta", "psi", "alpha", "beta", "zeta")


def _label(name: str) -> str:
    """Axis label of a DOF name: Greek letters for the Euler angles."""
    return f"$\\{name}$" if name in _GREEK else name


def _error_label(name: str) -> str:
    sym = f"\\{name}" if name in _GREEK else name
    return f"$e_{{{sym}}}$"


class _RigArtists:
    """The moving artists of one drawn rig (cables, platform, attachment points)."""

    def __init__(self, ax, rig, pose: np.ndarray, cable_color: str = _CABLE) -> None:
        self.rig = rig
        B = rig.attachment_points(pose)
        A = rig.anchors
        self.cables = [
            ax.plot(*np.column_stack((A[j], B[j])), color=cable_color, lw=0.8, gid="cable")[0]
            for j in range(rig.n_cables)
        ]
        self.body = Poly3DCollection(
            _hull_faces(B), facecolor=_BODY, edgecolor="#8a5a00", lw=0.3, alpha=0.55, gid="platform"
        )
        ax.add_collection3d(self.body)
        self.points = ax.plot(*B.T, "o", color="#8a5a00", ms=2, gid="attachment")[0]

    def update(self, pose: np.ndarray) -> list:
        B = self.rig.attachment_points(pose)
        A = self.rig.anchors
        for j, line in enumerate(self.cables):
            seg = np.column_stack((A[j], B[j]))
            line.set_data(seg[0], seg[1])
            line.set_3d_properties(seg[2])
        self.body.set_verts(_hull_faces(B))
        self.points.set_data(B[:, 0], B[:, 1])
        self.points.set_3d_properties(B[:, 2])
        return [*self.cables, self.body, self.points]


def draw_rig(
    ax,
    rig,
    pose: np.ndarray,
    path: np.ndarray | None = None,
    *,
    cable_color: str = _CABLE,
    anchor_marker: str = "s",
) -> _RigArtists:
    """Draw ``rig`` at ``pose`` (6,) on a 3-D axes: frame, anchors, cables, platform, path.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
    rig : plants.RigidRig
    pose : (6,) array, m and rad
    path : (K, 3) or (K, 6) array, optional
        Positions (m) of the centre of mass to draw as a line.
    cable_color, anchor_marker : str
        How the cables and anchors look (a figure with controllers' paths draws the cables
        grey, not in a controller's colour).
    """
    A = rig.anchors
    lo = np.minimum(A.min(axis=0), rig.frame_lower)
    hi = np.maximum(A.max(axis=0), rig.frame_upper)
    for e in _box_edges(rig.frame_lower, rig.frame_upper):
        ax.plot(*e.T, color="0.6", lw=0.5, ls="--", gid="frame")
    ax.plot(*A.T, anchor_marker, color="k", ms=3, gid="anchor")
    art = _RigArtists(ax, rig, pose, cable_color)
    if path is not None:
        P = np.asarray(path)[:, :3]
        ax.plot(*P.T, color=_PATH, lw=1.0, gid="path")
    _set_equal(ax, lo, hi)
    _axes_3d_text(ax)
    ax.view_init(elev=22, azim=-60)
    return art


def rig_figure(
    rig, pose: np.ndarray, path: np.ndarray | None = None, title: str | None = None
) -> Figure:
    """A figure of the rig at ``pose`` with an optional centre-of-mass ``path``."""
    with style():
        fig, ax = _figure_3d()
        draw_rig(ax, rig, pose, path)
        ax.set_title(title or f"{rig.name}: {rig.n_cables} cables")
        _fit_3d(fig, ax)
    return fig


def animate_rig(rig, t: np.ndarray, poses: np.ndarray, fps: float = 15.0, title: str | None = None):
    """An animation of the rig along ``poses`` (K, 6) sampled at ``t`` (K,) s.

    Frames are taken every ``1/fps`` s of the run (the run's own time, not the wall clock); the
    path so far is drawn behind the platform. Save it with :func:`save_animation`.

    Returns
    -------
    matplotlib.animation.FuncAnimation
        Its figure is ``anim._fig``.
    """
    t, poses = np.asarray(t, float), np.asarray(poses, float)
    frames = np.searchsorted(t, np.arange(t[0], t[-1] + 1e-12, 1.0 / fps))
    frames = np.unique(np.clip(frames, 0, len(t) - 1))
    with style():
        fig, ax = _figure_3d()
        art = draw_rig(ax, rig, poses[0])
        (trail,) = ax.plot([], [], [], color=_PATH, lw=1.0, gid="path")
        label = ax.set_title(f"{title or rig.name}  t = {t[0]:.2f} s")
        _fit_3d(fig, ax)

    def frame(k):
        out = art.update(poses[k])
        trail.set_data(poses[: k + 1, 0], poses[: k + 1, 1])
        trail.set_3d_properties(poses[: k + 1, 2])
        label.set_text(f"{title or rig.name}  t = {t[k]:.2f} s")
        return [*out, trail, label]

    return animation.FuncAnimation(fig, frame, frames=frames, interval=1000.0 / fps, blit=False)


def save_animation(anim, path: str | Path, fps: float = 15.0, dpi: int = 100) -> Path:
    """Write ``anim`` as a GIF (pillow) and return the path."""
    path = Path(path)
    anim.save(path, writer=animation.PillowWriter(fps=fps), dpi=dpi)
    return path


def pose_tracking_figure(
    t: np.ndarray,
    x: np.ndarray,
    x_ref: np.ndarray | None = None,
    dof_names: Sequence[str] = ("x", "y", "z", "phi", "theta", "psi"),
    units: Sequence[str] = _UNITS,
    label: str = "actual",
) -> Figure:
    """Six DOF against time: the pose and its target (left), the tracking error (right).

    Parameters
    ----------
    t : (K,) array, s
    x : (K, 6) array, m and rad
        The platform's pose (extra columns, e.g. rates, are ignored).
    x_ref : (K, 6) array, optional
        The target pose; without it only the left column is drawn.
    """
    t = np.asarray(t)
    x = np.asarray(x)[:, :6]
    sl = decimate(len(t))
    cols = 1 if x_ref is None else 2
    with style():
        fig = Figure(figsize=figsize("double", aspect=0.2, rows=6))
        axes = fig.subplots(6, cols, sharex=True, squeeze=False)
        for i in range(6):
            ax = axes[i, 0]
            ax.plot(t[sl], x[sl, i], color=_CABLE, label=label)
            if x_ref is not None:
                r = np.asarray(x_ref)[:, :6]
                ax.plot(t[sl], r[sl, i], **{**TARGET_STYLE, "gid": "target"}, label="target")
                axes[i, 1].plot(t[sl], x[sl, i] - r[sl, i], color=_CABLE)
                axes[i, 1].set_ylabel(f"{_error_label(dof_names[i])} ({units[i]})")
            ax.set_ylabel(f"{_label(dof_names[i])} ({units[i]})")
        for ax in axes[-1]:
            ax.set_xlabel("t (s)")
        axes[0, 0].legend(loc="upper right", ncol=2)
        if cols == 2:
            axes[0, 1].set_title("tracking error")
        for c in range(cols):
            fig.align_ylabels(axes[:, c])
        fig.tight_layout(h_pad=0.2, w_pad=1.5)
    return fig


def workspace_figure(rig, grid, title: str | None = None) -> Figure:
    """The feasible grid points of a :class:`plants.workspace.WorkspaceGrid` inside the rig."""
    with style():
        fig, ax = _figure_3d()
        lo = np.minimum(rig.anchors.min(axis=0), rig.frame_lower)
        hi = np.maximum(rig.anchors.max(axis=0), rig.frame_upper)
        for e in _box_edges(rig.frame_lower, rig.frame_upper):
            ax.plot(*e.T, color="0.6", lw=0.5, ls="--", gid="frame")
        ax.plot(*rig.anchors.T, "s", color="k", ms=3, gid="anchor")
        P = grid.points(True)
        ax.scatter(*P.T, s=5, color=_PATH, alpha=0.8, depthshade=True, gid="feasible",
                   label="feasible")  # fmt: skip
        Q = grid.points(False)
        ax.scatter(*Q.T, s=5, marker="x", lw=0.5, color="#D55E00", alpha=0.5, depthshade=False,
                   gid="infeasible", label="not feasible")  # fmt: skip
        ax.legend(loc="upper left", fontsize=6)
        _set_equal(ax, lo, hi)
        _axes_3d_text(ax)
        ax.view_init(elev=22, azim=-60)
        ang = (
            ""
            if grid.orientation is None
            else f", angles {np.round(grid.orientation, 3).tolist()} rad"
        )
        ax.set_title(
            title or f"{rig.name}: wrench-feasible {100 * grid.fraction:.0f}% of grid{ang}"
        )
        _fit_3d(fig, ax)
    return fig


def rig_of_record(record):
    """The :class:`plants.RigidRig` of a rigid-platform run, rebuilt from its record's
    ``meta["rig"]``."""
    from plants.rigid import RigidRig

    d = dict(record.meta["rig"])
    keep = ("name", "anchors", "attachments", "mass", "inertia", "gravity", "frame_lower")
    kw = {k: d[k] for k in (*keep, "frame_upper", "tension_min", "preload") if k in d}
    if "dof_names" in d:
        kw["dof_names"] = tuple(d["dof_names"])
    return RigidRig(**kw)


def record_rig_figure(record, title: str | None = None) -> Figure:
    """The 3-D rig drawing of a rigid-platform run (:class:`study.core.record.Record`): the rig
    rebuilt from the record's ``meta["rig"]`` at the run's last pose, with the centre of mass's
    path over the run (what :func:`reports.figures.plot_rig` draws for a rigid rig)."""
    x = np.asarray(record.x)
    return rig_figure(rig_of_record(record), x[-1], path=x[:, :3], title=title)


def draw_record_rigs(ax, records, palette, title: str = "") -> None:
    """One panel of :func:`reports.figures.plot_rigs` for a spatial rig, in 3-D: the frame,
    the anchors, the cables (grey) and the platform of the first run at its last pose, the
    target path (dashed) and every run's centre-of-mass path in its controller's colour.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
    records : mapping label -> Record
        Runs of one rigid rig.
    palette : reports.style.Palette
    title : str
    """
    first = next(iter(records.values()))
    x = np.asarray(first.x)
    rig = rig_of_record(first)
    art = draw_rig(ax, rig, x[-1], cable_color="#777777", anchor_marker="^")
    # The platform in greys: no controller's colour on what is not its data.
    art.body.set_facecolor("#BBBBBB")
    art.body.set_edgecolor("#777777")
    art.body.set_alpha(0.35)
    art.points.set_color("#555555")
    lo = np.minimum(rig.anchors.min(axis=0), rig.frame_lower)
    hi = np.maximum(rig.anchors.max(axis=0), rig.frame_upper)
    ax._min_span = {"x": float(hi[0] - lo[0]), "y": float(hi[1] - lo[1])}  # the rig's extent
    sl = decimate(len(x))
    xd = np.asarray(first.xd)[sl, :3]
    ax.plot(*xd.T, **{**TARGET_STYLE, "gid": "target"}, label="target")
    for label, rec in records.items():
        p = np.asarray(rec.x)[decimate(len(rec.x)), :3]
        ax.plot(*p.T, color=palette(label), lw=1.0, gid="path", label=label)
    ax.set_title(title, loc="left", pad=2)
