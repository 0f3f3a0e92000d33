"""Two-key grid sweeps in the report: the main metric over the grid as a heat map, the grid
points the per-point figures show, and sentences on what the map says.

A study whose ``sweep.grid`` has exactly two keys with two or more values each (a controller
gain x a limit level, say) gets:

- :func:`heatmap_payload` / :func:`plot_grid_heatmap`: one panel per controller (per rig,
  case and any other swept setting, as the report groups runs), the metric's value in each
  cell on one colour scale shared by every panel (a labelled colour bar), the keys on the axes
  with ticks at the swept values (a log axis where the values are log-spaced), failed runs as
  grey hatched cells named by status in the legend, each cell's value printed when the cells
  are large enough to read;
- :func:`pick_points`: when the grid has more points than the report draws per-point figures
  for, the points that show its range (the best, worst and median by the main metric, the
  centre and the corners), each with the rule that picked it;
- :func:`grid_sentences`: where the metric is lowest and highest, how it moves along each
  key, which runs failed, which controller is lowest per cell - numbers from the runs.

Summary rows in, plain data (picklable: the report draws figures in worker processes) and
figures out; nothing here touches disk. Metric values are in the summary's unit (m, s) and
shown in the display unit the payload names (mm for metres).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.colors import LogNorm, Normalize, to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle
from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

from .claimrows import _num, fmt_value  # _num: a summary cell as a number (NaN for text)
from .style import DOUBLE, SINGLE, style

__all__ = [
    "grid_keys",
    "grid_axis",
    "heatmap_payload",
    "plot_grid_heatmap",
    "pick_points",
    "pick_rule",
    "grid_sentences",
    "MAX_HEAT_PANELS",
    "CMAP",
]

#: Panels per heat-map figure at most (the rest go to a second figure, and so on).
MAX_HEAT_PANELS = 6
#: Panels per row of a heat-map figure.
HEAT_COLUMNS = 3
#: The colour map: perceptually uniform and colour-blind safe; dark = low.
CMAP = "viridis"
#: A log colour scale when the positive values span at least this factor.
LOG_COLOR_SPAN = 100.0
#: A cell's value is printed when the cell is at least this large (in): 4 digits at 5.5 pt.
MIN_CELL_W, MIN_CELL_H = 0.34, 0.15
#: Hatches of the failed cells, one per distinct status (in order of appearance).
HATCHES = ("////", "xxxx", "\\\\\\\\", "....", "++++")
FAILED_FACE, FAILED_EDGE = "#DDDDDD", "#888888"


# ---------------------------------------------------------------------------- the grid
def grid_keys(config: Mapping) -> list[str]:
    """The two keys of a two-key ``sweep.grid`` (each with at least two values), in the
    study's order; ``[]`` for any other sweep (one key, three, a zip or cases only)."""
    grid = ((config or {}).get("sweep") or {}).get("grid") or {}
    keys = [k for k, v in grid.items() if isinstance(v, list) and len(v) >= 2]
    return keys if len(keys) == 2 else []


def _tick(v: float) -> str:
    """A swept value as a tick label: ``1600``, ``0.25``, ``1e6`` (never ``1.6e+03``)."""
    return fmt_value(float(v), big=1e5)


def _spacing(xs: Sequence[float]) -> str:
    """ "log" for positive values evenly spaced in log (spanning a factor of 10 or more),
    "linear" for evenly spaced ones, else "category" (equal cells in the given order)."""
    xs = sorted(xs)
    if len(xs) < 2:
        return "category"
    d = np.diff(xs)
    if (d <= 0).any():
        return "category"
    lin = float(d.max() / d.min())
    if xs[0] > 0 and xs[-1] / xs[0] >= 10:
        dl = np.diff(np.log(xs))
        if float(dl.max() / dl.min()) <= min(lin, 2.0):
            return "log"
    return "linear" if lin <= 2.0 else "category"


