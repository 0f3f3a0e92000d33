"""Issue 24 item 2: the verdict of configs/section4b.yaml counts ONE comparison per case and
controller family (each MPC family runs once per case, at its frozen weight).

Synthetic summary rows (one per run id of the loaded study, status ok, made-up metrics) go
through the claims' own evaluation; per claim the applicable comparisons must be
cases x families less the not-applicable ones (the tension MPC has no run of its own in the
wrench-hold cases: the hold does not apply to it). A family with two weights in a case would
add a comparison there: the planted copy of the config shows the check catches it.
"""

from __future__ import annotations

import copy
from collections import Counter
from pathlib import Path

import pytest
import yaml

from reports.claims import NOT_APPLICABLE, evaluate_claims
from study.runs.runner import _row
from study.schemas.study import load_study

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "section4b.yaml"


def _synthetic_rows(resolved) -> list[dict]:
    """One summary row per run id, as the runner writes it, with made-up metrics."""
    rows = []
    for i, run in enumerate(resolved.runs):
        metrics = {"max_err_z": 0.01 + 0.001 * i, "settle_z": 2.0 + 0.1 * i}
        rows.append(_row(run, resolved.sweep_keys, "ok", "", 1.0, metrics, {}))
    return rows


def _counts(resolved):
    rows = _synthetic_rows(resolved)
    assert len(rows) == len({r["id"] for r in rows})
    merged = {(lab, case): other for lab, case, other in resolved.merged}
    return evaluate_claims(resolved.study.claims, rows, merged)


def _check_one_per_case_and_family(resolved) -> None:
    cases = [c.label for c in resolved.study.sweep.cases]
    for res in _counts(resolved):
        families = list(res.claim.against)
        na = sum(1 for lab, case, _ in resolved.merged if lab in families and case in cases)
        expected = len(cases) * len(families) - na
        assert res.count(NOT_APPLICABLE) == na, res.claim.name
        assert res.applicable == expected, (
            f"{res.claim.name}: {res.applicable} comparisons, expected {len(cases)} cases x "
            f"{len(families)} families - {na} not applicable = {expected}"
        )
        per = Counter((c.case, c.other) for c in res.comparisons if c.outcome != NOT_APPLICABLE)
        twice = {k: n for k, n in per.items() if n != 1}
        assert not twice, f"{res.claim.name}: more than one comparison for {twice}"


def test_section4b_counts_one_comparison_per_case_and_family():
    resolved = load_study(CONFIG)
    # the not-applicable ones, by the study's definition: tension MPC in the two *_wh cases
    assert sorted((lab, case) for lab, case, _ in resolved.merged) == [
        ("tension MPC", "four_feasible_wh"),
        ("tension MPC", "two_printed_wh"),
    ]
    assert len(resolved.study.claims) == 2
    _check_one_per_case_and_family(resolved)
    # 11 cases (7 of the paper's settings and 4 headroom levels) x 3 families - 2 = 31 per claim
    assert len(resolved.study.sweep.cases) == 11
    assert all(r.applicable == 31 for r in _counts(resolved))


def test_a_family_with_two_weights_in_a_case_is_caught():
    """Planted: MPC (no preview) at two q_pos in every case (a grid over its weight instead
    of the frozen one): the count check must fail."""
    doc = yaml.safe_load(CONFIG.read_text(encoding="utf-8"))
    bad = copy.deepcopy(doc)
    key = "MPC (no preview):controller.params.q_pos"
    for case in bad["sweep"]["cases"]:
        case["set"].pop(key, None)
    bad["sweep"]["grid"] = {key: [1.0e4, 1.0e5]}
    resolved = load_study(bad, base_dir=CONFIG.parent)
    with pytest.raises(AssertionError, match="comparisons, expected"):
        _check_one_per_case_and_family(resolved)
