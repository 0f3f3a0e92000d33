"""At-a-glance figures from ``summary.csv`` rows (no records needed): who deviates more, who
returns sooner, and by how much.

- :func:`plot_glance`: one case, every controller's max |e| and return time as a dot chart,
  the reference controller (ENV) highlighted with a vertical line through its value and each
  other controller's difference to it printed beside its dot.
- :func:`plot_headroom_map`: who wins on error and on return time, reference vs each other
  controller, over the box headroom: a map whose cells are the signed margins.
- :func:`plot_trend`: the study's trend claims, the metric along each claim's cases with every
  step coloured by whether it goes the claimed way.

Figures are returned, never written. Values in: metres and seconds as in the summary; shown in
mm and s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.colors import ListedColormap, TwoSlopeNorm
from matplotlib.figure import Figure
from matplotlib.ticker import ScalarFormatter

from .claimrows import _num
from .style import DOUBLE, Palette, style, text_length

__all__ = ["plot_glance", "plot_headroom_map", "plot_trend", "GlanceMetric", "margin_floor"]

#: (column, axis label, scale to display unit, unit)
GlanceMetric = tuple[str, str, float, str]

_WIN, _LOSE = "#0072B2", "#D55E00"  # reference better / worse (Okabe-Ito blue, vermillion)
#: A difference within the claim's margin: "equal within the margin" (its text; a map's cell).
TIE_GREY, TIE_CELL = "#777777", "#DDDDDD"


def _margin_parts(col: str, margins: Mapping[str, Sequence[float]] | None) -> tuple[float, float]:
    """(abs, rel) of a column's margin, summary units; default the resolution and 1 %."""
    if margins and col in margins:
        a, r = margins[col]
        return float(a), float(r)
    from study.core.resolution import resolution_of

    return resolution_of(col).resolution, 0.01


def margin_floor(
    col: str,
    values: Sequence[float] | np.ndarray,
    margins: Mapping[str, Sequence[float]] | None = None,
    scale: float = 1.0,
) -> float:
    """The largest margin of practical equivalence among a column's ``values`` (display units:
    the summary's times ``scale``): ``max(abs * scale, rel * max |v|)``, the claim's margin of
    the column where ``margins`` has it, else the metric's resolution and 1 %
    (:func:`_margin_parts`). Two values closer than this are "equal within the margin"; an
    axis of them spans at least 2 of it, so that such a difference never reads as a result."""
    m_abs, m_rel = _margin_parts(col, margins)
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    big = float(np.abs(v).max()) if v.size else 0.0
    return max(m_abs * scale, m_rel * big)


def _plain(ax, axis: str = "x") -> None:
    fmt = ScalarFormatter(useOffset=False)
    fmt.set_scientific(False)
    (ax.xaxis if axis == "x" else ax.yaxis).set_major_formatter(fmt)


def _diff_text(d: float, unit: str) -> str:
    if math.isnan(d):
        return ""
    if math.isinf(d):
        return "never back" if d > 0 else "ref. never back"
    if abs(d) < 0.01:  # a few micrometres: significant digits, never "-0.00 mm"
        return f"{d:+.1g} {unit}"
    digits = 2 if abs(d) < 10 else 1
    return f"{d:+.{digits}f} {unit}"


def _glance_span(col: str, finite: np.ndarray, margins, scale: float) -> tuple:
    """(lo, hi, span, floor): the data's range widened by the largest margin on each side."""
    lo, hi = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
    floor = margin_floor(col, finite, margins, scale)  # the largest margin here
    span = hi - lo if hi > lo else max(abs(hi), 1.0) * 0.05
    # Never zoom a difference within the margin into a result: at least one margin
    # beyond the data on each side (2 margins over the axis around the data).
    lo, hi = lo - floor, hi + floor
    return lo, hi, max(span, hi - lo), floor


#: The gap between a row's marker (or the reference's line) and its label, pt: in points,
#: so that a panel widened for a long label (:func:`_fit_labels`) keeps it.
LABEL_GAP = 5.0


