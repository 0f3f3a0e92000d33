"""Robustness figures: each metric against each effect's level, one line per controller.

A robustness study (``configs/robustness.yaml``) sweeps the realism effects one at a time as
*cases*, each case a ``set:`` of ``effects.*`` keys. :func:`effect_families` reads those cases
back into *families*: the cases that set the same keys (noise 1e-5, 1e-4, 1e-3 m), ordered as
in the study file, with the one key whose value changes along them (``effects.sensor.
position_std``) as the level, and the case that sets no effect (``ideal``) as the level
"off" at the head of every family. A case whose keys are a subset of a family's, agreeing
on them, joins that family at the level "0" of the missing key (``vel_diff``: a velocity
estimate and no noise, the first step of the noise family). A case that fits no family is a
family of its own, its tick the case label. Cases that sweep the effects on more than one
rig (or other setting) make families per rig, each with its own "off" and its ``where``
(``rig=two_cable``) in its axis label: a rig is never a level.

:func:`plot_robustness` draws one metric of the summary rows: one panel per family, the
levels along x (evenly spaced, in the study's order: the levels of one effect span decades),
one line per controller (its palette colour), one line style per setting (the rig of a
two-rig sweep). A run that did not end ``ok`` (diverged, hit the tension floor, timed out)
is drawn as a cross at what it measured before it stopped, and no line runs through it: the
figure shows where each controller breaks as well as how it degrades before that. Lengths are
drawn in mm; each panel's y axis spans at least 2 margins of practical equivalence (the
claim's, else the metric's resolution and 1 %: :func:`reports.glance.margin_floor`), so that
values equal within the margin are drawn flat, never zoomed into a trend. Where a panel is too
narrow for its levels' labels (many decades), every k-th level is labelled (every level keeps
its tick), and an x label wider than its panel goes on two lines.

Plain data in: summary rows (``dict`` per run, as :class:`study.runs.runner.Results` or
``reports.report`` read them) and the study's cases (its ``sweep.cases``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .claimrows import _lockstep, case_setting_columns, run_setting, setting_columns
from .glance import margin_floor
from .jobs import display_unit
from .labels import human_label, metric_label
from .style import DOUBLE, Palette, style

__all__ = [
    "Family",
    "effect_families",
    "sweeps_effects",
    "sets_effects",
    "plot_robustness",
    "ROBUSTNESS_METRICS",
    "OFF",
]

#: The tick of the case that sets no effect.
OFF = "off"
#: Metrics a robustness report draws, those of them the summary has (in this order).
ROBUSTNESS_METRICS = (
    "max_err_z",
    "max_err_x",
    "rms_err_z",
    "env_violations",
    "env_outside_time",
    "slack_time",
    "torque_index_max",
    "t_end",
)
#: Line styles of the settings (rigs), in summary order.
_DASHES = (
    "-",
    "--",
    ":",
    "-.",
    (0, (1, 3)),
    (0, (6, 2)),
    (0, (4, 1, 1, 1, 1, 1)),
    (0, (8, 2, 2, 2)),
)


@dataclass(frozen=True)
class Family:
    """One effect swept over levels.

    Attributes
    ----------
    key : str
        The varying key path without list indices (``effects.sensor.position_std``), or the
        effect's top key (``effects.drive``) for a family of one case.
    cases : tuple of str
        Case labels, the zero (no-effect) case first, then in the study file's order.
    levels : tuple of str
        One x tick per case (``"off"``, ``"0"``, ``"1e-05"``, ...).
    where : str
        What its cases share but the effect (``"rig=two_cable"``) where the cases sweep
        effects on several rigs or settings, each its own families; else "".
    """

    key: str
    cases: tuple[str, ...]
    levels: tuple[str, ...]
    #: What its cases share but the effect, where the study's cases sweep effects on more
    #: than one rig (or other setting): ``"rig=two_cable"``; else "".
    where: str = ""

    @property
    def xlabel(self) -> str:
        return human_label(self.key) + (f" ({self.where})" if self.where else "")


def _flatten(value, prefix: str = "") -> dict[str, object]:
    """Leaves of a nested ``set:`` value: ``{"effects.sensor.delay": 3, ...}``; list items by
    index (``effects.model.anchor_offset.0``)."""
    if isinstance(value, Mapping):
        out: dict[str, object] = {}
        for k, v in value.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(value, (list, tuple)):
        out = {}
        for i, v in enumerate(value):
            out.update(_flatten(v, f"{prefix}.{i}"))
        return out
    return {prefix: value}


def _strip_indices(path: str) -> str:
    return ".".join(p for p in path.split(".") if not p.isdigit())


def _tick(v) -> str:
    """A level as a short tick: ``1e-4``, ``2e4``, ``0.3``, ``-0.1``."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return str(v)
    if v != 0 and (abs(v) < 1e-2 or abs(v) >= 1e3):
        m, e = f"{v:.2e}".split("e")
        m = m.rstrip("0").rstrip(".")
        return f"{m}e{int(e)}"
    return f"{v:g}"


