"""reports/factors.py: the factor table from the study file's controllers and cases, on
synthetic summary rows with hand numbers (issue 24 item 2)."""

from __future__ import annotations

import math

import pytest

from reports.factors import (
    case_pairs,
    controller_pairs,
    factor_rows,
    factor_table,
    figure_rows,
    is_weight,
    tuning_pairs,
)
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
    assert any(n.startswith("Not varied") and "tuning" in n for n in notes)


def test_no_factor_no_rows():
    cfg = {"controllers": [{"name": "pid", "label": "PID"}], "sweep": {}}
    h, body, notes = factor_table(cfg, [], CLAIMS)
    assert body == [] and any("Not varied" in n for n in notes)


# ---------------------------------------------------------------------------- tuning
# A study in section4b's shape: each MPC family at its frozen weight (set per case), and the
# family detuned x10 and /10 in the cases its "cases" names. The claims name the families.
WEIGHTS = {"A": (1e2, 1.0), "C": (1e4, 1e2)}  # frozen (q_pos, q_vel) per case


def _weights(label: str, scale: float, case: str) -> dict:
    q, v = WEIGHTS[case]
    return {
        f"{label}:controller.params.q_pos": q * scale,
        f"{label}:controller.params.q_vel": v * scale,
    }


def _detuned(cases=("A", "C")) -> dict:
    ctrls = [
        {"name": "envelope", "label": "ENV 1 ms", "params": {"preset": "two_cable"}},
        {"name": "mpc_linear", "label": "MPC (preview)", "params": MPC},
        {"name": "mpc_linear", "label": "MPC (no preview)", "params": {**MPC, "preview": False}},
        {"name": "mpc_linear", "label": "MPC (preview) x10", "params": MPC, "cases": ["A", "C"]},
        {"name": "mpc_linear", "label": "MPC (preview) /10", "params": MPC, "cases": ["A", "C"]},
        {"name": "mpc_linear", "label": "MPC (no preview) x10",
         "params": {**MPC, "preview": False}, "cases": ["A", "C"]},
    ]  # fmt: skip
    sets = {}
    for case in ("A", "C"):
        st = {"rig": "two_cable"} if case == "A" else {
            "rig": "two_cable", "limits": {"tension": {"max": 9}}}  # fmt: skip
        for fam in ("MPC (preview)", "MPC (no preview)"):
            st |= _weights(fam, 1.0, case)
        if case in cases:
            st |= _weights("MPC (preview) x10", 10.0, case)
            st |= _weights("MPC (preview) /10", 0.1, case)
            st |= _weights("MPC (no preview) x10", 10.0, case)
        sets[case] = st
    b = {k: v for k, v in sets["A"].items() if "x10" not in k and "/10" not in k}
    b |= {"hold": "wrench"}  # the hold case: no detuned runs there
    return {
        "scenario": CONFIG["scenario"],
        "controllers": ctrls,
        "sweep": {"cases": [{"label": "A", "set": sets["A"]}, {"label": "B", "set": b},
                            {"label": "C", "set": sets["C"]}]},
    }  # fmt: skip


TUNED = _detuned()
FAMILY_CLAIMS = [
    ClaimSpec(name="dev", metric="max_err_z", subject="ENV 1 ms",
              against=["MPC (preview)", "MPC (no preview)"]),
]  # fmt: skip
# (case, label) -> max_err_z, m (status ok)
TUNED_HAND = {
    ("A", "ENV 1 ms"): 0.0100, ("A", "MPC (preview)"): 0.0120,
    ("A", "MPC (no preview)"): 0.0150, ("A", "MPC (preview) x10"): 0.0180,
    ("A", "MPC (preview) /10"): 0.0110, ("A", "MPC (no preview) x10"): 0.0250,
    ("B", "ENV 1 ms"): 0.0100, ("B", "MPC (preview)"): 0.0115, ("B", "MPC (no preview)"): 0.0140,
    ("C", "ENV 1 ms"): 0.0020, ("C", "MPC (preview)"): 0.0025,
    ("C", "MPC (no preview)"): 0.0045, ("C", "MPC (preview) x10"): 0.0035,
    ("C", "MPC (preview) /10"): 0.00255, ("C", "MPC (no preview) x10"): 0.0040,
}  # fmt: skip
TUNED_ROWS = [
    {"case": c, "label": lab, "rig": "two_cable", "status": "ok", "max_err_z": e}
    for (c, lab), e in TUNED_HAND.items()
]