def grid_axis(rows: Sequence[Mapping], key: str, dof_names: Sequence[str] | None = None) -> dict:
    """One axis of the heat map: the key's swept values over ``rows`` and how to draw them.

    Parameters
    ----------
    rows : summary rows (those without a value of ``key`` are ignored)
    key : str
        The summary column (``controller.params.kp``, ``PD:controller.params.kp``).
    dof_names : sequence of str, optional
        The rig's DOF names, for a list-valued key (``limits.box.upper`` = ``[5.2]``): its
        label then reads "... on z".

    Returns
    -------
    dict
        ``key``; ``cells``: the values as the summary has them (``repr`` of each, in order);
        ``pos``: the cell centres along the axis; ``ticks``: their labels; ``scale``: "log",
        "linear" or "category"; ``numeric``; ``label``: the axis label (words and unit);
        ``short``: the key's last part (``kp``); ``words``: the label's words for a sentence
        ("the position gain kp"); ``unit``.
    """
    from .labels import human_label, unit_of
    from .sweepjobs import _x_values

    seen: dict[str, Any] = {}
    for r in rows:
        v = r.get(key)
        if v is not None and repr(v) not in seen:
            seen[repr(v)] = v
    raw = list(seen.values())
    xs, suffix, numeric = _x_values(raw)
    words_key = key
    if suffix:  # one element of a list-valued key moves: "limits.box.upper[0]"
        words_key = key + suffix
    try:
        label = human_label(words_key, dof_names=dof_names)
    except Exception:  # a key the schema does not know: its last part
        label = words_key.rsplit(".", 1)[-1]
    unit = unit_of(key)
    scale = _spacing(xs) if numeric else "category"
    order = sorted(range(len(raw)), key=lambda i: xs[i]) if numeric else list(range(len(raw)))
    xs = [xs[i] for i in order]
    raw = [raw[i] for i in order]
    if numeric:
        ticks = [_tick(x) for x in xs]
    else:
        ticks = [str(v) if len(str(v)) <= 14 else str(v)[:12] + ".." for v in raw]
    pos = xs if scale != "category" else [float(i) for i in range(len(raw))]
    short = key.split(":", 1)[-1].rsplit(".", 1)[-1]
    words = label.rsplit(" (", 1)[0] if unit else label
    sym, sep, rest = words.partition(": ")
    words = f"the {rest} {sym}" if sep else f"the {words[:1].lower()}{words[1:]}"
    return {
        "key": key,
        "cells": [repr(v) for v in raw],
        "pos": [float(p) for p in pos],
        "ticks": ticks,
        "scale": scale,
        "numeric": bool(numeric),
        "label": label,
        "short": short,
        "words": words,
        "unit": unit,
    }


def _edges(pos: Sequence[float], scale: str) -> np.ndarray:
    """Cell edges around the centres ``pos``: midpoints (in log for a log axis), the outer
    ones half a step beyond."""
    c = np.log10(pos) if scale == "log" else np.asarray(pos, float)
    mid = 0.5 * (c[1:] + c[:-1])
    e = np.concatenate(([c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]))
    return 10**e if scale == "log" else e