def _is_effect(key: str) -> bool:
    return key.startswith("effects.")


def _swept_groups(cases: Sequence[Mapping] | None) -> list[list[Mapping]]:
    """The cases that sweep an effect's level, per group: those that set the same keys to
    the same values but for ``effects.*`` ones (the same rig, limits, reference, controllers'
    parameters), at least two of them, told apart by their effects alone; in the study's
    order. A case that sets effects on top of its own rig and limits (section IV-B's bench
    cases: the sensor and the drive of the torque rigs) is a case, not a level: against
    another rig's case its "off" would be a different experiment, not the effect taken away."""
    groups: dict[str, list[tuple[Mapping, dict]]] = {}
    for c in cases or ():
        leaves = _flatten(c.get("set") or {})
        base = {k: v for k, v in leaves.items() if not _is_effect(k)}
        groups.setdefault(repr(sorted(base.items(), key=lambda kv: kv[0])), []).append((c, leaves))
    swept: list[list[Mapping]] = []
    for members in groups.values():
        effects = {
            repr(sorted((k, v) for k, v in lv.items() if _is_effect(k))) for _, lv in members
        }
        if len(members) > 1 and len(effects) > 1:
            swept.append([c for c, _ in members])
    return swept


def _swept_cases(cases: Sequence[Mapping] | None) -> list[Mapping]:
    """Every case of :func:`_swept_groups`, in the study's order."""
    order = {id(c): i for i, c in enumerate(cases or ())}
    return sorted((c for g in _swept_groups(cases) for c in g), key=lambda c: order[id(c)])


def sets_effects(cases: Sequence[Mapping] | None) -> bool:
    """True when some case sets an ``effects.*`` key (a level of a sweep, or a case's own
    sensor and drive)."""
    return any(_is_effect(k) for c in cases or () for k in _flatten(c.get("set") or {}))


def sweeps_effects(cases: Sequence[Mapping] | None) -> bool:
    """True when some cases sweep an effect's level (the study is a robustness study): two
    or more cases alike but for their ``effects.*`` keys (:func:`_swept_cases`)."""
    return bool(_swept_cases(cases))


def effect_families(cases: Sequence[Mapping]) -> list[Family]:
    """The families of a robustness study's cases (see the module docstring).

    Each group of :func:`_swept_groups` (the cases alike but for their effects: one rig's)
    makes its own families, with its own "off" and its own levels: two rigs' noise cases are
    a noise family per rig (each told by its ``where``), never an axis of rigs.

    Parameters
    ----------
    cases : sequence of mappings
        The study's ``sweep.cases``: ``{"label": str, "set": mapping}`` each. Only the
        cases that sweep an effect's level (:func:`_swept_cases`) make families.
    """
    groups = _swept_groups(cases)
    order = {str(c["label"]): i for i, c in enumerate(cases or ())}
    fams: list[Family] = []
    for group in groups:
        leaves = {str(c["label"]): _flatten(c.get("set") or {}) for c in group}
        base = {k: v for k, v in next(iter(leaves.values())).items() if not _is_effect(k)}
        where = _where(base) if len(groups) > 1 else ""
        effects = {
            lab: {k: v for k, v in lv.items() if _is_effect(k)} for lab, lv in leaves.items()
        }
        fams += _group_families(effects, where)
    return sorted(fams, key=lambda f: order[f.cases[1] if f.levels[0] == OFF else f.cases[0]])


def _where(base: Mapping[str, object]) -> str:
    """What a group of cases shares but its effects, in a few words (``rig=two_cable``)."""
    return ", ".join(f"{k.rsplit('.', 1)[-1]}={_tick(v)}" for k, v in sorted(base.items()))


