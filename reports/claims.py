"""Claims as data: the questions a study file asks, evaluated on its ``summary.csv`` rows.

A study file states its claims in a ``claims:`` section; each entry is validated by the study's
schema, :class:`study.schemas.study.ClaimSpec` (the one schema: :func:`parse_claims` reads a
results folder's claims through it, so a bad entry is one message naming the file and the
key, as at load)::

    claims:
      - name: deviates less
        text: under the same limits the MPC deviates further from the target than ENV
        metric: max_err_z          # a summary.csv column
        subject: ENV               # the controller the claim is about
        against: ["MPC*", TMPC]    # labels or globs it is compared with
        better: lower              # ENV's value should be the lower one
        # margin: default max(0.1 mm, 1 % of the larger value): differences within are ties
      - name: printed max error
        metric: max_err_z
        subject: ENV
        value: 0.097               # a printed number ...
        margin: 0.01               # ... matched within 1 cm
        cases: [two_printed]
      - name: error grows with bA
        metric: max_err_z
        subject: ENV
        trend: increasing          # the metric rises ...
        over: [bA=0.16, paper, bA=0.64]   # ... along these cases, in this order

A comparison is evaluated per *case* (the ``case`` column) and per *setting* (the other swept
columns, e.g. an MPC's weight): each run of the subject against each run of a matching label in
the same case. Its *margin* is signed so that a positive margin means the claim holds
(``other - subject`` for ``better: lower``).

**Margin of practical equivalence.** A difference up to ``ClaimSpec.tie_margin(a, b) =
max(abs, rel * max(|a|, |b|))`` is a *tie* ("tie within the margin"; for a printed number, a
match). By default ``abs`` is the metric's resolution (:mod:`study.core.resolution`: 0.1 mm for
a position error, 0.01 s for a time) and ``rel`` 1 %; ``margin: x`` is the absolute margin x
alone, ``margin: {abs: .., rel: ..}`` either part. The older ``tolerance`` and ``rel_tolerance``
read as ``{abs: tolerance, rel: rel_tolerance}`` (0 for the one not given), as before.

**Failures count.** A run that did not end ``ok`` (diverged, hit the floor, a controller error,
a solver failure: ``study.core.record.STATUSES``) loses its comparisons: the other run wins
(the claim fails where the subject failed, holds where the compared run failed); when both
failed, the comparison is a *tie of failures*. A printed number is not reproduced by a run
that failed (fails). In a trend a failed run reads as the worst value, +inf. The verdict says
so ("ENV diverged in 3 cases (6 comparisons): counted as losses").

**Missing and no value.** A comparison is *missing* only where no run exists: a label named
without a glob that has no run in a case. Where both runs exist and finished but the metric is
NaN (unless ``nan: worst``, which reads NaN as the worst value, e.g. ``settle_z`` of a run that
never came back) or not a column, it has *no value*. Neither is ever dropped silently.

**Limits kept.** A comparison claim counts only runs whose delivered force and tensions kept
their limits (``box_excess_time`` and ``tension_excess_time`` 0, or NaN: no such limit;
:mod:`study.runs.excess`; for a run with winches, whose limit is each motor's torque and its
driver's to keep, only the box): a comparison with a run that left its limit is *excluded* (not
counted) and the verdict names the run and how long it was outside. ``limits_kept: ignore``
counts them all the same (still named). The failure rule comes first: a run that failed
loses, whether or not it kept its limit.

A comparison the study itself rules out is *not applicable*, neither missing nor counted: a
controller whose runs in a case are its runs in another case (the study resolves them to the
same scenario, e.g. ``"TMPC:hold": tension`` in a wrench-hold case: TMPC commands tensions, so
the hold does not apply to it) has no run of its own there. ``manifest.json`` lists these
(``merged``, from :attr:`study.schemas.study.ResolvedStudy.merged`); the verdict counts them
apart (``holds in 19 of 73 (15 ties within the margin, 2 not applicable)``).

Plain data out (:class:`ClaimResult`, :class:`Comparison`); :func:`verdict_lines` gives the
verdict in a few lines of text for a terminal.

A *trend* (``trend: increasing`` or ``decreasing`` with ``over:``, case labels in order) is a
claim about one controller across cases, e.g. a parameter's effect in a one-at-a-time sweep:
each step between consecutive cases of ``over`` is a comparison of the subject's run in the one
with its run of the same setting in the next; its margin is the step's change, signed so that
positive = in the claimed direction; steps within the margin are ties. With ``nan: worst`` a
NaN reads as +inf (e.g. ``settle_z`` of a run that never came back: the latest).
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import Field, ValidationError

from study.schemas.scenario import Strict, pydantic_to_config_error
from study.schemas.study import ClaimSpec

__all__ = [
    "ClaimSpec",
    "Comparison",
    "ClaimResult",
    "parse_claims",
    "evaluate_claims",
    "claims_of",
    "verdict_lines",
    "metric_unit",
    "format_margin",
    "margin_text",
    "merged_runs",
    "NOT_APPLICABLE",
    "NO_VALUE",
    "EXCLUDED",
]

HOLDS, FAILS, TIE, MISSING = "holds", "fails", "tie", "missing"
#: A comparison the study's own definition rules out (see the module doc): not counted.
NOT_APPLICABLE = "not applicable"
#: Both runs exist and finished, but the metric has no value (NaN, or no such column).
NO_VALUE = "no value"
#: A comparison with a run whose delivered force or tensions left their limit (a claim with
#: ``limits_kept: required``): not counted, and named in the verdict.
EXCLUDED = "excluded"
#: Outcomes that are not counted in "holds in k of n".
UNCOUNTED = (NOT_APPLICABLE, EXCLUDED)

#: How the verdict words a run's status (study.core.record.STATUSES) that is not ``ok``.
STATUS_WORDS = {
    "diverged": "diverged",
    "hit_floor": "hit the floor",
    "controller_error": "ended in a controller error",
    "solver_failed": "ended in a solver failure",
}

#: ``(label, case) -> other case``: a label's runs in a case that are its runs in another.
Merged = Mapping[tuple[str, str], str]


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
        The metric, in the summary's unit (NaN when missing; inf for ``nan: worst`` and for a
        failed run in a trend); for a trend, the subject's value in case a and in case b.
    margin : float
        Signed so that positive = the claim holds here, in the metric's unit (+-inf when one
        side failed).
    outcome : {"holds", "fails", "tie", "missing", "no value", "excluded", "not applicable"}
    note : str
        Why a comparison is missing, has no value, is excluded or not applicable, or which
        run failed.
    within : float
        The margin of practical equivalence of this comparison (``ClaimSpec.tie_margin``):
        a ``|margin|`` up to it is a tie. NaN where no two values were compared.
    failed : tuple of (label, status, case)
        The runs of this comparison that did not end ``ok``.
    left_limit : tuple of (label, str)
        The runs whose delivered force or tensions left their limit, with how long
        (``"box 0.12 s"``).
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
    within: float = math.nan
    failed: tuple[tuple[str, str, str], ...] = ()
    left_limit: tuple[tuple[str, str], ...] = ()

    @property
    def where(self) -> str:
        """The compared run named by label and setting, e.g. ``"MPC (q_pos=100)"``."""
        return f"{self.other} ({self.setting})" if self.setting else self.other


@dataclass(frozen=True)
class ClaimResult:
    """A claim and its comparisons, in summary order."""

    claim: ClaimSpec
    comparisons: tuple[Comparison, ...] = field(default_factory=tuple)

    def count(self, outcome: str) -> int:
        return sum(c.outcome == outcome for c in self.comparisons)

    @property
    def decided(self) -> int:
        """Comparisons that hold or fail (ties, missing and the rest left out)."""
        return self.count(HOLDS) + self.count(FAILS)

    @property
    def applicable(self) -> int:
        """Comparisons that exist by the study's definition (all but the not applicable)."""
        return len(self.comparisons) - self.count(NOT_APPLICABLE)

    @property
    def counted(self) -> int:
        """Comparisons counted in "holds in k of n": the applicable ones not excluded."""
        return self.applicable - self.count(EXCLUDED)

    @property
    def verdict(self) -> str:
        """``holds`` (everywhere), ``holds where measured`` (everywhere decided, but some
        comparisons missing, without a value or excluded), ``fails`` (nowhere), ``mixed``,
        ``tie``, ``not applicable`` (no comparison exists) or ``no data``. Comparisons that
        are not applicable do not change it."""
        h, f = self.count(HOLDS), self.count(FAILS)
        if h and f:
            return "mixed"
        if h:
            # A claim about every run must not read "holds" when some runs are not counted.
            gaps = self.count(MISSING) + self.count(NO_VALUE) + self.count(EXCLUDED)
            return f"{HOLDS} where measured" if gaps else HOLDS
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
def parse_claims(entries: Sequence[Mapping] | None, file: str = "<dict>") -> list[ClaimSpec]:
    """Claims from the ``claims:`` section of a (resolved) study document, validated by the
    study's own schema (:class:`study.schemas.study.ClaimSpec`).

    Raises
    ------
    ConfigError
        (a ``ValueError``) naming ``file``, the key (``claims[2].margin``) and what was
        expected, as :func:`study.schemas.study.load_study` does.
    """
    try:
        return list(_Claims.model_validate({"claims": entries or []}).claims)
    except ValidationError as exc:
        raise pydantic_to_config_error(exc, file, {}, model=_Claims) from None


