"""A short generated summary of what a study's numbers say, in sentences.

Per rig (and per sweep point when there are few): which controller had the lower max error
(the worst DOF's ``max |x - xd|``) and the faster recovery (the worst DOF's recovery time), and
by how much; runs that did not finish; and, when the study has an envelope controller and an
MPC, how often the paper's Section IV-B claims hold here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from .claimrows import own_sweep_labels
from .paper import SECTION_4B_CLAIMS
from .tables import Column, classify_columns, row_value

__all__ = ["summarise", "compare_group"]

#: Up to this many sweep points per rig get a sentence each; more are counted.
DETAIL_GROUPS = 3


def _worst_error(row: Mapping, cols: Sequence[Column]) -> float:
    vals = [row_value(row, c) for c in cols]
    vals = [v for v in vals if math.isfinite(v)]
    return max(vals) if vals else math.nan


def _worst_recovery(row: Mapping, cols: Sequence[Column]) -> float:
    # NaN on every DOF: no recovery to speak of (the limit never bound and released). NaN on
    # some DOF only: that DOF never came back within the band, so the run did not recover.
    vals = [row_value(row, c) for c in cols]
    if not vals or all(math.isnan(v) for v in vals):
        return math.nan
    return math.inf if any(math.isnan(v) for v in vals) else max(vals)


def compare_group(
    rows: Sequence[Mapping], label_key: str, err_cols: Sequence[Column], rec_cols: Sequence[Column]
) -> dict:
    """Rank the controllers of one sweep point.

    Returns
    -------
    dict
        ``error``: list of (label, worst max error m) sorted ascending (finite only);
        ``recovery``: list of (label, worst recovery s, inf = not recovered) sorted ascending.
    """
    # NaN is dropped before sorting: it compares false with everything and would scramble it.
    err = [(str(r.get(label_key)), _worst_error(r, err_cols)) for r in rows]
    rec = [(str(r.get(label_key)), _worst_recovery(r, rec_cols)) for r in rows]
    return {
        "error": sorted((p for p in err if math.isfinite(p[1])), key=lambda p: p[1]),
        "recovery": sorted((p for p in rec if not math.isnan(p[1])), key=lambda p: p[1]),
    }


def _error_sentence(ranked, col: str = "max_err_z") -> str:
    """Who had the lower max error, and by how much; runs whose errors are within the margin
    of practical equivalence of the lowest (``col``'s resolution and 1 %, the rule the
    at-a-glance figures write "equal within the margin" by: :func:`reports.glance.
    margin_floor`) are said to be equal, never lower."""
    from .glance import margin_floor

    if len(ranked) < 2:
        return ""
    vb = ranked[0][1]
    tied = [p for p in ranked if p[1] - vb <= margin_floor(col, (vb, p[1]))]
    if len(tied) > 1:
        names = ", ".join(lab for lab, _ in tied[:-1]) + f" and {tied[-1][0]}"
        vals = " vs ".join(f"{v:.3g} m" for _, v in tied)
        text = f"{names} had max errors equal within the margin ({vals})"
        rest = ranked[len(tied) :]
        if rest:
            text += "; then " + ", ".join(f"{lab} {v:.3g} m" for lab, v in rest)
        return text
    (b, vb), (n, vn) = ranked[0], ranked[1]
    ratio = _margin(vb, vn)
    est = "lower" if len(ranked) == 2 else "lowest"
    text = f"{b} had the {est} max error ({vb:.3g} m vs {vn:.3g} m for {n}, {ratio})"
    if len(ranked) > 2:
        text += "; then " + ", ".join(f"{lab} {v:.3g} m" for lab, v in ranked[2:])
    return text


def _margin(best: float, other: float) -> str:
    if best <= 0:
        return "zero error"
    r = other / best
    return f"{r:.2g}x lower" if r >= 2 else f"{100 * (1 - best / other):.2g}% lower"


def _recovery_sentence(ranked) -> str:
    if not ranked:
        return ""
    (b, vb) = ranked[0]
    if math.isinf(vb):
        return "no controller's error came back within the recovery band after the limit"
    if len(ranked) < 2:
        return f"{b} recovered in {vb:.3g} s"
    n, vn = ranked[1]
    if math.isinf(vn):
        return (
            f"{b} recovered in {vb:.3g} s while {n} did not come back within the band "
            "before the run ended"
        )
    if vn - vb < 1e-3:  # a tie (often both 0: back in the band as the limit releases)
        return f"{b} and {n} recovered alike ({vb:.3g} s after the limit released)"
    return f"{b} recovered faster ({vb:.3g} s vs {vn:.3g} s for {n}, {vn - vb:.3g} s sooner)"


def _settle_sentence(
    rows: Sequence[Mapping], label_key: str, cols, band: float, band_angle: float | None = None
) -> str:
    """When each controller was back within the band for good (``settle_<d>``, worst DOF)."""
    if not cols:
        return ""
    vals = [(str(r.get(label_key)), _worst_recovery(r, cols)) for r in rows]
    done = sorted(((lab, v) for lab, v in vals if math.isfinite(v)), key=lambda p: p[1])
    never = [lab for lab, v in vals if math.isinf(v)]
    band_txt = f"{100 * band:g} cm" if band < 1 else f"{band:g} m"
    if band_angle is not None:
        band_txt += f" ({band_angle:g} rad for an angle)"
    parts = []
    if done:
        shown = ", ".join(f"{lab} at {v:.3g} s" for lab, v in done[:3])
        more = f" (+{len(done) - 3} later" if len(done) > 3 else ""
        env = [(lab, v) for lab, v in done[3:] if lab.lower().startswith("env")][:1]
        more += f"; {env[0][0]} at {env[0][1]:.3g} s)" if env else (")" if more else "")
        parts.append(f"returned within {band_txt} for good: {shown}{more}")
    if never:
        parts.append(f"not back within {band_txt} by the end: {', '.join(never)}")
    return "; ".join(parts)


def _first_per_label(
    rows: Sequence[Mapping], label_key: str, params: Sequence[str] = ()
) -> list[Mapping]:
    """One row per run name at a point: a sweep aimed at one label gives it several runs
    there, each named by its swept value (``"grav PD kp=100"``, as the figures name them:
    :func:`reports.claimrows.own_sweep_labels`); runs that share a name (seeds) are spoken
    for by the first."""
    by: dict[str, list[Mapping]] = {}
    for r in rows:
        by.setdefault(str(r.get(label_key)), []).append(r)
    seen: dict[str, Mapping] = {}
    for lab, rs in by.items():
        for name, r in zip(own_sweep_labels(rs, lab, params), rs, strict=True):
            seen.setdefault(name, {**r, label_key: name} if name != lab else r)
    return list(seen.values())


def _targeted(param: str, labels: set[str]) -> bool:
    head, sep, _ = param.partition(":")
    return bool(sep) and head in labels


def _finish_sentence(rows: Sequence[Mapping], lab, rig_key, st) -> str:
    bad = [r for r in rows if st and r.get(st) not in ("ok", None)]
    n = len(rows)
    return f"{n} run{'s' * (n != 1)}; " + (
        "all finished."
        if not bad
        else f"{len(bad)} did not finish: " + _grouped_failures(bad, lab, rig_key, st) + "."
    )


def _point_sentence(rig: str, where: str, group, res, lab, cols, bands) -> str:
    """One sweep point's sentence: who has the smaller error, who is back for good, who
    recovers first, and who has no recovery time."""
    err_cols, rec_cols, settle_cols = cols
    parts = [
        p
        for p in (
            _error_sentence(res["error"], err_cols[0].name if err_cols else "max_err_z"),
            _settle_sentence(group, lab, settle_cols, *bands),
            _recovery_sentence(res["recovery"]),
        )
        if p
    ]
    none = [str(r.get(lab)) for r in group if math.isnan(_worst_recovery(r, rec_cols))]
    if rec_cols and none:
        parts.append(
            f"no recovery time for {', '.join(none)} (the limit never "
            "bound, or still bound at the end)"
        )
    return f"{rig}{where}: " + "; ".join(parts) + "."


def _rig_sentences(rig: str, rrows, rows, roles, cols, bands, claims) -> list[str]:
    """One rig's sentences, per sweep point (or counted, over :data:`DETAIL_GROUPS` points);
    the Section IV-B claims are counted into ``claims``."""
    lab = roles["label"]
    err_cols, rec_cols, settle_cols = cols
    # A sweep point is the value of every swept key that applies to all controllers; keys
    # aimed at one label ("MPC:...") are that label's own sweep, within the point.
    labels = {str(r.get(lab)) for r in rows}
    point_keys = [p for p in roles["params"] if not _targeted(p, labels)]
    groups: dict[tuple, list] = {}
    for r in rrows:
        groups.setdefault(tuple(repr(r.get(p)) for p in point_keys), []).append(r)
    for g in groups.values():
        _count_claims(g, lab, err_cols, settle_cols or rec_cols, claims)
    groups = {k: _first_per_label(g, lab, roles["params"]) for k, g in groups.items()}
    ranked = {k: compare_group(g, lab, err_cols, rec_cols) for k, g in groups.items()}
    if len({str(r.get(lab)) for r in rrows}) < 2:
        only = rrows[0].get(lab)
        worst = max((_worst_error(r, err_cols) for r in rrows), default=math.nan)
        return [f"{rig}: only {only} ran (worst max error {worst:.3g} m)."]
    if len(groups) > DETAIL_GROUPS:
        return [_count_sentence(rig, ranked)]
    return [
        _point_sentence(
            rig, _point_name(point_keys, groups[key][0]), groups[key], res, lab, cols, bands
        )
        for key, res in ranked.items()
    ]


def summarise(
    rows: Sequence[Mapping], band: float = 0.01, band_angle: float | None = None
) -> list[str]:
    """Sentences (one paragraph each) on what the summary rows say; see the module docstring.

    Parameters
    ----------
    band : float, m
        The recovery band the study used (for the "back within the band for good" sentence,
        from the ``settle_<d>`` columns) for a position DOF.
    band_angle : float, rad, optional
        The band for an angle DOF, when some run has one (a rigid platform's); None: no angles.
    """
    if not rows:
        return ["The study has no runs."]
    roles = classify_columns(rows)
    lab, rig_key, st = roles["label"], roles["rig"], roles["status"]
    cols = tuple(
        [c for c in roles["metrics"] if c.kind == kind]
        for kind in ("max_error", "recovery", "settle")
    )
    out = [_finish_sentence(rows, lab, rig_key, st)]
    chatter = _chatter_sentence(rows, lab, rig_key)
    if chatter:
        out.append(chatter)
    if not lab or not cols[0]:
        out.append("The summary has no controller label or max-error column to compare.")
        return out
    rigs = list(dict.fromkeys(str(r.get(rig_key)) for r in rows)) if rig_key else [""]
    claims = {"error": [0, 0], "recovery": [0, 0]}
    for rig in rigs:
        rrows = [r for r in rows if not rig_key or str(r.get(rig_key)) == rig]
        out += _rig_sentences(rig, rrows, rows, roles, cols, (band, band_angle), claims)
    for kind, claim in zip(("error", "recovery"), SECTION_4B_CLAIMS, strict=True):
        holds, total = claims[kind]
        if total:
            out.append(
                f'Paper, Sec. IV-B: "{claim}": holds in {holds} of {total} '
                f"envelope-vs-MPC comparison{'s' * (total != 1)} here."
            )
    return out


#: Up to this many chattering runs are named; more are counted.
CHATTER_NAMED = 6


def _grouped_failures(bad, lab, rig_key, st, most: int = 6) -> str:
    """``"PD on one_cable (hit_floor, 4 runs); PID on one_cable (hit_floor, 4 runs)"``: the
    runs that did not finish, one item per controller, rig and status."""
    groups: dict[tuple, int] = {}
    for r in bad:
        key = (r.get(lab), r.get(rig_key), r.get(st))
        groups[key] = groups.get(key, 0) + 1
    items = [
        f"{who} on {rig} ({status}" + (f", {k} runs)" if k > 1 else ")")
        for (who, rig, status), k in groups.items()
    ]
    return "; ".join(items[:most]) + (" ..." if len(items) > most else "")


def _chatter_sentence(rows: Sequence[Mapping], label_key: str | None, rig_key: str | None) -> str:
    """The runs whose command chatters (the ``chattering`` flag of ``study.runs.chatter``)."""
    from study.runs.chatter import CHATTER_RATE, CHATTER_REVERSALS

    flagged = [r for r in rows if _num(r.get("chattering")) == 1.0]
    if not flagged:
        return ""
    flagged.sort(key=lambda r: -(_num(r.get("chatter")) or 0.0))  # the worst first

    def name(r: Mapping) -> str:
        where = [str(r.get(k)) for k in (rig_key, "case") if k and r.get(k) not in (None, "")]
        if r.get("seed") not in (None, "", "nan"):  # the seeds of one setup: tell them apart
            where.append(f"seed {r['seed']}")
        per = _num(r.get("chatter"))
        rate = f"{per:.3g} weights/s" if per is not None else "?"
        return f"{r.get(label_key) if label_key else r.get('id')} ({', '.join(where + [rate])})"

    shown = ", ".join(name(r) for r in flagged[:CHATTER_NAMED])
    more = f" and {len(flagged) - CHATTER_NAMED} more" if len(flagged) > CHATTER_NAMED else ""
    n = len(flagged)
    return (
        f"Command chattering in {n} run{'s' * (n != 1)}: {shown}{more}. A run chatters when, on "
        f"some DOF, its commanded force reverses on more than {100 * CHATTER_REVERSALS:g} % of "
        f"the control steps and travels more than {CHATTER_RATE:g} times the weight m g per "
        "second (docs/metrics.md)."
    )


def _num(v) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _point_name(params: Sequence[str], row: Mapping) -> str:
    # Long values (a whole reference set by a case) would drown the sentence: the case names it.
    vals = [
        f"{p}={row.get(p)}"
        for p in params
        if row.get(p) not in (None, "") and len(str(row.get(p))) <= 24
    ]
    return f" ({', '.join(vals)})" if vals else ""


def _count_sentence(rig: str, ranked: dict) -> str:
    wins: dict[str, int] = {}
    ratios = []
    for res in ranked.values():
        e = res["error"]
        if len(e) >= 2:
            wins[e[0][0]] = wins.get(e[0][0], 0) + 1
            if e[0][1] > 0:
                ratios.append(e[1][1] / e[0][1])
    total = sum(wins.values())
    if not total:
        return f"{rig}: no sweep point had two controllers with a finite max error."
    best = max(wins, key=wins.get)
    ratios.sort()
    med = ratios[len(ratios) // 2] if ratios else math.nan
    return (
        f"{rig}: {best} had the lowest max error at {wins[best]} of {total} sweep points "
        f"(median margin over the next best {med:.2g}x)."
    )


def _is_kind(row: Mapping, lab: str, prefixes: tuple[str, ...]) -> bool:
    ctrl = str(row.get("controller") or row.get("controller_name") or "").lower()
    return str(row.get(lab)).lower().startswith(prefixes) or ctrl.startswith(prefixes)


def _count_claims(rows, lab, err_cols, back_cols, claims: dict) -> None:
    """Count the paper's two claims at one sweep point: the envelope controller's first run
    against each MPC run (a label's own sweep counts run by run). "Converges back faster" is
    read from ``back_cols`` (the settle columns when the summary has them: recovery counts
    only actuator clipping, which an MPC that commands on the bound never triggers)."""
    env = [r for r in rows if _is_kind(r, lab, ("env",))][:1]
    if not env:
        return
    for r in rows:
        if not _is_kind(r, lab, ("mpc", "tmpc")) or _is_kind(r, lab, ("env",)):
            continue
        for kind, f, cols in (
            ("error", _worst_error, err_cols),
            ("recovery", _worst_recovery, back_cols),
        ):
            e, m = f(env[0], cols), f(r, cols)
            if math.isnan(e) or math.isnan(m):
                continue
            claims[kind][1] += 1
            claims[kind][0] += int(e < m)
