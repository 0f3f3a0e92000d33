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
- **tuning**: in a case, two controllers of the same kind whose parameters there (the
  controller's ``params`` with the case's ``LABEL:controller.params.*`` keys applied) differ
  only in the cost's weights (``q``, ``r``, ``q_*``, ``r_*``: :func:`is_weight`), and in no
  other per-controller key of the case, of which exactly one is compared by a claim: level a
  is that one (its frozen weight), level b the other (the levels say by how much:
  ``frozen → ×10 (q_pos, q_vel)``).
  Section4b lists, per MPC family, the family detuned a decade either way with ``cases:``
  (``study.schemas.study.StudyControllerSpec``), run in one case per rig and limit kind;
  no claim names them, so the verdict still counts one comparison per case and family;
- **limit kind**: on the same rig and hold, a case limited by the box (``limits.box``)
  against one limited by the tensions (``limits.tension``); each controller against its own
  run. These cases differ in more than the limit (reference, effects, duration: the study
  file says why), so this row compares like with like only as far as the study allows.

A tuning variant (level b of a tuning pair) is a level of that factor alone: it is paired in
no other row (two detuned MPCs differ in preview *and* weights), and the report draws it in
no per-case figure (:func:`figure_rows`; it is in this table and the results tables). A case
key of a controller that does not run in both of two cases (its ``cases``) does not tell
those cases apart.

