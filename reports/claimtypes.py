"""What a claim's evaluation gives: the outcomes of a comparison (holds, fails, tie, missing,
no value, excluded, not applicable), a :class:`Comparison` and a claim's :class:`ClaimResult`.

Plain data; :mod:`reports.claimeval` makes them, :mod:`reports.claimtext` words them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from study.schemas.study import ClaimSpec

HOLDS = "holds"


FAILS = "fails"


TIE = "tie"


MISSING = "missing"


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
        The metric, in the summary's unit (NaN when missing and for a failed run of a
        comparison, whose other run keeps its value; inf for ``nan: worst`` and for a failed
        run in a trend); for a trend, the subject's value in case a and in case b.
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
