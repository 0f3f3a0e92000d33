"""Figure jobs over the summary rows alone (no record is read to draw them): each sweep against
the reference controller, the headroom map, the main metric's heat map over a two-key grid, the
robustness figures of a study of effects.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping

import numpy as np

from . import claims as C
from .jobs import (
    COMPARE_LABELS,
    MAX_PANELS,
    FigJob,
    _f,
    _is_num,
    _lab,
    _na_note,
    _rid,
    _slug,
    _title,
    _weight,
    display_unit,
    metric_label,
)
from .panels import _dof_names, _panel_key, sweep_axes


def _grid_jobs(config, rows, roles, err_col, results_dir) -> list[FigJob]:
    """The heat maps of a two-key sweep.grid (:mod:`reports.grid`): per rig, the main metric
    over the two keys, a panel per controller (and case, and any other swept setting), at most
    :data:`reports.grid.MAX_HEAT_PANELS` a figure, one colour scale for the rig's figures."""
    from . import grid as G

    keys = G.grid_keys(config)
    if not keys or not err_col or any(k not in rows[0] for k in keys):
        return []
    mlabel, scale = metric_label(err_col)
    unit = mlabel.rsplit("(", 1)[-1].rstrip(")") if "(" in mlabel else ""
    case_k = next((p for p in roles["params"] if p.lower() == "case"), None)
    by_rig: dict[str, list[Mapping]] = {}
    for r in rows:
        rig = str(r.get(roles["rig"]) or "rig") if roles["rig"] else "rig"
        by_rig.setdefault(rig, []).append(r)
    jobs = []
    for rig, rrows in by_rig.items():
        others = [
            p
            for p in roles["params"]
            if p not in keys
            and p.lower() not in ("seed", "case")
            and len({repr(r.get(p)) for r in rrows}) > 1
            and not (case_k and C._lockstep(rrows, case_k, p))
            and not any(C._lockstep(rrows, k, p) for k in keys)
        ]
        groups = ([case_k] if case_k and len({r.get(case_k) for r in rrows}) > 1 else []) + others
        payload = G.heatmap_payload(
            rrows,
            keys,
            (err_col, mlabel, scale),
            label_key=roles["label"],
            status_key=roles["status"],
            group_keys=groups,
            dof_names=_dof_names(results_dir, rrows),
        )
        if payload is None:
            continue
        vals = [v for p in payload["panels"] for row in p["values"] for v in row]
        fin = [v for v in vals if math.isfinite(v)]
        payload["range"] = [min(fin), max(fin)] if fin else None
        chunks = [
            payload["panels"][k : k + G.MAX_HEAT_PANELS]
            for k in range(0, len(payload["panels"]), G.MAX_HEAT_PANELS)
        ]
        for n, chunk in enumerate(chunks):
            part = {**payload, "panels": chunk}
            name = f"heatmap_{_slug(rig)}" + (f"_{n + 1}" if len(chunks) > 1 else "")
            jobs.append(
                FigJob(
                    name,
                    _heatmap_caption(rig, part, len(by_rig) > 1),
                    "glance",
                    "heatmap",
                    part,
                    lead=G.grid_sentences(part, unit),
                    lead_what=(
                        f"{mlabel.split(' (')[0]} over {part['x']['words']} and "
                        f"{part['y']['words']}"
                        + (f" on the {rig.replace('_', '-')} rig" if len(by_rig) > 1 else "")
                    ),
                )
            )
    return jobs


