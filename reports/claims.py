"""Claims as data: the questions a study file asks, evaluated on its ``summary.csv`` rows.

A study file states its claims in a ``claims:`` section (schema:
``study.schemas.study.ClaimSpec``)::

    claims:
      - name: deviates less
        text: under the same limits the MPC deviates further from the target than ENV
        metric: max_err_z          # a summary.csv column
        subject: ENV               # the controller the claim is about
        against: ["MPC*", TMPC]    # labels or globs it is compared with
        better: lower              # ENV's value should be the lower one
        tolerance: 1.0e-4          # m: margins within it are ties
      - name: printed max error
        metric: max_err_z
        subject: ENV
        value: 0.097               # a printed number ...
        tolerance: 0.01            # ... matched within 1 cm
        cases: [two_printed]
      - name: error grows with bA
        metric: max_err_z
        subject: ENV
        trend: increasing          # the metric rises ...
        over: [bA=0.16, paper, bA=0.64]   # ... along these cases, in this order
        tolerance: 1.0e-5          # m: steps within it are ties

A comparison is evaluated per *case* (the ``case`` column) and per *setting* (the other swept
columns, e.g. an MPC's weight): each run of the subject against each run of a matching label in
the same case. Its *margin* is signed so that a positive margin means the claim holds
(``other - subject`` for ``better: lower``); ``|margin| <= tolerance`` is a tie. A run that
failed (status not ``ok``), a label named without a glob that has no run in a case, and a NaN
metric (unless ``nan: worst``, which reads NaN as the worst value, e.g. ``settle_z`` of a run
that never came back) give a *missing* comparison, never a silent drop.

A comparison the study itself rules out is *not applicable*, neither missing nor counted: a
controller whose runs in a case are its runs in another case (the study resolves them to the
same scenario, e.g. ``"TMPC:hold": tension`` in a wrench-hold case: TMPC commands tensions, so
the hold does not apply to it) has no run of its own there. ``manifest.json`` lists these
(``merged``, from :attr:`study.schemas.study.ResolvedStudy.merged`); the verdict counts them
apart (``holds in 19 of 73 (15 ties, 2 not applicable)``).

Plain data out (:class:`ClaimResult`, :class:`Comparison`); :func:`verdict_lines` gives the
verdict in a few lines of text for a terminal.

A *trend* (``trend: increasing`` or ``decreasing`` with ``over:``, case labels in order) is a
claim about one controller across cases, e.g. a parameter's effect in a one-at-a-time sweep:
each step between consecutive cases of ``over`` is a comparison of the subject's run in the one
with its run of the same setting in the next; its margin is the step's change, signed so that
positive = in the claimed direction; steps within ``tolerance`` are ties. With ``nan: worst`` a
NaN reads as +inf (e.g. ``settle_z`` of a run that never came back: the latest).
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "Claim",
    "Comparison",
    "ClaimResult",
    "parse_claims",
    "evaluate_claims",
    "claims_of",
    "verdict_lines",
    "metric_unit",
    "format_margin",
    "merged_runs",
    "NOT_APPLICABLE",
]

HOLDS, FAILS, TIE, MISSING = "holds", "fails", "tie", "missing"
#: A comparison the study's own definition rules out (see the module doc): not counted.
NOT_APPLICABLE = "not applicable"

#: ``(label, case) -> other case``: a label's runs in a case that are its runs in another.
Merged = Mapping[tuple[str, str], str]


@dataclass(frozen=True)
class Claim:
    """One claim of a study (the fields of the study file's ``claims:`` entries)."""

    name: str
    metric: str
    subject: str
    against: tuple[str, ...] = ()
    value: float | None = None
    better: str = "lower"
    tolerance: float = 0.0
    rel_tolerance: float = 0.0
    cases: tuple[str, ...] = ()
    nan: str = "missing"
    text: str = ""
    trend: str | None = None
    over: tuple[str, ...] = ()

    @property
    def kind(self) -> str:
        """``"compare"`` (subject against other controllers), ``"value"`` (a printed number)
        or ``"trend"`` (the subject's metric across the cases of ``over``, in order)."""
        if self.trend is not None:
            return "trend"
        return "value" if self.value is not None else "compare"


@dataclass(frozen=True)
class Comparison:
    """One comparison of a claim.

    Attributes
    ----------
    case : str
        The case label ("" when the study has no cases). For a trend: "" or, when the claim's
        subject matches several labels, the subject's label.
    setting : str
        The other swept values of the compared run, e.g. ``"q_pos=100"`` ("" if none).
    subject, other : str
        The subject's label, and the compared label (``"paper"`` for a printed number; for a
        trend the step, ``"a → b"``, between two cases of ``over``).
    subject_value, other_value : float
        The metric, in the summary's unit (NaN when missing; inf for ``nan: worst``); for a
        trend, the subject's value in case a and in case b.
    margin : float
        Signed so that positive = the claim holds here, in the metric's unit.
    outcome : {"holds", "fails", "tie", "missing", "not applicable"}
    note : str
        Why a comparison is missing or not applicable.
    """

    case: str
    setting: str
    subject: str
    other: str
    subject_value: float
    other_value: float
    margin: float
    outcome: str
    note: str = ""

    @property
    def where(self) -> str:
        """The compared run named by label and setting, e.g. ``"MPC (q_pos=100)"``."""
        return f"{self.other} ({self.setting})" if self.setting else self.other


@dataclass(frozen=True)
class ClaimResult:
    """A claim and its comparisons, in summary order."""

    claim: Claim
    comparisons: tuple[Comparison, ...] = field(default_factory=tuple)

    def count(self, outcome: str) -> int:
        return sum(c.outcome == outcome for c in self.comparisons)

    @property
    def decided(self) -> int:
        """Comparisons that hold or fail (ties and missing ones left out)."""
        return self.count(HOLDS) + self.count(FAILS)

    @property
    def applicable(self) -> int:
        """Comparisons that exist by the study's definition (all but the not applicable)."""
        return len(self.comparisons) - self.count(NOT_APPLICABLE)

    @property
    def verdict(self) -> str:
        """``holds`` (everywhere), ``holds where measured`` (everywhere decided, but some
        comparisons missing: a failed run, a NaN), ``fails`` (nowhere), ``mixed``, ``tie``,
        ``not applicable`` (no comparison exists) or ``no data``. Comparisons that are not
        applicable do not change it."""
        h, f = self.count(HOLDS), self.count(FAILS)
        if h and f:
            return "mixed"
        if h:
            # A claim about every run must not read "holds" when some runs never finished.
            return f"{HOLDS} where measured" if self.count(MISSING) else HOLDS
        if f:
            return FAILS
        if self.count(TIE):
            return TIE
        if self.comparisons and not self.applicable:
            return NOT_APPLICABLE
        return "no data"

    def margins(self, outcome: str) -> tuple[float, float] | None:
        """(smallest, largest) finite margin among the comparisons with this outcome."""
        ms = [c.margin for c in self.comparisons if c.outcome == outcome]
        ms = [m for m in ms if math.isfinite(m)]
        return (min(ms), max(ms)) if ms else None


# ---------------------------------------------------------------------------- parsing
def parse_claims(entries: Sequence[Mapping] | None) -> list[Claim]:
    """Claims from the ``claims:`` section of a (resolved) study document.

    Raises
    ------
    ValueError
        An entry without ``name``/``metric``/``subject``, with none or more than one of
        ``against``, ``value`` and ``trend``, or a trend without two cases in ``over``
        (``load_study`` reports these with file and key first).
    """
    out = []
    for i, e in enumerate(entries or []):
        if not isinstance(e, Mapping):
            raise ValueError(f"claims[{i}]: expected a mapping, got {type(e).__name__}")
        missing = [k for k in ("name", "metric", "subject") if not e.get(k)]
        if missing:
            raise ValueError(f"claims[{i}]: missing {', '.join(missing)}")
        against = e.get("against") or []
        if isinstance(against, str):
            against = [against]
        value = e.get("value")
        trend = e.get("trend")
        if sum((bool(against), value is not None, trend is not None)) != 1:
            raise ValueError(
                f"claims[{i}] ({e['name']}): give exactly one of 'against', 'value', 'trend'"
            )
        over = e.get("over") or []
        over = [over] if isinstance(over, str) else list(over)
        if trend is not None:
            if trend not in ("increasing", "decreasing"):
                raise ValueError(
                    f"claims[{i}] ({e['name']}): trend must be 'increasing' or 'decreasing', "
                    f"got {trend!r}"
                )
            if len(over) < 2:
                raise ValueError(
                    f"claims[{i}] ({e['name']}): a trend needs 'over', at least two case labels"
                )
        cases = e.get("cases") or []
        out.append(
            Claim(
                name=str(e["name"]),
                metric=str(e["metric"]),
                subject=str(e["subject"]),
                against=tuple(str(a) for a in against),
                value=None if value is None else float(value),
                better=str(e.get("better", "lower")),
                tolerance=float(e.get("tolerance", 0.0)),
                rel_tolerance=float(e.get("rel_tolerance", 0.0)),
                cases=tuple(str(c) for c in ([cases] if isinstance(cases, str) else cases)),
                nan=str(e.get("nan", "missing")),
                text=str(e.get("text", "")),
                trend=None if trend is None else str(trend),
                over=tuple(str(c) for c in over),
            )
        )
    return out


# ---------------------------------------------------------------------------- evaluating
def _label(row: Mapping) -> str:
    for k in ("label", "controller_label", "controller"):
        if row.get(k) not in (None, ""):
            return str(row[k])
    return "run"


def _case(row: Mapping) -> str:
    v = row.get("case")
    return "" if v is None else str(v)


def _ok(row: Mapping) -> bool:
    s = row.get("status")
    return s is None or str(s) == "ok"


def _num(v) -> float:
    if isinstance(v, bool) or v is None:
        return math.nan
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def setting_columns(rows: Sequence[Mapping]) -> list[str]:
    """Swept columns other than ``case`` and the metrics: those that vary over the rows.

    The study runner writes the swept keys between ``message`` and ``wall_time``; without that
    layout, none are known and every run of a label in a case is a setting of its own.
    """
    if not rows:
        return []
    names = list(rows[0].keys())
    low = [n.lower() for n in names]
    if "message" in low and "wall_time" in low:
        cand = names[low.index("message") + 1 : low.index("wall_time")]
    else:
        cand = []
    cand = [c for c in cand if c.lower() not in ("case", "label", "seed", "rig")]
    if "rig" in names:  # first: the keys zipped with a swept rig then read as "rig=..."
        cand.insert(0, "rig")
    if any(n.lower() == "seed" for n in names):
        cand.append(next(n for n in names if n.lower() == "seed"))
    return [c for c in cand if len({repr(r.get(c)) for r in rows}) > 1]


def case_setting_columns(rows: Sequence[Mapping], cols: Sequence[str]) -> list[str]:
    """Of ``cols``, those that vary over one case's rows, less the ones moving in lock-step
    with an earlier one (a ``sweep.zip``: ``q_vel`` with ``q_pos``)."""
    kept: list[str] = []
    for c in cols:
        if len({repr(r.get(c)) for r in rows}) < 2:
            continue
        if any(_lockstep(rows, k, c) for k in kept):
            continue
        kept.append(c)
    return kept


def _lockstep(rows: Sequence[Mapping], a: str, b: str) -> bool:
    fwd: dict[str, str] = {}
    for r in rows:
        va, vb = repr(r.get(a)), repr(r.get(b))
        if fwd.setdefault(va, vb) != vb:
            return False
    return True


def short_key(col: str) -> str:
    """A swept column as a short name: ``MPC:controller.params.q_pos`` -> ``q_pos``."""
    col = col.split(":", 1)[-1]
    return col.rsplit(".", 1)[-1]


def fmt_value(v, big: float = 1e3) -> str:
    """A swept value as short text (numbers to 6 significant digits, 1e+04 as 1e4; a float
    from ``big`` up, or below 1e-3, in e-notation)."""
    if isinstance(v, float):
        if v != 0 and (abs(v) >= big or abs(v) < 1e-3):
            m, e = f"{v:.2e}".split("e")
            m = m.rstrip("0").rstrip(".")
            return f"{m}e{int(e)}"
        return f"{v:.6g}"
    return str(v)


def run_setting(row: Mapping, cols: Sequence[str]) -> str:
    """The setting of one run: its values of the swept columns it has (``q_pos=1e4``)."""
    parts = []
    for c in cols:
        v = row.get(c)
        if v is None or v == "":
            continue
        parts.append(f"{short_key(c)}={fmt_value(v)}")
    return ", ".join(parts)


def _matches(label: str, patterns: Sequence[str]) -> bool:
    return any(fnmatch.fnmatchcase(label, p) for p in patterns)


def _is_glob(p: str) -> bool:
    return any(ch in p for ch in "*?[")


def _value(row: Mapping, claim: Claim) -> tuple[float, str]:
    if not _ok(row):
        return math.nan, f"run {row.get('status')}"
    if claim.metric not in row:
        return math.nan, f"no column {claim.metric}"
    v = _num(row.get(claim.metric))
    if math.isnan(v):
        if claim.nan == "worst":
            return (math.inf if claim.better == "lower" else -math.inf), ""
        return math.nan, f"{claim.metric} is NaN"
    return v, ""


def _margin(claim: Claim, subject: float, other: float) -> float:
    if math.isinf(subject) and math.isinf(other) and subject == other:
        return 0.0  # both never settled: a tie
    return other - subject if claim.better == "lower" else subject - other


def _outcome(margin: float, tol: float) -> str:
    if math.isnan(margin):
        return MISSING
    if abs(margin) <= tol:
        return TIE
    return HOLDS if margin > 0 else FAILS


def _absent(label: str, case: str, merged: Merged, subject: str = "") -> tuple[str, str]:
    """The outcome and note of a comparison with no run of ``label`` (a label or glob) in
    ``case``: not applicable where the study merged its runs there into another case's."""
    other = next(
        (o for (lab, c), o in merged.items() if c == case and _matches(lab, [label])), None
    )
    who = f"{subject}: " if subject else ""
    if other is None:
        return MISSING, f"{who}no run of {label}"
    return NOT_APPLICABLE, (
        f"{who}{label} has no run of its own in {case}: its run there is its {other} run "
        "(the case changes nothing it sees)"
    )


def evaluate_claim(
    claim: Claim, rows: Sequence[Mapping], merged: Merged | None = None
) -> ClaimResult:
    """Evaluate one claim on summary rows (dicts as :func:`reports.tables.read_summary` gives).

    ``merged``: the labels' runs in a case that are their runs in another case (the results
    folder's ``manifest.json``, see the module doc): comparisons with them there are not
    applicable, where otherwise they would be missing.

    Returns
    -------
    ClaimResult
        One comparison per (case, subject run, compared run) for a comparison claim, per
        (case, subject run) for a printed value, per (step of ``over``, subject run) for a
        trend; in summary order.
    """
    merged = merged or {}
    if claim.kind == "trend":
        return _evaluate_trend(claim, rows, merged)
    cases = list(dict.fromkeys(_case(r) for r in rows))
    if claim.cases:
        cases = [c for c in cases if _matches(c, claim.cases)]
    comps: list[Comparison] = []
    for case in cases:
        crow = [r for r in rows if _case(r) == case]
        cols = case_setting_columns(crow, setting_columns(rows))
        subj = [r for r in crow if _matches(_label(r), [claim.subject])]
        if not subj:
            outcome, note = _absent(claim.subject, case, merged)
            comps.append(
                Comparison(
                    case, "", claim.subject, "-", math.nan, math.nan, math.nan, outcome, note
                )
            )
            continue
        for s in subj:
            sv, snote = _value(s, claim)
            if claim.kind == "value":
                printed = float(claim.value)
                tol = max(claim.tolerance, claim.rel_tolerance * abs(printed))
                dev = sv - printed
                margin = tol - abs(dev) if math.isfinite(dev) else math.nan
                out = MISSING if math.isnan(margin) else (HOLDS if margin >= 0 else FAILS)
                comps.append(
                    Comparison(
                        case, run_setting(s, cols), _label(s), "paper", sv, printed, dev, out, snote
                    )
                )
                continue
            # Runs of a grid point compare only with the same grid point: columns every
            # controller takes (no "LABEL:" prefix) must agree.
            shared = [c for c in cols if ":" not in c]
            others = [
                r
                for r in crow
                if r is not s
                and _matches(_label(r), claim.against)
                and not _matches(_label(r), [claim.subject])
                and all(repr(r.get(c)) == repr(s.get(c)) for c in shared)
            ]
            for o in others:
                ov, onote = _value(o, claim)
                m = math.nan if (snote or onote) else _margin(claim, sv, ov)
                note = "; ".join(
                    n
                    for n in (snote and f"{_label(s)}: {snote}", onote and f"{_label(o)}: {onote}")
                    if n
                )
                comps.append(
                    Comparison(
                        case,
                        run_setting(o, cols),
                        _label(s),
                        _label(o),
                        sv,
                        ov,
                        m,
                        _outcome(m, claim.tolerance),
                        note,
                    )
                )
            present = {_label(o) for o in others}
            for name in claim.against:
                if not _is_glob(name) and name not in present:
                    outcome, note = _absent(name, case, merged)
                    comps.append(
                        Comparison(case, "", _label(s), name, sv, math.nan, math.nan, outcome, note)
                    )
    return ClaimResult(claim, tuple(comps))


def _evaluate_trend(claim: Claim, rows: Sequence[Mapping], merged: Merged) -> ClaimResult:
    """A trend: per step (a -> b) of ``claim.over`` and per subject run in case a, the change
    to the run of the same label and setting in case b."""
    cols = setting_columns(rows)
    subj = [r for r in rows if _matches(_label(r), [claim.subject])]
    n_labels = len({_label(r) for r in subj})
    comps: list[Comparison] = []
    for a, b in zip(claim.over[:-1], claim.over[1:], strict=True):
        step = f"{a} \u2192 {b}"
        ra = [r for r in subj if _case(r) == a]
        rb = [r for r in subj if _case(r) == b]
        if not ra or not rb:
            gone = a if not ra else b
            outcome, note = _absent(claim.subject, gone, merged)
            note += f" in case {gone}" if outcome == MISSING else ""
            comps.append(
                Comparison("", "", claim.subject, step, math.nan, math.nan, math.nan, outcome, note)
            )
            continue
        # Settings: what varies among case a's subject runs (besides the label).
        scols = case_setting_columns(ra, cols)
        for s in ra:
            key = [repr(s.get(c)) for c in scols]
            o = next(
                (
                    r
                    for r in rb
                    if _label(r) == _label(s) and [repr(r.get(c)) for c in scols] == key
                ),
                None,
            )
            where = _label(s) if n_labels > 1 else ""
            setting = run_setting(s, scols)
            if o is None:
                outcome, note = _absent(_label(s), b, merged)
                note += f" in case {b}" if outcome == MISSING else ""
                comps.append(
                    Comparison(
                        where, setting, _label(s), step, math.nan, math.nan, math.nan, outcome, note
                    )
                )
                continue
            va, na = _trend_value(s, claim)
            vb, nb = _trend_value(o, claim)
            if na or nb:
                m = math.nan
            elif math.isinf(va) and math.isinf(vb):
                m = 0.0  # never back in both: no change
            else:
                m = vb - va if claim.trend == "increasing" else va - vb
            note = "; ".join(n for n in (na and f"{a}: {na}", nb and f"{b}: {nb}") if n)
            comps.append(
                Comparison(
                    where, setting, _label(s), step, va, vb, m, _outcome(m, claim.tolerance), note
                )
            )
    return ClaimResult(claim, tuple(comps))


def _trend_value(row: Mapping, claim: Claim) -> tuple[float, str]:
    # NaN as "worst" in a trend is +inf (the latest time), whatever 'better' says.
    v, note = _value(row, claim)
    return (math.inf if math.isinf(v) else v), note


def evaluate_claims(
    claims: Sequence[Claim], rows: Sequence[Mapping], merged: Merged | None = None
) -> list[ClaimResult]:
    """:func:`evaluate_claim` for each claim, in order."""
    return [evaluate_claim(c, rows, merged) for c in claims]


def merged_runs(manifest: Mapping) -> dict[tuple[str, str], str]:
    """``(label, case) -> other case`` from a results folder's manifest (its ``merged``
    list); {} for a manifest without it (written before it was kept) or a malformed one."""
    out: dict[tuple[str, str], str] = {}
    entries = manifest.get("merged") if isinstance(manifest, Mapping) else None
    for e in entries if isinstance(entries, list) else []:
        if isinstance(e, Mapping) and all(isinstance(e.get(k), str) for k in ("label", "case")):
            out[(e["label"], e["case"])] = str(e.get("runs_of", ""))
    return out


def claims_of(results_dir: Path | str) -> list[ClaimResult]:
    """The claims of a results folder (``config.resolved.yaml``) evaluated on its
    ``summary.csv``; [] when either is missing or the study states no claims."""
    import yaml

    from .tables import read_summary

    d = Path(results_dir)
    cfg, summ = d / "config.resolved.yaml", d / "summary.csv"
    if not cfg.is_file() or not summ.is_file():
        return []
    doc = yaml.safe_load(cfg.read_text(encoding="utf-8")) or {}
    claims = parse_claims(doc.get("claims") if isinstance(doc, dict) else None)
    if not claims:
        return []
    merged: dict[tuple[str, str], str] = {}
    if (d / "manifest.json").is_file():
        from study.core.resultsio import ResultsError, read_manifest

        try:
            merged = merged_runs(read_manifest(d / "manifest.json"))
        except ResultsError:
            pass  # an unreadable manifest: every absent run reads as missing
    return evaluate_claims(claims, read_summary(summ), merged)


# ---------------------------------------------------------------------------- wording
def metric_unit(metric: str) -> str:
    """The unit of a summary column, from its name (``max_err_z`` m, ``settle_z`` s)."""
    m = metric.lower()
    if m.startswith("chatter"):  # study/runs/chatter.py
        if m in ("chattering",) or m.startswith("chatter_reversals"):
            return ""
        if m == "chatter":
            return "1/s"
        return "N m/s" if m.endswith(("_phi", "_theta", "_psi")) else "N/s"
    if m.endswith(("_phi", "_theta", "_psi")) and ("err" in m or m.startswith("iae")):
        return "rad s" if m.startswith("iae") else "rad"  # a rigid platform's Euler angles
    if "rate" in m and m.startswith("tension"):
        return "N/s"
    if m.startswith(("tension", "max_f")):
        return "N"
    if "err" in m and not m.startswith("iae"):
        return "m"
    if m.startswith("iae"):
        return "m s"
    if any(k in m for k in ("settle", "recovery", "time", "solve")):
        return "s"
    return ""


def format_margin(v: float, unit: str) -> str:
    """A margin or value in a readable unit: metres as mm, seconds as s (3 significant)."""
    if math.isnan(v):
        return "-"
    if math.isinf(v):
        return "never" if v > 0 else "-never"
    if unit == "m":
        return f"{v * 1e3:.3g} mm"
    return f"{v:.3g} {unit}".strip()


def _range(pair, unit) -> str:
    lo, hi = pair
    if format_margin(lo, unit) == format_margin(hi, unit):  # equal as printed
        return format_margin(lo, unit)
    return f"{format_margin(lo, unit)} to {format_margin(hi, unit)}"


def group_where(
    comps: Sequence[Comparison],
    max_items: int = 6,
    universe: Sequence[Comparison] | None = None,
) -> str:
    """Comparisons named by case, then label with its settings: ``two_printed: MPC-np
    (q_pos=100, 1e3), TMPC; four_feasible: all 15``. With ``universe`` (all the claim's
    comparisons), a case where every comparison is in ``comps`` reads "all n", one where most
    are reads "all n but ..." naming the exceptions; long lists end in ``+k more``."""
    if comps and all(c.other == "paper" for c in comps):
        if universe is not None and len(comps) == len(universe) and len(comps) > 3:
            return f"all {len(comps)}"
        return _where_value(comps, max_items)
    by_case: dict[str, dict[str, list[str]]] = {}
    for c in comps:
        by_case.setdefault(c.case, {}).setdefault(c.other, [])
        if c.setting:
            by_case[c.case][c.other].append(c.setting)
    parts = []
    for case, labels in by_case.items():
        n_here = sum(len(s) or 1 for s in labels.values())
        if universe is not None:
            rest = [u for u in universe if u.case == case and u not in comps]
            if not rest and n_here > 3:  # a few are named, many are "all n"
                parts.append((f"{case}: " if case else "") + f"all {n_here}")
                continue
            if rest and n_here > 3 * len(rest):  # most of the case: name the exceptions
                but = group_where(rest, max_items).split(": ", 1)[-1] if case else group_where(rest)
                parts.append((f"{case}: " if case else "") + f"all {n_here + len(rest)} but {but}")
                continue
        items = []
        for lab, settings in labels.items():
            if settings:
                key = settings[0].split("=", 1)[0]
                vals = [s.split("=", 1)[-1] if s.startswith(key + "=") else s for s in settings]
                items.append(
                    f"{lab} ({key}={', '.join(vals)})"
                    if len(vals) < 5
                    else f"{lab} ({len(vals)} values of {key})"
                )
            else:
                items.append(lab)
        shown = items[:max_items]
        more = f", +{len(items) - max_items} more" if len(items) > max_items else ""
        parts.append((f"{case}: " if case else "") + ", ".join(shown) + more)
    return "; ".join(parts)


def _where_value(comps: Sequence[Comparison], max_items: int) -> str:
    """Printed-value comparisons named by case and setting: ``two: upper=[5.2], [100]``."""
    by_case: dict[str, list[str]] = {}
    for c in comps:
        by_case.setdefault(c.case, [])
        if c.setting:
            by_case[c.case].append(c.setting)
    items = []
    for case, settings in by_case.items():
        if settings:
            key = settings[0].split("=", 1)[0]
            vals = [s.split("=", 1)[-1] if s.startswith(key + "=") else s for s in settings]
            sett = f"{key}={', '.join(vals)}" if len(vals) < 5 else f"{len(vals)} settings"
            items.append(f"{case} ({sett})" if case else sett)
        else:
            items.append(case or "the study")
    more = f", +{len(items) - max_items} more" if len(items) > max_items else ""
    return ", ".join(items[:max_items]) + more


def summary_row(res: ClaimResult) -> dict[str, str]:
    """The verdict table's cells of one claim: claim, holds (k of n), where it holds, where it
    fails, margins."""
    c = res.claim
    unit = metric_unit(c.metric)
    holds = [x for x in res.comparisons if x.outcome == HOLDS]
    fails = [x for x in res.comparisons if x.outcome == FAILS]
    ties = [x for x in res.comparisons if x.outcome == TIE]
    miss = [x for x in res.comparisons if x.outcome == MISSING]
    na = [x for x in res.comparisons if x.outcome == NOT_APPLICABLE]
    # "all n but ..." counts what exists: not the comparisons that are not applicable
    totals = [x for x in res.comparisons if x.outcome != NOT_APPLICABLE]
    count = f"{len(holds)} of {res.applicable}"  # what is not applicable does not exist
    extra = []
    if ties:
        extra.append(f"{len(ties)} tie{'s' * (len(ties) > 1)}")
    if miss:
        extra.append(f"{len(miss)} missing")
    if na:
        extra.append(f"{len(na)} {NOT_APPLICABLE}")
    if extra:
        count += f" ({', '.join(extra)})"
    margins = []
    if c.kind == "value":
        devs = [x.margin for x in res.comparisons if math.isfinite(x.margin)]
        if devs:
            tol = max(c.tolerance, c.rel_tolerance * abs(c.value))
            margins.append(
                f"ours - printed: {_range((min(devs), max(devs)), unit)} "
                f"(tolerance {format_margin(tol, unit)})"
            )
    elif c.kind == "trend":
        if res.margins(HOLDS):
            margins.append(f"{c.trend} by {_range(res.margins(HOLDS), unit)} per step")
        if res.margins(FAILS):
            lo, hi = res.margins(FAILS)
            margins.append(f"against it by {_range((-hi, -lo), unit)}")
    else:
        if res.margins(HOLDS):
            margins.append(f"holds by {_range(res.margins(HOLDS), unit)}")
        if res.margins(FAILS):
            lo, hi = res.margins(FAILS)
            margins.append(f"fails by {_range((-hi, -lo), unit)}")
    return {
        "claim": c.text or c.name,
        "name": c.name,
        "count": count,
        "holds": group_where(holds, universe=totals) or "nowhere",
        "fails": group_where(fails, universe=totals) or "nowhere",
        "ties": group_where(ties, universe=totals),
        "missing": group_where(miss, universe=totals),
        "not_applicable": group_where(na),
        "margins": "; ".join(margins) or "-",
        "verdict": res.verdict,
    }


def verdict_lines(results_dir: Path | str, width: int = 100, where_lines: int = 1) -> list[str]:
    """The verdict of a results folder's claims in a few lines of text (for ``cdr-study run``
    to print at its end); [] when the study states no claims.

    Per claim: the headline (verdict, holds in k of n), where it holds and where it fails in at
    most ``where_lines`` lines each (cut with "..."; the report's verdict table has them
    whole), and the margins.
    """
    import textwrap

    lines = []
    for res in claims_of(results_dir):
        row = summary_row(res)
        lines.append(f"claim '{row['name']}': {res.verdict}, holds in {row['count']}")

        def where(text: str) -> list[str]:
            return textwrap.wrap(
                text,
                width,
                initial_indent="  ",
                subsequent_indent="    ",
                break_on_hyphens=False,
                max_lines=where_lines,
                placeholder=" ... (see the report)",
            )

        for key in ("holds", "fails"):
            if row[key] != "nowhere" or key == "holds":
                lines += where(f"{key} in: {row[key]}")
        if row["margins"] != "-":
            lines.append(f"  {row['margins']}")
        if row["not_applicable"]:  # said once, short: why those comparisons are not counted
            na = row["not_applicable"]
            lines += where(f"{NOT_APPLICABLE} in: {na} (no run of its own there)")
    return lines
