"""Paper figures from run records: each function takes data (and ``ax=None`` or ``fig=None``),
draws, and returns the figure. Nothing here writes a file (that is :mod:`reports.report`).

``records`` arguments accept one :class:`~study.core.record.Record`, a sequence of them, or a
mapping ``label -> Record``; a record's label is its controller label (see :func:`record_label`).
Artists that tests and readers look for carry a ``gid``: ``"target"``, ``"envelope"`` (band),
``"limit-active"`` (shaded intervals), ``"limit"`` (tension, box or torque limit lines),
``"recovery"`` (recovery-time marks), ``"commanded"`` (commanded force), ``"clip-marker"`` and
``"clip-value"`` (an off-scale command's marker and value), ``"zero"``, ``"reference"`` (a
controller not in a sweep), ``"path"``, ``"anchor"``, ``"cable"``, ``"frame"``.

Every figure keeps the figure rules of ``docs/architecture.md`` (checked by
``tests/figrules.py``): at most :data:`MAX_SERIES` controllers per axes (more are refused with
a ``ValueError``: draw them in :func:`series_groups`), one envelope band per axes, limit
shading under the data, panel labels (a), (b), ..., axis ranges from the data with minimum
spans, no offset text, one legend outside the axes, human labels, IEEE widths.

Long runs are sampled down (:func:`reports.style.decimate`) so a figure draws in well under a
second and its vector file stays small.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, NullFormatter

from study.core.bands import BAND, BAND_ANGLE, dof_bands
from study.core.record import Record

from .labels import human_label, metric_label
from .style import (
    BAND_ALPHA,
    DOUBLE,
    LIMIT_STYLE,
    MAX_SERIES,
    SHADE_ALPHA,
    SHADE_COLOR,
    TARGET_STYLE,
    Palette,
    decimate,
    figsize,
    style,
)

__all__ = [
    "MAX_SERIES",
    "series_groups",
    "record_label",
    "dof_names",
    "limit_intervals",
    "recovery_instants",
    "has_torque_index",
    "torque_index",
    "plot_trajectory",
    "plot_tensions",
    "plot_torque_index",
    "plot_control_input",
    "plot_error",
    "plot_comparison",
    "plot_sweep",
    "plot_sweep_metrics",
    "plot_solve_times",
    "timed_per_step",
    "COMPILED_STEP_NOTE",
    "plot_rig",
    "plot_rigs",
    "animate_run",
]

Records = Record | Sequence[Record] | Mapping[str, Record]


# ---------------------------------------------------------------------------- helpers
def record_label(rec: Record) -> str:
    """The controller label of a record: ``meta["label"]``, the scenario's controller label,
    or the controller's name, in that order."""
    meta = rec.meta or {}
    if meta.get("label"):
        return str(meta["label"])
    ctrl = (meta.get("scenario") or {}).get("controller") or {}
    if ctrl.get("label"):
        return str(ctrl["label"])
    name = (meta.get("controller") or {}).get("name") or ctrl.get("name")
    return str(name or "run")


def dof_names(rec: Record) -> list[str]:
    """The rig's DOF names from the record's metadata (``q0, q1 ...`` if absent)."""
    names = ((rec.meta or {}).get("rig") or {}).get("dof_names")
    n = rec.x.shape[1]
    return list(names) if names and len(names) == n else [f"q{i}" for i in range(n)]


#: DOF names typeset as Greek letters (a rigid platform's Euler angles).
_GREEK = {"phi": r"\phi", "theta": r"\theta", "psi": r"\psi"}


def dof_unit(rec: Record, d: int) -> str:
    """Unit of DOF ``d`` from the record's metadata: "m", or "rad" for a rigid platform's
    angles (records without ``dof_units`` are point-mass rigs: "m")."""
    units = ((rec.meta or {}).get("rig") or {}).get("dof_units")
    return str(units[d]) if units and len(units) == rec.x.shape[1] else "m"


def _tex(name: str) -> str:
    return _GREEK.get(name, name)


def _as_mapping(records: Records) -> dict[str, Record]:
    if isinstance(records, Record):
        return {record_label(records): records}
    if isinstance(records, Mapping):
        return dict(records)
    out: dict[str, Record] = {}
    for rec in records:
        label = record_label(rec)
        key, i = label, 2
        while key in out:  # two runs of one label stay apart
            key, i = f"{label} ({i})", i + 1
        out[key] = rec
    return out


def series_groups(
    labels: Sequence[str], size: int = MAX_SERIES, first: str | None = None
) -> list[list[str]]:
    """Split labels into groups of at most ``size`` for figures that draw one line per label.

    Every group starts with ``first`` (default the first label), so each figure shows the
    others against it; every other label is in exactly one group.
    """
    labels = list(labels)
    if len(labels) <= size:
        return [labels]
    ref = first if first in labels else labels[0]
    rest = [lab for lab in labels if lab != ref]
    n = int(np.ceil(len(rest) / (size - 1)))
    k = int(np.ceil(len(rest) / n))
    return [[ref, *rest[i : i + k]] for i in range(0, len(rest), k)]


def _require_series(recs: Mapping, what: str) -> None:
    if len(recs) > MAX_SERIES:
        raise ValueError(
            f"{what}: {len(recs)} controllers on one axes, at most {MAX_SERIES} stay readable; "
            "draw them in groups (reports.figures.series_groups) on several figures"
        )
    if not recs:
        raise ValueError(f"{what}: no records to draw")


