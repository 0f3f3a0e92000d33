"""Page 1's answer: per case, the subject (ENV) against the *best* MPC on each claim's metric,
the cases in plain words, and one sentence per limit kind generated from the study's results.

The best MPC of a case is, per claim, the compared controller family (the claim's ``against``)
with the best value of the claim's metric there (the lowest for ``better: lower``); the
difference is the subject's value minus it, and its outcome is that comparison's (a tie within
the claim's margin of practical equivalence, a win, a loss; a failed run loses). The cases are
named from their settings (rig, limit kind and its level, hold), never by their config label:
``"two-cable, box 0.02 N above the weight, force held"``.

Plain data out; :mod:`reports.pages` prints it, :mod:`reports.figkinds` (``"answer"``) draws it.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

from . import claimtypes as T
from .studyfacts import _scenario_kinds, case_scenarios

__all__ = [
    "CaseFacts",
    "CaseAnswer",
    "case_facts",
    "case_answers",
    "answer_sentences",
    "case_verdict_table",
    "case_order",
]

#: A sentence names the cases of an outcome when there are at most this many (more: the
#: figure and the verdict table on page 1 name them).
MAX_NAMED = 4

#: The limit kinds page 1 answers for, and how a sentence names them.
KIND_WORDS = {
    "box": "box limit on the force",
    "torque": "motor-torque limit",
    "tension": "tension cap",
}


@dataclass(frozen=True)
class CaseFacts:
    """A case in plain words: rig (``"two_cable"``), limit kind (``"box"``, ``"torque"``,
    ``"tension"`` or ``""``), hold (``"force"`` or ``"tensions"``), headroom (N above the
    weight: the box's upper bound minus m g, or for a tension / torque cap the vertical force
    the caps allow at the target above m g; NaN if unknown) and the label built from them."""

    case: str
    rig: str
    kind: str
    hold: str
    headroom: float
    label: str
    #: The label in a sentence's list: ``"two-cable +0.02 N, force held"``.
    short: str = ""
    #: The case's effects in words, where the rig, limit and hold do not tell it from
    #: another case (a robustness study's noise, delay, mismatch cases); else "".
    effects: str = ""


@dataclass(frozen=True)
class CaseAnswer:
    """One case and claim: the subject's value, the best compared family's, their difference
    (subject - best, in the summary's unit; +-inf where one side failed or is never back, the
    sign of the side that is worse) and the outcome of that comparison. ``failed``: the runs
    of that comparison that did not end ``ok``, as ``(label, status)``."""

    case: str
    metric: str
    subject: str
    best: str
    subject_value: float
    best_value: float
    diff: float
    outcome: str
    within: float
    failed: tuple[tuple[str, str], ...] = ()


def _rig_words(rig: str) -> str:
    return rig.replace("_", "-")


def _final_position(ref) -> list[float] | None:
    """Where a reference spec ends (per DOF), for the kinds whose end is plain."""
    if not isinstance(ref, Mapping):
        return None
    kind = ref.get("kind")
    if kind in ("stack", "sum"):
        parts = [_final_position(p) for p in ref.get("parts") or []]
        if not parts or any(p is None for p in parts):
            return None
        if kind == "stack":
            return [v for p in parts for v in p]
        return [sum(v) for v in zip(*parts, strict=True)]
    if kind == "constant":
        pos = ref.get("position")
        return [float(v) for v in pos] if isinstance(pos, list) else [float(pos)]
    if kind == "quintic":
        return [float(ref.get("end"))]
    if kind == "sinusoid":
        return [float(ref.get("offset") or 0.0)]
    return None


def _caps(tl: Mapping, n: int) -> list[float] | None:
    def vec(v):
        return [float(x) for x in v] if isinstance(v, list) else [float(v)] * n

    if tl.get("upper") is not None:
        return vec(tl["upper"])
    r = tl.get("drum_radius")
    if not r:
        return None
    if tl.get("torque_max") is not None:
        return [t / r for t in vec(tl["torque_max"])]
    if tl.get("torque_index") is not None:
        rated = float(tl.get("rated_torque") or 1.01)
        return [i / 100.0 * rated / r for i in vec(tl["torque_index"])]
    return None


def cap_headroom(rig_name: str, tl: Mapping, ref) -> float:
    """The vertical force (N) the tension caps allow above the weight at the reference's end,
    the other DOF's force held at 0 (a linear programme over the tensions); NaN if unknown."""
    try:
        import numpy as np
        from scipy.optimize import linprog

        from plants.presets import make_rig

        rig = make_rig(rig_name)
        pos = _final_position(ref)
        caps = _caps(tl, rig.n_cables)
        if pos is None or caps is None or len(pos) != rig.n_dof or rig.n_dof != 2:
            return math.nan
        W = rig.wrench_matrix(np.asarray(pos, float))
        low = tl.get("lower", 0.0) or 0.0
        lo = [float(v) for v in low] if isinstance(low, list) else [float(low)] * rig.n_cables
        lo = [max(v, float(np.max(rig.tension_min))) for v in lo]
        res = linprog(
            -W[-1],
            A_eq=W[:-1],
            b_eq=np.zeros(rig.n_dof - 1),
            bounds=list(zip(lo, caps, strict=True)),
        )
        return float(-res.fun - rig.mass * rig.gravity) if res.success else math.nan
    except Exception:  # noqa: BLE001 - a rig or limit this cannot read: no headroom
        return math.nan