class _Claims(Strict):
    """The ``claims:`` section alone (a results folder's study, read back)."""

    claims: list[ClaimSpec] = Field(default_factory=list)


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


def _status(row: Mapping) -> str:
    """A run's status, "" for one that ended ``ok`` (or a summary without the column)."""
    return "" if _ok(row) else str(row.get("status"))


def _failure_note(label: str, status: str) -> str:
    return f"{label} {STATUS_WORDS.get(status, status)}"


def _value(row: Mapping, claim: ClaimSpec) -> tuple[float, str]:
    """The claim's metric of a run that finished, and why it has none ("" if it has)."""
    if claim.metric not in row:
        return math.nan, f"no column {claim.metric}"
    v = _num(row.get(claim.metric))
    if math.isnan(v):
        if claim.nan == "worst":
            return (math.inf if claim.better == "lower" else -math.inf), ""
        return math.nan, f"{claim.metric} is NaN"
    return v, ""


def _left_limit(row: Mapping) -> str:
    """How long a run's delivered force or tensions were outside their limit, e.g.
    ``"box 0.12 s"`` ("" if they kept it, or the run has no limit: a NaN column).

    A run with a drive (winches: it has ``slack_time``) is limited where the paper's bench is,
    at each motor's torque, which its driver enforces; its cables' tension passes the
    computer's cap in transients (the drum's inertia, the cable's stretch, a slack cable under
    its minimum) as a real bench's do, so there the tensions' excess is reported in
    ``summary.csv`` but does not count as leaving the limit."""
    driven = row.get("slack_time") not in (None, "")
    parts = []
    checks = [("box_excess_time", "box")] + (
        [] if driven else [("tension_excess_time", "tensions")]
    )
    for col, what in checks:
        v = _num(row.get(col))
        if math.isfinite(v) and v > 0:
            parts.append(f"{what} {v:.3g} s")
    return ", ".join(parts)