def heatmap_payload(
    rows: Sequence[Mapping],
    keys: Sequence[str],
    metric: tuple[str, str, float],
    *,
    label_key: str | None = "label",
    status_key: str | None = "status",
    group_keys: Sequence[str] = (),
    dof_names: Sequence[str] | None = None,
) -> dict | None:
    """The heat map's data from summary rows: per panel, the metric at each grid cell.

    Parameters
    ----------
    rows : summary rows of one rig (every run of the study on it)
    keys : (x key, y key), summary columns
    metric : (column, label with display unit, scale to the display unit)
        E.g. ``("max_err_z", "max |e_z| (mm)", 1e3)``.
    group_keys : columns that split the runs into panels besides the controller label (the
        case, the other swept keys); the seed does not: a cell's value is the mean over its
        seeds.

    Returns
    -------
    dict or None
        ``x``, ``y`` (:func:`grid_axis`), ``metric``: {column, label, scale}, ``panels``: a
        list of {``title``, ``values``: (ny, nx) nested lists in the display unit, NaN where
        no finished run has a value; ``status``: (ny, nx) "ok", a failed status
        ("hit_floor"; several joined by "+"), or "" (no run); ``runs``: runs per cell;
        ``ids``: run ids per cell}; ``seeds``: the most runs in a cell; ``split``: the
        group keys' short names; ``unswept``: the labels that do not sweep both keys (no
        panel). None when no label varies over both keys.
    """
    col, mlabel, scale = metric
    kx, ky = keys
    ax_x, ax_y = grid_axis(rows, kx, dof_names), grid_axis(rows, ky, dof_names)
    ix = {c: i for i, c in enumerate(ax_x["cells"])}
    iy = {c: i for i, c in enumerate(ax_y["cells"])}
    groups: dict[tuple, list[Mapping]] = {}
    for r in rows:
        lab = str(r.get(label_key) or "run") if label_key else "run"
        groups.setdefault((lab, *(repr(r.get(g)) for g in group_keys)), []).append(r)
    panels = []
    most = 1
    unswept: list[str] = []
    for gkey, grows in groups.items():
        if any(len({repr(r.get(k)) for r in grows if r.get(k) is not None}) < 2 for k in keys):
            unswept.append(gkey[0])  # this label does not sweep both (a key aimed at another)
            continue
        cells: dict[tuple[int, int], list[Mapping]] = {}
        for r in grows:
            j, i = ix.get(repr(r.get(kx))), iy.get(repr(r.get(ky)))
            if i is not None and j is not None:
                cells.setdefault((i, j), []).append(r)
        ny, nx = len(ax_y["cells"]), len(ax_x["cells"])
        values = [[math.nan] * nx for _ in range(ny)]
        status = [[""] * nx for _ in range(ny)]
        runs = [[0] * nx for _ in range(ny)]
        ids: list[list[list[str]]] = [[[] for _ in range(nx)] for _ in range(ny)]
        for (i, j), rs in cells.items():
            runs[i][j] = len(rs)
            most = max(most, len(rs))
            ids[i][j] = [str(r.get("id") or "") for r in rs]
            st = [str(r.get(status_key) or "ok") if status_key else "ok" for r in rs]
            bad = list(dict.fromkeys(s for s in st if s != "ok"))
            if bad:  # one failed seed makes the cell not comparable: it is drawn as failed
                status[i][j] = "+".join(bad)
                continue
            status[i][j] = "ok"
            vals = [_num(r.get(col)) for r in rs]
            if all(math.isfinite(v) for v in vals):
                values[i][j] = float(np.mean(vals)) * scale
        # The case by its label (as the report names cases), other settings as key=value.
        extra = [
            _cell_word(v) if g.lower() == "case" else f"{g.rsplit('.', 1)[-1]}={_cell_word(v)}"
            for g, v in zip(group_keys, (grows[0].get(g) for g in group_keys), strict=True)
            if v not in (None, "")
        ]
        panels.append(
            {
                "title": ", ".join([gkey[0], *extra]),
                "label": gkey[0],
                "setting": list(gkey[1:]),
                "values": values,
                "status": status,
                "runs": runs,
                "ids": ids,
            }
        )
    if not panels:
        return None
    drawn = {p["label"] for p in panels}
    return {
        "x": ax_x,
        "y": ax_y,
        "metric": {"column": col, "label": mlabel, "scale": scale},
        "panels": panels,
        "seeds": most,
        "split": [g.rsplit(".", 1)[-1] for g in group_keys],
        "unswept": [lab for lab in dict.fromkeys(unswept) if lab not in drawn],
    }


def _cell_word(v) -> str:
    s = str(v)
    return s if len(s) <= 24 else s[:22] + ".."