def _box_headroom(rig_name: str, box) -> float:
    from .jobs import _weight

    up = box.get("upper") if isinstance(box, Mapping) else None
    if not isinstance(up, list) or not up or up[-1] is None:
        return math.nan
    try:
        return round(float(up[-1]) - _weight(rig_name), 4)
    except (TypeError, ValueError):
        return math.nan


def _label(rig: str, kind: str, hold: str, headroom: float, tl: Mapping | None) -> str:
    parts = [_rig_words(rig)]
    if kind == "box":
        if math.isnan(headroom):
            parts.append("box")
        else:
            side = "above" if headroom >= 0 else "below"
            parts.append(f"box {abs(headroom):.3g} N {side} the weight")
        parts.append(f"{hold} held")
    elif kind == "torque":
        idx = (tl or {}).get("torque_index")
        if isinstance(idx, list):
            parts.append("motor torque " + "/".join(f"{v:g}" for v in idx) + " % of rated")
        else:
            parts.append("motor torque")
    elif kind == "tension":
        lo, hi = (tl or {}).get("lower"), (tl or {}).get("upper")
        plain = all(isinstance(v, int | float) and not isinstance(v, bool) for v in (lo, hi))
        parts.append(f"tension caps {lo:g}-{hi:g} N" if plain else "tension caps")
    return ", ".join(parts)


def case_facts(config: Mapping) -> dict[str, CaseFacts]:
    """Each case of the study (its resolved config) in plain words, by case label.

    Cases that the rig, limit and hold do not tell apart (a robustness study's noise, delay,
    mismatch cases) get their effects in words too, as the setup's case table gives them."""
    from .setup import _effects_text

    out, effects = {}, {}
    for case, s in case_scenarios(config):
        effects[case] = s.get("effects")
        rig = s.get("rig")
        rig = str(rig.get("preset", "custom")) if isinstance(rig, Mapping) else str(rig)
        kinds = _scenario_kinds(s)
        kind = next((k for k in ("torque", "tension", "box") if k in kinds), "")
        hold = "force" if s.get("hold") == "wrench" else "tensions"
        limits = s.get("limits") or {}
        tl = limits.get("tension") if isinstance(limits.get("tension"), Mapping) else None
        if kind == "box":
            head = _box_headroom(rig, limits.get("box"))
        elif tl is not None:
            head = cap_headroom(rig, tl, s.get("reference"))
        else:
            head = math.nan
        label = _label(rig, kind, hold, head, tl)
        short = (
            f"{_rig_words(rig)} {head:+.3g} N, {hold} held"
            if kind == "box" and math.isfinite(head)
            else label
        )
        out[case] = CaseFacts(case, rig, kind, hold, head, label, short)
    seen: dict[str, int] = {}
    for f in out.values():
        seen[f.label] = seen.get(f.label, 0) + 1
    for case, f in out.items():
        if seen[f.label] > 1:
            words = _effects_text(effects[case])
            out[case] = replace(
                f, label=f"{f.label}, {words}", short=f"{f.short}, {words}", effects=words
            )
    return out