def _new_figure(
    fig: Figure | None, nrows: int, ncols: int = 1, *, width="double", aspect=0.42, sharex=True
) -> tuple[Figure, np.ndarray]:
    if fig is None:
        fig = Figure(figsize=figsize(width, aspect, rows=nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, sharex=sharex, squeeze=False)
    return fig, axes


def limit_intervals(
    t: np.ndarray, mask: np.ndarray, min_gap: float | None = None
) -> list[tuple[float, float]]:
    """Intervals where ``mask`` is true, as ``(start, width)`` in s.

    Parameters
    ----------
    t : (K,) array, s
        Sample times (uniform).
    mask : (K,) bool array
    min_gap : float, s, optional
        Gaps shorter than this are closed, so a limit chattering on and off draws as one
        interval; default 0.2 % of the run.
    """
    t = np.asarray(t, float)
    mask = np.asarray(mask, bool)
    if t.size == 0 or not mask.any():
        return []
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    if min_gap is None:
        min_gap = 0.002 * (t[-1] - t[0] + dt)
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    out: list[list[float]] = []
    for s, e in zip(starts, ends, strict=True):
        t0, t1 = t[s], t[e - 1] + dt
        if out and t0 - out[-1][1] < min_gap:
            out[-1][1] = t1
        else:
            out.append([t0, t1])
    return [(a, b - a) for a, b in out]


def recovery_instants(
    rec: Record, band: float = BAND, band_angle: float = BAND_ANGLE
) -> np.ndarray:
    """When each DOF counts as recovered, s: the instant that gives its recovery time.

    Mirrors the recovery metric of ``study.runs.metrics`` (``recovery_<d>``): over every instant
    the limit stops binding (on any DOF), the time until ``|x_d - xd_d| <= band_d`` first holds
    again (``band_d``: ``band``, m, for a position, ``band_angle``, rad, for an angle of a
    rigid platform, :func:`study.core.bands.dof_bands`), a release after which the limit binds
    again before the error is back skipped (the next release counts); the worst release sets
    the mark, at ``release + recovery time``.

    Returns
    -------
    (n_dof,) array, s
        NaN where the metric is NaN (the limit never binds, binds until the end, or the error
        does not come back within the band), and where it is zero: a DOF whose error was
        inside the band at every release had nothing to recover from, so it gets no mark.
    """
    active = np.asarray(rec.limit_active, bool).any(axis=1)
    n = rec.x.shape[1]
    out = np.full(n, np.nan)
    if active.size < 2 or active[-1]:
        return out
    releases = np.flatnonzero(active[:-1] & ~active[1:]) + 1
    if releases.size == 0:
        return out
    onsets = np.flatnonzero(~active[:-1] & active[1:]) + 1
    inside = np.abs(rec.error) <= dof_bands(rec.meta, n, band, band_angle)[None, :]
    t = rec.t
    for d in range(n):
        worst, mark = 0.0, np.nan  # strictly longer than zero: only a DOF that left the band
        for r in releases:
            hit = np.flatnonzero(inside[r:, d])
            if hit.size == 0:
                mark = np.nan
                break
            back = r + hit[0]
            if np.any((onsets > r) & (onsets <= back)):
                continue  # bound again before the error was back: the next release counts
            if t[back] - t[r] > worst:
                worst, mark = t[back] - t[r], t[back]
        out[d] = mark
    return out


def _panel_labels(axes: Sequence[Axes]) -> None:
    """(a), (b), ... as each panel's left title, before any title it already has."""
    axes = [ax for ax in axes if ax.get_visible()]
    if len(axes) < 2:
        return
    for i, ax in enumerate(axes):
        old = ax.get_title(loc="left")
        ax.set_title(f"({chr(ord('a') + i)}) {old}".strip(), loc="left", pad=2)


def _ensure_span(ax: Axes, min_span: float, which: str = "y") -> None:
    """Widen an axis to at least ``min_span`` about its centre (a flat line at 29.42 N must not
    draw on a 29.3375..29.3425 N axis), and record the minimum for the figure checks."""
    get, set_ = (ax.get_ylim, ax.set_ylim) if which == "y" else (ax.get_xlim, ax.set_xlim)
    lo, hi = get()
    if hi - lo < min_span:
        mid = 0.5 * (lo + hi)
        set_(mid - 0.5 * min_span, mid + 0.5 * min_span)
    spans = dict(getattr(ax, "_min_span", {}))
    spans[which] = float(min_span)
    ax._min_span = spans


def _fit(ax: Axes, arrays: Sequence[np.ndarray], pad: float = 0.08, min_span: float = 0.0) -> None:
    """Y limits from the data arrays (finite values only), padded, at least ``min_span``."""
    vals = [np.asarray(a, float).ravel() for a in arrays]
    vals = [v[np.isfinite(v)] for v in vals]
    vals = [v for v in vals if v.size]
    if not vals:
        return
    lo = min(float(v.min()) for v in vals)
    hi = max(float(v.max()) for v in vals)
    span = hi - lo
    if span <= 0:  # a constant: centre it in the minimum span (or one unit)
        half = 0.5 * (min_span or max(abs(lo) * 0.1, 1.0))
        ax.set_ylim(lo - half, hi + half)
    else:
        ax.set_ylim(lo - pad * span, hi + pad * span)
    if min_span:
        _ensure_span(ax, min_span)


#: Height of one controller's limit strip, in axes fraction, and the gap above the strips.
_STRIP, _STRIP_GAP = 0.035, 0.02


def _reserve_strips(ax: Axes, n: int) -> None:
    """Lower the y axis so that ``n`` limit strips fit under the data, never over a line."""
    lo, hi = ax.get_ylim()
    f = n * _STRIP + _STRIP_GAP
    ax.set_ylim(lo - f / (1 - f) * (hi - lo), hi)
    ax._strip_floor = lo


def _shade_limits(ax: Axes, rec: Record, d: int, color: str, slot: int, nslots: int) -> bool:
    """Shade where DOF ``d``'s limit binds: full height and light for one run, one strip per
    run along the bottom (in the margin :func:`_reserve_strips` made) for several."""
    ivals = limit_intervals(rec.t, rec.limit_active[:, d])
    if not ivals:
        return False
    if nslots == 1:
        y, h, c, a = 0.0, 1.0, SHADE_COLOR, SHADE_ALPHA
    else:
        y, h, c, a = 0.004 + _STRIP * slot, 0.8 * _STRIP, color, 0.85
    coll = ax.broken_barh(
        ivals,
        (y, h),
        transform=ax.get_xaxis_transform(),
        facecolors=c,
        alpha=a,
        edgecolor="none",
        zorder=0.3,
    )
    coll.set_gid("limit-active")
    return True


def _binds_anywhere(recs: Mapping[str, Record], d: int) -> bool:
    return any(bool(np.asarray(r.limit_active)[:, d].any()) for r in recs.values())


def _finite_any(a: np.ndarray) -> bool:
    return a.size > 0 and bool(np.isfinite(a).any())


def _limit_line(ax: Axes, t: np.ndarray, y: np.ndarray, label: str | None, **kw) -> None:
    if not _finite_any(y):
        return
    (line,) = ax.plot(
        t, np.where(np.isfinite(y), y, np.nan), label=label, **{**LIMIT_STYLE, "zorder": 2.6, **kw}
    )
    line.set_gid("limit")


def _has_band(rec: Record, d: int) -> bool:
    # The envelope is a signal of the controller that has one (the envelope controller
    # declares env_lower/env_upper); other records carry no such arrays.
    lo, hi = rec.arrays.get("env_lower"), rec.arrays.get("env_upper")
    return lo is not None and hi is not None and _finite_any(lo[:, d]) and _finite_any(hi[:, d])


def _band_owner(recs: Mapping[str, Record], envelope_of: str | None) -> str | None:
    """The one label whose envelope band is drawn: ``envelope_of``, else the first record that
    has an envelope. Two bands stack into an opaque grey; one is what a reader can see."""
    if envelope_of is not None:
        if envelope_of not in recs:
            raise ValueError(f"envelope_of={envelope_of!r} is not one of {list(recs)}")
        return envelope_of
    for label, rec in recs.items():
        if any(_has_band(rec, d) for d in range(rec.x.shape[1])):
            return label
    return None


def _draw_band(ax, rec: Record, d: int, sl: slice, color, *, relative: bool = False, scale=1.0):
    """The envelope band of DOF ``d`` (absolute positions, or the error band if ``relative``)."""
    if not _has_band(rec, d):
        return
    lo = rec.env_lower[sl, d] if relative else rec.absolute("env_lower")[sl, d]
    hi = rec.env_upper[sl, d] if relative else rec.absolute("env_upper")[sl, d]
    band = ax.fill_between(
        rec.t[sl], scale * lo, scale * hi, color=color, alpha=BAND_ALPHA, linewidth=0, zorder=1
    )
    band.set_gid("envelope")


def _proxy_line(**kw):
    from matplotlib.lines import Line2D

    return Line2D([], [], **kw)


def _proxy_patch(**kw):
    from matplotlib.patches import Patch

    return Patch(**kw)


class _Key:
    """What a figure's one legend explains: each controller's colour, then the line styles and
    shadings it used (in neutral grey, since they apply to every controller)."""

    def __init__(self) -> None:
        self.labels: dict[str, object] = {}
        self.styles: dict[str, object] = {}

    def controller(self, label: str, color: str) -> None:
        self.labels.setdefault(label, _proxy_line(color=color, linewidth=1.2))

    def style(self, name: str, handle) -> None:
        self.styles.setdefault(name, handle)

    def target(self) -> None:
        self.style("target", _proxy_line(**TARGET_STYLE))

    def band(self, owner: str, color: str) -> None:
        name = "envelope band" if owner.lower() == "envelope" else f"{owner} envelope"
        self.style(name, _proxy_patch(color=color, alpha=BAND_ALPHA, linewidth=0))

    def shading(self, several: bool) -> None:
        if several:
            self.style(
                "limit binds (strips)",
                _proxy_patch(color="#777777", alpha=0.85, linewidth=0),
            )
        else:
            self.style("limit binds", _proxy_patch(color=SHADE_COLOR, alpha=0.5, linewidth=0))

    def draw(self, fig: Figure, loc: str = "outside upper center") -> None:
        handles = list(self.labels.values()) + list(self.styles.values())
        names = list(self.labels) + list(self.styles)
        if not handles:
            return
        # As few rows as fit the width (7 pt serif: ~0.062 in a character, ~0.35 in for the
        # handle and the spacing of an entry; an entry of two lines is as wide as its longer).
        # Matplotlib splits the entries into columns as np.array_split does, each column as
        # wide as its longest entry: one long entry widens its whole column.
        entry = np.array([0.062 * max(map(len, n.split("\n"))) + 0.35 for n in names])
        room = _width_in(fig) - 0.3
        rows = max(1, int(np.ceil(entry.sum() / room)))
        while rows < len(names):
            cols = np.array_split(entry, int(np.ceil(len(names) / rows)))
            if sum(c.max() for c in cols if c.size) <= room:
                break
            rows += 1
        ncol = int(np.ceil(len(names) / rows))
        if loc == "outside upper center" and getattr(fig, "_suptitle", None) is not None:
            # Constrained layout stacks a suptitle and an upper legend on each other.
            loc = "outside lower center"
        fig.legend(handles, names, loc=loc, ncol=ncol, handlelength=1.8, columnspacing=1.2)


def _width_in(fig) -> float:
    """Width of a figure or of a subfigure, in."""
    if hasattr(fig, "get_size_inches"):
        return float(fig.get_size_inches()[0])
    return float(fig.bbox.width / fig.figure.dpi)


def _finish_time_figure(fig: Figure, axes, title: str | None, key: _Key) -> None:
    """The common end of a time-series figure: time axis label, panel labels, title, legend."""
    for ax in np.atleast_2d(axes)[-1]:
        ax.set_xlabel("time (s)")
    for ax in np.ravel(axes):
        _y_ticks(ax)
    _panel_labels(list(np.ravel(axes)))
    if title:
        fig.suptitle(title)
    key.draw(fig)


def _y_ticks(ax: Axes) -> None:
    """At least three labelled y ticks, so a short panel still shows its scale."""
    from matplotlib.ticker import MaxNLocator

    if ax.get_yscale() != "linear":
        return
    loc = MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10], min_n_ticks=3)
    floor = getattr(ax, "_strip_floor", None)
    if floor is None:
        ax.yaxis.set_major_locator(loc)
        return
    # Under the data sit the limit strips: no tick there, a value would seem to label a strip.
    lo, hi = ax.get_ylim()
    ticks = [v for v in loc.tick_values(floor, hi) if floor - 1e-12 <= v <= hi + 1e-12]
    ax.set_yticks(ticks)
    ax.set_ylim(lo, hi)