def _beside(ax, x: float, yi: float, txt: str, color: str | None = None) -> None:
    """A row's label, :data:`LABEL_GAP` right of the data x ``x``."""
    from matplotlib.transforms import ScaledTranslation

    gap = ScaledTranslation(LABEL_GAP / 72, 0, ax.figure.dpi_scale_trans)
    ax.text(x, yi, txt, va="center", fontsize=6, color=color, transform=ax.transData + gap)


def _difference_text(ax, v, ref_v, yi, col, unit, margins, scale, x_right) -> None:
    """The difference of one controller's value to the reference's, beside its dot; grey
    "equal within the margin" inside the margin of practical equivalence."""
    d = v - ref_v
    within = margin_floor(col, (v, ref_v), margins, scale)
    if abs(d) <= within:  # inside the margin of practical equivalence: a tie
        txt, col_t = "equal within the margin", TIE_GREY
    else:
        txt, col_t = _diff_text(d, unit), (_WIN if d > 0 else _LOSE)
    _beside(ax, x_right, yi, txt, col_t)


def _status(row: Mapping) -> str:
    """A run's end: ``"ok"``, or how it stopped (``"diverged"``, ``"hit_floor"`` ...)."""
    return str(row.get("status") or "ok")


def _failed_text(
    ax, x: float, yi: float, status: str, ref: tuple[str, str], head: str = ""
) -> None:
    """The text beside a row where the run or the reference ``ref`` (label, status) failed:
    the claims' rule, a run that failed loses and two that failed tie
    (:func:`reports.claimeval`), never a difference of what it measured until it stopped.
    Blue: the reference wins; vermillion: it loses; grey: both failed. ``head`` goes first
    (``"never back; "``: a run that finished without a value still wins)."""
    from .claimtypes import STATUS_WORDS

    def words(st: str) -> str:
        return STATUS_WORDS.get(st, st.replace("_", " "))

    _, ref_status = ref
    if status != "ok" and ref_status != "ok":
        txt, col = "both failed: tie", TIE_GREY
    elif status != "ok":
        txt, col = f"{words(status)}: loses", _WIN
    else:
        txt, col = f"wins: ref. {words(ref_status)}", _LOSE
    _beside(ax, x, yi, head + txt, col)


def _glance_panel(ax, metric: GlanceMetric, runs, reference: str, palette, margins) -> None:
    """One metric's dot chart: a row per run, the reference's value dashed, the differences
    to it printed; a run without a value an open "never" marker at the right; a run that
    failed a cross at what it measured until it stopped (at the right if nothing), its row
    labelled as lost, never as a difference."""
    col, xlabel, scale, unit = metric
    n = len(runs)
    y = np.arange(n)[::-1]
    vals = np.array([_num(r.get(col)) * scale for _, r in runs])
    ref_i = next((i for i, (lab, _) in enumerate(runs) if lab == reference), None)
    ref_v = vals[ref_i] if ref_i is not None else math.nan
    ref_st = _status(runs[ref_i][1]) if ref_i is not None else "ok"
    lo, hi, span, floor = _glance_span(col, vals[np.isfinite(vals)], margins, scale)
    # Room on the right for the difference labels and the "never" markers (a longer label
    # widens it: _fit_labels).
    x0, x1 = lo - 0.08 * span, hi + 0.55 * span
    never_x = hi + 0.12 * span
    if math.isfinite(ref_v):
        ax.axvline(ref_v, color=palette(reference), lw=0.9, ls="--", zorder=1)
    for yi, (lab, row), v in zip(y, runs, vals, strict=True):
        c, st, is_ref = palette(lab), _status(row), lab == reference
        xv = v if math.isfinite(v) else never_x
        if st != "ok":  # its own marker: a cross where it stopped
            ax.plot([xv], [yi], "x", ms=5, mew=1.2, color=c, zorder=3)
        elif math.isfinite(v):
            ax.plot([v], [yi], "o", ms=5 if is_ref else 4, color=c, zorder=3)
        else:
            ax.plot([never_x], [yi], "o", ms=4, color=c, mfc="white", mec=c, zorder=3)
        if st == "ok" and not math.isfinite(v):
            if not is_ref and ref_st != "ok":  # never back, yet it finished: the claims' win
                _failed_text(ax, never_x, yi, st, (reference, ref_st), "never back; ")
            else:
                _beside(ax, never_x, yi, "never")
            continue
        if is_ref:
            continue
        x_right = max(xv, ref_v if math.isfinite(ref_v) else xv)
        if st != "ok" or ref_st != "ok":
            _failed_text(ax, x_right, yi, st, (reference, ref_st))
        elif math.isfinite(ref_v):
            _difference_text(ax, v, ref_v, yi, col, unit, margins, scale, x_right)
    ax.set_xlim(x0, x1)
    # The y axis is categorical: its span is the rows (one row fills none of it).
    ax._min_span = {"y": n + 0.4}
    if hi - lo - 2 * floor < 0.25 * (x1 - x0):  # widened by the margin: declared
        ax._min_span["x"] = x1 - x0
    ax.set_xlabel(xlabel)
    _plain(ax)
    ax.grid(axis="y", color="#EEEEEE", lw=0.5)


