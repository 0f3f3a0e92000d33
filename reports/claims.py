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
verdict in a few lines of text for a terminal. The work is done in :mod:`reports.claimtypes`
(the outcomes), :mod:`reports.claimrows` (reading the rows), :mod:`reports.claimeval`
(evaluating) and :mod:`reports.claimtext` (wording); this module gathers their names.

A *trend* (``trend: increasing`` or ``decreasing`` with ``over:``, case labels in order) is a
claim about one controller across cases, e.g. a parameter's effect in a one-at-a-time sweep:
each step between consecutive cases of ``over`` is a comparison of the subject's run in the one
with its run of the same setting in the next; its margin is the step's change, signed so that
positive = in the claimed direction; steps within the margin are ties. With ``nan: worst`` a
NaN reads as +inf (e.g. ``settle_z`` of a run that never came back: the latest).
"""

from __future__ import annotations

from study.schemas.study import ClaimSpec

from .claimeval import claims_of, evaluate_claim, evaluate_claims, merged_runs, parse_claims
from .claimrows import (  # noqa: F401  (the row readers other modules and tests use)
    _lockstep,
    _num,
    case_setting_columns,
    fmt_value,
    run_setting,
    setting_columns,
    short_key,
)
from .claimtext import (
    failure_text,
    format_margin,
    margin_text,
    metric_unit,
    summary_row,
    verdict_lines,
)
from .claimtypes import (
    EXCLUDED,
    FAILS,
    HOLDS,
    MISSING,
    NO_VALUE,
    NOT_APPLICABLE,
    TIE,
    ClaimResult,
    Comparison,
)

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
    "HOLDS",
    "FAILS",
    "TIE",
    "MISSING",
    "evaluate_claim",
    "summary_row",
    "failure_text",
]