def _end_time(recs: Mapping[str, Record]) -> float:
    return max(float(r.t[-1]) for r in recs.values() if r.t.size)


# ---------------------------------------------------------------------------- trajectories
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
    controller's colour, ONE envelope band ``xd + env_lower .. xd + env_upper`` (of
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


def _shade_all(ax: Axes, recs: Mapping[str, Record], d: int, palette: Palette, key: _Key) -> None:
    """The limit shading of every record on one axes (after its y limits are final)."""
    several = len(recs) > 1
    if several and _binds_anywhere(recs, d):
        _reserve_strips(ax, len(recs))
    for i, (label, rec) in enumerate(recs.items()):
        if _shade_limits(ax, rec, d, palette(label), i, len(recs)):
            key.shading(several)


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
    """Tracking error ``x - xd`` against time per DOF, in mm, with recovery times marked.

    Parameters
    ----------
    marks : mapping label -> float or (n_dof,) array, s, optional
        The instant each controller counts as recovered (drawn as a vertical line in its
        colour), one for every DOF or one per DOF (see :func:`recovery_instants`); NaN or
        missing labels are not drawn.
    envelope : bool
        Also draw one envelope band ``env_lower .. env_upper`` (mm) around zero error: of
        ``envelope_of``, default the first record that has one. The y axis is fitted to the
        errors, so a wide envelope at the start does not flatten them.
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
    errs = []
    ref = recs[relative_to] if relative_to is not None else None
    # Errors are drawn times 1e3: mm, or mrad for an angle.
    milli = "mrad" if dof_unit(next(iter(recs.values())), d) == "rad" else "mm"
    name = _tex(name)
    for label, rec in recs.items():
        c = palette(label)
        sl = decimate(rec.t.size)
        e = 1e3 * rec.error[sl, d]
        if ref is not None:
            e = e - 1e3 * np.interp(rec.t[sl], ref.t, ref.error[:, d])
        errs.append(e)
        if label != relative_to:
            ax.plot(rec.t[sl], e, color=c, label=label, zorder=2)
        key.controller(label, c)
        tr = marks.get(label)
        if tr is not None and np.ndim(tr) > 0:  # one instant per DOF
            tr = np.asarray(tr, float)[d] if d < np.size(tr) else None
        if tr is not None and np.isfinite(tr):
            line = ax.axvline(tr, color=c, linestyle="-.", linewidth=0.8, zorder=2.2)
            line.set_gid("recovery")
            key.style(
                "recovered (back in band)",
                _proxy_line(color="#555555", linestyle="-.", linewidth=0.8),
            )
        if label == owner and _has_band(rec, d):
            _draw_band(ax, rec, d, sl, c, relative=True, scale=1e3)
            key.band(label, c)
    zero = ax.axhline(
        0.0,
        color=palette(relative_to) if ref is not None else "black",
        linewidth=1.0 if ref is not None else 0.5,
        zorder=1.5,
    )
    zero.set_gid("zero")
    if ref is not None:
        ax.set_ylabel(f"$e_{{{name}}} - e_{{{name}}}$({relative_to}) ({milli})")
    else:
        ax.set_ylabel(f"$e_{{{name}}}$ ({milli})")
    # The errors set the range (an envelope 0.3 m wide at t = 0 would flatten them); 1 mm at
    # least, so that a DOF tracked to micrometres reads as flat, not as noise.
    _fit(ax, errs, min_span=1.0)
    _shade_all(ax, recs, d, palette, key)
    ax.set_xlim(0.0, _end_time(recs))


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
    right column the tracking errors with the recovery times marked; one row per DOF.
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
    for label, rec in recs.items():
        c = palette(label)
        sl = decimate(rec.t.size)
        if label == owner and _has_band(rec, d):
            _draw_band(ax, rec, d, sl, c)
            key.band(label, c)
        ax.plot(rec.t[sl], rec.x[sl, d], color=c, label=label, zorder=2)
        key.controller(label, c)


def _fit_to_paths(ax: Axes, paths: list[np.ndarray]) -> None:
    # A wide envelope (0.3 m at t = 0) would squash the trajectories being compared: frame
    # the paths; the band is drawn in full in the per-controller trajectory figures.
    _fit(ax, paths, pad=0.25, min_span=0.02)


# ---------------------------------------------------------------------------- forces
def plot_tensions(
    records: Records,
    *,
    palette: Palette | None = None,
    fig: Figure | None = None,
    width: str = "double",
    title: str | None = None,
) -> Figure:
    """Cable tensions over time, one axes per cable, one line per controller (Figs. 8, 11,
    14, 15), with the tension limits (``tension_upper``, and ``tension_lower`` when above 0 N)
    drawn where finite. At most :data:`MAX_SERIES` records."""
    recs = _as_mapping(records)
    _require_series(recs, "plot_tensions")
    palette = palette or Palette()
    m = next(iter(recs.values())).tension.shape[1]
    ncols = 1 if m == 1 else 2
    nrows = int(np.ceil(m / ncols))
    key = _Key()
    with style():
        if fig is None:
            fig = Figure(
                figsize=figsize(width, 0.42 if ncols == 1 else 0.55, rows=nrows),
                layout="constrained",
            )
        axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False)
        for j in range(nrows * ncols, m, -1):  # no empty panel for an odd number of cables
            fig.delaxes(axes.flat[j - 1])
        for j in range(m):
            ax = axes.flat[j]
            drawn: list[np.ndarray] = []
            data = []
            for label, rec in recs.items():
                sl = decimate(rec.t.size)
                t = rec.t[sl]
                ax.plot(t, rec.tension[sl, j], color=palette(label), label=label, zorder=2)
                key.controller(label, palette(label))
                data.append(rec.tension[sl, j])
                up, lo = rec.tension_upper[sl, j], rec.tension_lower[sl, j]
                # One limit line per distinct bound, not one per run sharing it.
                for b in (up, lo):
                    if b is lo and not (_finite_any(lo) and np.nanmax(lo) > 0):
                        continue
                    if not any(o.shape == b.shape and np.array_equal(o, b) for o in drawn):
                        _limit_line(ax, t, b, "tension limit")
                        drawn.append(b)
                        if _finite_any(b):
                            data.append(b)
                            key.style("tension limit", _proxy_line(**LIMIT_STYLE))
            ax.set_ylabel(f"$F_{{{j + 1}}}$ (N)")
            ax.set_title(f"cable {j + 1}", loc="left", pad=2)
            _fit(ax, data, min_span=1.0)
            ax.set_xlim(0.0, _end_time(recs))
        shown = [ax for ax in axes.flat if ax in fig.axes]
        for ax in shown:
            _y_ticks(ax)
        for ax in shown[-ncols:]:
            ax.set_xlabel("time (s)")
            ax.xaxis.set_tick_params(labelbottom=True)
        _panel_labels(shown)
        if title:
            fig.suptitle(title)
        key.draw(fig)
    return fig


def has_torque_index(rec: Record) -> bool:
    """True when the record has a motor torque index: its tension limit came from a motor
    torque (has a drum radius), or its plant has a drive that recorded ``torque_index``."""
    if "torque_index" in rec.arrays:
        return True
    tl = ((rec.meta or {}).get("limits") or {}).get("tension") or {}
    return bool(tl.get("drum_radius"))


def _drive_winch(rec: Record) -> dict | None:
    """The drive's winch description (``meta["rig"]["drive"]["winch"]``), or None."""
    return (((rec.meta or {}).get("rig") or {}).get("drive") or {}).get("winch")


