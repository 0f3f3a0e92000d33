"""The factor table: for each factor a study varies one at a time, the change of each claim's
metric between the factor's two levels, everything else equal, per rig.

The factors are read from the study file, not from label or case-name conventions:

- **rate**: two controllers of the same kind whose parameters differ only in ``period``
  (ENV 1 ms against ENV 10 ms), in the same case;
- **preview**: two controllers of the same kind whose parameters differ only in ``preview``
  (MPC (preview) against MPC (no preview)), in the same case;
- **hold**: two cases whose ``set`` differ only in ``hold`` (and per-controller ``LABEL:hold``
  keys), the default hold (tension) against ``hold: wrench``; each controller against its own
  run in the other case, except a controller whose ``LABEL:hold`` keeps it at the other
  case's hold (the hold does not apply to it: it has no run of its own there);
- **limit kind**: on the same rig and hold, a case limited by the box (``limits.box``)
  against one limited by the tensions (``limits.tension``); each controller against its own
  run. These cases differ in more than the limit (reference, effects, duration: the study
  file says why), so this row compares like with like only as far as the study allows.

Tuning (the frozen weight against the others) needs the tuning study's results; without a
folder of them the factor is left out, and the table's notes say so.

A change is ``b - a`` (level b's value minus level a's) in the metric's unit; a run that did
not end ``ok`` has no value (counted as *failed*), and ``nan: worst`` reads a NaN as "never"
(+inf, counted as *never*). Per (factor, rig): the median change over its pairs, the range,
and how many pairs lie within the claim's margin of practical equivalence.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from study.schemas.study import ClaimSpec

from .claimrows import _case, _label, _num, _ok
from .claimtext import metric_unit

#: The order of the factors in the table.
FACTORS = ("rate", "preview", "hold", "limit kind")

_CONTROLLER_FACTORS = {"period": "rate", "preview": "preview"}


@dataclass(frozen=True)
class Pair:
    """Two runs that differ in one factor: level a's (case, label) and level b's."""

    factor: str
    levels: str
    a: tuple[str, str]
    b: tuple[str, str]


@dataclass
class FactorRow:
    """One factor on one rig: its pairs' changes of each metric."""

    factor: str
    levels: str
    rig: str
    pairs: list[Pair] = field(default_factory=list)
    #: metric -> the changes ``b - a`` (NaN: a run failed or has no value; +-inf: never)
    changes: dict[str, list[float]] = field(default_factory=dict)
    #: metric -> per pair, whether ``|b - a|`` is within the claim's margin
    within: dict[str, list[bool]] = field(default_factory=dict)
    #: metric -> (label, case) of the runs that failed
    failed: dict[str, list[tuple[str, str]]] = field(default_factory=dict)


# ---------------------------------------------------------------------------- the pairs
def _params(c: Mapping) -> dict:
    return dict(c.get("params") or {})


def controller_pairs(config: Mapping) -> list[tuple[str, str, str]]:
    """``(factor, label a, label b)`` for two controllers of one kind whose parameters
    differ in one key of :data:`_CONTROLLER_FACTORS` only: a = the faster (no ``period``,
    or the smaller) or the one with preview."""
    ctrls = [c for c in config.get("controllers") or [] if isinstance(c, Mapping)]
    out = []
    for i, ca in enumerate(ctrls):
        for cb in ctrls[i + 1 :]:
            if ca.get("name") != cb.get("name"):
                continue
            pa, pb = _params(ca), _params(cb)
            diff = {k for k in pa.keys() | pb.keys() if pa.get(k) != pb.get(k)}
            if len(diff) != 1 or (key := diff.pop()) not in _CONTROLLER_FACTORS:
                continue
            la, lb = str(ca.get("label") or ca["name"]), str(cb.get("label") or cb["name"])
            if key == "period":
                fa, fb = pa.get("period"), pb.get("period")
                slower_b = fa is None or (fb is not None and fb > fa)
                out.append(("rate", la, lb) if slower_b else ("rate", lb, la))
            else:
                with_b = pb.get("preview", True) and not pa.get("preview", True)
                out.append(("preview", lb, la) if with_b else ("preview", la, lb))
    return out


def _is_hold_key(k: str) -> bool:
    return k == "hold" or k.endswith(":hold")


def _limit_kind(case_set: Mapping, scenario: Mapping) -> str:
    """``box``, ``tension`` or "" (both or neither) for a case's limits."""
    lim = case_set.get("limits")
    if not isinstance(lim, Mapping):
        lim = dict(scenario.get("limits") or {})
        for k in ("box", "tension"):
            if f"limits.{k}" in case_set:
                lim[k] = case_set[f"limits.{k}"]
    kinds = [k for k in ("box", "tension") if lim.get(k)]
    return kinds[0] if len(kinds) == 1 else ""