#: Outcomes with no two values to compare: a case's best MPC is chosen among the others.
_UNUSABLE = (T.NOT_APPLICABLE, T.MISSING, T.EXCLUDED, T.NO_VALUE)


def _rank(c, sign: float) -> tuple[float, float]:
    """How good the compared run of ``c`` is (smaller: better): a failed or valueless one
    is the worst."""
    gone = any(f[0] == c.other for f in c.failed) or math.isnan(c.other_value)
    return (math.inf if gone else sign * c.other_value, -c.margin)


def case_answers(claims: Sequence) -> list[CaseAnswer]:
    """Per claim (comparison claims only) and case, the subject against the best compared
    family there (see the module docstring), in the claims' and cases' order."""
    out = []
    for res in claims:
        spec = res.claim
        if spec.kind != "compare":
            continue
        by_case: dict[str, list] = {}
        for c in res.comparisons:
            if c.outcome not in _UNUSABLE:
                by_case.setdefault(c.case, []).append(c)
        sign = 1.0 if spec.better == "lower" else -1.0
        for case, comps in by_case.items():
            best = min(comps, key=lambda c: _rank(c, sign))
            failed = tuple((f[0], f[1]) for f in best.failed)
            mine = any(f[0] == best.subject for f in failed)
            theirs = any(f[0] == best.other for f in failed)
            if mine or theirs:  # a failed run is worse than any value (both: equal)
                diff = 0.0 if mine and theirs else (sign if mine else -sign) * math.inf
            elif best.subject_value == best.other_value:
                diff = 0.0  # equal, both never back (inf) included
            else:
                diff = best.subject_value - best.other_value
            out.append(
                CaseAnswer(
                    case,
                    spec.metric,
                    best.subject,
                    best.other,
                    best.subject_value,
                    best.other_value,
                    diff,
                    best.outcome,
                    best.within,
                    failed,
                )
            )
    return out


def _unit(metric: str) -> tuple[str, float]:
    from .jobs import display_unit

    return display_unit(metric)


#: How a sentence says the subject did better / worse on a metric (by its name's start).
_WORDS = {
    "max_err": ("deviates less", "deviates more"),
    "rms_err": ("tracks closer", "tracks further off"),
    "settle": ("is back sooner", "is back later"),
}


def _words(metric: str) -> tuple[str, str, str]:
    """(better, worse, the metric's name with its DOF: ``"max |e_z|"``, ``"return time of
    z"``)."""
    from .jobs import metric_label

    name = metric_label(metric)[0].split(" (")[0]
    if metric.startswith("settle_"):
        name = f"return time of {metric.removeprefix('settle_')}"
    for k, w in _WORDS.items():
        if metric.startswith(k):
            return (*w, name)
    return (f"has the better {name}", f"has the worse {name}", name)


def _failure(a: CaseAnswer) -> str:
    """How the failed runs of an answer's comparison ended: ``"ENV diverged"`` ("" if none)."""
    return ", ".join(f"{lab} {T.STATUS_WORDS.get(st, st)}" for lab, st in a.failed)


def _best_words(claims: Sequence) -> str:
    """``"best MPC"`` when every compared family is an MPC, else ``"best other"``."""
    others = {lab for res in claims for lab in res.claim.against or []}
    return "best MPC" if others and all("MPC" in o for o in others) else "best other"


def _fmt(v: float, unit: str) -> str:
    return f"{v:.2g}" if unit == "s" else f"{v:.3g}"


def _amount(vals: list[float], unit: str, scale: float) -> str:
    """``"by 0.5 mm"``, ``"by 0.5-12 mm"`` ("" for none)."""
    vals = sorted(abs(v) * scale for v in vals if math.isfinite(v))
    if not vals:
        return ""
    u = f" {unit}" if unit else ""
    lo, hi = _fmt(vals[0], unit), _fmt(vals[-1], unit)
    return f"by {hi}{u}" if lo == hi else f"by {lo}-{hi}{u}"