def _index_of(rec: Record, sl: slice, j: int) -> np.ndarray:
    """Motor ``j``'s torque index on ``sl``: as the drive recorded it (the motor's own torque),
    else from the tension through the drum (a torque-derived tension limit, no drive)."""
    if "torque_index" in rec.arrays:
        return np.asarray(rec.arrays["torque_index"], float)[sl, j]
    return torque_index(rec, rec.tension[sl, j])


def _driver_limit_index(rec: Record, t: np.ndarray) -> np.ndarray:
    """The drive's torque limit as an index (%) on ``t`` (linear between a battery schedule's
    points, constant beyond them); NaN without a drive."""
    w = _drive_winch(rec)
    if not w:
        return np.full(t.shape, np.nan)
    tm, rated = w.get("torque_max"), float(w.get("rated_torque") or 1.01)
    if isinstance(tm, dict):
        tau = np.interp(t, np.asarray(tm["times"], float), np.asarray(tm["values"], float))
    else:
        tau = np.full(t.shape, float(np.max(tm)))
    return 100.0 * tau / rated


#: The torque index of the rated torque, %.
RATED_INDEX = 100.0


def torque_index(rec: Record, tension: np.ndarray) -> np.ndarray:
    """Motor torque index, percent of the rated torque: ``100 F r / T_rated``.

    Parameters
    ----------
    tension : (..., n_cables) array, N

    Returns
    -------
    (..., n_cables) array, %
    """
    tl = rec.meta["limits"]["tension"]
    r = float(tl["drum_radius"])
    rated = float(tl.get("rated_torque") or 1.01)
    return 100.0 * np.asarray(tension, float) * r / rated