def plot_glance(
    runs: Sequence[tuple[str, Mapping]],
    metrics: Sequence[GlanceMetric],
    reference: str,
    *,
    palette: Palette | None = None,
    title: str | None = None,
    margins: Mapping[str, Sequence[float]] | None = None,
) -> Figure:
    """A dot chart per metric: one row per controller, the reference highlighted.

    A difference to the reference within the margin of practical equivalence reads "equal
    within the margin" (grey), never "better"; the axis spans at least 2 margins beyond the
    data, so that such a difference is never zoomed into a result.

    Parameters
    ----------
    runs : sequence of (label, summary row)
        One run per controller, top to bottom.
    metrics : sequence of (column, axis label, scale, unit)
        E.g. ``("max_err_z", "max |e_z| (mm)", 1e3, "mm")``. A NaN value (e.g. never back
        within the band) is drawn as an open marker at the right edge, labelled "never".
    reference : str
        The label every difference is taken against (drawn first, in bold).
    margins : mapping column -> (abs, rel), optional
        The margin of a column's differences, in the summary's unit, as a claim on it has
        (``ClaimSpec.margin_parts``): ``max(abs, rel * max(|a|, |b|))``. Default (a column
        not listed): the metric's resolution (:mod:`study.core.resolution`) and 1 %.
    """
    palette = palette or Palette()
    labels = [lab for lab, _ in runs]
    n = len(labels)
    # A metric no controller has a value of (nobody ever back within the band) gets no panel:
    # a row of "never" markers on a made-up axis says nothing the caption cannot.
    metrics = [
        m for m in metrics if any(math.isfinite(_num(r.get(m[0]))) for _, r in runs)
    ] or list(metrics[:1])
    with style():
        # The rows' height holds the y label along it (one row alone is shorter than
        # "controller" set vertically: the label would run off the figure).
        rows_h = max(0.17 * n, text_length("controller", "axes.labelsize"))
        fig = Figure(figsize=(DOUBLE, 0.55 + rows_h), layout="constrained")
        axes = fig.subplots(1, len(metrics), sharey=True, squeeze=False)[0]
        for k, (ax, metric) in enumerate(zip(axes, metrics, strict=True)):
            _glance_panel(ax, metric, runs, reference, palette, margins)
            if len(metrics) > 1:
                ax.set_title(f"({chr(97 + k)})", loc="left", fontsize=8)
        axes[0].set_yticks(np.arange(n)[::-1], labels)
        axes[0].set_ylabel("controller")
        for t in axes[0].get_yticklabels():
            if t.get_text() == reference:
                t.set_fontweight("bold")
        axes[0].set_ylim(-0.7, n - 0.3)  # n + 0.4 rows: the declared y span
        if title:
            fig.suptitle(title, fontsize=8)
        _fit_labels(fig, axes)
    return fig


