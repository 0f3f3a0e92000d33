"""Page 1's figure: the subject (ENV) minus the best MPC of each case, on each claim's metric
(:mod:`reports.answer`), in one of two forms:

- against the headroom above the weight, per rig, hold and limit kind (:func:`plot_answer`),
  where some rig, hold and limit kind is compared at two headrooms or more: a row of panels
  per limit kind, a column per metric;
- per case (:func:`plot_answer_cases`), where the headroom does not vary (a robustness study:
  effects, not limits, differ): a row per case, a column per metric.

A point inside the claim's margin of practical equivalence is a tie: drawn hollow, with its
margin as a grey bar, so that a difference inside it does not read as a result. A difference
that is infinite (one side never back within the band, or a failed run) sits on the panel's
edge as a triangle, labelled with who.
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
from matplotlib.ticker import MaxNLocator

from .answer import KIND_WORDS

#: Marker per rig, line style per hold; colours from the colour-blind-safe palette every
#: figure uses (Okabe-Ito blue and vermillion for the rigs, its greys for ties and margins).
_MARKERS = {"two_cable": "o", "four_cable": "s"}
#: Tensions held: a short dash, so that the legend's sample (its gaps not hidden under the
#: marker in its middle, :func:`_finish`) reads dashed beside the solid force held.
_STYLES = {"force": "-", "tensions": (0, (2.2, 1.6))}
_COLORS = {"two_cable": "#0072B2", "four_cable": "#D55E00"}
#: Other rigs (the spatial ones) in the order they come: the palette's next colours, markers.
_MORE_COLORS = ("#009E73", "#CC79A7", "#E69F00", "#56B4E9")
_MORE_MARKERS = ("^", "D", "v", "P")


def _rig_style(rig: str, rigs: list[str]) -> tuple[str, str]:
    """(colour, marker) of a rig: the paper's rigs their own, the others by their place in
    ``rigs`` (the rigs of the figure, in order), so that no two rigs look alike."""
    if rig in _COLORS:
        return _COLORS[rig], _MARKERS[rig]
    k = [r for r in rigs if r not in _COLORS].index(rig) if rig in rigs else 0
    return _MORE_COLORS[k % len(_MORE_COLORS)], _MORE_MARKERS[k % len(_MORE_MARKERS)]


_MARGIN, _TIE = "#BBBBBB", "#000000"


def answer_payload(answers, facts) -> dict:
    """The figure's plain data from :func:`reports.answer.case_answers` and ``case_facts``:
    ``points`` (one per case and metric, the difference in the display unit, +-1e9 for an
    infinite one), ``metrics`` (metric -> label), ``subject``, ``cases`` (case -> its label in
    the per-case form, in the answers' order)."""
    from .answer import _failure, case_order
    from .jobs import display_unit, metric_label

    pts, metrics = [], {}
    cases = _case_names(case_order(answers, facts), facts)
    for a in answers:
        f = facts.get(a.case)
        unit, scale = display_unit(a.metric)
        metrics.setdefault(a.metric, metric_label(a.metric)[0])
        pts.append(
            {
                "case": a.case,
                "metric": a.metric,
                "kind": f.kind if f is not None else "",
                "rig": f.rig if f is not None else "",
                "hold": f.hold if f is not None else "",
                "headroom": f.headroom if f is not None else math.nan,
                "label": (f.short or f.label) if f is not None else a.case,
                "diff": a.diff * scale if math.isfinite(a.diff) else (math.copysign(1e9, a.diff)),
                "within": a.within * scale if math.isfinite(a.within) else 0.0,
                "outcome": a.outcome,
                "best": a.best,
                "why": _failure(a),
            }
        )
    subject = answers[0].subject if answers else "ENV"
    return {"points": pts, "metrics": metrics, "subject": subject, "cases": cases}


def _case_names(cases: list[str], facts) -> dict[str, str]:
    """Each case's name in the per-case figure: only what tells the cases apart (the rig
    where the rigs differ, the limit where the limits differ, the hold, the effects)."""
    fs = [facts.get(c) for c in cases]
    known = [f for f in fs if f is not None]

    def varies(key) -> bool:
        return len({key(f) for f in known}) > 1

    out = {}
    for c, f in zip(cases, fs, strict=True):
        if f is None:
            out[c] = c
            continue
        parts = []
        if varies(lambda g: g.rig):
            parts.append(f.rig.replace("_", "-"))
        if varies(lambda g: (g.kind, tuple(g.label.split(", ")[1:2]))):  # the limit's words
            limit = f.label.split(", ")[1:2] if f.kind else ["no limit"]
            parts += limit
        if varies(lambda g: g.hold):
            parts.append(f"{f.hold} held")
        if f.effects and f.effects != "none":
            parts.append(f.effects)
        out[c] = ", ".join(parts) or f.short or f.label
    return out


def _edge_text(p: dict, subj: str) -> str:
    """What an infinite difference means: who failed, or who is never back."""
    if p.get("why"):
        return p["why"]
    return f"{subj if p['diff'] > 0 else p['best']} never back"


def _short(kind: str, metric: str, label: str) -> str:
    """A panel title that fits half a column: the limit kind and the metric in a few words."""
    where = {"box": "box limit", "torque": "motor torque", "tension": "tension cap"}.get(kind, kind)
    if metric.startswith("max_err_"):
        what = f"max |e_{metric.removeprefix('max_err_')}|"
    elif metric.startswith("settle_"):
        what = f"return time, {metric.removeprefix('settle_')}"
    else:
        what = label.split(" (")[0]
    return f"{where}: {what}" if where else what


def _headroom_axis(ax, heads: list[float]) -> None:
    """The headroom axis: symmetric-log where the headrooms span more than a decade (0.02 N
    beside 4 N), else linear, padded so that the points at its ends are whole."""
    h = np.asarray(heads, float)
    h = h[np.isfinite(h)]
    lo, hi = (float(h.min()), float(h.max())) if h.size else (0.0, 1.0)
    big, small = max(abs(lo), abs(hi)), min((abs(v) for v in h if v), default=0.0)
    if small and big / small > 10 or (lo < 0 < hi and big > 1):
        ax.set_xscale("symlog", linthresh=0.1)
        # padded like the linear axis, in its own measure: a factor beyond the decade
        # (4 N -> 7 N), a step inside the linear part, so that no end marker is cut
        ax.set_xlim(*(v * 1.8 if abs(v) > 0.1 else v + math.copysign(0.05, v or -1)
                      for v in (lo, hi)))  # fmt: skip
        return
    pad = max(0.15 * (hi - lo), 0.25 * big, 0.05)
    ax.set_xlim(lo - pad, hi + pad)
    ax.xaxis.set_major_locator(MaxNLocator(5))
    ax._min_span = {**getattr(ax, "_min_span", {}), "x": hi - lo + 2 * pad}


def _finish(fig, axes, handles: list, bottom: float):
    """The panel letters, the legend under the panels (the rig keys ``handles``, then a tie and
    the margin), the layout."""
    from matplotlib.lines import Line2D

    from .figbase import _panel_labels

    handles = handles + [
        Line2D([], [], color=_TIE, marker="o", mfc="white", ls="", label="tie (within margin)"),
        Line2D([], [], color=_MARGIN, lw=4, label="± margin"),
    ]
    _panel_labels(list(np.ravel(axes)))
    # a long sample: a dashed line shows its dashes on both sides of the marker
    fig.legend(handles=handles, loc="lower center", ncol=min(4, len(handles)), fontsize=6.5,
               frameon=False, handlelength=3.6)  # fmt: skip
    fig.tight_layout(rect=(0, bottom, 1, 1))
    return fig


def plot_answer(payload: dict):
    import matplotlib.pyplot as plt

    from .style import DOUBLE

    pts = payload["points"]
    metrics = payload["metrics"]
    rigs = list(dict.fromkeys(p["rig"] for p in pts))
    kinds = [k for k in KIND_WORDS if any(p["kind"] == k for p in pts)]
    ncol, nrow = max(1, len(metrics)), max(1, len(kinds))
    fig, axes = plt.subplots(nrow, ncol, figsize=(DOUBLE, 1.6 * nrow + 0.55), squeeze=False)
    subj = payload["subject"]
    for i, kind in enumerate(kinds):
        for j, (metric, mlabel) in enumerate(metrics.items()):
            ax = axes[i][j]
            mine = [p for p in pts if p["kind"] == kind and p["metric"] == metric]
            heads = [p["headroom"] for p in pts if p["kind"] == kind] or [0.0]
            finite = [abs(p["diff"]) for p in mine if abs(p["diff"]) < 1e8]
            data = max(finite + [p["within"] for p in mine] + [1e-6]) * 1.1
            # the axis beyond the data: room for an infinite difference's triangle (whole,
            # inside) and above it the corner words, clear of every point
            top, edge = 1.5 * data, 1.12 * data
            groups: dict[tuple, list] = {}
            for p in mine:
                groups.setdefault((p["rig"], p["hold"]), []).append(p)
            for (rig, hold), g in groups.items():
                g = sorted(g, key=lambda p: p["headroom"])
                x = np.array([p["headroom"] for p in g], float)
                y = np.array([np.clip(p["diff"], -edge, edge) for p in g], float)
                c, m = _rig_style(rig, rigs)
                ax.plot(x, y, ls=_STYLES.get(hold, ":"), color=c, lw=1.0, alpha=0.7)
                for p, xi, yi in zip(g, x, y, strict=True):
                    tie = p["outcome"] == "tie"
                    if p["within"]:
                        ax.plot([xi, xi], [-p["within"], p["within"]], color=_MARGIN, lw=4,
                                solid_capstyle="butt")  # fmt: skip
                    inf = abs(p["diff"]) >= 1e8
                    ax.plot(
                        xi, yi, ("^" if yi > 0 else "v") if inf else m, ms=6, color=c,
                        mfc="white" if tie else c, mew=1.2,
                    )  # fmt: skip
                    if inf:  # named below (above) the triangle, toward the panel's middle
                        left = xi <= np.median(heads)
                        off = (6 if left else -6, -10 if yi > 0 else 4)
                        ax.annotate(_edge_text(p, subj), (xi, yi), fontsize=6, xytext=off,
                                    ha="left" if left else "right",
                                    textcoords="offset points")  # fmt: skip
            ax.axhline(0, color=_TIE, lw=0.6)
            ax.set_ylim(-top, top)
            _headroom_axis(ax, heads)
            ax.grid(alpha=0.3, which="both")
            ax.tick_params(labelsize=7)
            # a left title, so that the panel letter (_panel_labels) leads it, not overlaps it
            ax.set_title(f"{_short(kind, metric, mlabel)}", fontsize=8, loc="left")
            unit = mlabel[mlabel.rfind("(") + 1 : -1] if "(" in mlabel else ""
            ax.set_ylabel(f"{subj} − best MPC ({unit})", fontsize=7)
            if i == nrow - 1 or True:
                ax.set_xlabel(
                    "headroom (N): "
                    + ("caps' vertical force − m g" if kind != "box" else "box upper − m g"),
                    fontsize=7,
                )
            ax.text(0.99, 0.97, f"{subj} worse ↑", transform=ax.transAxes, fontsize=6,
                    va="top", ha="right", color="0.35")  # fmt: skip
            ax.text(0.99, 0.03, f"{subj} better ↓", transform=ax.transAxes, fontsize=6,
                    va="bottom", ha="right", color="0.35")  # fmt: skip
    from matplotlib.lines import Line2D

    handles = [
        Line2D(
            [],
            [],
            color=_rig_style(r, rigs)[0],
            marker=_rig_style(r, rigs)[1],
            ls=_STYLES.get(h, ":"),
            label=f"{r.replace('_', '-')}, {h} held",
        )  # fmt: skip
        for r, h in dict.fromkeys((p["rig"], p["hold"]) for p in pts if p["kind"])
    ]
    return _finish(fig, axes, handles, bottom=0.08)


def plot_answer_cases(payload: dict):
    """The per-case form: a row per case (its effects or setting in words), a column per
    metric; the difference subject - best other on x, ties hollow on their grey margin."""
    import matplotlib.pyplot as plt

    from .style import DOUBLE

    pts, metrics, subj = payload["points"], payload["metrics"], payload["subject"]
    rigs = list(dict.fromkeys(p["rig"] for p in pts))
    cases = list(payload["cases"])
    labels = [textwrap.fill(payload["cases"][c], 34) for c in cases]
    lines = sum(lab.count("\n") + 1 for lab in labels)
    ncol = max(1, len(metrics))
    fig, axes = plt.subplots(
        1, ncol, figsize=(DOUBLE, 0.95 + 0.17 * lines + 0.08 * len(cases)), squeeze=False,
        sharey=True,
    )  # fmt: skip
    for j, (metric, mlabel) in enumerate(metrics.items()):
        ax = axes[0][j]
        mine = {p["case"]: p for p in pts if p["metric"] == metric}
        finite = [abs(p["diff"]) for p in mine.values() if abs(p["diff"]) < 1e8]
        top = max(finite + [p["within"] for p in mine.values()] + [1e-6]) * 1.3
        for i, case in enumerate(cases):
            p = mine.get(case)
            if p is None:
                continue
            c = _rig_style(p["rig"], rigs)[0]
            if p["within"]:
                ax.plot([-p["within"], p["within"]], [i, i], color=_MARGIN, lw=4,
                        solid_capstyle="butt")  # fmt: skip
            inf = abs(p["diff"]) >= 1e8
            x = float(np.clip(p["diff"], -top, top))
            tie = p["outcome"] == "tie"
            marker = (">" if x > 0 else "<") if inf else _rig_style(p["rig"], rigs)[1]
            ax.plot(x, i, marker, ms=6, color=c, mfc="white" if tie else c, mew=1.2)
            if inf:  # the words inside the panel, toward its centre
                ax.annotate(_edge_text(p, subj), (x, i), fontsize=6, va="center",
                            xytext=(-7 if x > 0 else 7, 0), textcoords="offset points",
                            ha="right" if x > 0 else "left")  # fmt: skip
            elif p.get("why"):  # a tie of failures; how each failed is in Table 1 (the
                # words from the centre would run past the panel's edge)
                ax.annotate("both failed: a tie", (x, i), fontsize=6, va="center",
                            xytext=(7, 0), textcoords="offset points")  # fmt: skip
        ax.axvline(0, color=_TIE, lw=0.6)
        ax.set_xlim(-top, top)
        ax.set_ylim(len(cases) - 0.5, -0.5)  # the first case on top
        ax._min_span = {"y": float(len(cases))}  # a row per case, however few (figure rules)
        ax.set_yticks(range(len(cases)), labels, fontsize=6.5)
        if j == 0:
            ax.set_ylabel("case", fontsize=7)
        ax.grid(alpha=0.3, axis="x")
        ax.tick_params(labelsize=7)
        ax.set_title(_short("", metric, mlabel), fontsize=8, loc="left")
        unit = mlabel[mlabel.rfind("(") + 1 : -1] if "(" in mlabel else ""
        ax.set_xlabel(f"{subj} − best other ({unit})\n← {subj} better  |  {subj} worse →",
                      fontsize=7)  # fmt: skip
    from matplotlib.lines import Line2D

    handles = [
        Line2D(
            [],
            [],
            color=_rig_style(r, rigs)[0],
            marker=_rig_style(r, rigs)[1],
            ls="",
            label=r.replace("_", "-") or "rig",
        )  # fmt: skip
        for r in dict.fromkeys(p["rig"] for p in pts)
    ]
    return _finish(fig, axes, handles, bottom=0.1)