A change is ``b - a`` (level b's value minus level a's) in the metric's unit; a run that did
not end ``ok`` has no value (counted as *failed*), and ``nan: worst`` reads a NaN as "never"
(+inf, counted as *never*). Per (factor, rig): the median change over its pairs, the range,
and how many pairs lie within the claim's margin of practical equivalence.
"""

from __future__ import annotations

import fnmatch
import math
import re
import statistics
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field

from study.schemas.study import ClaimSpec

from .claimrows import _case, _label, _num, _ok
from .claimtext import metric_unit

#: The order of the factors in the table.
FACTORS = ("rate", "preview", "tuning", "hold", "limit kind")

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


def _controllers(config: Mapping) -> list[Mapping]:
    return [c for c in config.get("controllers") or [] if isinstance(c, Mapping)]


def _name(c: Mapping) -> str:
    return str(c.get("label") or c["name"])


def controller_pairs(config: Mapping, exclude: Collection[str] = ()) -> list[tuple[str, str, str]]:
    """``(factor, label a, label b)`` for two controllers of one kind whose parameters
    differ in one key of :data:`_CONTROLLER_FACTORS` only: a = the faster (no ``period``,
    or the smaller) or the one with preview; none of them in ``exclude`` (the tuning
    variants)."""
    ctrls = [c for c in _controllers(config) if _name(c) not in exclude]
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


def _kind_words(case_set: Mapping, scenario: Mapping) -> str:
    """A case's limit kind in the report's words: ``"box"``, ``"motor torque"`` (tension caps
    from a motor's torque index), ``"tension caps"``, or ""."""
    kind = _limit_kind(case_set, scenario)
    if kind != "tension":
        return kind
    tl = case_set.get("limits.tension")
    if tl is None:
        tl = (case_set.get("limits") or scenario.get("limits") or {}).get("tension")
    return "motor torque" if isinstance(tl, Mapping) and "torque_index" in tl else "tension caps"


def _case_sets(config: Mapping) -> dict[str, dict]:
    cases = [c for c in (config.get("sweep") or {}).get("cases") or [] if isinstance(c, Mapping)]
    return {str(c["label"]): dict(c.get("set") or {}) for c in cases}


def runs_in(c: Mapping, case: str) -> bool:
    """Whether the controller ``c`` (a ``controllers`` entry) runs in ``case`` (its
    ``cases``, labels or globs; none: every case)."""
    pats = c.get("cases") or []
    pats = [pats] if isinstance(pats, str) else pats
    return not pats or any(fnmatch.fnmatchcase(case, str(p)) for p in pats)


def case_pairs(config: Mapping) -> list[tuple[str, str, str, frozenset[str]]]:
    """``(factor, case a, case b, labels the factor does not apply to)`` from the cases'
    ``set`` values: hold (default against wrench) and limit kind (box against tension, same
    rig and hold)."""
    scen = config.get("scenario") or {}
    sets = _case_sets(config)
    ctrls = {_name(c): c for c in _controllers(config)}
    default_hold = str(scen.get("hold") or "tension")
    out = []
    names = list(sets)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            sa, sb = sets[a], sets[b]
            # a key of a controller that is not in both cases tells no run of both apart
            away = {lab for lab, c in ctrls.items() if not (runs_in(c, a) and runs_in(c, b))}

            def rest(st: Mapping, away=away) -> dict:
                return {
                    k: v
                    for k, v in st.items()
                    if not _is_hold_key(k) and k.rpartition(":")[0] not in away
                }

            rest_a, rest_b = rest(sa), rest(sb)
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


# ---------------------------------------------------------------------------- tuning
_WEIGHT = re.compile(r"[qr](_\w+)?")
_PARAMS = "controller.params"


def is_weight(key: str) -> bool:
    """Whether a controller parameter is one of its cost's weights: ``q``, ``r``, ``q_*``,
    ``r_*`` (the MPCs' and LQR's ``q_pos``, ``q_vel``, ``r``), or a part of one
    (``q_pos[1]``)."""
    return bool(_WEIGHT.fullmatch(re.split(r"[.\[]", key, maxsplit=1)[0]))


def _in_case(c: Mapping, case_set: Mapping) -> tuple[str, dict, dict]:
    """A controller in a case: its kind, its parameters there (``params`` with the case's
    ``controller.params.*`` keys for it applied, a part of a parameter as its own key) and
    its other keys of the case (``LABEL:hold``)."""
    label = _name(c)
    name, params, other = str(c.get("name")), _params(c), {}
    for k, v in case_set.items():
        who, sep, path = k.rpartition(":")
        if sep and who != label:
            continue
        if path == "controller.name":
            name = str(v)
        elif path == _PARAMS and isinstance(v, Mapping):
            params = {**params, **v}
        elif path.startswith(_PARAMS + "."):
            params[path[len(_PARAMS) + 1 :]] = v
        elif sep:
            other[path] = v
    return name, params, other


def _ratio(pa: Mapping, pb: Mapping, keys: Sequence[str]) -> float | None:
    """The one factor b's weights are a's (``q_pos`` x10 and ``q_vel`` x10: 10), or None."""
    rs = []
    for k in keys:
        va, vb = pa.get(k), pb.get(k)
        va, vb = (va, vb) if isinstance(va, list) else ([va], [vb])
        if not isinstance(vb, list) or len(va) != len(vb):
            return None
        for x, y in zip(va, vb, strict=True):
            if not all(isinstance(z, int | float) and not isinstance(z, bool) for z in (x, y)):
                return None
            if x == 0 or y == 0 or (x > 0) != (y > 0):
                return None
            rs.append(y / x)
    if not rs or any(not math.isclose(r, rs[0], rel_tol=1e-9) for r in rs):
        return None
    return rs[0]


def _claimed(claims: Sequence[ClaimSpec], label: str) -> bool:
    pats = [p for c in claims if c.kind == "compare" for p in (c.subject, *c.against)]
    return any(fnmatch.fnmatchcase(label, p) for p in pats)


def tuning_pairs(
    config: Mapping, claims: Sequence[ClaimSpec] = ()
) -> list[tuple[str, str, str, str]]:
    """``(case, label a, label b, levels)``: in ``case``, two controllers of one kind that
    both run there and differ in the cost's weights only (:func:`is_weight`; their
    parameters there, :func:`_in_case`), of which a claim compares exactly one: a, at the
    frozen weight; b, no claim's, the detuned one. ``levels``: e.g. ``"frozen → ×10 (q_pos,
    q_vel)"``."""
    ctrls = _controllers(config)
    out = []
    for case, st in _case_sets(config).items():
        here = [c for c in ctrls if runs_in(c, case)]
        for i, ca in enumerate(here):
            for cb in here[i + 1 :]:
                (na, pa, oa), (nb, pb, ob) = _in_case(ca, st), _in_case(cb, st)
                diff = sorted(k for k in pa.keys() | pb.keys() if pa.get(k) != pb.get(k))
                if na != nb or oa != ob or not diff or not all(map(is_weight, diff)):
                    continue
                la, lb = _name(ca), _name(cb)
                if _claimed(claims, la) == _claimed(claims, lb):
                    continue  # no frozen level: neither, or both, compared by a claim
                if _claimed(claims, lb):
                    la, lb, pa, pb = lb, la, pb, pa
                r = _ratio(pa, pb, diff)
                by = "other weights" if r is None else (f"×{r:g}" if r > 1 else f"/{1 / r:g}")
                out.append((case, la, lb, f"frozen → {by} ({', '.join(diff)})"))
    return out


def tuning_variants(config: Mapping, claims: Sequence[ClaimSpec] = ()) -> set[str]:
    """The labels that are level b of a tuning pair (the detuned controllers)."""
    return {lb for _, _, lb, _ in tuning_pairs(config, claims)}


def figure_rows(
    config: Mapping, rows: Sequence[Mapping], claims: Sequence[ClaimSpec] = ()
) -> list[Mapping]:
    """``rows`` without the runs of the tuning variants: what the per-case figures draw (the
    factor table and the results tables have them)."""
    hide = tuning_variants(config, claims)
    return [r for r in rows if _label(r) not in hide] if hide else list(rows)


def factor_pairs(
    config: Mapping, rows: Sequence[Mapping], claims: Sequence[ClaimSpec] = ()
) -> list[Pair]:
    """Every pair of runs (as (case, label)) that differ in one factor, from the study file,
    kept where both runs are in ``rows``; ``claims`` tell a tuning pair's frozen level."""
    have = {(_case(r), _label(r)) for r in rows}
    cases = list(dict.fromkeys(_case(r) for r in rows))
    tuning = tuning_pairs(config, claims)
    variants = {lb for _, _, lb, _ in tuning}
    out: list[Pair] = []
    for factor, la, lb in controller_pairs(config, variants):
        out += [
            Pair(factor, f"{la} → {lb}", (c, la), (c, lb))
            for c in cases
            if (c, la) in have and (c, lb) in have
        ]
    out += [
        Pair("tuning", levels, (c, la), (c, lb))
        for c, la, lb, levels in tuning
        if (c, la) in have and (c, lb) in have
    ]
    labels = [lab for lab in dict.fromkeys(_label(r) for r in rows) if lab not in variants]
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
    """The changes per (factor, rig), in :data:`FACTORS` order then rig order; tuning per
    level (x10, /10), rig and limit kind (the weights are frozen per rig and limit kind:
    ``"two_cable (box)"``)."""
    by = {(_case(r), _label(r)): r for r in rows}
    metrics = list({c.metric: c for c in claims if c.metric}.values())
    sets, scen = _case_sets(config), config.get("scenario") or {}
    out: dict[tuple[str, str, str], FactorRow] = {}
    for p in factor_pairs(config, rows, claims):
        ra, rb = by[p.a], by[p.b]
        rig = _rig(ra)
        levels = p.levels if p.factor in _BY_LABELS else _case_levels(p.factor)
        if p.factor == "tuning" and (kind := _kind_words(sets.get(p.a[0], {}), scen)):
            rig = f"{rig} ({kind})"
        elif p.factor == "limit kind":
            levels = f"box → {_kind_words(sets.get(p.b[0], {}), scen)}"
        # one row per tuning level; rate and preview keep one row per rig
        key = (p.factor, levels if p.factor == "tuning" else "", rig)
        fr = out.setdefault(key, FactorRow(p.factor, levels, rig))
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


#: The factors whose pairs are two controllers in one case (the others: one controller in two).
_BY_LABELS = ("rate", "preview", "tuning")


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
    from .jobs import metric_label

    metrics = list(dict.fromkeys(c.metric for c in claims if c.metric))
    headers = ["factor", "levels (a → b)", "rig", "pairs"] + [
        f"change of {metric_label(m)[0].split(' (')[0]} (b − a): median (range)" for m in metrics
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
        rig = fr.rig.replace("_", "-")  # "two-cable (box)"
        body.append([fr.factor, fr.levels, rig, what] + [change_text(fr, m) for m in metrics])
    present = {fr.factor for fr in frs}
    notes = [
        "Each pair differs in the factor alone (read from the study file: controllers whose "
        "parameters differ only in period, preview or, in a case, the cost's weights; cases "
        "whose set differs only in hold); "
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
    if "tuning" in present:
        notes.append(
            "Tuning: a controller the claims compare, at its frozen weight, against the same "
            "controller with only its weights scaled (run in the cases it lists); the "
            "detuned runs enter no claim and no per-case figure (they are in the results "
            "tables)."
        )
    missing = [f for f in FACTORS if f not in present]
    if missing:
        notes.append("Not varied by this study: " + ", ".join(missing) + ".")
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