def plot_torque_index(
    records: Records,
    *,
    palette: Palette | None = None,
    fig: Figure | None = None,
    width: str = "double",
    title: str | None = None,
) -> Figure:
    """Motor torque index over time, one axes per motor (the paper's Figs. 6, 9, 12).

    A run with a drive draws the index its motors recorded (``torque_index``, the motor's own
    torque, friction and drum inertia included) and its driver's torque limit (following the
    battery); a run whose tension limit comes from a motor torque draws ``100 F r / T_rated``
    and that limit as an index. The rated torque (100 %) is drawn where the data reach a
    quarter of it; further off, the panel's right title says so (a line at 100 % would
    flatten a 10 % index into the axis).

    Raises
    ------
    ValueError
        When no record has a torque index (see :func:`has_torque_index`), or more than
        :data:`MAX_SERIES`.
    """
    recs = {k: r for k, r in _as_mapping(records).items() if has_torque_index(r)}
    if not recs:
        raise ValueError(
            "no record has a torque index: no drive and no torque limit "
            "(meta['limits']['tension']['drum_radius'])"
        )
    _require_series(recs, "plot_torque_index")
    palette = palette or Palette()
    m = next(iter(recs.values())).tension.shape[1]
    key = _Key()
    with style():
        # Rows tall enough for the y label of each (one motor: the legend needs the room).
        fig, axes = _new_figure(fig, m, width=width, aspect=0.34 if m == 1 else 0.42)
        for j in range(m):
            ax = axes[j, 0]
            drawn: list[tuple[np.ndarray, bool]] = []
            data = []
            limits = []
            for label, rec in recs.items():
                sl = decimate(rec.t.size)
                t = rec.t[sl]
                idx = _index_of(rec, sl, j)
                ax.plot(t, idx, color=palette(label), label=label, zorder=2)
                key.controller(label, palette(label))
                data.append(idx)
                tl = ((rec.meta or {}).get("limits") or {}).get("tension") or {}
                if tl.get("drum_radius"):  # the controller's torque-derived tension limit
                    up, always = torque_index(rec, rec.tension_upper[sl, j]), True
                else:  # the driver's torque limit
                    up, always = _driver_limit_index(rec, t), False
                if _finite_any(up) and not any(np.array_equal(b, up) for b, _ in drawn):
                    drawn.append((up, always))
                    limits.append((t, up, always))
            peak = max((float(np.nanmax(np.abs(d))) for d in data if _finite_any(d)), default=0.0)
            for t, up, always in limits:
                # A driver's limit far above the data (a 300 % peak against a 10 % index) is
                # not drawn: it would flatten the data into the axis.
                if always or np.nanmin(up) <= 4.0 * max(peak, 1e-12):
                    _limit_line(ax, t, up, "torque limit")
                    data.append(up)
                    key.style("torque limit", _proxy_line(**LIMIT_STYLE))
            if peak >= 0.25 * RATED_INDEX:
                rated = {**LIMIT_STYLE, "linestyle": "--", "linewidth": 0.8}
                ax.axhline(RATED_INDEX, **rated, zorder=2.5, gid="guide", label="rated torque")
                data.append(np.array([RATED_INDEX]))
                key.style("rated torque", _proxy_line(**rated))
            else:
                ax.set_title(f"peak {peak:.0f} % of rated", loc="right", fontsize="small")
            ax.set_ylabel(f"motor {j + 1} index (%)")
            _fit(ax, data, min_span=2.0)
            ax.set_xlim(0.0, _end_time(recs))
        _finish_time_figure(fig, axes, title, key)
    return fig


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
            if len(recs) > 1 and _binds_anywhere(recs, d):
                for mk in ax.get_lines():
                    if getattr(mk, "_clip_side", "") == "down":
                        mk.set_ydata([len(recs) * _STRIP + _STRIP_GAP + 0.03])
            ax.set_xlim(0.0, _end_time(recs))
        _finish_time_figure(fig, axes, title, key)
    return fig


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


# ---------------------------------------------------------------------------- studies
def _category(x) -> str:
    """A swept value as a short tick label (a list-valued key: ``[-, 29.42]``)."""
    if isinstance(x, str):
        try:
            import json

            x = json.loads(x)
        except ValueError:
            return x
    if isinstance(x, list | tuple):
        return "[" + ", ".join("-" if v is None else _category(v) for v in x) + "]"
    if isinstance(x, float):
        return f"{x:g}"
    return str(x)


def _sweep_points(rows, param, metric, by) -> tuple[dict[str, list[tuple]], list]:
    groups: dict[str, list[tuple]] = {}
    cats: list = []
    for r in rows:
        x, y = r.get(param), r.get(metric)
        if x is None or x == "" or not _is_finite(y):
            continue
        if not _is_number(x):
            x = _category(x)
            if x not in cats:
                cats.append(x)
        groups.setdefault(str(r.get(by, "")), []).append((x, float(y)))
    return groups, cats


def _auto_unit(groups, metric: str) -> tuple[float, str | None]:
    """Scale and unit for a metric in m or s whose values are small (mm, µm, ms), so that the
    tick labels stay short and no multiplier appears; ``(1.0, None)`` to keep the unit."""
    from .labels import metric_label as _ml

    label = _ml(metric)
    vals = [abs(v) for pts in groups.values() for _, v in pts]
    big = max(vals, default=0.0)
    if big == 0.0:
        return 1.0, None
    if label.endswith("(m)"):
        if big < 1e-3:
            return 1e6, "µm"
        if big < 1.0:
            return 1e3, "mm"
    if label.endswith("(s)") and big < 0.1:
        return 1e3, "ms"
    return 1.0, None


def _is_number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def plot_sweep(
    rows: Sequence[Mapping],
    param: str,
    metric: str,
    *,
    by: str = "label",
    ax: Axes | None = None,
    palette: Palette | None = None,
    ylabel: str | None = None,
    xlabel: str | None = None,
    logx: bool = False,
    scale: float = 1.0,
) -> Figure:
    """A metric against a swept parameter, one line per controller (Figs. A1-A3 style).

    Parameters
    ----------
    rows : sequence of mappings
        Summary rows (e.g. from :func:`reports.tables.read_summary`); rows whose ``param`` or
        ``metric`` is missing or not finite are skipped.
    param, metric : str
        Column names; ``param`` numeric (else drawn as categories in first-seen order, list
        values as ``[-, 29.42]``).
    by : str
        Column that names the line (the controller label); at most :data:`MAX_SERIES` lines.
    xlabel, ylabel : str, optional
        Default: the human label of ``param`` (:func:`reports.labels.human_label`) and of
        ``metric`` (:func:`reports.labels.metric_label`).
    scale : float
        Factor on the metric's values (1e3 to draw metres as mm; say so in ``ylabel``).

    Raises
    ------
    ValueError
        No finite point to draw on a new figure (an empty panel), or too many lines.
    """
    palette = palette or Palette()
    groups, cats = _sweep_points(rows, param, metric, by)
    if len(groups) > MAX_SERIES:
        raise ValueError(
            f"plot_sweep: {len(groups)} lines on one axes, at most {MAX_SERIES}; "
            "pass fewer rows per figure"
        )
    if not groups and ax is None:
        raise ValueError(f"plot_sweep: no finite {metric!r} against {param!r} to draw")
    unit = None
    if ylabel is None and scale == 1.0:
        scale, unit = _auto_unit(groups, metric)
    with style():
        if ax is None:
            fig = Figure(figsize=figsize("single", 0.7), layout="constrained")
            ax = fig.subplots()
        else:
            fig = ax.get_figure()
        _draw_sweep(ax, groups, cats, palette, logx, scale)
        ax.set_xlabel(xlabel or human_label(param))
        ax.set_ylabel(ylabel or metric_label(metric, unit=unit))
        if groups:
            ax.legend(loc="best")
        else:
            ax.text(0.5, 0.5, "no finite values", transform=ax.transAxes, ha="center")
    return fig


def _decade(x: float, _pos=None) -> str:
    """A log-axis tick as plain text: ``0.01``, ``100``, ``1000``, ``1e4``, ``1e-3``."""
    if x <= 0 or not np.isfinite(x):
        return ""
    k = np.log10(x)
    if abs(k - round(k)) > 1e-9:
        return f"{x:g}"
    k = int(round(k))
    return f"{10.0**k:g}" if -2 <= k <= 3 else f"1e{k}"


