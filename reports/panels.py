"""Which panels the report draws: a panel is (rig, case, grid point); a grid with more points
than :data:`reports.jobs.MAX_PANELS` gets the points :func:`panel_picks` picks (the lowest,
highest and median main metric, the centre, the corners), else the first ones.

Also the records a panel's figures read, the sweep axes of a controller's own sweep, and the
main metric the glance figures show.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from study.core.bands import rotational
from study.core.record import Record, RecordError

from . import claims as C
from .claimrows import own_sweep_labels
from .jobs import (
    MAX_LABELS,
    MAX_PANELS,
    MIN_PICKS,
    _f,
    _is_num,
    _reference_label,
    _rid,
    metric_label,
)


def panel_params(rows: Sequence[Mapping], roles) -> list[str]:
    """Swept columns that every controller takes (no ``LABEL:`` prefix) and the case does not
    fix: a ``sweep.grid`` over such a key gives each value a panel of its own."""
    case_k = next((p for p in roles["params"] if p.lower() == "case"), None)
    out = []
    for p in roles["params"]:
        if p.lower() in ("case", "seed") or ":" in p:
            continue
        if case_k and C._lockstep(rows, case_k, p):  # set by the case: not a grid of its own
            continue
        out.append(p)
    return out


def _panel_key(r: Mapping, roles) -> str:
    rig_k = roles["rig"]
    case_k = next((p for p in roles["params"] if p.lower() == "case"), None)
    rig = str(r.get(rig_k) or "rig") if rig_k else "rig"
    case = str(r.get(case_k) or "") if case_k else ""
    key = f"{rig}/{case}" if case else rig  # "/": _title tells the rig from the case
    for p in roles.get("panel_params", ()):
        key += f" {p.rsplit('.', 1)[-1]}={C.fmt_value(r.get(p))}"
    return key


def _all_panels(rows, roles) -> dict[str, dict[str, Mapping]]:
    """``{panel name: {label: row}}``: per (rig, case, grid point), the first row of each
    label, every panel; a label's own sweep (``"grav PD:controller.params.kp"``) names each
    of its runs there by its value (``"grav PD kp=100"``, :func:`reports.claimrows.
    own_sweep_labels`), so that two runs never read as one."""
    lab_k = roles["label"]
    by_label: dict[str, dict[str, list[Mapping]]] = {}
    for r in rows:
        labels = by_label.setdefault(_panel_key(r, roles), {})
        labels.setdefault(str(r.get(lab_k) or "run") if lab_k else "run", []).append(r)
    panels: dict[str, dict[str, Mapping]] = {}
    for key, labels in by_label.items():
        panel = panels.setdefault(key, {})
        for lab, rs in labels.items():
            for name, r in zip(own_sweep_labels(rs, lab, roles["params"]), rs, strict=True):
                panel.setdefault(name, r)
    return panels


def figure_names(rows: Sequence[Mapping], roles) -> list[str]:
    """Every name a figure gives a run or a controller: each label (the sweep and solve-time
    figures draw a label as one), and each name a panel gives a run of a label's own sweep
    (``"grav PD kp=100"``, :func:`_all_panels`). The report's palette is built from these, so
    that a run has one colour in every figure; from the labels alone, each figure would give
    a swept run whatever colour was free when it asked (:class:`reports.style.Palette`)."""
    lab_k = roles["label"]
    names = {str(r.get(lab_k) or "run") if lab_k else "run" for r in rows}
    for panel in _all_panels(rows, roles).values():
        names.update(panel)
    return sorted(names)


def _panels(
    rows, roles, metric: str | None = None, picks: dict[str, list[str]] | None = None
) -> tuple[dict[str, dict[str, Mapping]], list[str]]:
    """The panels drawn (at most :data:`MAX_PANELS`) and the names of those left out: the
    ones :func:`panel_picks` picked (``picks``, or computed from ``metric``) where the panels
    are grid points, else the first ones."""
    panels = _all_panels(rows, roles)
    names = list(panels)
    if picks is None:
        picks = panel_picks(panels, roles, metric)
    if picks:
        return {k: panels[k] for k in names if k in picks}, [k for k in names if k not in picks]
    return {k: panels[k] for k in names[:MAX_PANELS]}, names[MAX_PANELS:]


def _budgets(sizes: Sequence[int], total: int) -> list[int]:
    """``total`` panels shared among groups of ``sizes`` points: evenly, a group's unused
    share passed on to the others in order."""
    out = [0] * len(sizes)
    left = total
    while left > 0 and any(o < s for o, s in zip(out, sizes, strict=True)):
        needy = [i for i, (o, s) in enumerate(zip(out, sizes, strict=True)) if o < s]
        share = max(1, left // len(needy))
        for i in needy:
            give = min(share, sizes[i] - out[i], left)
            out[i] += give
            left -= give
            if left == 0:
                break
    return out


def panel_picks(panels, roles, metric: str | None) -> dict[str, list[str]]:
    """When the panels are the points of a sweep.grid and more than :data:`MAX_PANELS`: the
    ones to draw, each with the rules that picked it (:func:`reports.grid.pick_points`; per
    rig and case, the panels shared among them), ``{panel name: reasons}``; ``{}`` when every
    panel is drawn, the panels are not grid points, or a rig and case would get fewer than
    :data:`MIN_PICKS` of its points (many cases: then the first panels are drawn).

    The values ranked are the main metric (``metric``) of each point's reference controller
    (the run its figures draw), of finished runs only.
    """
    from . import grid as G

    params = roles.get("panel_params") or []
    if len(panels) <= MAX_PANELS or not params:
        return {}
    case_k = next((p for p in roles["params"] if p.lower() == "case"), None)
    groups: dict[tuple, list[str]] = {}
    for pname, labels in panels.items():
        r0 = next(iter(labels.values()))
        rig = r0.get(roles["rig"]) if roles["rig"] else None
        groups.setdefault((repr(rig), repr(r0.get(case_k)) if case_k else ""), []).append(pname)
    if len(groups) >= MAX_PANELS:
        return {}
    sizes = [len(g) for g in groups.values()]
    budgets = _budgets(sizes, MAX_PANELS)
    if any(b < min(s, MIN_PICKS) for b, s in zip(budgets, sizes, strict=True)):
        return {}  # too little room per case to show a range: the first panels, as listed
    st_k = roles["status"]
    words = metric_label(metric)[0].split(" (")[0] if metric else ""
    picks: dict[str, list[str]] = {}
    for names, budget in zip(groups.values(), budgets, strict=True):
        firsts = [next(iter(panels[n].values())) for n in names]
        moving = [p for p in params if len({repr(r.get(p)) for r in firsts}) > 1]
        axes = [G.grid_axis(firsts, p)["cells"] for p in moving]
        coords = [tuple(ax.index(repr(r.get(p))) for ax, p in zip(axes, moving, strict=True))
                  for r in firsts]  # fmt: skip
        ref = _reference_label(panels[names[0]])
        values = []
        for n in names:
            row = panels[n].get(ref)
            ok = row is not None and (not st_k or str(row.get(st_k) or "ok") == "ok")
            values.append(_f(row.get(metric)) if ok and metric else math.nan)
        for k, reasons in G.pick_points(
            coords, values, [len(a) for a in axes], budget, f"{words} of {ref}"
        ):
            picks[names[k]] = reasons
    return picks


def label_groups(labels: list[str], size: int = MAX_LABELS, first: str | None = None) -> list:
    """Split a panel's labels into groups of at most ``size`` for the comparison figures.

    Every group starts with the reference label (``first``, default the first label), so each
    figure shows the others against it; the other labels are spread evenly, in order, and each
    appears in exactly one group.

    Returns
    -------
    list of list of str
    """
    if len(labels) <= size:
        return [list(labels)]
    ref = first if first in labels else labels[0]
    rest = [lab for lab in labels if lab != ref]
    n = math.ceil(len(rest) / (size - 1))
    k = math.ceil(len(rest) / n)
    return [[ref, *rest[i : i + k]] for i in range(0, len(rest), k)]


def _load(results_dir: Path, panels) -> tuple[dict[str, Record], list[tuple[str, str]]]:
    records, missing = {}, []
    for labels in panels.values():
        for row in labels.values():
            rid = str(row.get("id") or row.get("run_id") or "")
            if not rid or rid in records:
                continue
            path = results_dir / "runs" / f"{rid}.npz"
            try:
                rec = Record.load(path, checked=True)
            except (OSError, ValueError, KeyError) as exc:
                missing.append((rid, f"{type(exc).__name__}: {exc}"))
                continue
            if rec.t.size == 0:
                missing.append((rid, "empty record"))
                continue
            records[rid] = rec
    return records, missing


def _panel_records(labels: Mapping[str, Mapping], records) -> dict[str, Record]:
    out = {}
    for label, row in labels.items():
        rec = records.get(str(row.get("id") or row.get("run_id") or ""))
        if rec is not None:
            out[label] = rec
    return out


def _dof_names(results_dir: Path, rows) -> tuple[str, ...] | None:
    """The DOF names of the first readable record of ``rows`` (for axis labels "... on z")."""
    for r in rows[:5]:
        try:
            meta = Record.read_meta(results_dir / "runs" / f"{_rid(r)}.npz", checked=True)
        except RecordError:
            continue
        names = (meta.get("rig") or {}).get("dof_names")
        if names:
            return tuple(names)
    return None


def _picks_note(all_panels, panels, roles, metric: str | None, heat: bool) -> str:
    """Which grid points the per-point figures show and by which rule (:func:`panel_picks`)."""
    from . import grid as G

    ref = _reference_label(next(iter(all_panels.values())))
    words = f"{metric_label(metric)[0].split(' (')[0]} of {ref}" if metric else "metric"
    return (
        f"The grid has {len(all_panels)} points; the per-point figures show {len(panels)} of "
        f"them, picked as {G.pick_rule(words, len(roles.get('panel_params') or []))} (each "
        "caption names the rule that picked its point). "
        + ("The heat map has every point, and the" if heat else "The")
        + " results tables in the appendix have every run."
    )


def _glance_columns(rows, claims) -> tuple[str | None, str | None]:
    """The max-error and return-time columns the at-a-glance figures show: the claims'
    metrics, else the DOF with the largest max error."""
    names = set(rows[0])
    err = next((c.claim.metric for c in claims if c.claim.metric.startswith("max_err")), None)
    settle = next((c.claim.metric for c in claims if c.claim.metric.startswith("settle")), None)
    if err is None:
        cands = [n for n in names if n.startswith("max_err_")]
        if cands:
            err = max(sorted(cands), key=lambda n: np.nanmax([_f(r.get(n)) for r in rows] + [0]))
    if settle is None and err is not None and f"settle_{err[8:]}" in names:
        settle = f"settle_{err[8:]}"
    return err, settle


def _has_angles(paths) -> bool:
    """Whether the first readable record among ``paths`` has an angle DOF (its rig's units,
    :func:`study.core.bands.rotational`): the captions then name the band in radians too."""
    for p in paths:
        try:
            meta = Record.read_meta(p, checked=True)
        except RecordError:  # a missing or unreadable record: its figure says so, not the caption
            continue
        n = len(((meta.get("rig") or {}).get("dof_names")) or ())
        return bool(rotational(meta, n).any())
    return False


def _strip_label(col: str, labels: set[str]) -> str:
    """A sweep column without its controller-label prefix (``MPC:controller.params.q_pos``)."""
    head, sep, tail = col.partition(":")
    return tail if sep and head in labels else col


def _lockstep(rows: list[Mapping], a: str, b: str) -> bool:
    """True when columns ``a`` and ``b`` determine each other over ``rows`` (a zip sweep)."""
    fwd: dict[str, str] = {}
    bwd: dict[str, str] = {}
    for r in rows:
        va, vb = repr(r.get(a)), repr(r.get(b))
        if fwd.setdefault(va, vb) != vb or bwd.setdefault(vb, va) != va:
            return False
    return True


def sweep_axes(rows: list[Mapping], params: list[str], lab_k: str | None) -> dict:
    """The sweeps of one panel's rows, per controller label.

    A label's swept columns are those that vary over its rows; columns that move in lock-step
    (a ``sweep.zip``) form one axis, plotted against its first numeric column. Columns aimed
    at one label (``LABEL:key``) are matched across labels by the key without the prefix.

    Returns
    -------
    dict
        ``(x key, (lock-step keys...)) -> {label: (x column, [the axis' columns])}``, with
        keys stripped of label prefixes; in first-seen order.
    """
    by_label: dict[str, list[Mapping]] = {}
    for r in rows:
        by_label.setdefault(str(r.get(lab_k) or "run") if lab_k else "run", []).append(r)
    labels = set(by_label)
    axes: dict[tuple, dict] = {}
    for lab, rl in by_label.items():
        varying = [p for p in params if len({repr(r.get(p)) for r in rl}) > 1]
        groups: list[list[str]] = []
        for c in varying:
            g = next((g for g in groups if _lockstep(rl, g[0], c)), None)
            if g is None:
                groups.append([c])
            else:
                g.append(c)
        for g in groups:
            x = next((c for c in g if len({r.get(c) for r in rl if _is_num(r.get(c))}) > 1), None)
            if x is None:  # no numeric column (a list-valued key): drawn by value, in order
                x = g[0]
            key = (
                _strip_label(x, labels),
                tuple(_strip_label(c, labels) for c in g if c != x),
            )
            axes.setdefault(key, {})[lab] = (x, g, varying)
    return axes