# ---------------------------------------------------------------------------- the figure
def _value_text(v: float) -> str:
    """A cell's value in at most 6 characters: 1028, 449, 12.3, 0.853, 0.0064, 2.2e-4."""
    if v == 0:
        return "0"
    if abs(v) >= 1e4 or abs(v) < 1e-3:
        m, e = f"{v:.1e}".split("e")
        return f"{m.rstrip('0').rstrip('.')}e{int(e)}"
    if abs(v) < 1e-2:
        return f"{v:.2g}"  # 0.0064: as long as 0.0126 is
    return f"{v:.0f}" if abs(v) >= 1e3 else f"{v:.3g}"


def _norm(values: np.ndarray):
    """The shared colour scale: log when the positive values span :data:`LOG_COLOR_SPAN`."""
    fin = values[np.isfinite(values)]
    if fin.size == 0:
        return Normalize(0.0, 1.0)
    lo, hi = float(fin.min()), float(fin.max())
    if lo > 0 and hi / lo >= LOG_COLOR_SPAN:
        return LogNorm(lo, hi)
    if hi == lo:
        pad = abs(hi) * 0.05 or 1.0
        lo, hi = lo - pad, hi + pad
    return Normalize(lo, hi)


def _dark(rgb) -> bool:
    r, g, b = to_rgb(rgb)
    return 0.2126 * r + 0.7152 * g + 0.0722 * b < 0.5