def _group_families(leaves: Mapping[str, Mapping[str, object]], where: str) -> list[Family]:
    """One group's families (``leaves``: its cases' effect keys, by label, in order)."""
    zero = [lab for lab, lv in leaves.items() if not lv]
    groups: dict[frozenset, list[str]] = {}
    for lab, lv in leaves.items():
        if lab not in zero:
            groups.setdefault(frozenset(lv), []).append(lab)
    # A one-case group whose keys are a subset of a bigger group's, agreeing on them, joins it.
    for sig, labs in list(groups.items()):
        if len(labs) != 1:
            continue
        for other, olabs in groups.items():
            if other is sig or len(olabs) < 2 or not sig < other:
                continue
            first = leaves[olabs[0]]
            fixed = {k for k in other if all(leaves[o][k] == first[k] for o in olabs)}
            if all(leaves[labs[0]][k] == first[k] for k in sig & fixed):
                olabs.insert(0, labs[0])
                del groups[sig]
                break
    fams = []
    for sig, labs in groups.items():
        full = [lab for lab in labs if frozenset(leaves[lab]) == sig]
        varying = [k for k in sorted(sig) if len({repr(leaves[lab][k]) for lab in full}) > 1]
        if len(full) > 1 and varying:
            key = varying[0]
            ticks = [_tick(leaves[lab].get(key, 0)) for lab in labs]
            name = _strip_indices(key)
        else:  # one case: its label is its level
            ticks = list(labs)
            name = ".".join(sorted(sig)[0].split(".")[:2])
        fams.append(Family(name, tuple(zero[:1] + labs), tuple([OFF] * bool(zero) + ticks), where))
    return fams


def _num(v) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return math.nan
    return x


def _robustness_points(rows: Sequence[Mapping], metric: str, families: Sequence[Family]):
    """The runs' values of ``metric`` per (family index, label, setting): (x index, value,
    ended ok) each; and the settings in the order first met."""
    scols = setting_columns(rows)
    # A two-rig sweep: the rig names the setting, and the keys zipped with it go.
    by_rig = len({str(r.get("rig")) for r in rows}) > 1
    if by_rig:
        scols = [c for c in scols if not _lockstep(rows, "rig", c)]
    by_case: dict[str, list[Mapping]] = {}
    for r in rows:
        by_case.setdefault(str(r.get("case", "")), []).append(r)
    settings: list[str] = []
    points: dict[tuple[int, str, str], list[tuple[int, float, bool]]] = {}
    for fi, fam in enumerate(families):
        for xi, case in enumerate(fam.cases):
            crows = by_case.get(case, [])
            cols = case_setting_columns(crows, scols) if crows else []
            for r in crows:
                v = _num(r.get(metric))
                if not math.isfinite(v):
                    continue
                s = ", ".join(
                    p for p in (f"rig={r.get('rig')}" if by_rig else "", run_setting(r, cols)) if p
                )
                if s not in settings:
                    settings.append(s)
                ok = str(r.get("status", "ok")) == "ok"
                points.setdefault((fi, str(r["label"]), s), []).append((xi, v, ok))
    return points, settings


def _family_lines(ax, fi: int, labels, settings, points, palette, dash, scale) -> tuple:
    """One family's lines, a line per controller and setting (an x where a run stopped);
    returns the values drawn (display units) and whether a run stopped."""
    vals, broke = [], False
    for lab in labels:
        for s in settings:
            pts = sorted(points.get((fi, lab, s), []))
            if not pts:
                continue
            c = palette(lab)
            x = np.array([p[0] for p in pts], float)
            y = scale * np.array([p[1] for p in pts], float)
            ok = np.array([p[2] for p in pts], bool)
            yl = np.where(ok, y, np.nan)  # no line through a run that stopped
            ax.plot(x, yl, ls=dash[s], color=c, lw=1.1, marker="o", ms=2.5, zorder=2)
            if (~ok).any():
                broke = True
                ax.plot(x[~ok], y[~ok], "x", color=c, ms=5, mew=1.2, zorder=3)
            vals.append(y)
    return np.concatenate(vals), broke