def _where(cases: list[str], facts: Mapping[str, CaseFacts], n_kind: int) -> tuple[str, str]:
    """(``"in all 5 cases"`` or ``"in 2 of 5"``, the cases named when not all: per rig, the
    headrooms, e.g. ``"two-cable at +0.02 N (force held), +0.1 N"``; cases that share rig,
    headroom and hold by their effects, e.g. ``"two-cable at +0.02 N with sensor (delay
    10)"``)."""
    if len(cases) == n_kind:
        return {1: "in its one case", 2: "in both cases"}.get(n_kind, f"in all {n_kind} cases"), ""
    by_rig: dict[str, list[str]] = {}
    for c in cases:
        f = facts.get(c)
        if f is None:
            by_rig.setdefault("", []).append(c)
        elif f.kind == "box" and math.isfinite(f.headroom):
            both = {g.hold for g in facts.values() if g.rig == f.rig and g.headroom == f.headroom}
            hold = f" ({f.hold} held)" if len(both) > 1 else ""
            if f.effects:  # the headroom does not tell this case from another: its effects do
                key = f"{_rig_words(f.rig)} at {f.headroom:+.3g} N{hold} with"
                by_rig.setdefault(key, []).append(f.effects)
            else:
                key = f"{_rig_words(f.rig)} at"
                by_rig.setdefault(key, []).append(f"{f.headroom:+.3g} N{hold}")
        else:
            by_rig.setdefault("", []).append(f.label)
    names = "; ".join(
        (f"{rig} " + ", ".join(v)) if rig else "; ".join(v) for rig, v in by_rig.items()
    )
    return f"in {len(cases)} of {n_kind}", names


def _tie_margins(group: list[CaseAnswer], unit: str, scale: float) -> str:
    """The margins the ties of ``group`` are within, as Table 1 prints them: ``"within the
    margin of 0.1 mm"`` when it is one, else per margin the number of cases (``"each within
    its case's margin: 0.1 mm in 3, 4.55 mm in 1"``): a case's margin scales with its values,
    and the largest alone would say a two-cable tie is 4.55 mm wide."""
    u = f" {unit}" if unit else ""
    lims = sorted(a.within * scale for a in group if math.isfinite(a.within))
    if not lims:
        return "within the margin"
    counts = Counter(_fmt(v, unit) for v in lims)  # sorted: the smallest first
    if len(counts) == 1:
        return f"within the margin of {next(iter(counts))}{u}"
    return "each within its case's margin: " + ", ".join(
        f"{m}{u} in {k}" for m, k in counts.items()
    )


def _metric_clause(answers: list[CaseAnswer], facts, n_kind: int) -> str:
    metric = answers[0].metric
    better, worse, name = _words(metric)
    unit, scale = _unit(metric)
    parts = []
    for outcome, verb in ((T.HOLDS, better), (T.FAILS, worse), (T.TIE, "ties")):
        group = [a for a in answers if a.outcome == outcome]
        if not group:
            continue
        where, names = _where([a.case for a in group], facts, n_kind)
        if len(group) > MAX_NAMED:  # the figure and the table below name them
            names = ""
        if outcome == T.TIE:
            amt = _tie_margins(group, unit, scale)
            both = sum(bool(a.failed) for a in group)  # a tie of failures: both failed
            if both == len(group):
                amt = "both runs failed"
            elif both:
                amt += f"; in {both} both runs failed"
        else:
            amt = _amount([a.diff for a in group], unit, scale)
            who = "the other" if outcome == T.HOLDS else answers[0].subject
            gone = [a for a in group if a.failed]
            never = sum(not math.isfinite(a.diff) for a in group) - len(gone)
            ends = Counter(
                f"{lab} {T.STATUS_WORDS.get(st, st)}" for a in gone for lab, st in a.failed
            )
            extra = [f"{w} in {k}" for w, k in ends.items()]
            if never:
                extra.append(f"{who} never back in {never}")
            amt = ", ".join(x for x in (amt, *extra) if x)
        inner = "; ".join(x for x in (names, amt) if x)
        parts.append(f"{verb} {where}" + (f" ({inner})" if inner else ""))
    if not parts:
        return f"on {name} no case compared"
    return (
        f"on {name} it " + ", ".join(parts[:-1]) + (" and " if len(parts) > 1 else "") + parts[-1]
    )