def _fit_labels(fig: Figure, axes, pad: float = 3.0) -> None:
    """Widen each panel's x range on the right until its row labels end inside it, ``pad``
    px short of its edge ("never back; wins: ref. ended in a controller error" is longer
    than the room a difference takes). A label starts ``g`` px right of a data x ``xs`` and
    is ``w`` px wide: with the range ``[x0, X]`` over ``W`` px it ends inside when ``X >= x0
    + (xs - x0) W / (W - pad - w - g)``. Twice: the layout moves the panels as ticks change."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)  # a canvas to measure on (savefig picks its own per format)
    for _ in range(2):
        fig.get_layout_engine().execute(fig)
        renderer = fig.canvas.get_renderer()
        for ax in axes:
            box = ax.get_window_extent(renderer)
            x0, x1 = ax.get_xlim()
            need = x1
            for t in ax.texts:
                ext = t.get_window_extent(renderer)
                xs = t.get_position()[0]
                off = ext.x0 - ax.transData.transform((xs, 0.0))[0]  # its gap, px
                room = box.width - pad - ext.width - off
                if room > 0:
                    need = max(need, x0 + (xs - x0) * box.width / room)
            if need > x1:
                ax.set_xlim(x0, need)
                if "x" in getattr(ax, "_min_span", {}):
                    ax._min_span["x"] = need - x0  # the declared span: the widened one


def plot_headroom_map(
    headroom: Sequence[float],
    designs: Sequence[str],
    margins: Sequence[np.ndarray],
    titles: Sequence[str],
    units: Sequence[str],
    reference: str,
    within: Sequence[np.ndarray] | None = None,
) -> Figure:
    """Who wins, the reference or each design, over the box headroom: one map per metric.

    A cell whose difference is within the claim's margin of practical equivalence is a tie:
    drawn grey and written "equal" (as :func:`plot_glance` writes "equal within the margin"),
    never a shade of a win.

    Parameters
    ----------
    headroom : (H,) N, the upward headroom of the box above the weight (columns)
    designs : (D,) labels (rows)
    margins : per metric a (D, H) array, signed so that > 0 = the reference wins, in the
        display unit (mm, s); NaN = no data (e.g. neither came back).
    within : per metric a (D, H) array, optional
        Each cell's margin of practical equivalence, display unit (:func:`margin_floor` of
        the two values); default none (no cell is a tie).
    """
    with style():
        fig = Figure(figsize=(DOUBLE, 0.9 + 0.22 * len(designs)), layout="constrained")
        axes = fig.subplots(1, len(margins), squeeze=False, sharey=True)[0]
        for k, (ax, m, title, unit) in enumerate(zip(axes, margins, titles, units, strict=True)):
            m = np.asarray(m, float)
            w = np.zeros_like(m) if within is None else np.asarray(within[k], float)
            tie = np.isfinite(m) & (np.abs(m) <= np.nan_to_num(w, nan=-1.0))
            shown = np.where(tie, np.nan, m)  # the colour scale is of the results only
            vmax = np.nanmax(np.abs(shown)) if np.isfinite(shown).any() else 1.0
            vmax = vmax if vmax > 0 else 1.0
            im = ax.imshow(
                shown,
                cmap="RdBu_r",
                norm=TwoSlopeNorm(0.0, -vmax, vmax),
                aspect="auto",
                interpolation="nearest",
            )
            if tie.any():
                grey = ListedColormap([TIE_CELL])
                ax.imshow(np.where(tie, 0.0, np.nan), cmap=grey, aspect="auto",
                          interpolation="nearest")  # fmt: skip
            for (i, j), v in np.ndenumerate(m):
                txt = "-" if not np.isfinite(v) else ("0" if abs(v) < 0.01 else f"{v:+.2g}")
                dark = np.isfinite(v) and not tie[i, j] and abs(v) > 0.6 * vmax
                ax.text(
                    j,
                    i,
                    "equal" if tie[i, j] else txt,
                    ha="center",
                    va="center",
                    fontsize=5.5,
                    color="white" if dark else "black",
                )
            ax.set_xticks(range(len(headroom)), [f"{h:g}" for h in headroom], fontsize=6)
            ax.set_yticks(range(len(designs)), designs, fontsize=6)
            ax.set_xlabel("upward headroom of the box above the weight (N)", fontsize=7)
            ax.set_title(f"({chr(97 + k)}) {title}", loc="left", fontsize=7)
            cb = fig.colorbar(im, ax=ax, shrink=0.9, pad=0.01)
            cb.set_label(f"{reference} better by ({unit})", fontsize=6)
            cb.ax.tick_params(labelsize=5)
        axes[0].set_ylabel("controller", fontsize=7)
    return fig


def plot_trend(
    claims: Sequence[Mapping],
    *,
    ncols: int = 3,
) -> Figure:
    """Trend claims at a glance: per claim and setting, the metric along the claim's cases, each
    step coloured by its outcome (blue: in the claimed direction, vermillion: against it, grey:
    a tie, missing or not applicable).

    Parameters
    ----------
    claims : sequence of mappings
        One per panel: ``title`` (str), ``ylabel`` (str, with unit), ``cases`` (the ``over``
        labels, in order), ``values`` (one per case, display unit; NaN = no value, inf = never
        back), ``outcomes`` (one per step: ``"holds"``, ``"fails"``, ``"tie"``, ``"missing"``,
        ``"not applicable"``); optional ``setting`` (a second title line) and ``tolerance``
        (display unit: the y range spans at least 10 tolerances, so that a tie looks flat).

    Returns
    -------
    Figure
        ``ncols`` panels per row, at IEEE double-column width; panels labelled (a), (b), ...
    """
    n = len(claims)
    if n == 0:
        raise ValueError("plot_trend: no trend to draw")
    nc = min(ncols, n)
    nr = math.ceil(n / nc)
    colors = {"holds": _WIN, "fails": _LOSE}
    with style():
        fig = Figure(figsize=(DOUBLE, 0.35 + 1.55 * nr), layout="constrained")
        axes = fig.subplots(nr, nc, squeeze=False)
        for k, ax in enumerate(axes.flat):
            if k >= n:
                ax.remove()  # no empty panels
                continue
            c = claims[k]
            vals = np.array([_num(v) for v in c["values"]], dtype=float)
            x = np.arange(len(vals))
            finite = vals[np.isfinite(vals)]
            lo, hi = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
            span = hi - lo if hi > lo else max(abs(hi), 1e-12) * 0.1
            floor = 10 * float(c.get("tolerance") or 0.0)
            if span < floor:  # ties drawn flat: the range is at least 10 tolerances
                mid = 0.5 * (lo + hi)
                lo, hi, span = mid - floor / 2, mid + floor / 2, floor
            top = hi + 0.15 * span  # where "never" is drawn
            shown = np.where(np.isinf(vals), top, vals)
            for i, out in enumerate(c["outcomes"]):
                a, b = shown[i], shown[i + 1]
                if math.isfinite(a) and math.isfinite(b):
                    ax.plot([i, i + 1], [a, b], lw=1.6, color=colors.get(out, "#999999"), zorder=2)
            for xi, v, s in zip(x, vals, shown, strict=True):
                if np.isinf(v):
                    ax.plot([xi], [s], "o", ms=4, mfc="white", mec="black", zorder=3)
                    ax.annotate("never", (xi, s), textcoords="offset points", xytext=(0, 4),
                                ha="center", fontsize=5.5)  # fmt: skip
                elif math.isfinite(v):
                    ax.plot([xi], [v], "o", ms=3.5, color="black", zorder=3)
            ax.set_xticks(x, list(c["cases"]), rotation=20 if len(x) > 3 else 0, ha="right"
                          if len(x) > 3 else "center")  # fmt: skip
            ax.tick_params(labelsize=6)
            ax.set_xlim(-0.3, len(x) - 0.7)
            ax.set_ylim(lo - 0.12 * span, top + 0.18 * span)
            _plain(ax, "y")
            ax.set_ylabel(c["ylabel"], fontsize=6.5)
            title = f"({chr(97 + k)}) {c['title']}"
            if c.get("setting"):
                title += f"\n{c['setting']}"
            ax.set_title(title, loc="left", fontsize=6.5)
    return fig