def _family_axes(ax, k: int, fam: Family, allv, metric: str, margins, display) -> None:
    """A family's panel's axes: its levels on x, at least 2 margins on y; ``display`` is
    the metric's (unit, scale)."""
    unit, scale = display
    y0, y1, widened = _y_range(allv, margin_floor(metric, allv, margins, scale))
    ax.set_ylim(y0, y1)
    ax.set_xticks(range(len(fam.levels)), list(fam.levels), rotation=0)
    ax.set_xlim(-0.3, len(fam.levels) - 0.7)
    # The x axis is the family's levels, all of them, whichever have a value; the y
    # axis at least 2 margins (a spread within the margin is drawn flat, never zoomed),
    # declared where it is that minimum.
    ax._min_span = {"x": len(fam.levels) - 0.4, **({"y": y1 - y0} if widened else {})}
    ax.tick_params(labelsize=6)
    ax.set_xlabel(fam.xlabel, fontsize=6.5)
    ax.set_ylabel(metric_label(metric, unit=unit), fontsize=6.5)
    ax.ticklabel_format(axis="y", useOffset=False, style="plain")
    ax.set_title(f"({chr(97 + k)})", loc="left", fontsize=6.5)


def _robustness_legend(fig, labels, settings, points, palette, dash, broke: bool) -> None:
    # Only the controllers drawn: a metric that does not apply to a controller (an
    # envelope metric of one without an envelope) has no line of it, nor a key.
    shown = [lab for lab in labels if any(k[1] == lab for k in points)]
    handles = [Line2D([], [], color=palette(lab), lw=1.1, label=lab) for lab in shown]
    if len(settings) > 1:
        handles += [
            Line2D([], [], color="#444444", ls=dash[s], lw=1.1, label=t)
            for s, t in zip(settings, _setting_texts(settings), strict=True)
        ]
    if broke:
        handles.append(
            Line2D([], [], color="#444444", ls="", marker="x", ms=5, label="run stopped")
        )
    # As many columns as fit the figure's width: a legend wider than the figure is cut at
    # both edges (the first column's samples, the last column's texts).
    for ncols in range(min(len(handles), 8), 0, -1):
        leg = fig.legend(
            handles=handles, loc="outside upper center", ncols=ncols, fontsize=6.5, frameon=False
        )
        if ncols == 1 or leg.get_window_extent().width <= 0.98 * fig.bbox.width:
            break
        leg.remove()


def _setting_texts(settings: Sequence[str]) -> list[str]:
    """The settings' legend texts: the rig alone where that tells them apart (a two-rig
    sweep), else each setting in full, so that no two line styles read the same."""
    short = [_short(s) for s in settings]
    if len(set(short)) == len(short):
        return short
    return [
        ", ".join(_short(p) if p.startswith("rig=") else p for p in s.split(", "))
        or "(the scenario)"
        for s in settings
    ]


def plot_robustness(
    rows: Sequence[Mapping],
    metric: str,
    families: Sequence[Family],
    *,
    palette: Palette | None = None,
    ncols: int = 4,
    margins: Mapping[str, Sequence[float]] | None = None,
) -> Figure:
    """One metric of a robustness study against each effect's level, per controller.

    Parameters
    ----------
    rows : sequence of mappings
        Summary rows: ``label``, ``case``, ``status`` and the ``metric`` column (a run
        without it, e.g. a slack time where the plant has no drive, draws no point).
    metric : str
        A ``summary.csv`` column (:mod:`study.runs.metrics`).
    families : sequence of Family
        From :func:`effect_families`; a family with no value of the metric is left out.
    ncols : int
        Panels per row, at IEEE double-column width; panels labelled (a), (b), ...
    margins : mapping column -> (abs, rel), optional
        The claims' margins of practical equivalence (as :func:`reports.glance.plot_glance`
        takes them); default the metric's resolution and 1 %. Each panel's y axis spans at
        least 2 margins: values within one are drawn flat ("equal within the margin").
        Lengths are drawn in mm (:func:`reports.jobs.display_unit`).

    Raises
    ------
    ValueError
        When no run has the metric in any family.
    """
    palette = palette or Palette()
    labels = list(dict.fromkeys(str(r["label"]) for r in rows))
    points, settings = _robustness_points(rows, metric, families)
    drawn = sorted({fi for fi, _, _ in points})
    if not drawn:
        raise ValueError(f"plot_robustness: no run has a value of {metric!r}")
    n = len(drawn)
    nc = min(ncols, n)
    nr = math.ceil(n / nc)
    dash = {s: _DASHES[i % len(_DASHES)] for i, s in enumerate(settings)}
    display = display_unit(metric)
    broke = False
    with style():
        fig = Figure(figsize=(DOUBLE, 0.55 + 1.45 * nr), layout="constrained")
        axes = fig.subplots(nr, nc, squeeze=False)
        for k, ax in enumerate(axes.flat):
            if k >= n:
                ax.remove()
                continue
            fi = drawn[k]
            allv, stopped = _family_lines(
                ax, fi, labels, settings, points, palette, dash, display[1]
            )
            broke = broke or stopped
            _family_axes(ax, k, families[fi], allv, metric, margins, display)
        _robustness_legend(fig, labels, settings, points, palette, dash, broke)
        _fit_x_texts(fig, [ax for ax in axes.flat if ax in fig.axes])
    return fig