def _heatmap_caption(rig: str, payload: Mapping, name_rig: bool) -> str:
    """What the heat map shows, its scales, and the runs drawn as failed (by status)."""
    from .heatmap import LOG_COLOR_SPAN

    ax_x, ax_y, met = payload["x"], payload["y"], payload["metric"]

    def axis(a, where: str) -> str:
        how = [a["unit"]] if a["unit"] and a["numeric"] else []
        how += ["log axis"] if a["scale"] == "log" else []
        how += ["cells evenly spaced"] if a["scale"] == "category" and a["numeric"] else []
        return f"{a['words']} ({', '.join([*how, where])})"

    failed: dict[str, int] = {}
    missing = 0
    for p in payload["panels"]:
        for srow, nrow in zip(p["status"], p["runs"], strict=True):
            for st, n in zip(srow, nrow, strict=True):
                if st == "":
                    missing += 1
                elif st != "ok":
                    failed[st] = failed.get(st, 0) + n
    rng = payload.get("range")
    log = bool(rng and rng[0] > 0 and rng[1] / rng[0] >= LOG_COLOR_SPAN)
    text = (
        ("" if not name_rig else f"{rig.replace('_', '-')} rig: ")
        + f"{met['label']} over {axis(ax_x, 'across')} and {axis(ax_y, 'up')}, a panel "
        f"per {' and '.join(['controller', *payload.get('split', [])])}, on one colour scale"
        + (" (logarithmic: the values span a factor of more than 100)" if log else "")
        + "; dark is low."
        + (
            f" Each cell is the mean of its {payload['seeds']} seeds."
            if payload["seeds"] > 1
            else " Each cell is one run."
        )
    )
    if failed:
        text += (
            " Grey, hatched: runs that did not finish ("
            + ", ".join(
                f"{st.replace('+', ' / ')}: {n} run{'s' * (n != 1)}" for st, n in failed.items()
            )
            + "), not coloured by what they measured until they stopped."
        )
    if missing:
        text += f" White: no run at that point ({missing} cell{'s' * (missing != 1)})."
    if payload.get("unswept"):
        text += f" Not swept over both keys, so not drawn: {', '.join(payload['unswept'])}."
    return text


def _robustness_jobs(config, rows, panels, results_dir, claims=()) -> list[FigJob]:
    """A study sweeping ``effects.*`` (reports/robustness.py): each metric against each
    effect's level per controller, at a glance (each axis at least 2 of the claims' margins on
    its metric wide); the motor torque index (the paper's Figs. 6, 9, 12) of the panels whose
    plant has a drive."""
    from . import robustness as RB
    from .plan import _claim_margins

    cases = (config.get("sweep") or {}).get("cases") or ()
    if not RB.sets_effects(cases):
        return []  # no case sets an effect: no drive of a case's own either
    # The figures against each effect's level only where cases sweep one (robustness.yaml);
    # a study whose cases set effects of their own (section IV-B's bench) is cases x
    # controllers: its glance figures are per case.
    fams = [vars(f) for f in RB.effect_families(cases)]
    jobs = []
    for m in RB.ROBUSTNESS_METRICS if fams else ():
        vals = {_f(r.get(m)) for r in rows} - {math.nan}
        if len({v for v in vals if not math.isnan(v)}) < 2:
            continue  # the same for every run: the tables say it
        jobs.append(FigJob(
            f"robustness_{m}", f"{RB.metric_label(m, unit=display_unit(m)[0])} against each "
            "effect's level (off: the ideal rig), one line per controller; a cross is a run "
            "that stopped (diverged, hit the tension floor) at what it measured until then."
            + _na_note(rows, m),
            "glance", "robustness",
            {"rows": [dict(r) for r in rows], "metric": m, "families": fams,
             "margins": _claim_margins(claims)},
        ))  # fmt: skip
    drive: dict[str, dict[str, str]] = {}  # per case and rig (not the panels: capped)
    for r in rows:
        if not math.isnan(_f(r.get("torque_index_max"))):
            where = f"{r.get('case', '')} {r.get('rig', '')}".strip()
            runs = drive.setdefault(where, {})
            if len(runs) < COMPARE_LABELS:
                runs[str(r.get("label"))] = str(results_dir / "runs" / f"{_rid(r)}.npz")
    for where, runs in list(drive.items())[:MAX_PANELS]:
        jobs.append(FigJob(
            f"torque_index_{_slug(where)}", f"{where}: motor torque index (% of the rated "
            "torque) as the winches delivered it.", "paper", "torque_index", {"runs": runs},
        ))  # fmt: skip
    return jobs


