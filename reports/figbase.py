"""What every record figure shares: reading a record's series and labels, the limit intervals
and return (settle) instants, the axes helpers (spans, panel labels, ticks, limit shading, the
envelope band) and the one legend outside the axes (:class:`_Key`).

The figure rules these keep are in :mod:`reports.figures`' docstring.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from study.core.bands import BAND, BAND_ANGLE, dof_bands
from study.core.record import Record

from .style import (
    BAND_ALPHA,
    LIMIT_STYLE,
    MAX_SERIES,
    SHADE_ALPHA,
    SHADE_COLOR,
    TARGET_STYLE,
    Palette,
    figsize,
    text_length,
)

Records = Record | Sequence[Record] | Mapping[str, Record]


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


def settle_instants(rec: Record, band: float = BAND, band_angle: float = BAND_ANGLE) -> np.ndarray:
    """When each DOF is back within its band for good, s: the metric ``settle_<d>`` of
    :mod:`study.runs.metrics`, the one return time of every controller (the end of the last
    plant step with ``|x_d - xd_d| > band_d``; ``band_d``: ``band``, m, for a position,
    ``band_angle``, rad, for an angle of a rigid platform, :func:`study.core.bands.dof_bands`).

    The recovery time ``recovery_<d>`` ends at the same instant (it is the part of it after
    the last release of the limit), so the figures mark this one instant for every controller,
    whether or not its limit binds.

    Returns
    -------
    (n_dof,) array, s
        0 where the error never left the band (nothing to mark: the legend says "in band
        throughout"), NaN where it is outside at the end (not back: the legend says so).
    """
    n = rec.x.shape[1]
    out = np.full(n, np.nan)
    if rec.t.size == 0:
        return out
    dt = float((rec.meta or {}).get("dt") or (rec.t[1] - rec.t[0] if rec.t.size > 1 else 0.0))
    outside = np.abs(rec.error) > dof_bands(rec.meta, n, band, band_angle)[None, :]
    for d in range(n):
        k = np.flatnonzero(outside[:, d])
        if k.size == 0:
            out[d] = 0.0
        elif k[-1] < rec.t.size - 1:
            out[d] = float(rec.t[k[-1]] + dt)
    return out


#: The former name: the figures' return marks are the settle instants (see above).
recovery_instants = settle_instants


#: A curve within this of an earlier one (in the panel's unit: m or rad, mm or mrad on the
#: error panels) counts as lying on it: the resolution of ``max_err_<d>`` in the metrics
#: registry, 0.1 mm (0.1 mrad).
COINCIDE = 1e-4

#: How the k-th curve that lies on an earlier one is drawn (k = 1, 2, ...; the last repeats):
#: dashed, then dotted, then dash-dotted, over the earlier one, so both colours show.
_OVERLAY_STYLES = ((0, (4.0, 4.0)), (0, (1.2, 2.4)), (0, (5.0, 2.0, 1.2, 2.0)))


def _overlay_tol(arrays, floor: float) -> float:
    """How close two curves of a panel must be to count as one: ``floor`` (the metric's
    resolution), or 1 % of the panel's data span where that is more (what a reader cannot
    tell apart at the drawn scale: 0.3 mm on a 110 mm error)."""
    vals = [np.asarray(a, float)[np.isfinite(a)] for a in arrays]
    vals = [v for v in vals if v.size]
    if not vals:
        return floor
    span = max(float(v.max()) for v in vals) - min(float(v.min()) for v in vals)
    return max(floor, 0.01 * span)


class _Overlay:
    """The curves drawn on one panel, and how the next one is drawn if it lies on one of them
    within ``tol`` over its whole time range (rule: the first drawn stays solid, each later
    coinciding curve gets the next dash pattern of :data:`_OVERLAY_STYLES`)."""

    def __init__(self, tol: float) -> None:
        self.tol = tol
        self.curves: list[tuple[np.ndarray, np.ndarray]] = []
        self.repeats = 0

    def style(self, t: np.ndarray, y: np.ndarray) -> dict:
        t, y = np.asarray(t, float), np.asarray(y, float)
        on = any(_coincide(t, y, t0, y0, self.tol) for t0, y0 in self.curves)
        self.curves.append((t, y))
        if not on:
            return {}
        self.repeats += 1
        ls = _OVERLAY_STYLES[min(self.repeats, len(_OVERLAY_STYLES)) - 1]
        return {"linestyle": ls, "linewidth": 1.3}


def _coincide(t, y, t0, y0, tol: float) -> bool:
    ok = np.isfinite(y)
    if t.size == 0 or t0.size < 2 or not ok.any():
        return False
    y0i = np.interp(t[ok], t0, y0, left=np.nan, right=np.nan)
    both = np.isfinite(y0i)
    if both.sum() < 0.9 * ok.sum():
        return False
    return bool(np.max(np.abs(y[ok][both] - y0i[both])) <= tol)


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
    """The envelope band of DOF ``d`` (absolute positions, or the error band if ``relative``);
    returns its drawn lower and upper edges (None where there is no band)."""
    if not _has_band(rec, d):
        return None
    lo = rec.env_lower[sl, d] if relative else rec.absolute("env_lower")[sl, d]
    hi = rec.env_upper[sl, d] if relative else rec.absolute("env_upper")[sl, d]
    band = ax.fill_between(
        rec.t[sl], scale * lo, scale * hi, color=color, alpha=BAND_ALPHA, linewidth=0, zorder=1
    )
    band.set_gid("envelope")
    return scale * lo, scale * hi


def _proxy_line(**kw):
    from matplotlib.lines import Line2D

    return Line2D([], [], **kw)


def _proxy_patch(**kw):
    from matplotlib.patches import Patch

    return Patch(**kw)


#: The legend's words for a return mark (each controller's ``settle_<d>``, in its colour).
RETURN_KEY = "back in band for good"


class _Key:
    """What a figure's one legend explains: each controller's colour, then the line styles and
    shadings it used (in neutral grey, since they apply to every controller)."""

    def __init__(self) -> None:
        self.labels: dict[str, object] = {}
        self.styles: dict[str, object] = {}
        #: Return marks: label -> DOF names not back at the end / in the band throughout.
        self.not_back: dict[str, list[str]] = {}
        self.in_band: dict[str, list[str]] = {}
        self.dofs: set[str] = set()

    def controller(self, label: str, color: str, **line) -> None:
        self.labels.setdefault(label, _proxy_line(color=color, linewidth=1.2, **line))

    def overlaid(self, label: str, color: str, line: dict) -> None:
        """``label``'s curve lay on an earlier one: its legend line is drawn as its curve."""
        self.labels[label] = _proxy_line(color=color, **line)
        self.style(
            "dashed: on an earlier curve",
            _proxy_line(color="#555555", linestyle=(0, (4.0, 4.0)), linewidth=1.0),
        )

    def returned(self, label: str, dof: str, instant: float) -> None:
        """Note a controller's return on DOF ``dof`` (its settle instant, s, NaN not back)."""
        self.dofs.add(dof)
        if np.isnan(instant):
            self.not_back.setdefault(label, []).append(dof)
        elif instant <= 0.0:
            self.in_band.setdefault(label, []).append(dof)
        else:
            self.style(RETURN_KEY, _proxy_line(color="#555555", linestyle="-.", linewidth=0.8))

    def _who(self, which: dict[str, list[str]]) -> str:
        """The controllers of ``which``, per DOF where the figure has several ("all" where
        every controller of the legend is one): ``z: all`` or ``ENV, PD``."""
        per: dict[str, list[str]] = {}
        for lab, ds in which.items():
            for dof in ds:
                per.setdefault(dof, []).append(lab)
        labs = lambda ls: "all" if set(ls) >= set(self.labels) > set() else ", ".join(ls)  # noqa: E731
        if len(self.dofs) <= 1 or (
            set(per) == self.dofs and len({tuple(ls) for ls in per.values()}) == 1
        ):  # one DOF, or the same controllers on every DOF: said once
            return labs(next(iter(per.values())))
        return "; ".join(f"{dof}: {labs(ls)}" for dof, ls in per.items())

    def _notes(self) -> dict[str, object]:
        out = {}
        blank = _proxy_line(linestyle="none")
        if self.not_back:
            out[f"not back in band ({self._who(self.not_back)})"] = blank
        if self.in_band:
            out[f"in band throughout ({self._who(self.in_band)})"] = blank
        return out

    def style(self, name: str, handle) -> None:
        self.styles.setdefault(name, handle)

    def target(self) -> None:
        self.style("target", _proxy_line(**TARGET_STYLE))

    def band(self, owner: str, color: str, cut: bool = False) -> None:
        """``owner``'s envelope band, one entry however many panels draw it: "cut at 3x max
        |e|" when it is cut in any of them (a panel per DOF, each cut or not)."""
        name = "envelope band" if owner.lower() == "envelope" else f"{owner} envelope"
        cut_name = f"{name} (cut at 3x max |e|)"
        if cut_name in self.styles:
            return  # said cut by an earlier panel
        handle = _proxy_patch(color=color, alpha=BAND_ALPHA, linewidth=0)
        if cut and name in self.styles:  # an earlier panel's uncut entry, in its place
            self.styles = {(cut_name if k == name else k): v for k, v in self.styles.items()}
            return
        self.style(cut_name if cut else name, handle)

    def shading(self, several: bool) -> None:
        if several:
            self.style(
                "limit binds (strips)",
                _proxy_patch(color="#777777", alpha=0.85, linewidth=0),
            )
        else:
            self.style("limit binds", _proxy_patch(color=SHADE_COLOR, alpha=0.5, linewidth=0))

    def draw(self, fig: Figure, loc: str = "outside upper center") -> None:
        notes = self._notes()
        handles = [*self.labels.values(), *self.styles.values(), *notes.values()]
        names = [*self.labels, *self.styles, *notes]
        if not handles:
            return
        # As few rows as fit the width (each entry its text's length, measured, and ~0.35 in
        # for the handle and the spacing; an entry of two lines is as wide as its longer).
        # Matplotlib splits the entries into columns as np.array_split does, each column as
        # wide as its longest entry: one long entry widens its whole column.
        entry = np.array(
            [max(text_length(t, "legend.fontsize") for t in n.split("\n")) + 0.35 for n in names]
        )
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


def _shade_all(ax: Axes, recs: Mapping[str, Record], d: int, palette: Palette, key: _Key) -> None:
    """The limit shading of every record on one axes (after its y limits are final)."""
    several = len(recs) > 1
    if several and _binds_anywhere(recs, d):
        _reserve_strips(ax, len(recs))
    for i, (label, rec) in enumerate(recs.items()):
        if _shade_limits(ax, rec, d, palette(label), i, len(recs)):
            key.shading(several)