def test_weights_are_the_cost_weights():
    assert all(map(is_weight, ["q", "r", "q_pos", "q_vel", "r_dot", "q_pos[1]"]))
    assert not any(map(is_weight, ["horizon", "period", "preview", "qp_solver", "rate"]))


def test_tuning_pairs_the_frozen_weight_with_its_detuned_copies():
    pairs = tuning_pairs(TUNED, FAMILY_CLAIMS)
    assert pairs == [
        (case, fam, f"{fam} {k}", f"frozen → {by} (q_pos, q_vel)")
        for case in ("A", "C")
        for fam, k, by in (
            ("MPC (preview)", "x10", "×10"),
            ("MPC (preview)", "/10", "/10"),
            ("MPC (no preview)", "x10", "×10"),
        )
    ]
    # the frozen level is the one the claims compare, wherever it is listed
    swapped = {**TUNED, "controllers": TUNED["controllers"][::-1]}
    assert sorted(tuning_pairs(swapped, FAMILY_CLAIMS)) == sorted(pairs)


def test_tuning_changes_by_hand():
    frs = [fr for fr in factor_rows(TUNED, TUNED_ROWS, FAMILY_CLAIMS) if fr.factor == "tuning"]
    # a row per level, rig and limit kind: A is a box case, C a tension case
    by = {(fr.levels, fr.rig): fr for fr in frs}
    up, down = "frozen → ×10 (q_pos, q_vel)", "frozen → /10 (q_pos, q_vel)"
    assert set(by) == {
        (lv, f"two_cable ({k})") for lv in (up, down) for k in ("box", "tension caps")
    }

    def changes(levels, kind):
        fr = by[(levels, f"two_cable ({kind})")]
        return {(p.a, p.b): d for p, d in zip(fr.pairs, fr.changes["max_err_z"], strict=True)}

    assert changes(up, "box") == pytest.approx({
        (("A", "MPC (preview)"), ("A", "MPC (preview) x10")): 0.0060,
        (("A", "MPC (no preview)"), ("A", "MPC (no preview) x10")): 0.0100,
    })  # fmt: skip
    assert changes(up, "tension caps") == pytest.approx({
        (("C", "MPC (preview)"), ("C", "MPC (preview) x10")): 0.0010,
        (("C", "MPC (no preview)"), ("C", "MPC (no preview) x10")): -0.0005,
    })  # fmt: skip
    assert list(changes(down, "box").values()) == pytest.approx([-0.0010])
    assert list(changes(down, "tension caps").values()) == pytest.approx([0.00005])
    # 0.05 mm: within the 0.1 mm margin
    assert by[(down, "two_cable (tension caps)")].within["max_err_z"] == [True]
    h, body, _ = factor_table(TUNED, TUNED_ROWS, FAMILY_CLAIMS)
    row = next(r for r in body if r[0] == "tuning" and r[1] == up and r[2] == "two-cable (box)")
    assert row[3] == "2 runs (MPC (no preview), MPC (preview)) in A"
    assert row[4] == "+8 mm (+6 mm to +10 mm); 0 of 2 within the margin"