def _margin(claim: ClaimSpec, subject: float, other: float) -> float:
    if math.isinf(subject) and math.isinf(other) and subject == other:
        return 0.0  # both never settled: a tie
    return other - subject if claim.better == "lower" else subject - other


def _outcome(margin: float, within: float) -> str:
    if math.isnan(margin):
        return NO_VALUE
    if abs(margin) <= within:  # inside the margin of practical equivalence: a tie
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
    claim: ClaimSpec, rows: Sequence[Mapping], merged: Merged | None = None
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
            if claim.kind == "value":
                comps.append(_compare_value(claim, case, s, cols))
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
            comps += [_compare_runs(claim, case, s, o, cols) for o in others]
            present = {_label(o) for o in others}
            sv = _value(s, claim)[0] if not _status(s) else math.nan
            for name in claim.against:
                if not _is_glob(name) and name not in present:
                    outcome, note = _absent(name, case, merged)
                    comps.append(
                        Comparison(case, "", _label(s), name, sv, math.nan, math.nan, outcome, note)
                    )
    return ClaimResult(claim, tuple(comps))


def _compare_value(claim: ClaimSpec, case: str, s: Mapping, cols: Sequence[str]) -> Comparison:
    """The subject's run against the printed number: a match within the margin holds; a run
    that failed reproduces no number (fails)."""
    printed = float(claim.value)
    setting, label, status = run_setting(s, cols), _label(s), _status(s)
    if status:
        note = f"{_failure_note(label, status)}: counted as a loss"
        return Comparison(
            case, setting, label, "paper", math.nan, printed, math.nan, FAILS, note,
            failed=((label, status, case),),
        )  # fmt: skip
    sv, note = _value(s, claim)
    dev = sv - printed
    within = claim.tie_margin(sv, printed)
    if not math.isfinite(dev):
        out = NO_VALUE
    else:
        out = HOLDS if abs(dev) <= within else FAILS
    return Comparison(case, setting, label, "paper", sv, printed, dev, out, note, within)