def _x_values(vals: list) -> tuple[list[float], str, bool]:
    """Numbers to plot a swept column against: the values themselves, the one element that
    varies of list values (``[null, 29.42]`` -> 29.42), else positions 0, 1, ...

    Returns (xs, suffix for the axis label, numeric)."""
    if all(_is_num(v) for v in vals):
        return [float(v) for v in vals], "", True
    parsed = []
    for v in vals:
        try:
            parsed.append(json.loads(v) if isinstance(v, str) else v)
        except (TypeError, ValueError):
            parsed.append(None)
    if all(isinstance(p, list) for p in parsed) and len({len(p) for p in parsed}) == 1:
        n = len(parsed[0])
        moving = [i for i in range(n) if len({repr(p[i]) for p in parsed}) > 1]
        if len(moving) == 1 and all(_is_num(p[moving[0]]) for p in parsed):
            i = moving[0]
            return [float(p[i]) for p in parsed], f"[{i}]", True
    order = list(dict.fromkeys(repr(v) for v in vals))
    return [float(order.index(repr(v))) for v in vals], "", False


def _sweep_jobs(rows, roles, panels, refs, metrics) -> list[FigJob]:
    """One figure per sweep axis (a controller's own sweep, or a grid) and panel: the swept
    controllers' metrics against the swept value (:func:`reports.figures.plot_sweep_metrics`,
    one panel per metric that has a value), the reference controller as a dashed line."""
    if not metrics:
        return []
    from .labels import human_label

    lab_k = roles["label"]
    params = [
        p
        for p in roles["params"]
        if p.lower() not in ("case", "seed") and p not in roles["panel_params"]
    ]
    by_panel: dict[str, list[Mapping]] = {}
    for r in rows:
        by_panel.setdefault(_panel_key(r, roles), []).append(r)
    cols = [m[0] for m in metrics]
    jobs = []
    for pname in panels:
        prows = by_panel.get(pname, [])
        ref = refs[pname]
        for (xkey, moving), swept in sweep_axes(prows, params, lab_k).items():
            points, logx, suffix, numeric = [], True, "", True
            for lab, (xcol, group, varying) in swept.items():
                rl = [r for r in prows if _lab(r, roles) == lab]
                others = [c for c in varying if c not in group]
                sel = [r for r in rl if all(repr(r.get(c)) == repr(rl[0].get(c)) for c in others)]
                xs, suffix, numeric = _x_values([r.get(xcol) for r in sel])
                if not numeric:  # categories: the values themselves, in the study's order
                    xs = [_parsed(r.get(xcol)) for r in sel]
                for x, r in zip(xs, sel, strict=True):
                    points.append({"label": lab, "x": x, **{c: _f(r.get(c)) for c in cols}})
                logx &= numeric and min(xs) > 0 and max(xs) / min(xs) >= 50
            ref_row = None
            if ref not in swept:  # the reference is swept itself: no separate line
                ref_row = next((r for r in prows if _lab(r, roles) == ref), None)
            references = {ref: {c: _f(ref_row.get(c)) for c in cols}} if ref_row else {}
            try:
                xlabel = human_label(xkey) + suffix
            except Exception:  # a key the schema does not know: its last part
                xlabel = xkey.rsplit(".", 1)[-1] + suffix
            words = xlabel.split(" (")[0]
            if moving:
                xlabel += " (with " + ", ".join(m.rsplit(".", 1)[-1] for m in moving) + ")"
            swept_labels = list(swept)
            with_ = ", ".join(m.rsplit(".", 1)[-1] for m in moving)
            jobs.append(
                FigJob(
                    f"sweep_{_slug(xkey)}_{_slug(pname)}",
                    f"{_title(pname)}: {words[:1].lower() + words[1:]} swept for "
                    f"{', '.join(swept_labels)}"
                    + (f" (with {with_})" if moving else "")
                    + (f", against {ref} (dashed, not swept)" if references else "")
                    + ": "
                    + " and ".join(m[1] for m in metrics)
                    + ". A missing point: no value (e.g. never back within the band).",
                    "glance",
                    "sweep",
                    {
                        "rows": points,
                        "metrics": {m[0]: m[1] for m in metrics},
                        "scales": {m[0]: m[2] for m in metrics},
                        "references": references,
                        "xlabel": xlabel,
                        "logx": bool(logx),
                    },
                )
            )
    return jobs