def _draw_sweep(ax: Axes, groups, cats, palette: Palette, logx: bool, scale: float) -> None:
    ys = []
    for label, pts in groups.items():
        xs = [cats.index(x) if x in cats else float(x) for x, _ in pts]
        order = np.argsort(xs, kind="stable")
        y = scale * np.asarray([v for _, v in pts])[order]
        ys.append(y)
        ax.plot(
            np.asarray(xs)[order],
            y,
            marker="o",
            markersize=3,
            color=palette(label),
            label=label,
            zorder=2,
        )
    if cats:
        ax.set_xticks(range(len(cats)), cats)
        long = max(len(c) for c in cats) * len(cats) > 40
        if long:
            ax.tick_params(axis="x", labelrotation=25)
            for lab in ax.get_xticklabels():
                lab.set_horizontalalignment("right")
        ax.set_xlim(-0.5, len(cats) - 0.5)
    if logx and not cats:
        ax.set_xscale("log")
        # Decades as plain text ("100", "1e4"): matplotlib's default typesets each one as
        # mathtext, the slowest text there is; minor ticks unlabelled.
        ax.xaxis.set_major_formatter(FuncFormatter(_decade))
        ax.xaxis.set_minor_formatter(NullFormatter())
    if ys:
        vals = np.concatenate(ys)
        # A flat metric (every run the same to 1e-6) draws as flat, not as noise at 1e-6.
        big = float(np.max(np.abs(vals)))
        _fit(ax, ys, pad=0.12, min_span=0.1 * big if big > 0 else 1.0)


def plot_sweep_metrics(
    rows: Sequence[Mapping],
    param: str,
    metrics: Mapping[str, str | None] | Sequence[str],
    *,
    by: str = "label",
    palette: Palette | None = None,
    xlabel: str | None = None,
    logx: bool | None = None,
    references: Mapping[str, Mapping[str, float]] | None = None,
    scales: Mapping[str, float] | None = None,
    title: str | None = None,
    width: str = "double",
) -> Figure:
    """Several metrics against one swept parameter, one panel per metric that has data.

    Parameters
    ----------
    metrics : mapping metric -> y label (None: :func:`reports.labels.metric_label`), or names
        Metrics with no finite value get no panel (no empty panels); if none has data a
        ``ValueError`` says so.
    logx : bool, optional
        Default: log when the swept values are positive and span a factor of 50 or more.
    references : mapping label -> {metric: value}, optional
        Controllers not in this sweep, drawn as a dashed horizontal line in their colour
        (``gid="reference"``) on each panel: the envelope controller beside an MPC weight
        sweep.
    scales : mapping metric -> factor, optional
        E.g. ``{"max_err_z": 1e3}`` with a y label in mm.
    """
    palette = palette or Palette()
    if not isinstance(metrics, Mapping):
        metrics = {m: None for m in metrics}
    scales = dict(scales or {})
    refs = dict(references or {})
    have = {m: lab for m, lab in metrics.items() if _sweep_points(rows, param, m, by)[0]}
    if not have:
        raise ValueError(f"plot_sweep_metrics: no finite value of {list(metrics)} to draw")
    xs = [r.get(param) for r in rows if _is_number(r.get(param))]
    if logx is None:
        logx = bool(xs) and min(xs) > 0 and max(xs) / min(xs) >= 50
    key = _Key()
    with style():
        n = len(have)
        fig = Figure(figsize=figsize(width, 0.62 if n > 1 else 0.45), layout="constrained")
        axes = fig.subplots(1, n, squeeze=False)[0]
        for ax, (m, ylabel) in zip(axes, have.items(), strict=True):
            groups, cats = _sweep_points(rows, param, m, by)
            s, unit = scales.get(m, 1.0), None
            if m not in scales and ylabel is None:
                s, unit = _auto_unit(groups, m)
            _draw_sweep(ax, groups, cats, palette, logx, s)
            for label in groups:
                key.controller(label, palette(label))
            for label, vals in refs.items():
                v = vals.get(m)
                if v is not None and _is_finite(v):
                    line = ax.axhline(
                        s * float(v), color=palette(label), linestyle="--", linewidth=0.8
                    )
                    line.set_gid("reference")
                    key.controller(label, palette(label))
                    key.style("not swept (dashed)", _proxy_line(color="#555555", linestyle="--"))
            if refs:
                ys = [np.asarray(ln.get_ydata(), float) for ln in ax.get_lines()]
                big = max(float(np.nanmax(np.abs(y))) for y in ys if np.isfinite(y).any())
                _fit(ax, ys, pad=0.12, min_span=0.1 * big if big > 0 else 1.0)
            ax.set_xlabel(xlabel or human_label(param))
            ax.set_ylabel(ylabel or metric_label(m, unit=unit))
        _panel_labels(list(axes))
        if title:
            fig.suptitle(title)
        key.draw(fig, loc="outside lower center")
    return fig


def _is_finite(v) -> bool:
    try:
        return bool(np.isfinite(float(v)))
    except (TypeError, ValueError):
        return False


def plot_solve_times(
    data: Records | Mapping[str, np.ndarray],
    *,
    ax: Axes | None = None,
    palette: Palette | None = None,
) -> Figure:
    """Distribution of the controller's step time per controller: an empirical CDF on a log
    time axis (ms), one line per controller, median marked.

    More than :data:`MAX_SERIES` controllers are split over panels side by side (double
    width, sharing the percent axis), each with at most that many lines, one legend below;
    with ``ax`` given they must fit on it.

    A record of the compiled law (``meta["loop"]["controller"] == "compiled"``) holds no
    per-step timings: each control step carries an equal share of the kernel's wall time. Its
    line is drawn dashed at that mean (a vertical line: every step "takes" it) and the legend
    says so, instead of a distribution that would look measured.

    Parameters
    ----------
    data : records, or mapping label -> (J,) array of step times in s
        For records, ``solve_time`` (the wall time of each ``controller.step``) is used.
    """
    palette = palette or Palette()
    shared: set[str] = set()  # labels whose step times are equal shares, not timings
    if isinstance(data, Mapping) and all(not isinstance(v, Record) for v in data.values()):
        times = {k: np.asarray(v, float) for k, v in data.items()}
    else:
        recs = _as_mapping(data)
        times = {k: r.solve_time for k, r in recs.items()}
        shared = {k for k, r in recs.items() if timed_per_step(r) is False}
    times = {k: np.sort(1e3 * v[np.isfinite(v) & (v > 0)]) for k, v in times.items()}
    times = {k: v for k, v in times.items() if v.size}
    if ax is not None and len(times) > MAX_SERIES:
        _require_series(times, "plot_solve_times")
    groups = series_groups(list(times)) if times else [[]]
    key = _Key()
    with style():
        if ax is None:
            # Side by side at double width when split (stacked single-column panels made a
            # tall figure whose text looked oversized on the page); one legend below.
            n = len(groups)
            width = "single" if n == 1 else "double"
            fig = Figure(figsize=figsize(width, 0.72), layout="constrained")
            axes = list(fig.subplots(1, n, sharey=True, squeeze=False)[0])
        else:
            fig, axes = ax.get_figure(), [ax]
        for a, group in zip(axes, groups, strict=True):
            for label in group:
                ms = times[label]
                c = palette(label)
                if label in shared:
                    mean = float(ms.mean())
                    (ln,) = a.plot(
                        [mean, mean], [0.0, 100.0], color=c, linestyle="--", label=label, zorder=2
                    )
                    ln.set_gid("untimed")
                    key.controller(label, c)
                    key.style(
                        COMPILED_STEP_NOTE,
                        _proxy_line(color="#555555", linestyle="--", linewidth=1.0),
                    )
                    continue
                p = np.arange(1, ms.size + 1) / ms.size
                a.step(ms, 100 * p, where="post", color=c, label=label, zorder=2)
                (md,) = a.plot([np.median(ms)], [50.0], marker="o", markersize=3, color=c)
                md.set_gid("guide")
                key.controller(label, c)
            a.set_xscale("log")
            a.xaxis.set_major_formatter(FuncFormatter(_decade))
            a.xaxis.set_minor_formatter(NullFormatter())
            a.set_ylim(0, 101)
            a.set_xlabel("controller step time (ms)")
        axes[0].set_ylabel("steps at or below (%)")
        _panel_labels(axes)
        if ax is None:
            if set(times) - shared:
                key.style("median", _proxy_line(color="#555555", marker="o", linestyle="none"))
            key.draw(fig, loc="outside lower center")
        elif times:
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    return fig


