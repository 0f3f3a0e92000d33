"""reports/factors.py: the factor table from the study file's controllers and cases, on
synthetic summary rows with hand numbers (issue 24 item 2)."""

from __future__ import annotations

import math

import pytest

from reports.factors import case_pairs, controller_pairs, factor_rows, factor_table
from study.schemas.study import ClaimSpec

MPC = {"period": 0.01, "horizon": 30}
CONFIG = {
    "scenario": {"rig": "two_cable", "limits": {"box": {"lower": [None, 1.0]}}},
    "controllers": [
        {"name": "envelope", "label": "ENV 1 ms", "params": {"preset": "two_cable"}},
        {"name": "envelope", "label": "ENV 10 ms",
         "params": {"preset": "two_cable", "period": 0.01}},
        {"name": "mpc_linear", "label": "MPC (preview)", "params": MPC},
        {"name": "mpc_linear", "label": "MPC (no preview)", "params": {**MPC, "preview": False}},
        {"name": "mpc_tension", "label": "tension MPC", "params": MPC},
    ],
    "sweep": {
        "cases": [
            # names carry no convention: the pairs come from the set values
            {"label": "A", "set": {"rig": "two_cable", "q": 1}},
            {"label": "B", "set": {"rig": "two_cable", "q": 1, "hold": "wrench",
                                   "tension MPC:hold": "tension"}},
            {"label": "C", "set": {"rig": "two_cable", "limits": {"tension": {"max": 9}}}},
        ]
    },
}  # fmt: skip
CLAIMS = [
    ClaimSpec(name="dev", metric="max_err_z", subject="ENV 1 ms", against=["MPC*"]),
    ClaimSpec(name="ret", metric="settle_z", subject="ENV 1 ms", against=["MPC*"], nan="worst"),
]

# (case, label) -> (status, max_err_z m, settle_z s)
HAND = {
    ("A", "ENV 1 ms"): ("ok", 0.0100, 2.00),
    ("A", "ENV 10 ms"): ("diverged", math.nan, math.nan),
    ("A", "MPC (preview)"): ("ok", 0.0120, 3.00),
    ("A", "MPC (no preview)"): ("ok", 0.0150, 3.50),
    ("A", "tension MPC"): ("ok", 0.0130, 3.20),
    ("B", "ENV 1 ms"): ("ok", 0.0100, 2.00),
    ("B", "ENV 10 ms"): ("diverged", math.nan, math.nan),
    ("B", "MPC (preview)"): ("ok", 0.0110, 2.80),
    ("B", "MPC (no preview)"): ("ok", 0.0150, math.nan),  # never back
    ("C", "ENV 1 ms"): ("ok", 0.0020, 1.00),
    ("C", "ENV 10 ms"): ("ok", 0.0030, 1.50),
    ("C", "MPC (preview)"): ("ok", 0.0025, 1.20),
    ("C", "MPC (no preview)"): ("ok", 0.0045, 1.40),
    ("C", "tension MPC"): ("ok", 0.0021, 1.00),
}
ROWS = [
    {"case": c, "label": lab, "rig": "two_cable", "status": st, "max_err_z": e, "settle_z": s}
    for (c, lab), (st, e, s) in HAND.items()
]


def test_pairs_come_from_the_study_file():
    assert controller_pairs(CONFIG) == [
        ("rate", "ENV 1 ms", "ENV 10 ms"),
        ("preview", "MPC (preview)", "MPC (no preview)"),
    ]
    assert case_pairs(CONFIG) == [
        ("hold", "A", "B", frozenset({"tension MPC"})),
        ("limit kind", "A", "C", frozenset()),
    ]


def test_changes_by_hand():
    frs = {fr.factor: fr for fr in factor_rows(CONFIG, ROWS, CLAIMS)}
    assert list(frs) == ["rate", "preview", "hold", "limit kind"]
    # rate: A and B diverged at 10 ms (no value), C: +1 mm, +0.5 s
    assert frs["rate"].changes["max_err_z"][2] == pytest.approx(0.001)
    assert sum(math.isnan(d) for d in frs["rate"].changes["max_err_z"]) == 2
    # preview: +3 mm (A), +4 mm (B), +2 mm (C) -> median +3 mm
    assert frs["preview"].changes["max_err_z"] == pytest.approx([0.003, 0.004, 0.002])
    # ... settle: +0.5 s, never (B), +0.2 s
    assert frs["preview"].changes["settle_z"][1] == math.inf
    # hold: the tension MPC is not paired; ENV 1 ms unchanged (within the margin)
    hold = frs["hold"]
    assert sorted(p.a[1] for p in hold.pairs) == ["ENV 1 ms", "ENV 10 ms", "MPC (no preview)",
                                                  "MPC (preview)"]  # fmt: skip
    i = [p.a[1] for p in hold.pairs].index("MPC (preview)")
    assert hold.changes["max_err_z"][i] == pytest.approx(-0.001)
    assert hold.within["max_err_z"][[p.a[1] for p in hold.pairs].index("ENV 1 ms")]
    # limit kind: tension MPC 13 -> 2.1 mm
    lk = frs["limit kind"]
    j = [p.a[1] for p in lk.pairs].index("tension MPC")
    assert lk.changes["max_err_z"][j] == pytest.approx(0.0021 - 0.0130)


def test_table_text_and_shape():
    h, body, notes = factor_table(CONFIG, ROWS, CLAIMS)
    assert all(len(r) == len(h) for r in body)
    preview = next(r for r in body if r[0] == "preview")
    assert preview[1] == "MPC (preview) → MPC (no preview)"
    assert preview[4] == "+3 mm (+2 mm to +4 mm); 0 of 3 within the margin"
    assert "1 never back" in preview[5]
    rate = next(r for r in body if r[0] == "rate")
    assert "2 pairs failed (ENV 10 ms in A, B)" in rate[4]
    assert any("Tuning" in n and "left out" in n for n in notes)


def test_no_factor_no_rows():
    cfg = {"controllers": [{"name": "pid", "label": "PID"}], "sweep": {}}
    h, body, notes = factor_table(cfg, [], CLAIMS)
    assert body == [] and any("Not varied" in n for n in notes)