def _parsed(v):
    """A summary cell as its value: JSON text (a list-valued key) parsed, else as it is."""
    if isinstance(v, str):
        try:
            return json.loads(v)
        except ValueError:
            return v
    return v


def _headroom_jobs(rows, roles, panels, refs, err_col, settle_col, claim_margins=None):
    """The headroom map, when panels differ by the box's upper bound (a grid over it): per
    design (label) and headroom, the reference's margin on error and on return time, and each
    cell's margin of practical equivalence (``claim_margins``: column -> (abs, rel), the
    claims'; else the metric's resolution and 1 %, :func:`reports.glance.margin_floor`)."""
    from .glance import margin_floor

    box_keys = [p for p in roles["panel_params"] if p.startswith("limits.box")]
    if not box_keys or not err_col:
        return []
    if len(roles["panel_params"]) > 1:
        # A grid over the box and another key: the panels at one headroom differ in the other
        # key, so a column per headroom would mix them; the grid's heat map shows both.
        return []
    key = box_keys[0]
    by_rig: dict[str, list] = {}
    for pname, labels in panels.items():
        any_row = next(iter(labels.values()))
        rig = str(any_row.get(roles["rig"])) if roles["rig"] else "rig"
        by_rig.setdefault(rig, []).append((pname, labels))
    jobs = []
    for rig, plist in by_rig.items():
        ups = _x_values([next(iter(lb.values())).get(key) for _, lb in plist])
        if not ups[2] or len(plist) < 2:
            continue
        weight = _weight(rig)
        order = sorted(range(len(plist)), key=lambda i: ups[0][i])
        head = [round(ups[0][i] - weight, 4) for i in order]
        ref = refs[plist[0][0]]
        designs = [lab for lab in plist[0][1] if lab != ref]
        if not designs:  # one controller: nobody to place against the reference
            continue
        mets = [(err_col, "max |e| (ref. lower = better)", 1e3, "mm")]
        if settle_col:
            mets.append((settle_col, "return time (ref. sooner = better)", 1.0, "s"))
        margins, within = [], []
        for col, _, scale, _ in mets:
            m = np.full((len(designs), len(order)), np.nan)
            w = np.full_like(m, np.nan)
            for j, i in enumerate(order):
                labels = plist[i][1]
                rv = _f(labels.get(ref, {}).get(col)) if ref in labels else math.nan
                for di, d in enumerate(designs):
                    if d in labels:
                        dv = _f(labels[d].get(col))
                        m[di, j] = (dv - rv) * scale
                        pair = (dv * scale, rv * scale)
                        w[di, j] = margin_floor(col, pair, claim_margins, scale)
            margins.append(m.tolist())
            within.append(w.tolist())
        jobs.append(
            FigJob(
                f"headroom_{_slug(rig)}",
                f"Headroom map, {rig.replace('_', '-')} rig: {ref}'s margin over each design "
                f"(positive, red: {ref} better; blue: the design better) on (a) max error and "
                f"(b) return time, against the box's upward headroom above the weight "
                f"({weight:.2f} N). Grey cells (equal): the difference is within the claim's "
                "margin, equal within the margin. A dash: no value (e.g. neither came back).",
                "glance",
                "headroom",
                {
                    "headroom": head,
                    "designs": designs,
                    "margins": margins,
                    "titles": [m[1] for m in mets],
                    "units": [m[3] for m in mets],
                    "reference": ref,
                    "within": within,
                },
            )
        )
    return jobs
