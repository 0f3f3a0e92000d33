"""The report's figure plan: per panel the glance, paper-style and per-run figures, and the
trend claims' figures, as :class:`reports.jobs.FigJob` (nothing is drawn here).

The figures over the summary rows alone (sweeps, headroom, heat maps, robustness) are planned
in :mod:`reports.sweepjobs`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from study.core.bands import BAND_ANGLE, band_words

from . import claims as C
from .jobs import (
    COMPARE_LABELS,
    MAX_TREND_PANELS,
    TENSION_LABELS,
    FigJob,
    _is_num,
    _panel_title,
    _reference_label,
    _rid,
    _slug,
    display_unit,
    metric_label,
)
from .panels import _has_angles
from .studyfacts import (
    LIMIT_KINDS,
    binding_words,
)
from .sweepjobs import _headroom_jobs, _sweep_jobs


def _has_envelope(row: Mapping) -> bool:
    """Whether a run kept an envelope (its envelope metric applies: a number, not empty)."""
    return _is_num(row.get("env_outside_time"))


def _binds_clause(limits: Sequence[str]) -> str:
    """ " and the intervals <a limit of the study's kinds binds>" ("" for a study without)."""
    words = binding_words(limits)
    return f" and the intervals {words}" if words else ""


def _featured(
    panel: Mapping[str, Mapping], ref: str, wanted: Sequence[str], label_key: str | None
) -> list[str]:
    """The reference, then the runs the claims compare it with (in summary order), then the
    rest: the order in which the paper-style figures take controllers. A run is named by the
    panel (``"grav PD kp=100"`` for a label's own sweep) and matched by that name or by its
    row's label (``"grav PD"``): a claim ``against: ["grav PD"]`` speaks of each of its runs."""
    import fnmatch

    def claimed(name: str) -> bool:
        own = str(panel[name].get(label_key) or "") if label_key else ""
        return any(fnmatch.fnmatchcase(name, p) or (own and fnmatch.fnmatchcase(own, p))
                   for p in wanted)  # fmt: skip

    names = list(panel)
    hit = [n for n in names if n != ref and claimed(n)]
    return [ref, *hit, *[n for n in names if n != ref and n not in hit]]


class _Where:
    """Where a panel's records are and what it is called in a caption."""

    def __init__(self, results_dir, picks: Mapping[str, Sequence[str]]) -> None:
        self.runs_dir = results_dir / "runs"
        self.picks = picks

    def title(self, pname: str) -> str:
        """The panel's name, and the rule that picked it if one did."""
        why = self.picks.get(pname)
        return _panel_title(pname) + (f" (picked as {' and '.join(why)})" if why else "")

    def path(self, r) -> str:
        return str(self.runs_dir / f"{_rid(r)}.npz")


def _glance_caption(
    where, pname, labels, roles, ref, metrics, settle_col, words, margins=None
) -> str:
    """The glance figure's caption, and the metrics it shows: only those some controller has
    a value of get a panel (plot_glance drops the others); the caption says why one is
    missing. ``margins``: the claims' (:func:`_claim_margins`); a metric no claim is on is
    greyed within its resolution and 1 % (:func:`reports.glance.margin_floor`), and the
    caption says which."""
    shown = [m for m in metrics if any(_is_num(r.get(m[0])) for r in labels.values())]
    gone = [m for m in metrics if m not in shown]
    shown = shown or metrics[:1]
    claimed = bool(margins) and all(m[0] in margins for m in shown)
    margin = (
        "the claim's margin"
        if claimed
        else "the margin of practical equivalence (the claim's where a claim is on the "
        "metric, else the metric's resolution and 1 %)"
        if margins
        else "the margin of practical equivalence (the metric's resolution and 1 %)"
    )
    caption = (
        f"{where.title(pname)}: every controller's {shown[0][1].split(' (')[0]}"
        + (f" and {shown[1][1].split(' (')[0]}" if len(shown) > 1 else "")
        + f", against {ref} (dashed line; the differences to it are printed, blue "
        f"where {ref} is better, grey where the difference is within {margin}: equal "
        "within the margin)."
        + (
            f" Return time: from when |e| stays within the {words} band; open marker: never back."
            if len(shown) > 1
            else ""
        )
        + (
            f" No controller is back within the {words} band for good in this "
            "case (no return-time panel)."
            if gone and gone[0][0] == settle_col
            else ""
        )
        + _unfinished(labels, roles, glance=True)
    )
    return caption


def _glance_jobs(where, panels, refs, roles, metrics, settle_col, claims, bands) -> list[FigJob]:
    """Per panel: every controller's metrics against the reference controller's."""
    jobs = []
    if not metrics:
        return jobs
    for pname, labels in panels.items():
        ref = refs[pname]
        order = [ref] + [lab for lab in labels if lab != ref]
        words = band_words(*bands, _has_angles(where.path(r) for r in labels.values()))
        jobs.append(
            FigJob(
                f"glance_{_slug(pname)}",
                _glance_caption(
                    where,
                    pname,
                    labels,
                    roles,
                    ref,
                    metrics,
                    settle_col,
                    words,
                    _claim_margins(claims),
                ),  # fmt: skip
                "glance",
                "glance",
                {
                    "runs": [(lab, dict(labels[lab])) for lab in order],
                    "metrics": metrics,
                    "reference": ref,
                    "margins": _claim_margins(claims),
                },
            )
        )
    return jobs


def _compare_jobs(where, panels, refs, roles, wanted, bands, limits) -> list[FigJob]:
    """Per panel: the featured controllers' trajectories and errors, and their tensions."""
    band, band_angle = bands
    jobs = []
    for pname, labels in panels.items():
        ref = refs[pname]
        group = _featured(labels, ref, wanted, roles["label"])[:COMPARE_LABELS]
        runs = {lab: where.path(labels[lab]) for lab in group}
        rest = len(labels) - len(group)
        words = band_words(band, band_angle, _has_angles(runs.values()))
        shown = f" The other {rest} controllers are in the at-a-glance figure." if rest else ""
        jobs.append(
            FigJob(
                f"compare_{_slug(pname)}",
                f"{where.title(pname)}: trajectories against the target"
                + (f", with the envelope band of {ref}" if _has_envelope(labels[ref]) else "")
                + f" (left), and tracking errors with the instants each is back within the "
                f"{words} band" + _binds_clause(limits) + f" (right), "
                f"{', '.join(group)}.{shown}" + _unfinished({g: labels[g] for g in group}, roles),
                "paper",
                "compare",
                {"runs": runs, "band": band, "band_angle": band_angle},
            )
        )
        tgroup = group[:TENSION_LABELS]
        jobs.append(
            FigJob(
                f"tensions_{_slug(pname)}",
                f"{where.title(pname)}: cable tensions of {', '.join(tgroup)}."
                + tension_excess_words({g: labels[g] for g in tgroup}),
                "paper",
                "tensions",
                {"runs": {lab: where.path(labels[lab]) for lab in tgroup}},
            )
        )
    return jobs


def _input_jobs(where, panels, refs, roles, wanted, limits) -> tuple[list[FigJob], dict]:
    """Per panel the generalised force figure; and each rig's first panel (rig -> (panel,
    reference label, its record)), for the rig figures."""
    jobs = []
    rigs: dict[str, tuple[str, str, str]] = {}
    for pname, labels in panels.items():
        group = _featured(labels, refs[pname], wanted, roles["label"])[:COMPARE_LABELS]
        jobs.append(
            FigJob(
                f"control_input_{_slug(pname)}",
                f"{where.title(pname)}: generalised force delivered (and commanded, where it "
                "differs)"
                + (" against the box" if "box" in limits else "")
                + f", {', '.join(group)}."
                + box_excess_words({g: labels[g] for g in group}),
                "appendix",
                "control_input",
                {"runs": {lab: where.path(labels[lab]) for lab in group}},
            )
        )
        rig = str(next(iter(labels.values())).get(roles["rig"])) if roles["rig"] else ""
        if rig not in rigs:
            rigs[rig] = (pname, refs[pname], where.path(labels[refs[pname]]))
    return jobs, rigs


def _rig_jobs(where, rigs: dict[str, tuple[str, str, str]]) -> list[FigJob]:
    """The rig and the reference controller's path: one figure, or a panel per rig."""
    if len(rigs) == 1:
        ((rig, (pname, lab, rec)),) = rigs.items()
        return [
            FigJob(
                f"rig_{_slug(pname)}",
                f"{where.title(pname)}: the {rig.replace('_', '-')} rig and {lab}'s path.",
                "appendix",
                "rig",
                {"runs": {lab: rec}},
            )
        ]
    if not rigs:
        return []
    # one figure, a panel per rig (each drawn in its own case's first panel)
    return [
        FigJob(
            "rigs",
            "The rigs, each with the reference controller's path in its first case: "
            + "; ".join(
                f"({chr(97 + i)}) {where.title(p)}, {lab}"
                for i, (p, lab, _) in enumerate(rigs.values())
            )
            + ".",
            "appendix",
            "rigs",
            {
                "groups": {
                    f"{rig.replace('_', '-')} rig": {lab: rec}
                    for rig, (_, lab, rec) in rigs.items()
                }
            },
        )
    ]


def _one_per_controller(where, runs: Mapping[str, Mapping]) -> dict[str, str]:
    """``{run name: record path}``, one run per controller label: a label's own sweep
    (``"grav PD kp=100"``, ``"grav PD kp=400"``) steps in the same time, its first run
    speaks for it (the step-time figure's legend stays one entry per controller), under its
    panel name and so in its colour in every other figure."""
    out: dict[str, tuple[str, str]] = {}
    for name, r in runs.items():
        out.setdefault(str(r.get("label") or name), (name, where.path(r)))
    return dict(out.values())


def _solve_time_jobs(where, panels) -> list[FigJob]:
    first_panel = next(iter(panels.values()), {})
    if not first_panel:
        return []
    return [
        FigJob(
            "solve_times",
            "Controller step time (wall time of each control step), distribution per "
            f"controller, in {where.title(next(iter(panels)))}. A controller that ran as the "
            "compiled law is not timed step by step: its dashed line is the kernel's wall "
            "time per control step.",
            "appendix",
            "solve_times",
            {"runs": _one_per_controller(where, first_panel)},
        )
    ]


def _plan(
    results_dir,
    rows,
    roles,
    panels,
    palette,
    band,
    err_col,
    settle_col,
    claims=(),
    band_angle=BAND_ANGLE,
    *,
    picks: Mapping[str, Sequence[str]] | None = None,
    limits: Sequence[str] = LIMIT_KINDS,
) -> list[FigJob]:
    """The figures of the report, in order; ``limits`` are the limit kinds the study sets
    (:func:`reports.studyfacts.limit_kinds`): the captions name only those."""
    metrics = _glance_metrics(err_col, settle_col)
    where = _Where(results_dir, picks or {})
    refs = {pname: _reference_label(labels) for pname, labels in panels.items()}
    bands = (band, band_angle)
    jobs = _glance_jobs(where, panels, refs, roles, metrics, settle_col, claims, bands)
    trends = _trend_jobs(claims)
    heads = _headroom_jobs(rows, roles, panels, refs, err_col, settle_col, _claim_margins(claims))
    if heads:  # the map answers first; the per-point dot charts go to the appendix
        for j in jobs:
            j.section = "appendix"
    jobs = trends + heads + jobs
    jobs += _sweep_jobs(rows, roles, panels, refs, metrics)
    wanted = [p for c in claims for p in c.claim.against]
    jobs += _compare_jobs(where, panels, refs, roles, wanted, bands, limits)
    inputs, rigs = _input_jobs(where, panels, refs, roles, wanted, limits)
    return jobs + inputs + _rig_jobs(where, rigs) + _solve_time_jobs(where, panels)


def _amount(v: float, unit: str) -> str:
    return f"{v:.3g} {unit}" if abs(v) < 1e3 else f"{v:.0f} {unit}"


def box_excess_words(runs: Mapping[str, Mapping]) -> str:
    """The control-input caption's words on the delivered force outside the box, from the
    runs' summary rows (``box_excess_time_<d>``, ``box_excess_max_<d>``: study/runs/excess.py,
    the intervals the figure hatches): per run that left it, per DOF, how long and by how much
    at most; that every run kept it; or "" where no run has a box."""
    from study.core.metric_registry import unit_of

    out, boxed = [], False
    for lab, r in runs.items():
        if not _is_num(r.get("box_excess_time")):
            continue  # no box in this run
        boxed = True
        parts = []
        for k, t in r.items():
            d = k.removeprefix("box_excess_time_")
            if d == k or not (_is_num(t) and t > 0):
                continue
            mx = r.get(f"box_excess_max_{d}")
            up = f", up to {_amount(mx, unit_of(f'box_excess_max_{d}'))}" if _is_num(mx) else ""
            parts.append(f"{d} {t:.3g} s{up}")
        if parts:
            st = str(r.get("status") or "ok")
            out.append(f"{lab}{'' if st == 'ok' else f' ({st})'}: {', '.join(parts)}")
    if out:
        return (
            " Delivered force outside the box (hatched, in the controller's colour): "
            + "; ".join(out)
            + "."
        )
    return " The delivered force kept the box in every run shown." if boxed else ""


def tension_excess_words(runs: Mapping[str, Mapping]) -> str:
    """The tension caption's words on the tensions outside their bounds, from the runs'
    summary rows (``tension_excess_time``, ``tension_excess_max_<j>``): per run, how long and
    the largest excess with its cable; "" where every run kept them."""
    out, driven = [], False
    for lab, r in runs.items():
        t = r.get("tension_excess_time")
        if not (_is_num(t) and t > 0):
            continue
        cab = {
            k.removeprefix("tension_excess_max_"): v
            for k, v in r.items()
            if k.startswith("tension_excess_max_") and _is_num(v)
        }
        worst = f", up to {_amount(max(cab.values()), 'N')} (cable {max(cab, key=cab.get)})"
        out.append(f"{lab} {t:.3g} s" + (worst if cab else ""))
        driven |= r.get("slack_time") not in (None, "")
    if not out:
        return ""
    return (
        " Tensions outside their bounds: "
        + "; ".join(out)
        + (
            " (on winches: transients of the drum and the elastic cable, a slack one "
            "included; the limit kept is each motor's torque)"
            if driven
            else ""
        )
        + "."
    )


def _trend_jobs(claims) -> list[FigJob]:
    """The trend claims as figures: per claim and setting one panel, the metric along the
    claim's cases, each step coloured by its outcome."""
    panels = []
    for res in claims:
        c = res.claim
        if c.kind != "trend":
            continue
        steps = [f"{a} \u2192 {b}" for a, b in zip(c.over[:-1], c.over[1:], strict=True)]
        ylabel, scale = metric_label(c.metric)
        groups: dict[tuple[str, str], dict[str, C.Comparison]] = {}
        for x in res.comparisons:
            groups.setdefault((x.case, x.setting), {})[x.other] = x
        for (where, setting), by_step in groups.items():
            vals = [math.nan] * len(c.over)
            outs = []
            for i, st in enumerate(steps):
                x = by_step.get(st)
                outs.append(x.outcome if x else C.MISSING)
                if x is None:
                    continue
                for j, v in ((i, x.subject_value), (i + 1, x.other_value)):
                    if not math.isnan(v):
                        vals[j] = v * scale if math.isfinite(v) else math.inf
            if all(math.isnan(v) for v in vals):
                continue
            panels.append(
                {
                    "title": c.name,
                    "setting": ", ".join(t for t in (where, setting) if t),
                    # the widest margin of practical equivalence of the panel's steps
                    "tolerance": max(
                        (x.within for x in by_step.values() if math.isfinite(x.within)),
                        default=0.0,
                    )
                    * scale,
                    "ylabel": ylabel,
                    "cases": list(c.over),
                    "values": vals,
                    "outcomes": outs,
                }
            )
    jobs = []
    for k in range(0, len(panels), MAX_TREND_PANELS):
        part = f"_{k // MAX_TREND_PANELS + 1}" if len(panels) > MAX_TREND_PANELS else ""
        jobs.append(
            FigJob(
                f"trends{part}",
                "The study's trend claims: per claim (and setting) the metric along the claim's "
                "cases, in order; a blue step goes the claimed way, a vermillion one against "
                "it, a grey one is a tie (within the claim's margin) or has no value. Open "
                "marker: never back within the band.",
                "glance",
                "trend",
                {"claims": panels[k : k + MAX_TREND_PANELS]},
            )
        )
    return jobs


def _glance_metrics(err_col, settle_col) -> list:
    out = []
    if err_col:
        label, scale = metric_label(err_col)
        out.append((err_col, label, scale, display_unit(err_col)[0]))
    if settle_col:
        d = settle_col[7:]
        out.append((settle_col, f"return time, {d} (s)", 1.0, "s"))
    return out


def _unfinished(labels: Mapping[str, Mapping], roles, glance: bool = False) -> str:
    """A caption's note on the runs of a panel that did not finish (their values are what
    they measured until they stopped), or ""; ``glance``: the dot chart's cross, and the
    claims' rule its labels follow (a run that failed loses)."""
    st = roles["status"]
    if not st:
        return ""
    bad: dict[str, list[str]] = {}
    for lab, r in labels.items():
        s = str(r.get(st) or "ok")
        if s != "ok":
            bad.setdefault(s, []).append(lab)
    if not bad:
        return ""
    return (
        " Did not finish: "
        + "; ".join(f"{', '.join(labs)} ({s})" for s, labs in bad.items())
        + (
            ", drawn as a cross at what they measured until they stopped; a run that failed "
            "loses, whatever it measured"
            if glance
            else ", drawn with what they measured until they stopped"
        )
        + "."
    )


def _claim_margins(claims) -> dict[str, tuple[float, float]]:
    """metric -> (abs, rel) of the first claim on it: the margin the glance figures grey
    ("equal within the margin") and keep their axes wider than (reports.glance)."""
    out: dict[str, tuple[float, float]] = {}
    for res in claims:
        c = res.claim
        if c.metric and c.metric not in out:
            out[c.metric] = tuple(c.margin_parts())
    return out