def case_pairs(config: Mapping) -> list[tuple[str, str, str, frozenset[str]]]:
    """``(factor, case a, case b, labels the factor does not apply to)`` from the cases'
    ``set`` values: hold (default against wrench) and limit kind (box against tension, same
    rig and hold)."""
    scen = config.get("scenario") or {}
    cases = [c for c in (config.get("sweep") or {}).get("cases") or [] if isinstance(c, Mapping)]
    sets = {str(c["label"]): dict(c.get("set") or {}) for c in cases}
    default_hold = str(scen.get("hold") or "tension")
    out = []
    names = list(sets)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            sa, sb = sets[a], sets[b]
            rest_a = {k: v for k, v in sa.items() if not _is_hold_key(k)}
            rest_b = {k: v for k, v in sb.items() if not _is_hold_key(k)}
            ha, hb = sa.get("hold", default_hold), sb.get("hold", default_hold)
            if rest_a == rest_b and ha != hb:
                if ha != default_hold:  # a = the default hold
                    a, b, sa, sb, ha, hb = b, a, sb, sa, hb, ha
                # a controller kept at a's hold in b has no run of its own there
                skip = {k[:-5] for k, v in sb.items() if k.endswith(":hold") and v == ha}
                out.append(("hold", a, b, frozenset(skip)))
                continue
            ka, kb = _limit_kind(sa, scen), _limit_kind(sb, scen)
            if {ka, kb} == {"box", "tension"} and ha == hb:
                ra, rb = sa.get("rig", scen.get("rig")), sb.get("rig", scen.get("rig"))
                if ra == rb:
                    out.append(("limit kind", a, b, frozenset()) if ka == "box" else
                               ("limit kind", b, a, frozenset()))  # fmt: skip
    return out


def factor_pairs(config: Mapping, rows: Sequence[Mapping]) -> list[Pair]:
    """Every pair of runs (as (case, label)) that differ in one factor, from the study file,
    kept where both runs are in ``rows``."""
    have = {(_case(r), _label(r)) for r in rows}
    cases = list(dict.fromkeys(_case(r) for r in rows))
    out: list[Pair] = []
    for factor, la, lb in controller_pairs(config):
        out += [
            Pair(factor, f"{la} → {lb}", (c, la), (c, lb))
            for c in cases
            if (c, la) in have and (c, lb) in have
        ]
    labels = list(dict.fromkeys(_label(r) for r in rows))
    for factor, ca, cb, skip in case_pairs(config):
        levels = f"{ca} → {cb}"
        out += [
            Pair(factor, levels, (ca, lab), (cb, lab))
            for lab in labels
            if lab not in skip and (ca, lab) in have and (cb, lab) in have
        ]
    return out


# ---------------------------------------------------------------------------- the changes
def _value(row: Mapping, claim: ClaimSpec) -> float:
    """The metric of a run; NaN for one that failed (or has none), +inf for ``nan: worst``."""
    if not _ok(row):
        return math.nan
    v = _num(row.get(claim.metric))
    if math.isnan(v) and claim.nan == "worst":
        return math.inf
    return v


def _rig(row: Mapping) -> str:
    return str(row.get("rig") or "")


def factor_rows(
    config: Mapping, rows: Sequence[Mapping], claims: Sequence[ClaimSpec]
) -> list[FactorRow]:
    """The changes per (factor, rig), in :data:`FACTORS` order then rig order."""
    by = {(_case(r), _label(r)): r for r in rows}
    metrics = list({c.metric: c for c in claims if c.metric}.values())
    out: dict[tuple[str, str], FactorRow] = {}
    for p in factor_pairs(config, rows):
        ra, rb = by[p.a], by[p.b]
        rig = _rig(ra)
        levels = p.levels if p.factor in ("rate", "preview") else _case_levels(p.factor)
        fr = out.setdefault((p.factor, rig), FactorRow(p.factor, levels, rig))
        fr.pairs.append(p)
        for claim in metrics:
            va, vb = _value(ra, claim), _value(rb, claim)
            d = vb - va if not (math.isinf(va) and math.isinf(vb) and va == vb) else 0.0
            fr.changes.setdefault(claim.metric, []).append(d)
            ok = math.isfinite(d) and abs(d) <= claim.tie_margin(va, vb)
            fr.within.setdefault(claim.metric, []).append(ok)
            bad = [(lab, c) for (c, lab), r in ((p.a, ra), (p.b, rb)) if not _ok(r)]
            fr.failed.setdefault(claim.metric, []).extend(bad)
    order = {f: i for i, f in enumerate(FACTORS)}
    return sorted(out.values(), key=lambda r: order.get(r.factor, len(order)))


def _case_levels(factor: str) -> str:
    return {"hold": "tension → wrench", "limit kind": "box → tension"}.get(factor, "")


