"""The figure rules of the report, checked on a drawn figure's geometry (no image snapshots).

``check_figure(fig)`` draws the figure (``fig.canvas.draw()`` on an Agg canvas) and returns a
list of problems, one readable sentence each; an empty list means the figure passes. The rules
are those a reviewer applies to a paper figure:

======================  ======================================================================
rule                    what is measured
======================  ======================================================================
``width``               figure width is an IEEE column: 3.5 in (single) or 7.16 in (double)
``series``              at most :data:`MAX_SERIES` data series (distinct colours) per axes
``bands``               at most one envelope band (``gid="envelope"``) per axes
``shading``             limit shading (``gid="limit-active"``, and the hatching of a
                        delivered force outside its box, ``gid="limit-excess"``) under every
                        line; full-height shading light (alpha <= 0.3); a strip never under a
                        data point
``commanded``           a commanded force (``gid="commanded"``) outside the axes has a clip
                        marker with its value (``gid="clip-value"``) on that axes
``panels``              several axes: each carries a panel label (a), (b), ... in order
``limits``              the data fill >= 25 % of each axis' span (else the span is the
                        figure's declared minimum span, ``ax._min_span``); tick labels short
``overlap``             no two texts (tick labels, labels, titles, legend entries) overlap
``inside``              every text inside the figure (no truncated titles)
``legend``              no legend or title covers a data point; a legend <= 20 % of the area
``empty``               no visible axes without data
``offset``              no offset / scientific-multiplier text on any axis
``labels``              every axes has a y label; no text is a config key path
``palette``             every series colour from the colour-blind-safe palette
======================  ======================================================================

A 3-D axes (mplot3d) is read in 3-D: ``limits`` compares the data along each of x, y and z
(lines' ``get_data_3d``, scatter offsets, polygon faces) with that axis' 3-D limits (its
artists' 2-D data are projections, which those limits do not measure), and the z axis' tick
labels and label are texts like the others (``overlap``, ``inside``, ``offset``). The rules
on drawn positions (``legend`` covering data) read the projected points, as drawn.

Other helpers' figures (the at-a-glance chart, the headroom map) are checked the same way:
``assert not check_figure(fig)``. ``skip`` turns a rule off where it does not apply (say so at
the call site).
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Iterable

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_hex
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.text import Text

__all__ = ["check_figure", "MAX_SERIES", "ALLOWED_COLORS", "RULES"]

MAX_SERIES = 6
#: Largest share of the figure's area a legend may take.
MAX_LEGEND_SHARE = 0.2
WIDTHS = (3.5, 7.16)
RULES = (
    "width",
    "series",
    "bands",
    "shading",
    "commanded",
    "panels",
    "limits",
    "overlap",
    "inside",
    "legend",
    "empty",
    "offset",
    "labels",
    "palette",
)
#: Okabe-Ito and Paul Tol's bright / muted / vibrant sets, plus black and greys.
ALLOWED_COLORS = {
    c.lower()
    for c in (
        "#000000 #E69F00 #56B4E9 #009E73 #F0E442 #0072B2 #D55E00 #CC79A7 "
        "#4477AA #EE6677 #228833 #CCBB44 #66CCEE #AA3377 #BBBBBB "
        "#332288 #88CCEE #44AA99 #117733 #999933 #DDCC77 #CC6677 #882255 #AA4499 #DDDDDD "
        "#0077BB #33BBEE #009988 #EE7733 #CC3311 #EE3377 #661100 #6699CC #888888"
    ).split()
}
# Lines that are not data series: guides drawn by the figure functions.
_GUIDES = {"target", "limit", "recovery", "reference", "cable", "guide", "clip-marker", "zero"}
# The drawing of a rig in 3-D (reports/spatial.py): its frame, anchors and platform's
# attachment points are the rig, not data series.
_GUIDES |= {"frame", "anchor", "attachment"}
# Shadings over time (where a limit binds; where the delivered force left its box): not data.
_SHADES = ("limit-active", "limit-excess")
_KEY_PATH = re.compile(r"\b[a-z][a-z0-9_]*\.[a-z][a-z0-9_]*\.[a-z0-9_\[\]]+")
_PANEL = re.compile(r"^\(([a-z])\)")


def _visible_axes(fig: Figure) -> list[Axes]:
    # Colorbars and inset axes are parts of a panel, not panels.
    out = []
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        if getattr(ax, "_colorbar", None) is not None or ax.get_label() == "<colorbar>":
            continue
        if ax.get_gid() == "inset" or getattr(ax, "_axes_locator", None) is not None:
            continue
        out.append(ax)
    return out


def _figures(fig) -> list:
    """The figure and its subfigures, recursively (each may have a suptitle and legends)."""
    out = [fig]
    for sub in getattr(fig, "subfigs", []):
        out += _figures(sub)
    return out


def _texts(fig: Figure) -> list[tuple[str, Text]]:
    """Every visible, non-empty text of the figure with a name saying what it is."""
    out: list[tuple[str, Text]] = []
    for sub in _figures(fig):
        if sub._suptitle is not None:
            out.append(("suptitle", sub._suptitle))
        for leg in sub.legends:
            out += [("legend", t) for t in leg.get_texts()]
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        for name, axis in zip(("x tick", "y tick", "z tick"), _axes_of(ax), strict=False):
            lo, hi = sorted(axis.get_view_interval())
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                if not (lo - 1e-9 * abs(hi - lo) <= tick.get_loc() <= hi + 1e-9 * abs(hi - lo)):
                    continue
                for lab in (tick.label1, tick.label2):
                    out.append((name, lab))
            out.append((f"{name[0]} label", axis.label))
            out.append((f"{name[0]} offset", axis.get_offset_text()))
        out += [("title", t) for t in (ax.title, ax._left_title, ax._right_title)]
        out += [("text", t) for t in ax.texts]
        leg = ax.get_legend()
        if leg is not None:
            out += [("legend", t) for t in leg.get_texts()]
    return [(n, t) for n, t in out if t.get_visible() and t.get_text().strip()]


#: Smallest gap between two texts side by side, in: "-0.4" and "0.0" 0.025 in apart read as
#: "-0.40.0" (a space at 7 pt is ~0.03 in).
MIN_GAP = 0.035


def _overlap(a, b, gap: float) -> bool:
    """Two text boxes that overlap, or sit on one line closer than ``gap`` (px)."""
    x_overlap = min(a.x1, b.x1) - max(a.x0, b.x0)
    y_overlap = min(a.y1, b.y1) - max(a.y0, b.y0)
    return x_overlap > -gap and y_overlap > 0.5


def _data_lines(ax: Axes) -> list[Line2D]:
    return [ln for ln in ax.get_lines() if ln.get_visible() and ln.get_gid() not in _GUIDES]


def _series_color(ln: Line2D) -> str | None:
    try:
        return to_hex(ln.get_color()).lower()
    except ValueError:
        return None


def _points(ax: Axes, lines: Iterable[Line2D], max_points: int = 400) -> np.ndarray:
    """Display coordinates of the lines' finite vertices inside the axes view, (P, 2)."""
    pts = []
    for ln in lines:
        xy = np.asarray(ln.get_xydata(), float)
        if xy.size == 0:
            continue
        xy = xy[np.isfinite(xy).all(axis=1)]
        step = max(1, len(xy) // max_points)
        xy = xy[::step]
        if xy.size == 0:
            continue
        disp = ln.get_transform().transform(xy)
        bb = ax.bbox
        inside = (
            (disp[:, 0] >= bb.x0)
            & (disp[:, 0] <= bb.x1)
            & (disp[:, 1] >= bb.y0)
            & (disp[:, 1] <= bb.y1)
        )
        pts.append(disp[inside])
    return np.vstack(pts) if pts else np.empty((0, 2))


def _is_3d(ax: Axes) -> bool:
    """Whether ``ax`` is an mplot3d axes (its artists' 2-D data are projections)."""
    return getattr(ax, "name", "") == "3d"


def _axes_of(ax: Axes) -> tuple:
    """The axes' axis objects: x, y (and z on a 3-D axes)."""
    return (ax.xaxis, ax.yaxis, ax.zaxis) if _is_3d(ax) else (ax.xaxis, ax.yaxis)


def _limits(ax: Axes, which: int) -> list[float]:
    """The view limits of axis ``which`` (0 x, 1 y, 2 z), ascending."""
    get = (ax.get_xlim, ax.get_ylim, getattr(ax, "get_zlim", None))[which]
    return sorted(get())


def _data_extent_3d(ax: Axes, which: int) -> tuple[float, float] | None:
    """Range of a 3-D axes' data along x (0), y (1) or z (2) in data units: lines'
    ``get_data_3d``, scatter offsets, polygon faces (their 2-D data are projections, which
    the 3-D limits do not measure)."""
    vals: list[np.ndarray] = []
    for ln in ax.get_lines():
        if ln.get_visible() and ln.get_gid() not in ("recovery", "clip-marker"):
            if hasattr(ln, "get_data_3d"):
                vals.append(np.asarray(ln.get_data_3d()[which], float))
    for coll in ax.collections:
        if not coll.get_visible():
            continue
        if getattr(coll, "_offsets3d", None) is not None:
            vals.append(np.asarray(coll._offsets3d[which], float))
        elif getattr(coll, "_faces", None) is not None:
            vals.append(np.asarray(coll._faces, float)[..., which])
    v = np.concatenate([np.ravel(a) for a in vals]) if vals else np.empty(0)
    v = v[np.isfinite(v)]
    lo, hi = _limits(ax, which)
    v = v[(v >= lo - 1e-12 * abs(hi)) & (v <= hi + 1e-12 * abs(hi))]
    return (float(v.min()), float(v.max())) if v.size else None


def _data_extent(ax: Axes, which: int) -> tuple[float, float] | None:
    """Range of the data along x (0) or y (1) in data units, from lines, collections, patches
    (or z (2): a 3-D axes' data are read in 3-D, :func:`_data_extent_3d`)."""
    if _is_3d(ax):
        return _data_extent_3d(ax, which)
    vals: list[np.ndarray] = []
    for ln in ax.get_lines():
        if not ln.get_visible() or ln.get_gid() in ("recovery", "clip-marker"):
            continue
        if ln.get_transform() != ax.transData:
            continue  # axvline/axhline: blended transforms, not data extent
        xy = np.asarray(ln.get_xydata(), float)
        if xy.size:
            vals.append(xy[:, which])
    for coll in ax.collections:
        if coll.get_gid() in _SHADES or not coll.get_visible():
            continue
        if coll.get_transform() == ax.transData:
            for p in coll.get_paths():
                vals.append(p.vertices[:, which])
        elif coll.get_offset_transform() == ax.transData:
            off = np.asarray(coll.get_offsets(), float)
            if off.size:
                vals.append(off[:, which])
    for patch in ax.patches:
        if patch.get_transform() is not None and patch.get_visible():
            try:
                bb = patch.get_extents().transformed(ax.transData.inverted())
            except Exception:  # a patch in axes coordinates
                continue
            vals.append(np.array([bb.x0, bb.x1] if which == 0 else [bb.y0, bb.y1]))
    if not vals:
        return None
    v = np.concatenate([np.ravel(a) for a in vals])
    v = v[np.isfinite(v)]
    lim = sorted(ax.get_xlim() if which == 0 else ax.get_ylim())
    v = v[(v >= lim[0] - 1e-12 * abs(lim[1])) & (v <= lim[1] + 1e-12 * abs(lim[1]))]
    return (float(v.min()), float(v.max())) if v.size else None


def _has_data(ax: Axes) -> bool:
    for ln in ax.get_lines():
        xy = np.asarray(ln.get_xydata(), float)
        if ln.get_visible() and xy.size and np.isfinite(xy).all(axis=1).any():
            return True
    for coll in ax.collections:
        if coll.get_visible() and (len(coll.get_paths()) or len(coll.get_offsets())):
            if coll.get_gid() not in _SHADES:
                return True
    return bool(ax.images) or any(
        p.get_visible() and p.get_gid() not in (None, "frame") for p in ax.patches
    )


def check_figure(fig: Figure, *, skip: Iterable[str] = ()) -> list[str]:
    """Draw ``fig`` and return the figure rules it breaks, one sentence each.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    skip : iterable of str
        Rule names (:data:`RULES`) not to check.

    Returns
    -------
    list of str
        Empty when the figure passes every rule checked.
    """
    skip = set(skip)
    unknown = skip - set(RULES)
    if unknown:
        raise ValueError(f"unknown rules {sorted(unknown)}; known: {', '.join(RULES)}")
    if fig.canvas is None or not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    problems: list[str] = []
    axes = _visible_axes(fig)

    def name(ax: Axes) -> str:
        i = fig.axes.index(ax)
        title = (ax._left_title.get_text() or ax.get_title() or ax.get_ylabel())[:30]
        return f"axes {i} ({title!r})"

    if "width" not in skip:
        w = float(fig.get_size_inches()[0])
        if not any(abs(w - x) < 0.01 for x in WIDTHS):
            problems.append(f"figure width {w:.2f} in is not an IEEE column (3.5 or 7.16 in)")

    texts = _texts(fig)
    boxes = [(n, t, t.get_window_extent(renderer)) for n, t in texts]
    fig_bb = fig.bbox

    if "offset" not in skip:
        for n, t, _ in boxes:
            if n.endswith("offset"):
                problems.append(f"offset notation {t.get_text()!r} on an {n[0]} axis")

    if "inside" not in skip:
        for n, t, bb in boxes:
            if (
                bb.x0 < fig_bb.x0 - 1
                or bb.x1 > fig_bb.x1 + 1
                or bb.y0 < -1
                or bb.y1 > fig_bb.y1 + 1
            ):
                problems.append(f"{n} {t.get_text()!r} is cut off by the figure's edge")

    if "overlap" not in skip:
        for (n1, t1, b1), (n2, t2, b2) in itertools.combinations(boxes, 2):
            if n1 == n2 == "legend" and t1.axes is t2.axes:
                # Entries of one legend are laid out by the legend itself.
                continue
            if _overlap(b1, b2, MIN_GAP * fig.dpi):
                problems.append(f"{n1} {t1.get_text()!r} overlaps {n2} {t2.get_text()!r}")

    if "labels" not in skip:
        for n, t, _ in boxes:
            if _KEY_PATH.search(t.get_text()):
                problems.append(f"{n} {t.get_text()!r} is a config key path, not a human label")
        for ax in axes:
            if not ax.get_ylabel().strip() and not ax.get_yaxis().get_label().get_text():
                # A panel sharing its y axis (sharey, tick labels hidden) with a labelled one
                # is read along that one's label.
                sib = [o for o in ax.get_shared_y_axes().get_siblings(ax) if o is not ax]
                hidden = not any(t.get_visible() and t.get_text() for t in ax.get_yticklabels())
                if hidden and any(o.get_ylabel().strip() for o in sib):
                    continue
                problems.append(f"{name(ax)} has no y label")

    if "legend" not in skip:
        legends = [leg for sub in _figures(fig) for leg in sub.legends]
        legends += [ax.get_legend() for ax in fig.axes if ax.get_legend()]
        for leg in legends:
            bb = leg.get_window_extent(renderer)
            share = (bb.width * bb.height) / (fig_bb.width * fig_bb.height)
            if share > MAX_LEGEND_SHARE:
                problems.append(
                    f"legend of {len(leg.get_texts())} entries takes {share:.0%} of the figure"
                )
        covers = [("legend", leg.get_window_extent(renderer)) for leg in legends]
        covers += [(n, bb) for n, t, bb in boxes if n in ("title", "suptitle")]
        for ax in axes:
            pts = _points(ax, ax.get_lines())
            if pts.size == 0:
                continue
            for what, bb in covers:
                hit = (
                    (pts[:, 0] > bb.x0)
                    & (pts[:, 0] < bb.x1)
                    & (pts[:, 1] > bb.y0)
                    & (pts[:, 1] < bb.y1)
                )
                if hit.any():
                    problems.append(f"a {what} covers data of {name(ax)}")

    if "empty" not in skip:
        for ax in axes:
            if not _has_data(ax):
                problems.append(f"{name(ax)} is an empty panel")

    if "panels" not in skip and len(axes) > 1:
        letters = []
        for ax in axes:
            found = [
                m.group(1)
                for t in (ax._left_title, ax.title, *ax.texts)
                if (m := _PANEL.match(t.get_text().strip()))
            ]
            letters.append(found[0] if found else None)
        expected = [chr(ord("a") + i) for i in range(len(axes))]
        if letters != expected:
            problems.append(f"panel labels {letters}, expected {expected}")

    for ax in axes:
        lines = _data_lines(ax)
        if "series" not in skip:
            colors = {c for ln in lines if (c := _series_color(ln)) and len(ln.get_xdata()) >= 2}
            if len(colors) > MAX_SERIES:
                problems.append(f"{name(ax)} has {len(colors)} series (at most {MAX_SERIES})")
        if "palette" not in skip:
            for ln in lines:
                c = _series_color(ln)
                if c is not None and c not in ALLOWED_COLORS:
                    problems.append(
                        f"{name(ax)}: series {ln.get_label()!r} colour {c} not in the palette"
                    )
        if "bands" not in skip:
            bands = [c for c in ax.collections if c.get_gid() == "envelope"]
            if len(bands) > 1:
                problems.append(f"{name(ax)} stacks {len(bands)} envelope bands (at most 1)")
        if "shading" not in skip:
            problems += _check_shading(ax, name(ax))
        if "commanded" not in skip:
            problems += _check_commanded(ax, name(ax))
        if "limits" not in skip:
            problems += _check_limits(ax, name(ax))
    return problems


def _check_shading(ax: Axes, where: str) -> list[str]:
    out = []
    shades = [c for c in ax.collections if c.get_gid() in _SHADES]
    if not shades:
        return out
    lines = [ln for ln in ax.get_lines() if ln.get_visible()]
    zmin = min((ln.get_zorder() for ln in lines), default=np.inf)
    for s in shades:
        if s.get_zorder() >= zmin:
            out.append(f"{where}: limit shading drawn over a line (zorder {s.get_zorder()})")
        ys = np.concatenate([p.vertices[:, 1] for p in s.get_paths()]) if s.get_paths() else []
        if len(ys) == 0:
            continue
        y0, y1 = float(np.min(ys)), float(np.max(ys))
        full = y1 - y0 > 0.5
        alpha = s.get_alpha() if s.get_alpha() is not None else 1.0
        if full and alpha > 0.3:
            out.append(f"{where}: full-height limit shading too dark (alpha {alpha:.2f} > 0.3)")
        if not full:
            # A strip along the axes: no data point may sit in its height.
            to_axes = ax.transAxes.inverted()
            for ln in _data_lines(ax) + [ln for ln in lines if ln.get_gid() in ("target", "limit")]:
                xy = np.asarray(ln.get_xydata(), float)
                xy = xy[np.isfinite(xy).all(axis=1)]
                if xy.size == 0 or ln.get_transform() != ax.transData:
                    continue
                ya = to_axes.transform(ax.transData.transform(xy))[:, 1]
                if ((ya >= y0 - 1e-9) & (ya <= y1)).any():
                    out.append(f"{where}: limit strip hides part of {ln.get_label()!r}")
                    break
    for ln in lines:
        if ln.get_gid() == "limit" and (ln.get_alpha() or 1.0) < 0.8:
            out.append(f"{where}: bound line faded (alpha {ln.get_alpha()})")
    return out


def _check_commanded(ax: Axes, where: str) -> list[str]:
    lo, hi = sorted(ax.get_ylim())
    values = [t.get_text() for t in (*ax.texts, ax._right_title) if t.get_gid() == "clip-value"]
    out = []
    for ln in ax.get_lines():
        if ln.get_gid() != "commanded":
            continue
        y = np.asarray(ln.get_ydata(), float)
        y = y[np.isfinite(y)]
        if y.size and (y.max() > hi or y.min() < lo) and not values:
            out.append(
                f"{where}: commanded {ln.get_label()!r} leaves the axes "
                f"({y.min():.4g}..{y.max():.4g}) with no clip marker giving its value"
            )
    return out


def _is_number(text: str) -> bool:
    try:
        float(text.strip("$"))
    except ValueError:
        return False
    return True


def _check_limits(ax: Axes, where: str) -> list[str]:
    out = []
    for which, axis in enumerate(_axes_of(ax)):
        if axis.get_scale() != "linear":
            continue
        lim = _limits(ax, which)
        span = lim[1] - lim[0]
        ext = _data_extent(ax, which)
        if ext is None or span <= 0:
            continue
        fill = (ext[1] - ext[0]) / span
        min_span = getattr(ax, "_min_span", {}).get("xyz"[which])
        if fill < 0.25 and not (min_span and span <= 1.6 * min_span):
            out.append(
                f"{where}: the data fill {fill:.0%} of the {'xyz'[which]} range "
                f"{lim[0]:.4g}..{lim[1]:.4g}"
            )
        if min_span and span < 0.99 * min_span:
            out.append(f"{where}: {'xyz'[which]} span {span:.3g} below its minimum {min_span:.3g}")
        for lab in axis.get_ticklabels():
            text = lab.get_text().replace("\u2212", "-")
            if lab.get_visible() and _is_number(text) and len(text.strip("$")) > 7:
                out.append(f"{where}: tick label {text!r} too long (a too narrow span?)")
                break
    return out
