"""Figures over time of one or more runs: the trajectory, the tracking error, the two side by
side (:func:`plot_comparison`, the paper's Figs. 13-15) and the control input against its box.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from study.core.record import Record

from .figbase import (
    _STRIP,
    _STRIP_GAP,
    COINCIDE,
    Records,
    _as_mapping,
    _band_owner,
    _binds_anywhere,
    _draw_band,
    _end_time,
    _ensure_span,
    _finish_time_figure,
    _finite_any,
    _fit,
    _has_band,
    _Key,
    _limit_line,
    _new_figure,
    _Overlay,
    _overlay_tol,
    _proxy_line,
    _proxy_patch,
    _require_series,
    _shade_all,
    _tex,
    dof_names,
    dof_unit,
    limit_intervals,
)
from .style import (
    LIMIT_STYLE,
    TARGET_STYLE,
    Palette,
    decimate,
    style,
)


def plot_trajectory(
    records: Records,
    *,
    dofs: Sequence[int] | None = None,
    palette: Palette | None = None,
    fig: Figure | None = None,
    width: str = "double",
    title: str | None = None,
    envelope_of: str | None = None,
) -> Figure:
    """Trajectory against the target per DOF (Figs. 5, 7, 10, 13).

    Draws, per DOF axes: the target ``xd`` (dashed black), each record's position ``x`` in its
    controller's colour (dashed over an earlier one it lies on within :data:`COINCIDE`, as
    :func:`plot_error` draws it), ONE envelope band ``xd + env_lower .. xd + env_upper`` (of
    ``envelope_of``, default the first record that has one), and the intervals where that
    DOF's limit binds (``limit_active``): shaded lightly for one record, one coloured strip
    per record under the data for several.

    Parameters
    ----------
    records : Record, sequence or mapping label -> Record
        Runs on the same rig and reference; at most :data:`MAX_SERIES`.
    dofs : sequence of int, optional
        DOF indices to draw (default all).
    envelope_of : str, optional
        The label whose envelope band is drawn.

    Raises
    ------
    ValueError
        More than :data:`MAX_SERIES` records (split them with :func:`series_groups`).
    """
    recs = _as_mapping(records)
    _require_series(recs, "plot_trajectory")
    palette = palette or Palette()
    first = next(iter(recs.values()))
    names = dof_names(first)
    dofs = list(range(len(names))) if dofs is None else list(dofs)
    owner = _band_owner(recs, envelope_of)
    key = _Key()
    with style():
        fig, axes = _new_figure(fig, len(dofs), width=width)
        for row, d in enumerate(dofs):
            ax = axes[row, 0]
            _draw_paths(ax, recs, d, owner, palette, key)
            ax.set_ylabel(f"${_tex(names[d])}$ ({dof_unit(first, d)})")
            _ensure_span(ax, 0.02)
            _shade_all(ax, recs, d, palette, key)
            ax.set_xlim(0.0, _end_time(recs))
        _finish_time_figure(fig, axes, title, key)
    return fig


def plot_error(
    records: Records,
    *,
    marks: Mapping[str, float] | None = None,
    dofs: Sequence[int] | None = None,
    palette: Palette | None = None,
    fig: Figure | None = None,
    width: str = "double",
    title: str | None = None,
    envelope: bool = False,
    envelope_of: str | None = None,
    relative_to: str | None = None,
) -> Figure:
    """Tracking error ``x - xd`` against time per DOF, in mm, with each controller's return
    for good marked.

    Curves that coincide: a controller's curve that lies within :data:`COINCIDE` (0.1 mm, the
    resolution of ``max_err_<d>``, or 1 % of the panel's data span where that is more: what
    the eye cannot tell apart) of a curve drawn before it on the same panel, over its whole
    time range, is drawn dashed over it (a third dotted, a fourth dash-dotted), and its legend
    line so, so that four curves plotted are four curves seen.

    Parameters
    ----------
    marks : mapping label -> float or (n_dof,) array, s, optional
        Each controller's return for good, its ``settle_<d>`` (:func:`settle_instants`), one
        for every DOF or one per DOF: a dash-dotted vertical line in its colour, "back in band
        for good" in the legend; NaN (not back at the end) draws no line and the legend says
        "not back in band: <label>"; 0 (never out of the band) neither, "in band throughout".
        A label missing from ``marks`` gets nothing.
    envelope : bool
        Also draw one envelope band ``env_lower .. env_upper`` (mm) around zero error: of
        ``envelope_of``, default the first record that has one. The y axis holds the errors
        and the band where it is within 3x the largest |error| (beyond, the band is cut at the
        panel's edge and its legend entry says so), so a wide envelope at the start does not
        flatten the errors and a narrow one is never clipped.
    relative_to : str, optional
        Draw each controller's error minus this controller's (interpolated onto its time
        grid), mm: six curves 1-2 mm apart on an 88 mm error become readable. The reference
        itself is the zero line; no envelope is drawn.
    """
    recs = _as_mapping(records)
    _require_series(recs, "plot_error")
    palette = palette or Palette()
    marks = dict(marks or {})
    first = next(iter(recs.values()))
    names = dof_names(first)
    dofs = list(range(len(names))) if dofs is None else list(dofs)
    owner = _band_owner(recs, envelope_of) if envelope and relative_to is None else None
    if relative_to is not None and relative_to not in recs:
        raise ValueError(f"relative_to={relative_to!r} is not one of {list(recs)}")
    key = _Key()
    with style():
        fig, axes = _new_figure(fig, len(dofs), width=width, aspect=0.36)
        for row, d in enumerate(dofs):
            _draw_error(axes[row, 0], recs, d, names[d], marks, palette, key, owner, relative_to)
        _finish_time_figure(fig, axes, title, key)
    return fig


def _draw_error(
    ax: Axes,
    recs: dict[str, Record],
    d: int,
    name: str,
    marks: dict,
    palette: Palette,
    key: _Key,
    owner: str | None = None,
    relative_to: str | None = None,
) -> None:
    errs, edges = [], []
    ref = recs[relative_to] if relative_to is not None else None
    # Errors are drawn times 1e3: mm, or mrad for an angle.
    milli = "mrad" if dof_unit(next(iter(recs.values())), d) == "rad" else "mm"
    tex = _tex(name)
    # A difference panel shows small numbers: there only the resolution counts as "the same".
    spans = [1e3 * r.error[:, d] for r in recs.values()] if ref is None else []
    over = _Overlay(_overlay_tol(spans, 1e3 * COINCIDE))
    for label, rec in recs.items():
        c = palette(label)
        sl = decimate(rec.t.size)
        e = 1e3 * rec.error[sl, d]
        if ref is not None:
            e = e - 1e3 * np.interp(rec.t[sl], ref.t, ref.error[:, d])
        errs.append(e)
        key.controller(label, c)
        if label != relative_to:
            line = over.style(rec.t[sl], e)
            ax.plot(rec.t[sl], e, color=c, label=label, zorder=2, **line)
            if line:
                key.overlaid(label, c, line)
        if label in marks:
            _mark_return(ax, marks[label], d, name, label, c, key)
        if label == owner and _has_band(rec, d):
            edges.append((label, c, _draw_band(ax, rec, d, sl, c, relative=True, scale=1e3)))
    zero = ax.axhline(
        0.0,
        color=palette(relative_to) if ref is not None else "black",
        linewidth=1.0 if ref is not None else 0.5,
        zorder=1.5,
    )
    zero.set_gid("zero")
    if ref is not None:
        ax.set_ylabel(f"$e_{{{tex}}} - e_{{{tex}}}$({relative_to}) ({milli})")
    else:
        ax.set_ylabel(f"$e_{{{tex}}}$ ({milli})")
    # The y range holds the errors and the envelope band where it is finite and within 3x the
    # largest |error|: a band 300 mm wide at t = 0 would flatten a 10 mm error, so beyond 3x
    # it is cut at the panel's edge (the legend says so), and within it nothing is clipped.
    # 1 mm at least, so that a DOF tracked to micrometres reads as flat, not as noise.
    big = max((float(np.nanmax(np.abs(x))) for x in errs if np.isfinite(x).any()), default=0.0)
    room = max(3.0 * big, 0.5)
    held = list(errs)
    for label, c, lohi in edges:
        band = np.concatenate([np.ravel(b) for b in lohi])
        band = band[np.isfinite(band)]
        held.append(np.clip(band, -room, room))
        key.band(label, c, cut=bool(np.any(np.abs(band) > room)))
    _fit(ax, held, min_span=1.0)
    _shade_all(ax, recs, d, palette, key)
    ax.set_xlim(0.0, _end_time(recs))


def _mark_return(ax: Axes, mark, d: int, name: str, label: str, color, key: _Key) -> None:
    """``label``'s return for good on DOF ``d`` (its settle instant; a number for every DOF or
    one per DOF): a dash-dotted vertical line in its colour where it is after the start; NaN
    (not back at the end) and 0 (in the band throughout) are named in the legend instead."""
    if np.ndim(mark) > 0:
        if d >= np.size(mark):
            return
        mark = np.asarray(mark, float)[d]
    tr = float(mark) if mark is not None else np.nan
    key.returned(label, name, tr)
    if np.isfinite(tr) and tr > 0.0:
        line = ax.axvline(tr, color=color, linestyle="-.", linewidth=0.8, zorder=2.2)
        line.set_gid("recovery")


def plot_comparison(
    records: Records,
    *,
    marks: Mapping[str, float] | None = None,
    palette: Palette | None = None,
    fig: Figure | None = None,
    title: str | None = None,
    envelope_of: str | None = None,
) -> Figure:
    """Controllers on the same axes, one rig (Fig. 13): left column the trajectories against
    the target (with ONE envelope band, of ``envelope_of`` or the first record that has one),
    right column the tracking errors with each controller's return for good (``marks``, as
    :func:`plot_error`'s) marked; one row per DOF. Curves that coincide are drawn as
    :func:`plot_error` draws them.
    Double-column width; at most :data:`MAX_SERIES` records (see :func:`series_groups`)."""
    recs = _as_mapping(records)
    _require_series(recs, "plot_comparison")
    palette = palette or Palette()
    first = next(iter(recs.values()))
    names = dof_names(first)
    owner = _band_owner(recs, envelope_of)
    key = _Key()
    with style():
        fig, axes = _new_figure(fig, len(names), 2, aspect=0.42)
        for d in range(len(names)):
            ax = axes[d, 0]
            _draw_paths(ax, recs, d, owner, palette, key)
            _fit_to_paths(ax, [first.xd[:, d]] + [r.x[:, d] for r in recs.values()])
            ax.set_ylabel(f"${_tex(names[d])}$ ({dof_unit(first, d)})")
            ax.set_xlim(0.0, _end_time(recs))
            _draw_error(axes[d, 1], recs, d, names[d], dict(marks or {}), palette, key)
        _finish_time_figure(fig, axes, title, key)
    return fig


def _draw_paths(
    ax: Axes, recs: dict[str, Record], d: int, owner: str | None, palette: Palette, key: _Key
) -> None:
    """DOF ``d`` of every record against the target (the first record's), with the envelope
    band of ``owner`` only (one band per panel)."""
    first = next(iter(recs.values()))
    sl = decimate(first.t.size)
    (tl,) = ax.plot(first.t[sl], first.xd[sl, d], label="target", **TARGET_STYLE, zorder=3)
    tl.set_gid("target")
    key.target()
    over = _Overlay(_overlay_tol([r.x[:, d] for r in recs.values()], COINCIDE))
    for label, rec in recs.items():
        c = palette(label)
        sl = decimate(rec.t.size)
        if label == owner and _has_band(rec, d):
            _draw_band(ax, rec, d, sl, c)
            key.band(label, c)
        line = over.style(rec.t[sl], rec.x[sl, d])
        ax.plot(rec.t[sl], rec.x[sl, d], color=c, label=label, zorder=2, **line)
        key.controller(label, c)
        if line:
            key.overlaid(label, c, line)


def _fit_to_paths(ax: Axes, paths: list[np.ndarray]) -> None:
    # A wide envelope (0.3 m at t = 0) would squash the trajectories being compared: frame
    # the paths; the band is drawn in full in the per-controller trajectory figures.
    _fit(ax, paths, pad=0.25, min_span=0.02)


#: A commanded force beyond the delivered range by more than this share of that range is not
#: fitted into the axes (it would flatten the delivered force): it gets a clip marker instead.
COMMAND_ROOM = 0.6


def plot_control_input(
    records: Records,
    *,
    palette: Palette | None = None,
    fig: Figure | None = None,
    width: str = "double",
    title: str | None = None,
) -> Figure:
    """Generalised force per DOF: delivered (solid) and commanded (thin, where it differs),
    with the box limits drawn where finite and the binding intervals shaded.

    Where a record's delivered force is outside its box (:func:`study.runs.excess.excess`
    beyond :data:`~study.runs.excess.EXCESS_TOL`, the definition of the summary's
    ``box_excess_time_<d>``), that interval is hatched over the panel's height in the
    controller's colour (``gid="limit-excess"``, under the lines), with a legend entry; the
    report's caption gives each run's time and largest excess from its summary row.

    The y range holds the delivered force and the bounds; a command that leaves the box by a
    little is fitted in too. One that asks far more (a PID wound up to 40 N against a 29.42 N
    bound) is drawn to the axes' edge, where a marker in its colour points at its peak and
    the panel's right title gives the value ("commanded up to 40.3 N (PID)"), so a reader sees
    how far over the box each controller asks without losing the delivered force.
    """
    recs = _as_mapping(records)
    _require_series(recs, "plot_control_input")
    palette = palette or Palette()
    names = dof_names(next(iter(recs.values())))
    key = _Key()
    with style():
        fig, axes = _new_figure(fig, len(names), width=width, aspect=0.36)
        for d, name in enumerate(names):
            ax = axes[d, 0]
            drawn: list[np.ndarray] = []
            held, cmds = [], {}
            for label, rec in recs.items():
                c = palette(label)
                sl = decimate(rec.t.size)
                t = rec.t[sl]
                ax.plot(t, rec.w_applied[sl, d], color=c, label=f"{label} delivered", zorder=2)
                key.controller(label, c)
                held.append(rec.w_applied[sl, d])
                if rec.limit_active[:, d].any():
                    (cl,) = ax.plot(
                        t,
                        rec.w_cmd[sl, d],
                        color=c,
                        linewidth=0.6,
                        alpha=0.8,
                        zorder=2.1,
                        label=f"{label} commanded",
                    )
                    cl.set_gid("commanded")
                    cmds[label] = rec
                    key.style("commanded (thin)", _proxy_line(color="#555555", linewidth=0.6))
                for b in (rec.box_lower[sl, d], rec.box_upper[sl, d]):
                    if not any(np.array_equal(b, o) for o in drawn):
                        _limit_line(ax, t, b, "box limit")
                        drawn.append(b)
                        if _finite_any(b):
                            held.append(b)
                            key.style("box limit", _proxy_line(**LIMIT_STYLE))
            # A rigid platform's wrench: force (N) on x, y, z, moment about the CoM (N m) on
            # the world axes (its rows 3..5 are moments, not forces along the Euler angles).
            moment = dof_unit(next(iter(recs.values())), d) == "rad"
            ax.set_ylabel(f"$M_{{{'xyz'[d - 3]}}}$ (N m)" if moment else f"$w_{{{name}}}$ (N)")
            _fit_command(ax, held, cmds, d, palette)
            _shade_all(ax, recs, d, palette, key)
            for label, rec in recs.items():
                if _mark_excess(ax, rec, d, palette(label)):
                    key.style(EXCESS_KEY, _proxy_patch(**_EXCESS_STYLE, edgecolor="#555555"))
            if len(recs) > 1 and _binds_anywhere(recs, d):
                for mk in ax.get_lines():
                    if getattr(mk, "_clip_side", "") == "down":
                        mk.set_ydata([len(recs) * _STRIP + _STRIP_GAP + 0.03])
            ax.set_xlim(0.0, _end_time(recs))
        _finish_time_figure(fig, axes, title, key)
    return fig


#: The legend's words for the intervals where the delivered force left the box.
EXCESS_KEY = "delivered outside the box (hatched)"
_EXCESS_STYLE = {"facecolor": "none", "hatch": "////", "linewidth": 0.0, "alpha": 0.3}


def excess_intervals(rec: Record, d: int) -> list[tuple[float, float]]:
    """``(start, width)``, s, of the intervals where DOF ``d``'s delivered force is outside
    its box: :func:`study.runs.excess.excess` beyond ``EXCESS_TOL``, as the summary's
    ``box_excess_time_<d>`` counts it (no gap closed: each plant step outside is drawn)."""
    from study.runs import excess as X

    lo, hi = rec.arrays.get("box_lower"), rec.arrays.get("box_upper")
    if lo is None or hi is None or rec.t.size == 0:
        return []
    over = X.excess(rec.w_applied[:, d : d + 1], lo[:, d : d + 1], hi[:, d : d + 1])[:, 0]
    return limit_intervals(rec.t, over > X.EXCESS_TOL, min_gap=0.0)


def _mark_excess(ax: Axes, rec: Record, d: int, color: str) -> bool:
    """Hatch, full height and light, where the delivered force of DOF ``d`` left the box."""
    ivals = excess_intervals(rec, d)
    if not ivals:
        return False
    coll = ax.broken_barh(
        ivals,
        (0.0, 1.0),
        transform=ax.get_xaxis_transform(),
        edgecolor=color,
        zorder=0.25,
        **_EXCESS_STYLE,
    )
    coll.set_gid("limit-excess")
    return True


def _fit_command(ax: Axes, held, cmds: Mapping[str, Record], d: int, palette: Palette) -> None:
    vals = np.concatenate([np.ravel(h)[np.isfinite(np.ravel(h))] for h in held] or [[0.0]])
    lo, hi = float(vals.min()), float(vals.max())
    span = max(hi - lo, 0.2)
    c_lo = min((float(np.nanmin(r.w_cmd[:, d])) for r in cmds.values()), default=lo)
    c_hi = max((float(np.nanmax(r.w_cmd[:, d])) for r in cmds.values()), default=hi)
    room = COMMAND_ROOM * span
    lo2 = c_lo if lo - room <= c_lo < lo else lo
    hi2 = c_hi if hi < c_hi <= hi + room else hi
    s2 = max(hi2 - lo2, 0.2)
    ax.set_ylim(lo2 - 0.08 * s2, hi2 + 0.08 * s2)
    _ensure_span(ax, 0.2)
    bottom, top = ax.get_ylim()
    # The commanded line stops at the edge (it must not run into the limit strips below the
    # data); a marker just inside the edge points at each controller's off-scale peak.
    for line in ax.get_lines():
        if line.get_gid() == "commanded":
            y = np.asarray(line.get_ydata(), float)
            line.set_ydata(np.where((y < bottom) | (y > top), np.nan, y))
    over, under = [], []
    for label, rec in cmds.items():
        w = rec.w_cmd[:, d]
        for side, k in (("up", int(np.nanargmax(w))), ("down", int(np.nanargmin(w)))):
            v = float(w[k])
            if (side == "up" and v > top) or (side == "down" and v < bottom):
                (mk,) = ax.plot(
                    [rec.t[k]],
                    [0.95 if side == "up" else 0.05],
                    transform=ax.get_xaxis_transform(),
                    marker="^" if side == "up" else "v",
                    color=palette(label),
                    markersize=4.5,
                    linestyle="none",
                    zorder=4,
                )
                mk.set_gid("clip-marker")
                mk._clip_side = side
                (over if side == "up" else under).append((v, label))
    parts = []
    who = (lambda lab: f" ({lab})") if len(cmds) > 1 else (lambda lab: "")
    if over:
        v, lab = max(over)
        parts.append(f"max {v:.4g} N{who(lab)}")
    if under:
        v, lab = min(under)
        parts.append(f"min {v:.4g} N{who(lab)}")
    if parts:
        # The values of the markers at the edge, as the panel's right title (outside the data).
        ax.set_title("commanded " + ", ".join(parts), loc="right", pad=2).set_gid("clip-value")