def test_a_detuned_controller_is_a_level_of_tuning_alone():
    """The detuned MPC (no preview) x10 and MPC (preview) x10 differ only in preview in the
    controllers list, and a detuned controller runs in a box and a tension case: neither
    makes a preview or a limit-kind pair; the hold pair of A and B stands although A sets
    weights for controllers that do not run in B."""
    frs = factor_rows(TUNED, TUNED_ROWS, FAMILY_CLAIMS)
    other = [p for fr in frs if fr.factor != "tuning" for p in fr.pairs]
    assert other and not any(" x10" in p.a[1] + p.b[1] or "/10" in p.a[1] + p.b[1] for p in other)
    assert [p.a[0] for fr in frs if fr.factor == "preview" for p in fr.pairs] == ["A", "B", "C"]
    assert ("hold", "A", "B", frozenset()) in case_pairs(TUNED)
    lk = [fr for fr in frs if fr.factor == "limit kind"]
    assert sorted(p.a[1] for fr in lk for p in fr.pairs) == sorted(
        ["ENV 1 ms", "MPC (preview)", "MPC (no preview)"]
    )


def _planted(edit) -> dict:
    import copy

    cfg = copy.deepcopy(TUNED)
    edit(cfg)
    return cfg


def _set(case: str):
    def edit(cfg):
        return next(c for c in cfg["sweep"]["cases"] if c["label"] == case)["set"]

    return edit


@pytest.mark.parametrize(
    "edit",
    [
        # the detuned copy also sees another horizon: more than the weights differ
        lambda cfg: cfg["controllers"][3].update(params={**MPC, "horizon": 20}),
        # ... in one case only, by a case key
        lambda cfg: _set("A")(cfg).update({"MPC (preview) x10:controller.params.horizon": 20}),
        # ... or another hold in that case
        lambda cfg: _set("A")(cfg).update({"MPC (preview) x10:hold": "wrench"}),
        # ... or another controller kind there
        lambda cfg: _set("A")(cfg).update({"MPC (preview) x10:controller.name": "mpc_tension"}),
    ],
    ids=["params", "case-params", "case-hold", "case-kind"],
)
def test_planted_more_than_the_weights_is_not_tuning(edit):
    """Planted: MPC (preview) x10 differs from MPC (preview) in more than its weights (in
    case A, or everywhere): it must not be paired as tuning there."""
    cfg = _planted(edit)
    got = {(c, b) for c, _, b, _ in tuning_pairs(cfg, FAMILY_CLAIMS)}
    assert ("A", "MPC (preview) x10") not in got
    assert ("A", "MPC (preview) /10") in got  # the honest copy still is


def test_no_frozen_level_no_tuning():
    """Both or neither controller compared by a claim: no level is the frozen weight."""
    both = [ClaimSpec(name="dev", metric="max_err_z", subject="ENV 1 ms", against=["MPC*"])]
    assert tuning_pairs(TUNED, both) == []
    assert tuning_pairs(TUNED, []) == []
    # a detuned copy is never paired with another detuned copy
    assert all(a in ("MPC (preview)", "MPC (no preview)")
               for _, a, _, _ in tuning_pairs(TUNED, FAMILY_CLAIMS))  # fmt: skip


def test_the_figures_leave_the_detuned_runs_out():
    shown = {r["label"] for r in figure_rows(TUNED, TUNED_ROWS, FAMILY_CLAIMS)}
    assert shown == {"ENV 1 ms", "MPC (preview)", "MPC (no preview)"}
    assert figure_rows(CONFIG, ROWS, CLAIMS) == ROWS  # no tuning factor: every run


def test_limit_kind_in_words():
    from reports.factors import _kind_words

    scen = {"limits": {"box": {"upper": [None, 29.42]}}}
    assert _kind_words({}, scen) == "box"
    torque = {"limits": {"tension": {"torque_index": [36, 36], "drum_radius": 0.013}}}
    assert _kind_words(torque, scen) == "motor torque"
    assert _kind_words({"limits.tension": {"max": 40.0}, "limits.box": None}, scen) == (
        "tension caps"
    )
