"""A study controller's ``cases``: it runs in those sweep cases only (a level of one factor,
run where that factor is studied: section4b's detuned MPCs, reports/factors.py)."""

from __future__ import annotations

import copy

import pytest

from study.schemas.study import load_study
from study.schemas.yamlio import ConfigError

DOC = {
    "name": "cases",
    "scenario": {
        "rig": "one_cable",
        "limits": {"box": {"lower": [None], "upper": [6.0]}},
        "reference": {"kind": "constant", "position": 0.8},
        "duration": 0.5,
    },
    "controllers": [
        {"name": "pd", "label": "PD", "params": {"kp": 400.0}},
        {"name": "pd", "label": "PD soft", "params": {"kp": 100.0}, "cases": ["a*"]},
        {"name": "pd", "label": "PD b", "params": {"kp": 900.0}, "cases": "b"},
    ],
    "sweep": {
        "cases": [
            {"label": "a1", "set": {"duration": 0.4}},
            {"label": "a2", "set": {"duration": 0.3}},
            {"label": "b", "set": {"duration": 0.2}},
        ]
    },
}


def _runs(doc) -> set[tuple[str, str]]:
    return {(r.label, r.case) for r in load_study(doc).runs}


def test_a_controller_runs_in_its_cases_only():
    assert _runs(DOC) == {
        ("PD", "a1"), ("PD", "a2"), ("PD", "b"),
        ("PD soft", "a1"), ("PD soft", "a2"),
        ("PD b", "b"),
    }  # fmt: skip


def test_cases_leave_the_run_ids_unchanged():
    """``cases`` says where a controller runs, not what it runs: its runs keep their ids."""
    plain = copy.deepcopy(DOC)
    for c in plain["controllers"]:
        c.pop("cases", None)
    ids = {(r.label, r.case): r.id for r in load_study(plain).runs}
    for r in load_study(DOC).runs:
        assert ids[(r.label, r.case)] == r.id


@pytest.mark.parametrize(
    ("cases", "words"),
    [(["a3"], "no case 'a3' in sweep.cases"), (["bb"], "did you mean 'b'")],
)
def test_a_misspelt_case_is_an_error(cases, words):
    bad = copy.deepcopy(DOC)
    bad["controllers"][1]["cases"] = cases
    with pytest.raises(ConfigError, match=words):
        load_study(bad)


def test_cases_without_sweep_cases_is_an_error():
    bad = copy.deepcopy(DOC)
    bad["sweep"] = {}
    with pytest.raises(ConfigError, match=r"controllers\[1\]\.cases"):
        load_study(bad)


def test_the_setup_table_says_where_a_controller_runs():
    from reports.setup import controller_table

    _, rows = controller_table(DOC)
    by = {r[0]: r[2] for r in rows}
    assert by["PD soft"] == "kp 100; only in a*"
    assert by["PD b"].endswith("; only in b") and "only" not in by["PD"]