#: What the step-time figure and tables say of a run of the compiled law.
COMPILED_STEP_NOTE = "compiled law: mean per step,\nnot timed per step"


def timed_per_step(rec: Record) -> bool | None:
    """Whether ``rec``'s step times were measured step by step: False for the compiled law
    (``meta["loop"]["controller"] == "compiled"``: each step holds an equal share of the
    kernel's wall time), True for a controller called step by step, None when the record
    does not say (written before the loop recorded it)."""
    loop = (rec.meta or {}).get("loop")
    if not isinstance(loop, Mapping) or "controller" not in loop:
        return None
    return loop["controller"] != "compiled"


# ---------------------------------------------------------------------------- the rig
def _planar(rec: Record, p: np.ndarray) -> np.ndarray:
    """(K, n_dof) positions of a point-mass rig as (K, 2) points (x, z); a 1-DOF rig moves
    along z at x = 0. A rig of another dimension is no plane's: an error, never a line (a
    rigid rig is drawn in 3-D, :func:`reports.spatial.draw_record_rigs`)."""
    p = np.atleast_2d(p)
    if p.shape[1] == 2:
        return p
    if p.shape[1] == 1:
        return np.column_stack((np.zeros(len(p)), p[:, 0]))
    raise ValueError(f"a rig of {p.shape[1]} DOF is not drawn in a plane (only 1 or 2 DOF)")


def _is_rigid(rec: Record) -> bool:
    """Whether ``rec`` is a run of a rigid (spatial) platform, drawn in 3-D."""
    return (((rec.meta or {}).get("rig")) or {}).get("kind") == "rigid"


def _rig_panel(fig: Figure, ax: Axes, recs, palette, snapshots: int, name: str) -> Axes:
    """Draw one rig of :func:`plot_rigs` on ``ax`` (a planar rig) or on a 3-D axes put in its
    place (a rigid rig); returns the axes drawn on."""
    if not _is_rigid(next(iter(recs.values()))):
        plot_rig(recs, ax=ax, palette=palette, snapshots=snapshots, title=name, legend=False)
        return ax
    from .spatial import draw_record_rigs

    spec = ax.get_subplotspec()
    ax.remove()
    ax3 = fig.add_subplot(spec, projection="3d")
    draw_record_rigs(ax3, recs, palette, title=name)
    return ax3


def _anchors(rec: Record) -> np.ndarray:
    a = np.asarray(((rec.meta or {}).get("rig") or {}).get("anchors", []), float)
    if a.size == 0:
        raise ValueError("record has no rig anchors in meta['rig']['anchors']")
    return _planar(rec, a)


def _rig_title(meta_rig: Mapping) -> str:
    name = str(meta_rig.get("name", "rig"))
    return {"one_cable": "one-cable rig", "two_cable": "two-cable rig"}.get(
        name, {"four_cable": "four-cable rig"}.get(name, name.replace("_", " "))
    )


def plot_rig(
    record: Record | Records,
    *,
    ax: Axes | None = None,
    palette: Palette | None = None,
    snapshots: int = 4,
    title: str | None = None,
    legend: bool = True,
) -> Figure:
    """The rig drawn in its plane: frame, anchors, the cables at a few instants, and the
    platform's path over the run beside the target path (single-column width).

    ``record`` may be several records of one rig (a mapping label -> Record, at most
    :data:`MAX_SERIES`): one panel, every controller's path in its colour, the cables of the
    first. The view is the frame and the anchors (equal scale, the axes box adapts, not the
    limits), so a 0..1.2 m frame is drawn 0..1.2 m high.
    """
    recs = _as_mapping(record)
    _require_series(recs, "plot_rig")
    palette = palette or Palette()
    first = next(iter(recs.values()))
    meta_rig = (first.meta or {}).get("rig") or {}
    if meta_rig.get("kind") == "rigid" and ax is None:  # a spatial rig: the 3-D drawing
        from .spatial import record_rig_figure

        return record_rig_figure(first, title=title)
    A = _anchors(first)
    with style():
        own = ax is None
        if ax is None:
            fig = Figure(figsize=figsize("single", 0.8), layout="constrained")
            ax = fig.subplots()
        else:
            fig = ax.get_figure()
        lo, hi = meta_rig.get("frame_lower"), meta_rig.get("frame_upper")
        pts = [A]
        if lo is not None and hi is not None and len(lo) == 2:
            ax.add_patch(_rect(lo, hi))
            pts.append(np.array([lo, hi], float))
        sl = decimate(first.t.size)
        path0 = _planar(first, first.x[sl])
        idx = np.linspace(0, path0.shape[0] - 1, max(snapshots, 1)).astype(int)
        for n, k in enumerate(idx):
            alpha = 0.25 + 0.6 * (n + 1) / len(idx)
            for a in A:
                (cl,) = ax.plot(
                    [a[0], path0[k, 0]],
                    [a[1], path0[k, 1]],
                    color="#777777",
                    linewidth=0.6,
                    alpha=alpha,
                    zorder=1,
                )
                cl.set_gid("cable")
        target = _planar(first, first.xd[sl])
        (tl,) = ax.plot(target[:, 0], target[:, 1], label="target", zorder=3, **TARGET_STYLE)
        tl.set_gid("target")
        pts.append(target)
        for label, rec in recs.items():
            s = decimate(rec.t.size)
            path = _planar(rec, rec.x[s])
            (pl,) = ax.plot(path[:, 0], path[:, 1], color=palette(label), label=label, zorder=2)
            pl.set_gid("path")
            ax.plot(*path[-1], marker="s", color=palette(label), markersize=3.5, linestyle="none")
            pts.append(path)
        an = ax.scatter(A[:, 0], A[:, 1], marker="^", s=22, color="black", zorder=4)
        an.set_gid("anchor")
        pts = np.vstack(pts)
        x0, x1 = float(pts[:, 0].min()), float(pts[:, 0].max())
        z0, z1 = float(pts[:, 1].min()), float(pts[:, 1].max())
        h = max(z1 - z0, 0.1)
        if x1 - x0 < 0.3 * h:  # one cable: a vertical line; give it a sensible width
            xc = 0.5 * (x0 + x1)
            x0, x1 = xc - 0.3 * h, xc + 0.3 * h
            ax._min_span = {"x": x1 - x0}
        pad = 0.06 * max(x1 - x0, h)
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(z0 - pad, z1 + pad)
        cx, cz = 0.5 * (x0 + x1), 0.5 * (z0 + z1)
        for j, a in enumerate(A):
            # Inside the frame, towards its centre: above a top anchor the label would meet
            # the title, below a floor anchor the tick labels.
            left, top = a[0] <= cx, a[1] >= cz
            ax.annotate(
                f"A{j + 1}",
                a,
                xytext=(4 if left else -4, -9 if top else 4),
                textcoords="offset points",
                fontsize=6,
                ha="left" if left else "right",
            )
        ax.set_aspect("equal", adjustable="box")
        from matplotlib.ticker import MaxNLocator

        ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.yaxis.set_major_locator(MaxNLocator(5))
        ax.set_xlabel("$x$ (m)")
        ax.set_ylabel("$z$ (m)")
        ax.set_title(title if title is not None else _rig_title(meta_rig), loc="left", pad=2)
        if not legend:
            pass
        elif own:  # beside the frame: inside, the legend would sit on a cable or the path
            ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0, fontsize=6)
        else:  # a panel of someone else's figure: keep to the axes
            ax.legend(loc="lower center", fontsize=6)
    return fig