def answer_sentences(
    claims: Sequence, facts: Mapping[str, CaseFacts], kinds: Sequence[str] = ("box", "torque")
) -> list[str]:
    """One sentence per limit kind of ``kinds`` the study's cases have: on each comparison
    claim's metric, where the subject beats the best compared family, by how much, where it
    loses and where the two tie within the claim's margin."""
    answers = case_answers(claims)
    if not answers:
        return []
    subject = answers[0].subject
    best = f"the {_best_words(claims)}"
    out = []
    for kind in kinds:
        cases = [c for c, f in facts.items() if f.kind == kind]
        mine = [a for a in answers if a.case in cases]
        if not mine:
            continue
        seen = {a.case for a in mine}
        rigs = sorted({facts[c].rig for c in seen}, key=lambda r: (len(r), r))
        clauses = [
            _metric_clause([a for a in mine if a.metric == m], facts, len(seen))
            for m in dict.fromkeys(a.metric for a in mine)
        ]
        n = len(seen)
        out.append(
            f"Under the {KIND_WORDS.get(kind, kind)} ({n} case{'s' * (n != 1)}, "
            f"{' and '.join(_rig_words(r) for r in rigs)} rig{'s' * (len(rigs) != 1)}), "
            f"{subject} against {best} of each case: " + "; ".join(clauses) + "."
        )
    return out


def _cell(a: CaseAnswer) -> str:
    unit, scale = _unit(a.metric)
    u = f" {unit}" if unit else ""
    if a.failed:  # who failed decides it (both: a tie of failures)
        word = "worse" if a.outcome == T.FAILS else "better"
        word = "tie" if a.diff == 0 else word
        return f"{_failure(a)}: {word}; vs {a.best}"
    if math.isinf(a.subject_value) and a.subject_value == a.best_value:
        d = "both never back"
    elif math.isfinite(a.diff):
        d = f"{a.diff * scale:+.3g}{u}"
    else:
        never = a.subject if math.isinf(a.subject_value) else a.best
        d = f"{never} never back"
    word = {T.HOLDS: "better", T.FAILS: "worse", T.TIE: "tie"}.get(a.outcome, a.outcome)
    if a.outcome == T.TIE and math.isfinite(a.within):
        word = f"tie (±{_fmt(a.within * scale, unit)}{u})"
    return f"{d}, {word}; vs {a.best}"  # whose "better": the column's subject


def case_order(answers: Sequence[CaseAnswer], facts: Mapping[str, CaseFacts]) -> list[str]:
    """The answers' cases in page 1's order: by limit kind (box, torque, tension, none), rig,
    hold and headroom; the study's order within."""
    cases = [c for c in facts if any(a.case == c for a in answers)]
    cases += [c for c in dict.fromkeys(a.case for a in answers) if c not in cases]
    order = {k: i for i, k in enumerate(("box", "torque", "tension", ""))}
    return sorted(
        cases,
        key=lambda c: (
            order.get(facts[c].kind, 9) if c in facts else 9,
            facts[c].rig if c in facts else "",
            facts[c].hold if c in facts else "",
            facts[c].headroom if c in facts and math.isfinite(facts[c].headroom) else 0.0,
        ),
    )


def case_verdict_table(claims: Sequence, facts: Mapping[str, CaseFacts]):
    """Page 1's verdict: a row per case (plain words), a column per comparison claim: the
    subject minus the best compared family, the outcome and which family that is."""
    answers = case_answers(claims)
    metrics = list(dict.fromkeys(a.metric for a in answers))
    if not answers:
        return [], []
    from .jobs import metric_label

    subject = answers[0].subject
    headers = ["case"] + [
        f"{metric_label(m)[0].split(' (')[0]}: {subject} − {_best_words(claims)}" for m in metrics
    ]
    by = {(a.case, a.metric): a for a in answers}
    cases = case_order(answers, facts)
    rows = [
        [facts[c].label if c in facts else c]
        + [_cell(by[(c, m)]) if (c, m) in by else "-" for m in metrics]
        for c in cases
    ]
    return headers, rows