def _signed(v: float, unit: str) -> str:
    if v == 0:
        return "0 mm" if unit == "m" else f"0 {unit}".strip()
    if math.isinf(v):
        return "+never" if v > 0 else "-never"
    if unit == "m":
        return f"{v * 1e3:+.3g} mm"
    return f"{v:+.3g} {unit}".strip()


def change_text(fr: FactorRow, metric: str) -> str:
    """``"+0.03 mm (-0.01 to +2.1 mm); 3 of 4 within the margin"``, the failed and the
    never-back pairs named apart."""
    unit = metric_unit(metric)
    ds = fr.changes.get(metric, [])
    fin = [d for d in ds if math.isfinite(d)]
    never = [d for d in ds if math.isinf(d)]
    parts = []
    if fin:
        med, lo, hi = statistics.median(fin), min(fin), max(fin)
        rng = f" ({_signed(lo, unit)} to {_signed(hi, unit)})" if len(fin) > 1 else ""
        parts.append(f"{_signed(med, unit)}{rng}")
        parts.append(f"{sum(fr.within.get(metric, []))} of {len(ds)} within the margin")
    if never:
        parts.append(f"{len(never)} never back at one level")
    failed = fr.failed.get(metric, [])
    if failed:
        n = sum(1 for d in ds if math.isnan(d))
        by: dict[str, list[str]] = {}
        for lab, case in failed:
            by.setdefault(lab, []).append(case)
        who = "; ".join(f"{lab} in {', '.join(dict.fromkeys(cs))}" for lab, cs in by.items())
        parts.append(f"{n} pair{'s' if n != 1 else ''} failed ({who})")
    return "; ".join(parts) or "–"


def factor_table(
    config: Mapping, rows: Sequence[Mapping], claims: Sequence[ClaimSpec]
) -> tuple[list[str], list[list[str]], list[str]]:
    """Headers, rows and notes of the factor table (rows [] when the study varies no
    factor): factor | levels (a → b) | rig | pairs | one column per claim metric."""
    metrics = list(dict.fromkeys(c.metric for c in claims if c.metric))
    headers = ["factor", "levels (a → b)", "rig", "pairs"] + [
        f"change of {m} (b − a): median (range)" for m in metrics
    ]
    frs = factor_rows(config, rows, claims)
    body = []
    for fr in frs:
        where = sorted({c for p in fr.pairs for c in (p.a[0], p.b[0])})
        labels = sorted({p.a[1] for p in fr.pairs})
        what = (
            f"{len(fr.pairs)} cases: " + ", ".join(where)
            if fr.factor in ("rate", "preview")
            else f"{len(fr.pairs)} runs ({', '.join(labels)}) in " + ", ".join(where)
        )
        body.append([fr.factor, fr.levels, fr.rig, what] + [change_text(fr, m) for m in metrics])
    present = {fr.factor for fr in frs}
    notes = [
        "Each pair differs in the factor alone (read from the study file: controllers whose "
        "parameters differ only in period or preview, cases whose set differs only in hold); "
        "a change is level b's value minus level a's; within the margin = within the "
        "claim's margin of practical equivalence."
    ]
    if "limit kind" in present:
        notes.append(
            "Limit kind: a box case against a motor-torque case on the same rig and hold; "
            "these differ also in the reference, the bench effects and the duration."
        )
    if "hold" in present:
        notes.append(
            "Hold: a controller that commands tensions (its LABEL:hold keeps the tension "
            "hold) has no run of its own under hold: wrench and is not paired."
        )
    missing = [f for f in FACTORS if f not in present]
    if missing:
        notes.append("Not varied by this study: " + ", ".join(missing) + ".")
    notes.append(
        "Tuning (the frozen weight against the other weights) is left out: it needs a "
        "tuning study's results (for section4b, configs/section4b/tuning.yaml's), which "
        "this report does not read."
    )
    return headers, body, notes


def factor_section(pages) -> None:
    """The factor table in the report (after the verdict, in the setup section), when the
    study states claims and varies a factor; ``pages`` is :class:`reports.pages._Pages`."""
    ctx = pages.ctx
    claims = [r.claim for r in ctx.claims if r.claim.kind == "compare"]
    if not claims:
        return
    h, body, notes = factor_table(ctx.config, ctx.rows, claims)
    if not body:
        return
    pages.doc.para(
        "One factor at a time: the change of each claim's metric between the factor's two "
        "levels, everything else equal, per rig (median over the pairs, their range, and how "
        "many lie within the claim's margin)."
    )
    pages.table(
        h,
        body,
        "Factors: the change of each claim's metric between the factor's levels.",
        "tab-factors",
        widths={"factor": "0.7fr", "levels (a → b)": "1.3fr", "rig": "0.8fr", "pairs": "2fr"}
        | {x: "2fr" for x in h[4:]},
        size="7pt",
        notes=notes,
    )