def plot_rigs(
    groups: Mapping[str, Records],
    *,
    palette: Palette | None = None,
    snapshots: int = 3,
    title: str | None = None,
) -> Figure:
    """Several rigs side by side (double-column width): one panel per rig (or case), each with
    every controller's path (:func:`plot_rig`), panel labels, one legend below.

    Parameters
    ----------
    groups : mapping panel title -> records
        E.g. ``{"two-cable, printed box": recs_two, "four-cable, feasible box": recs_four}``;
        at most 3 panels a row.
    """
    if not groups:
        raise ValueError("plot_rigs: no rigs to draw")
    palette = palette or Palette()
    n = len(groups)
    ncols = min(n, 3)
    nrows = int(np.ceil(n / ncols))
    key = _Key()
    with style():
        fig = Figure(figsize=(DOUBLE, 0.6 + 2.3 * nrows), layout="constrained")
        axes = fig.subplots(nrows, ncols, squeeze=False)
        for j in range(nrows * ncols, n, -1):
            fig.delaxes(axes.flat[j - 1])
        drawn = []
        for ax, (name, recs) in zip(axes.flat, groups.items(), strict=False):
            recs = _as_mapping(recs)
            drawn.append(_rig_panel(fig, ax, recs, palette, snapshots, name))
            for label in recs:
                key.controller(label, palette(label))
        key.target()
        key.style("cables", _proxy_line(color="#777777", linewidth=0.6))
        key.style("anchors", _proxy_line(color="black", marker="^", linestyle="none"))
        _panel_labels(drawn)
        if title:
            fig.suptitle(title)
        key.draw(fig, loc="outside lower center")
    return fig


def _rect(lo, hi):
    from matplotlib.patches import Rectangle

    r = Rectangle(
        (lo[0], lo[1]),
        hi[0] - lo[0],
        hi[1] - lo[1],
        fill=False,
        edgecolor="#999999",
        linewidth=0.6,
        linestyle="--",
    )
    r.set_gid("frame")
    return r


def animate_run(record: Record, *, frames: int = 60, fps: int = 15, fig: Figure | None = None):
    """An animation of one run: the platform moving, its cables coloured by tension (and
    labelled in N), the target as a cross. Small by design (``frames`` frames), single-column
    width.

    Returns
    -------
    matplotlib.animation.FuncAnimation
        Save with ``anim.save(path, writer=PillowWriter(fps))``; the figure is ``anim._fig``.
    """
    from matplotlib import colormaps
    from matplotlib.animation import FuncAnimation
    from matplotlib.colors import Normalize

    A = _anchors(record)
    P, T = _planar(record, record.x), _planar(record, record.xd)
    F = record.tension
    idx = np.linspace(0, len(P) - 1, max(2, frames)).astype(int)
    cap = record.tension_upper[np.isfinite(record.tension_upper)]
    fmax = float(cap.max()) if cap.size else float(np.nanmax(F))
    norm, cmap = Normalize(0.0, max(fmax, 1e-9)), colormaps["viridis"]
    with style():
        if fig is None:
            # A fixed layout: re-solving a constrained layout on every frame triples the time.
            fig = Figure(figsize=(3.5, 2.9), dpi=100)
            fig.subplots_adjust(left=0.16, right=0.97, bottom=0.15, top=0.91)
        ax = fig.subplots()
        pts = np.vstack((A, P, T))
        h = max(np.ptp(pts[:, 1]), 0.1)
        xc = 0.5 * (pts[:, 0].min() + pts[:, 0].max())
        half = max(0.5 * np.ptp(pts[:, 0]), 0.3 * h)
        pad = 0.06 * max(2 * half, h)
        ax.set_xlim(xc - half - pad, xc + half + pad)
        ax.set_ylim(pts[:, 1].min() - pad, pts[:, 1].max() + pad)
        ax.set_aspect("equal", adjustable="box")
        from matplotlib.ticker import MaxNLocator

        ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.set_xlabel("$x$ (m)")
        ax.set_ylabel("$z$ (m)")
        ax.scatter(A[:, 0], A[:, 1], marker="^", color="black", s=20)
        cables = [ax.plot([], [], linewidth=2.0, gid="cable")[0] for _ in A]
        box = {"facecolor": "white", "alpha": 0.7, "edgecolor": "none", "pad": 0.5}
        texts = [ax.text(0, 0, "", fontsize=6, bbox=box, zorder=5) for _ in A]
        (plat,) = ax.plot(
            [],
            [],
            marker="s",
            color=Palette()(record_label(record)),
            markersize=6,
            linestyle="none",
        )
        (targ,) = ax.plot([], [], marker="x", color="black", markersize=6, linestyle="none")
        targ.set_gid("target")
        clock = ax.set_title("", loc="left", pad=2)
        fig.colorbar(_Mappable(norm, cmap), ax=ax, label="tension (N)", shrink=0.8)

        def draw(n):
            k = idx[n]
            for j, (line, txt) in enumerate(zip(cables, texts, strict=True)):
                line.set_data([A[j, 0], P[k, 0]], [A[j, 1], P[k, 1]])
                line.set_color(cmap(norm(F[k, j])))
                mid = 0.5 * (A[j] + P[k])
                txt.set_position(mid)
                txt.set_text(f"{F[k, j]:.1f} N")
            plat.set_data([P[k, 0]], [P[k, 1]])
            targ.set_data([T[k, 0]], [T[k, 1]])
            clock.set_text(f"{record_label(record)}   t = {record.t[k]:.2f} s")
            return [*cables, *texts, plat, targ, clock]

        anim = FuncAnimation(fig, draw, frames=len(idx), interval=1000 / fps, blit=False)
    return anim


def _Mappable(norm, cmap):
    from matplotlib.cm import ScalarMappable

    return ScalarMappable(norm=norm, cmap=cmap)