def _compare_runs(
    claim: ClaimSpec, case: str, s: Mapping, o: Mapping, cols: Sequence[str]
) -> Comparison:
    """The subject's run ``s`` against the run ``o``: the failure rule first (a run that did
    not end ``ok`` loses; two that failed tie), then the limit rule (a run that left its
    limit excludes the comparison under ``limits_kept: required``), then the metric."""
    sl, ol = _label(s), _label(o)
    setting = run_setting(o, cols)
    left = tuple((lab, t) for lab, t in ((sl, _left_limit(s)), (ol, _left_limit(o))) if t)
    sf, of = _status(s), _status(o)
    if sf or of:
        failed = tuple((lab, st, case) for lab, st in ((sl, sf), (ol, of)) if st)
        if sf and of:
            margin, outcome, note = 0.0, TIE, "both failed: a tie of failures"
        else:
            margin, outcome = (-math.inf, FAILS) if sf else (math.inf, HOLDS)
            note = f"{_failure_note(*failed[0][:2])}: counted as a loss"
        # a failed run's excess is a symptom of its failure: only the other's is named
        left = tuple((lab, t) for lab, t in left if lab not in {f[0] for f in failed})
        return Comparison(
            case, setting, sl, ol, math.nan, math.nan, margin, outcome, note,
            failed=failed, left_limit=left,
        )  # fmt: skip
    sv, snote = _value(s, claim)
    ov, onote = _value(o, claim)
    if left and claim.limits_kept == "required":
        note = "left the limit: " + "; ".join(f"{lab} ({t})" for lab, t in left)
        return Comparison(case, setting, sl, ol, sv, ov, math.nan, EXCLUDED, note, left_limit=left)
    m = math.nan if (snote or onote) else _margin(claim, sv, ov)
    within = claim.tie_margin(sv, ov)
    note = "; ".join(n for n in (snote and f"{sl}: {snote}", onote and f"{ol}: {onote}") if n)
    return Comparison(
        case, setting, sl, ol, sv, ov, m, _outcome(m, within), note, within, left_limit=left
    )


def _evaluate_trend(claim: ClaimSpec, rows: Sequence[Mapping], merged: Merged) -> ClaimResult:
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
            comps.append(_trend_step(claim, (a, s), (b, o), where, setting, step))
    return ClaimResult(claim, tuple(comps))


def _trend_step(claim: ClaimSpec, sa, sb, where: str, setting: str, step: str) -> Comparison:
    """One step of a trend: the subject's run in case a, ``sa = (a, row)``, to its run in
    case b; a run that failed reads as the worst value (+inf), as a NaN with ``nan: worst``."""
    (a, ra), (b, rb) = sa, sb
    va, na = _trend_value(ra, claim)
    vb, nb = _trend_value(rb, claim)
    failed = tuple((_label(r), st, c) for c, r in ((a, ra), (b, rb)) if (st := _status(r)))
    if na or nb:
        m = math.nan
    elif math.isinf(va) and math.isinf(vb):
        m = 0.0  # never back (or failed) in both: no change
    else:
        m = vb - va if claim.trend == "increasing" else va - vb
    notes = [f"{c}: {n}" for c, n in ((a, na), (b, nb)) if n]
    notes += [f"{c}: {_failure_note(lab, st)}, read as the worst value" for lab, st, c in failed]
    within = claim.tie_margin(va, vb)
    return Comparison(
        where, setting, _label(ra), step, va, vb, m, _outcome(m, within), "; ".join(notes),
        within, failed=failed,
    )  # fmt: skip


def _trend_value(row: Mapping, claim: ClaimSpec) -> tuple[float, str]:
    # NaN as "worst" in a trend is +inf (the latest time), whatever 'better' says; so is a
    # run that failed (the caller names it).
    if _status(row):
        return math.inf, ""
    v, note = _value(row, claim)
    return (math.inf if math.isinf(v) else v), note