#: Least room between two x tick labels side by side, in (tests/figrules.py's MIN_GAP, and a
#: little more: the final layout may narrow a panel a bit).
_TICK_GAP = 0.05


def _label_every(widths: Sequence[float], step: float, gap: float) -> int:
    """The least k such that labels of ``widths`` (px) on ticks ``step`` px apart, every k-th
    of them kept from the first, stand at least ``gap`` px apart (all of them: 1)."""
    n = len(widths)
    for k in range(1, n):
        if all(k * step - (widths[i] + widths[i + k]) / 2 >= gap for i in range(0, n - k, k)):
            return k
    return max(n, 1)


def _fit_x_texts(fig: Figure, axes) -> None:
    """Make each panel's x texts fit its width once laid out: label every k-th level only
    (the first, "off", always; every level keeps its tick) when the levels' labels would run
    into each other (many decades in a narrow panel), and set an x label wider than its panel
    on two lines."""
    fig.draw_without_rendering()  # the constrained layout: each panel's width
    for ax in axes:
        width = ax.bbox.width
        labels = [t for t in ax.get_xticklabels() if t.get_text()]
        locs = list(ax.get_xticks())
        if len(labels) > 1:
            step = width / (ax.get_xlim()[1] - ax.get_xlim()[0])  # px per level
            w = [t.get_window_extent().width for t in labels]
            k = _label_every(w, step, _TICK_GAP * fig.dpi)
            if k > 1:
                texts = [t.get_text() for t in labels]
                ax.set_xticks(locs, [x if i % k == 0 else "" for i, x in enumerate(texts)])
        xl = ax.xaxis.label
        if xl.get_window_extent().width > 0.95 * width and " " in xl.get_text():
            words = xl.get_text().split(" ")
            cut = min(range(1, len(words)), key=lambda i: abs(len(" ".join(words[:i])) -
                      len(" ".join(words[i:]))))  # fmt: skip
            xl.set_text(" ".join(words[:cut]) + "\n" + " ".join(words[cut:]))


def _y_range(values: np.ndarray, margin: float) -> tuple[float, float, bool]:
    """A panel's y limits: the data padded by 10 %, at least 2 ``margin`` wide (the glance
    figures' rule, :func:`reports.glance.margin_floor`: values closer than the margin are
    equal within it and drawn flat). A non-negative metric's axis stays at 0 or above but for
    a sliver. A flat metric (one value at every level: a count, the time simulated) gets a span
    of its own, 10 % of its value, at least the 2 margins: 2 margins of a tiny resolution about
    6 s would read 5.9999995 .. 6.0000010. Returns (low, high, whether widened to that least
    span)."""
    lo, hi = float(values.min()), float(values.max())
    pad = 0.1 * (hi - lo)
    y0, y1 = lo - pad, hi + pad
    least = 2 * margin if margin > 0 else 0.0
    if hi == lo:
        least = max(least, abs(hi) * 0.1, 0.1)
    if y1 - y0 >= least:
        return y0, y1, False
    y0 = 0.5 * (lo + hi - least)
    if lo >= 0:
        y0 = max(y0, -0.05 * least)
    return y0, y0 + least, True


def _short(setting: str) -> str:
    """A setting's legend text: the rig when the setting names one (a two-rig sweep)."""
    for part in setting.split(", "):
        if part.startswith("rig="):
            return part[4:].replace("_", "-")
    return setting or "(the scenario)"