def _set_axis(ax, axis: dict, which: str, edges: np.ndarray, max_labels: int) -> None:
    """Scale, limits and ticks at the swept values (every k-th labelled when crowded)."""
    a = ax.xaxis if which == "x" else ax.yaxis
    if axis["scale"] == "log":
        (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    (ax.set_xlim if which == "x" else ax.set_ylim)(edges[0], edges[-1])
    k = max(1, math.ceil(len(axis["pos"]) / max(2, max_labels)))
    labels = [t if n % k == 0 else "" for n, t in enumerate(axis["ticks"])]
    (ax.set_xticks if which == "x" else ax.set_yticks)(axis["pos"], labels)
    a.set_minor_locator(NullLocator())


def plot_grid_heatmap(payload: Mapping, *, annotate: bool | None = None) -> Figure:
    """The main metric over a two-key grid: one panel per controller, a shared colour scale.

    Parameters
    ----------
    payload : mapping
        As :func:`heatmap_payload` returns it (at most :data:`MAX_HEAT_PANELS` panels).
    annotate : bool, optional
        Print each cell's value; default: when the cells are at least
        :data:`MIN_CELL_W` x :data:`MIN_CELL_H` in.

    Returns
    -------
    Figure
        Single column for one panel, else double column with :data:`HEAT_COLUMNS` panels a
        row; the colour bar on the right, labelled with the metric and its unit; a legend
        below for the failed cells (a hatch per status) and the cells without a run. Cells are
        a ``QuadMesh`` (``gid="heatmap"``) whose masked array holds the values; failed and
        empty cells are ``Rectangle`` patches with ``gid`` "failed" / "missing".
    """
    panels = list(payload["panels"])
    if not panels:
        raise ValueError("plot_grid_heatmap: no panel to draw")
    if len(panels) > MAX_HEAT_PANELS:
        raise ValueError(f"plot_grid_heatmap: at most {MAX_HEAT_PANELS} panels a figure")
    ax_x, ax_y, met = payload["x"], payload["y"], payload["metric"]
    nx, ny = len(ax_x["pos"]), len(ax_y["pos"])
    n = len(panels)
    ncols = min(n, HEAT_COLUMNS)
    nrows = math.ceil(n / ncols)
    width = SINGLE if n == 1 else DOUBLE
    # Room taken by the y label and ticks (left) and the colour bar (right), in.
    panel_w = (width - 0.75 - 0.7) / ncols
    panel_h = min(2.4, max(1.2, 0.22 * ny + 0.3))
    stack = np.array([np.asarray(p["values"], float) for p in panels])
    statuses = list(dict.fromkeys(
        s for p in panels for row in p["status"] for s in row if s not in ("ok", "")
    ))  # fmt: skip
    hatch = {s: HATCHES[k % len(HATCHES)] for k, s in enumerate(statuses)}
    empty = any(s == "" for p in panels for row in p["status"] for s in row)
    no_value = any(
        s == "ok" and not math.isfinite(v)
        for p in panels
        for srow, vrow in zip(p["status"], p["values"], strict=True)
        for s, v in zip(srow, vrow, strict=True)
    )
    legend = bool(statuses) or empty or no_value
    height = nrows * (panel_h + 0.45) + 0.35 + (0.25 if legend else 0.0)
    if annotate is None:
        annotate = panel_w / nx >= MIN_CELL_W and panel_h / ny >= MIN_CELL_H
    # One scale for every figure of the rig when the payload gives it ("range"), else these.
    rng = payload.get("range")
    norm = _norm(np.asarray(rng, float) if rng else stack)
    xe, ye = _edges(ax_x["pos"], ax_x["scale"]), _edges(ax_y["pos"], ax_y["scale"])
    with style():
        fig = Figure(figsize=(width, height), layout="constrained")
        axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
        mesh = None
        for k, ax in enumerate(axes.flat):
            if k >= n:
                ax.remove()  # no empty panels
                continue
            p = panels[k]
            vals = np.asarray(p["values"], float)
            mesh = ax.pcolormesh(
                xe, ye, np.ma.masked_invalid(vals), cmap=CMAP, norm=norm, shading="flat"
            )
            mesh.set_gid("heatmap")
            for i in range(ny):
                for j in range(nx):
                    # The cell's text sits at the swept values themselves (on a log axis
                    # the cell's geometric centre).
                    box = (xe[j], ye[i], xe[j + 1] - xe[j], ye[i + 1] - ye[i])
                    centre = (ax_x["pos"][j], ax_y["pos"][i])
                    st = p["status"][i][j]
                    _cell(ax, st, vals[i, j], box, centre, hatch.get(st, ""), annotate, mesh)
            _set_axis(ax, ax_x, "x", xe, int(panel_w / 0.42))
            _set_axis(ax, ax_y, "y", ye, int(panel_h / 0.17))
            ax.grid(False)  # after the scales: setting one re-applies the style's grid
            title = p["title"] if n == 1 else f"({chr(97 + k)}) {p['title']}"
            ax.set_title(title, loc="left", fontsize=7.5)
            if k + ncols >= n:  # no panel below: its own x ticks and label
                ax.set_xlabel(ax_x["label"], fontsize=7.5)
                ax.tick_params(labelbottom=True)
            if k % ncols == 0:
                ax.set_ylabel(ax_y["label"], fontsize=7.5)
            else:
                ax.tick_params(labelleft=False)
        cb = fig.colorbar(
            mesh, ax=list(fig.axes), shrink=0.95 if nrows > 1 else 1.0, aspect=22, pad=0.02
        )
        cb.set_label(met["label"], fontsize=7.5)
        cb.ax.tick_params(labelsize=6.5)
        if isinstance(norm, LogNorm):
            cb.ax.yaxis.set_major_locator(LogLocator(base=10))
            cb.ax.yaxis.set_minor_locator(NullLocator())
        cb.ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: _value_text(v)))
        if legend:
            handles = [
                Patch(facecolor=FAILED_FACE, edgecolor=FAILED_EDGE, hatch=hatch[s], lw=0.0,
                      label=f"did not finish: {s.replace('+', ' / ')}")
                for s in statuses
            ]  # fmt: skip
            if empty:
                handles.append(Patch(facecolor="white", edgecolor="#BBBBBB", label="no run"))
            if no_value:
                handles.append(Patch(facecolor="white", edgecolor="#888888", hatch="",
                                     label="no value (-)"))  # fmt: skip
            fig.legend(handles=handles, loc="outside lower center", ncols=len(handles),
                       fontsize=7, handlelength=1.6)  # fmt: skip
    return fig