def evaluate_claims(
    claims: Sequence[ClaimSpec], rows: Sequence[Mapping], merged: Merged | None = None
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
    claims = parse_claims(doc.get("claims") if isinstance(doc, dict) else None, str(cfg))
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
    """The unit of a summary column (``max_err_z`` m, ``settle_z`` s; "" for a count or a
    column not listed), from :mod:`study.core.resolution`."""
    from study.core.resolution import resolution_of

    return resolution_of(metric).unit


def margin_text(claim: ClaimSpec) -> str:
    """A claim's margin of practical equivalence in words: ``"max(0.1 mm, 1 % of the larger
    value)"``, ``"0.01 mm"`` (absolute only), ``"2 % of the larger value"``."""
    ab, rel = claim.margin_parts()
    unit = metric_unit(claim.metric)
    parts = []
    if ab > 0 or rel == 0:
        parts.append(format_margin(ab, unit))
    if rel > 0:
        parts.append(f"{rel * 100:.3g} % of the larger value")
    return parts[0] if len(parts) == 1 else f"max({', '.join(parts)})"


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


def _plural(n: int, word: str, many: str = "") -> str:
    return f"{n} {word if n == 1 else (many or word + 's')}"


def failure_text(res: ClaimResult) -> str:
    """The runs of a claim's comparisons that did not end ``ok`` and how they were counted:
    ``"ENV diverged in a, b, c (6 comparisons), hit the floor in d (2); MPC diverged in b
    (1): counted as losses; both sides failed in 1 case: ties of failures"``; "" if none."""
    by: dict[str, dict[str, dict[str, int]]] = {}  # label -> status -> case -> comparisons
    both: set[str] = set()
    for c in res.comparisons:
        if len(c.failed) > 1 and c.outcome == TIE:
            both.add(c.case)
        for lab, st, case in c.failed:
            cases = by.setdefault(lab, {}).setdefault(st, {})
            cases[case] = cases.get(case, 0) + 1
    if not by:
        return ""
    first = True
    parts = []
    for lab, statuses in by.items():
        items = []
        for st, cases in statuses.items():
            n = sum(cases.values())
            named = ", ".join(c for c in cases if c) if len(cases) <= 3 else ""
            place = f"in {named}" if named else f"in {_plural(len(cases), 'case')}"
            count = _plural(n, "comparison") if first else str(n)  # the unit said once
            items.append(f"{STATUS_WORDS.get(st, st)} {place} ({count})")
            first = False
        parts.append(f"{lab} {', '.join(items)}")
    how = "read as the worst value" if res.claim.kind == "trend" else "counted as losses"
    text = f"{'; '.join(parts)}: {how}"
    if both and res.claim.kind != "trend":
        text += f"; both sides failed in {_plural(len(both), 'case')}: ties of failures"
    return text


def limits_text(res: ClaimResult, max_items: int = 6) -> str:
    """The runs whose delivered force or tensions left their limit, and whether the claim
    excluded their comparisons: ``"outside the limit: ENV in two (box 0.12 s); excluded"``."""
    runs = list(dict.fromkeys((lab, c.case, t) for c in res.comparisons for lab, t in c.left_limit))
    if not runs:
        return ""
    shown = [f"{lab} in {case} ({t})" if case else f"{lab} ({t})" for lab, case, t in runs]
    more = f", +{len(shown) - max_items} more" if len(shown) > max_items else ""
    if res.claim.limits_kept == "required":
        rule = f"{_plural(res.count(EXCLUDED), 'comparison')} excluded (limits_kept: required)"
    else:
        rule = "counted all the same (limits_kept: ignore)"
    return f"delivered force outside the limit: {', '.join(shown[:max_items])}{more}; {rule}"


def failure_brief(res: ClaimResult) -> str:
    """:func:`failure_text` short, for a table cell: ``"failed runs lose: ENV in 4 cases,
    MPC in 1; both failed in 1 case (a tie)"``."""
    cases: dict[str, set[str]] = {}
    both = {c.case for c in res.comparisons if len(c.failed) > 1 and c.outcome == TIE}
    for c in res.comparisons:
        for lab, _, case in c.failed:
            cases.setdefault(lab, set()).add(case)
    if not cases:
        return ""
    how = "read as the worst" if res.claim.kind == "trend" else "lose"
    items = [
        f"{lab} in {_plural(len(cs), 'case') if i == 0 else len(cs)}"
        for i, (lab, cs) in enumerate(cases.items())
    ]
    text = f"failed runs {how}: {', '.join(items)}"
    if both and res.claim.kind != "trend":
        text += f"; both failed in {_plural(len(both), 'case')} (a tie)"
    return text


def limits_brief(res: ClaimResult) -> str:
    """:func:`limits_text` short, for a table cell: ``"outside the limit: ENV 3 runs, MPC 1;
    5 comparisons excluded"``."""
    runs: dict[str, set] = {}
    for c in res.comparisons:
        for lab, t in c.left_limit:
            runs.setdefault(lab, set()).add((c.case, t))
    if not runs:
        return ""
    items = [
        f"{lab} {_plural(len(r), 'run') if i == 0 else len(r)}"
        for i, (lab, r) in enumerate(runs.items())
    ]
    rule = (
        f"{_plural(res.count(EXCLUDED), 'comparison')} excluded"
        if res.claim.limits_kept == "required"
        else "counted (limits_kept: ignore)"
    )
    return f"delivered force outside the limit: {', '.join(items)}; {rule}"


def _count_text(res: ClaimResult) -> str:
    """``"3 of 7 (2 ties within the margin, 1 missing, 2 excluded)"``: what is not applicable
    or excluded is not in n."""
    count = f"{res.count(HOLDS)} of {res.counted}"
    # a tie of two failed runs is no equivalence of values: said apart
    of_failures = sum(c.outcome == TIE and len(c.failed) > 1 for c in res.comparisons)
    extra = []
    if res.count(TIE) > of_failures:
        extra.append(_plural(res.count(TIE) - of_failures, "tie") + " within the margin")
    if of_failures:
        extra.append(_plural(of_failures, "tie") + " of failures")
    for outcome in (MISSING, NO_VALUE, EXCLUDED, NOT_APPLICABLE):
        if res.count(outcome):
            extra.append(f"{res.count(outcome)} {outcome}")
    return count + (f" ({', '.join(extra)})" if extra else "")


def _margins_text(res: ClaimResult) -> list[str]:
    c = res.claim
    unit = metric_unit(c.metric)
    margins = []
    if c.kind == "value":
        devs = [x.margin for x in res.comparisons if math.isfinite(x.margin)]
        if devs:
            margins.append(f"ours - printed: {_range((min(devs), max(devs)), unit)}")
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
    return [*margins, f"margin {margin_text(c)}"]


def summary_row(res: ClaimResult) -> dict[str, str]:
    """The verdict table's cells of one claim: claim, holds (k of n), where it holds, where it
    fails, ties, missing, no value, excluded, not applicable, the failed runs, the runs that
    left their limit, margins (the margin of practical equivalence last)."""
    c = res.claim

    def where(outcome: str) -> str:
        comps = [x for x in res.comparisons if x.outcome == outcome]
        return group_where(comps, universe=totals)

    # "all n but ..." counts what exists: not the comparisons that are not applicable
    totals = [x for x in res.comparisons if x.outcome != NOT_APPLICABLE]
    return {
        "claim": c.text or c.name,
        "name": c.name,
        "count": _count_text(res),
        "holds": where(HOLDS) or "nowhere",
        "fails": where(FAILS) or "nowhere",
        "ties": where(TIE),
        "missing": where(MISSING),
        "no_value": where(NO_VALUE),
        "excluded": where(EXCLUDED),
        "not_applicable": group_where([x for x in res.comparisons if x.outcome == NOT_APPLICABLE]),
        "failures": failure_text(res),
        "failures_brief": failure_brief(res),
        "limits": limits_text(res),
        "limits_brief": limits_brief(res),
        "margin": margin_text(c),
        "margins": "; ".join(_margins_text(res)),
        "verdict": res.verdict,
    }


def verdict_lines(results_dir: Path | str, width: int = 100, where_lines: int = 1) -> list[str]:
    """The verdict of a results folder's claims in a few lines of text (for ``cdr-study run``
    to print at its end); [] when the study states no claims.

    Per claim: the headline (verdict, holds in k of n), where it holds and where it fails in at
    most ``where_lines`` lines each (cut with "..."; the report's verdict table has them
    whole), the margins with the margin of practical equivalence, the runs that failed (and
    how they were counted) and the runs that left their limit.
    """
    import textwrap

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

    lines = []
    for res in claims_of(results_dir):
        row = summary_row(res)
        lines.append(f"claim '{row['name']}': {res.verdict}, holds in {row['count']}")
        for key in ("holds", "fails"):
            if row[key] != "nowhere" or key == "holds":
                lines += where(f"{key} in: {row[key]}")
        lines.append(f"  {row['margins']}")
        for key in ("failures", "limits"):  # said whole: what a reader must not miss
            if row[key]:
                lines += textwrap.wrap(
                    row[key], width, initial_indent="  ", subsequent_indent="    "
                )
        if row["not_applicable"]:  # said once, short: why those comparisons are not counted
            na = row["not_applicable"]
            lines += where(f"{NOT_APPLICABLE} in: {na} (no run of its own there)")
    return lines