def _cell(ax, st: str, v: float, box, centre, hatch: str, annotate: bool, mesh) -> None:
    """One cell's overlay: a hatched patch over a failed run's cell (status ``st``), an
    outline around a cell with no run (""), else the value ``v`` as text at ``centre``.
    ``box`` is the cell's (x0, y0, width, height) in data coordinates."""
    if st not in ("ok", ""):
        r = Rectangle(box[:2], box[2], box[3], facecolor=FAILED_FACE, edgecolor=FAILED_EDGE,
                      hatch=hatch, lw=0.0, zorder=2)  # fmt: skip
        r.set_gid("failed")
        ax.add_patch(r)
        return
    if st == "":
        r = Rectangle(box[:2], box[2], box[3], facecolor="white", edgecolor="#BBBBBB", lw=0.5,
                      zorder=2)  # fmt: skip
        r.set_gid("missing")
        ax.add_patch(r)
        return
    if not math.isfinite(v):
        ax.text(*centre, "-", ha="center", va="center", fontsize=6, color="#555555")
        return
    if annotate:
        color = "white" if _dark(mesh.cmap(mesh.norm(v))) else "black"
        ax.text(*centre, _value_text(v), ha="center", va="center", fontsize=5.5, color=color)


# ---------------------------------------------------------------------------- the points shown
def pick_points(
    coords: Sequence[tuple[int, ...]],
    values: Sequence[float],
    shape: Sequence[int],
    budget: int,
    metric_words: str,
) -> list[tuple[int, list[str]]]:
    """The grid points to draw per-point figures for, when there is room for ``budget``.

    Rules, in order of priority (a point picked by several lists each reason): the lowest and
    the highest value, the point nearest the grid's centre, the corners (the ends of a one-key
    sweep), the median value. Values that are not finite (a failed run) are not ranked.

    Parameters
    ----------
    coords : per point its index along each grid key
    values : per point the main metric (NaN: no value)
    shape : the number of values along each key
    budget : how many points at most
    metric_words : what the values are, for the reasons ("max |e_z| of PD")

    Returns
    -------
    list of (point index, reasons)
        In the points' order (not the rules'); all points, unpicked, when they fit.
    """
    if len(coords) <= budget:
        return [(k, []) for k in range(len(coords))]
    where = {tuple(c): k for k, c in enumerate(coords)}
    ranked = sorted(
        (k for k, v in enumerate(values) if math.isfinite(v)), key=lambda k: (values[k], k)
    )
    wants: list[tuple[int | None, str]] = []
    if ranked:
        wants.append((ranked[0], f"the lowest {metric_words}"))
        wants.append((ranked[-1], f"the highest {metric_words}"))
    centre = tuple(s // 2 for s in shape)
    wants.append((where.get(centre), "the grid's centre"))
    corner = "a corner of the grid" if len(shape) > 1 else "an end of the sweep"
    for bits in _corner_order(len(shape)):
        c = tuple((s - 1) * b for s, b in zip(shape, bits, strict=True))
        wants.append((where.get(c), corner))
    if ranked:
        wants.append((ranked[len(ranked) // 2], f"the median {metric_words}"))
    picked: dict[int, list[str]] = {}
    for k, why in wants:
        if k is None:
            continue
        if k not in picked and len(picked) >= budget:
            continue
        reasons = picked.setdefault(k, [])
        if why not in reasons:
            reasons.append(why)
    return [(k, picked[k]) for k in sorted(picked)]


def pick_rule(metric_words: str, dims: int) -> str:
    """The rule of :func:`pick_points` in words, for the report's note."""
    ends = "its corners" if dims > 1 else "its two ends"
    return (
        f"the lowest, the highest and the median {metric_words}, the point at the grid's "
        f"centre and {ends}"
    )


def _corner_order(d: int) -> list[tuple[int, ...]]:
    """The corners of a d-dimensional grid: all-low, all-high, then the mixed ones."""
    import itertools

    corners = list(itertools.product((0, 1), repeat=d))
    lo, hi = tuple([0] * d), tuple([1] * d)
    return [lo, hi, *[c for c in corners if c not in (lo, hi)]]


# ---------------------------------------------------------------------------- the words
def _at(payload: Mapping, i: int, j: int) -> str:
    ax_x, ax_y = payload["x"], payload["y"]
    return f"{_point(ax_x, j)}, {_point(ax_y, i)}"


def _point(axis: Mapping, k: int) -> str:
    unit = f" {axis['unit']}" if axis["unit"] and axis["numeric"] else ""
    return f"{axis['short']} = {axis['ticks'][k]}{unit}"


def _fmt(v: float, unit: str) -> str:
    """A value for a sentence: 3 significant digits, never in e-notation above 1e-4."""
    text = f"{v:.0f}" if abs(v) >= 1e3 else f"{v:.3g}" if abs(v) >= 1e-4 else _value_text(v)
    return f"{text} {unit}".strip()


#: Steps along a key smaller than this share of the line's largest value are ties ("flat").
FLAT = 0.01


def _trend(lines: list[list[float]]) -> tuple[int, int, int, int]:
    """Over lines of values along one key: how many fall, rise, stay flat (every step within
    :data:`FLAT` of the line's largest value) and are none of these (up and down), of the
    lines with two finite values or more. A line falls when no step rises beyond the
    tolerance and one falls beyond it."""
    falls = rises = flat = mixed = 0
    for line in lines:
        v = [x for x in line if math.isfinite(x)]
        if len(v) < 2:
            continue
        tol = FLAT * max(abs(x) for x in v)
        d = np.diff(v)
        down, up = bool((d < -tol).any()), bool((d > tol).any())
        if down and up:
            mixed += 1
        elif down:
            falls += 1
        elif up:
            rises += 1
        else:
            flat += 1
    return falls, rises, flat, mixed


def _trend_words(axis: Mapping, other: Mapping, lines: list[list[float]]) -> str:
    """How the values move as ``axis``' key grows, over the lines at each value of the other
    key: "falls as kp grows at each of the 3 upper values" (empty for a non-numeric key)."""
    falls, rises, flat, mixed = _trend(lines)
    total = falls + rises + flat + mixed
    if total == 0 or not axis["numeric"]:
        return ""
    where = f"{other['short']} value{'s' * (total != 1)}"
    grows = f"as {axis['short']} grows"
    for n, word in ((falls, "falls"), (rises, "rises")):
        if n == total:
            return f"{word} {grows} at each of the {total} {where}"
    if flat == total:
        return f"stays within {100 * FLAT:g} % {grows} at each of the {total} {where}"
    parts = [
        f"{word} at {n}"
        for n, word in (
            (falls, "falls"),
            (rises, "rises"),
            (flat, f"stays within {100 * FLAT:g} %"),
            (mixed, "goes up and down"),
        )
        if n
    ]
    return f"{grows}, it " + ", ".join(parts[:-1]) + f" and {parts[-1]} of the {total} {where}"


def _failed_words(payload: Mapping, p: Mapping) -> str:
    """The failed cells of a panel: a whole row or column named by its value, else the
    cells (up to 3)."""
    ax_x, ax_y = payload["x"], payload["y"]
    st = p["status"]
    ny, nx = len(st), len(st[0])
    bad = [(i, j) for i in range(ny) for j in range(nx) if st[i][j] not in ("ok", "")]
    if not bad:
        return ""
    kinds = list(dict.fromkeys(st[i][j] for i, j in bad))
    runs = sum(p["runs"][i][j] for i, j in bad)
    rows_full = [i for i in range(ny) if all(st[i][j] not in ("ok", "") for j in range(nx))]
    cols_full = [j for j in range(nx) if all(st[i][j] not in ("ok", "") for i in range(ny))]
    places = [f"{_point(ax_y, i)} (every {ax_x['short']})" for i in rows_full]
    places += [f"{_point(ax_x, j)} (every {ax_y['short']})" for j in cols_full]
    rest = [(i, j) for i, j in bad if i not in rows_full and j not in cols_full]
    places += [_at(payload, i, j) for i, j in rest[:3]]
    if len(rest) > 3:
        places.append(f"{len(rest) - 3} more")
    n = len(bad)
    return (
        f"{n} cell{'s' * (n != 1)} ({runs} run{'s' * (runs != 1)}) did not finish "
        f"({', '.join(k.replace('+', ' / ') for k in kinds)}): " + "; ".join(places)
    )


def grid_sentences(payload: Mapping, unit: str) -> list[str]:
    """What the heat map shows, one sentence per panel and one across panels.

    Parameters
    ----------
    payload : as :func:`heatmap_payload` returns it
    unit : the display unit of the values ("mm")

    Returns
    -------
    list of str
        Per panel: where the metric is lowest and highest (the values and the grid points),
        how it moves along each key, the cells whose runs did not finish; then, with two or
        more controllers in a setting, which is lowest in how many of the cells where each
        has a value.
    """
    met = payload["metric"]["label"].split(" (")[0]
    ax_x, ax_y = payload["x"], payload["y"]
    out = []
    for p in payload["panels"]:
        v = np.asarray(p["values"], float)
        parts = []
        if np.isfinite(v).any():
            flat = np.where(np.isfinite(v), v, np.inf)
            i_lo, j_lo = np.unravel_index(int(np.argmin(flat)), v.shape)
            flat = np.where(np.isfinite(v), v, -np.inf)
            i_hi, j_hi = np.unravel_index(int(np.argmax(flat)), v.shape)
            lo, hi = v[i_lo, j_lo], v[i_hi, j_hi]
            parts.append(
                f"{met} is lowest at {_at(payload, i_lo, j_lo)} ({_fmt(lo, unit)}) and highest "
                f"at {_at(payload, i_hi, j_hi)} ({_fmt(hi, unit)})"
            )
            tx = _trend_words(ax_x, ax_y, [list(row) for row in v])
            ty = _trend_words(ax_y, ax_x, [list(col) for col in v.T])
            parts += [t if t.startswith("as ") else f"it {t}" for t in (tx, ty) if t]
        else:
            parts.append(f"no cell has a value of {met}")
        failed = _failed_words(payload, p)
        if failed:
            parts.append(failed)
        out.append(f"{p['title']}: " + "; ".join(parts) + ".")
    out += _lowest_sentences(payload, met)
    return [s for s in out if s]


def _lowest_sentences(payload: Mapping, met: str) -> list[str]:
    """Per setting (case, other swept keys) with two controllers or more: which controller
    has the lowest value in how many cells (of those where each of them has one)."""
    by_setting: dict[tuple, list[Mapping]] = {}
    for p in payload["panels"]:
        by_setting.setdefault(tuple(p.get("setting", ())), []).append(p)
    out = []
    for panels in by_setting.values():
        if len(panels) < 2:
            continue
        stack = np.array([np.asarray(p["values"], float) for p in panels])
        every = np.isfinite(stack).all(axis=0)
        n = int(every.sum())
        if n == 0:
            continue
        vals = stack[:, every]  # (controllers, cells)
        best = np.argmin(vals, axis=0)
        two = np.sort(vals, axis=0)[:2]
        tie = two[1] - two[0] <= FLAT * np.abs(two[1])  # the next within 1 %: no winner
        counts = [(p["label"], int(((best == k) & ~tie).sum())) for k, p in enumerate(panels)]
        counts.sort(key=lambda c: -c[1])
        shown = [f"{t} in {c}" for t, c in counts if c]
        if tie.any():
            shown.append(f"tied within {100 * FLAT:g} % in {int(tie.sum())}")
        where = panels[0]["title"][len(panels[0]["label"]) :].lstrip(", ")
        cells = f"{n} cell{'s' * (n != 1)}"
        out.append(
            f"Lowest {met} per cell{f' ({where})' if where else ''}, of the {cells} where "
            f"every controller has one: {', '.join(shown)}."
        )
    return out
