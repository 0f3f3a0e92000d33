"""Every YAML under configs/ loads: studies are validated and every run built, scenarios built.

Nothing is simulated: a broken config (a renamed parameter, a bad sweep key, a reference out of
the frame) fails here, in CI, instead of at the start of a long study.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from study.schemas.scenario import load_scenario
from study.schemas.study import load_study

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
FILES = sorted(CONFIGS.rglob("*.yaml"))


def _is_study(path: Path) -> bool:
    """A study has a ``scenario`` section or ``extends`` another file; a scenario has neither."""
    doc = yaml.safe_load(path.read_text())
    return isinstance(doc, dict) and ("scenario" in doc or "extends" in doc)


def test_there_are_configs():
    names = {p.relative_to(CONFIGS).as_posix() for p in FILES}
    assert "section4b.yaml" in names
    assert {"appendix/a1_shape.yaml", "appendix/a2_lambdas.yaml", "appendix/a3_gains.yaml"} <= names


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.relative_to(CONFIGS).as_posix())
def test_config_loads_and_builds(path: Path):
    if _is_study(path):
        study = load_study(path)  # validates and builds every run
        assert study.runs, f"{path}: no runs"
        assert len({r.id for r in study.runs}) == len(study.runs)
    else:
        scenario, lines = load_scenario(path)
        rig, limits, controller, reference = scenario.build(str(path), lines)
        assert reference.n_dof == rig.n_dof


FAMILIES = ("MPC (preview)", "MPC (no preview)", "tension MPC")


def test_section4b_covers_the_comparison():
    """The main study keeps its rigs, boxes, torque cases and one row per controller family.

    75 runs: 11 cases (7, and the 4 headroom cases page 1's figure draws against headroom:
    two_head_*, issue 24 item 7) x 7 rows (ENV 1 ms, ENV 10 ms, MPC (preview), MPC (no
    preview), tension MPC, PID, LQR), less the tension MPC's two wrench-hold duplicates (one
    id, run once); and 24 for the tuning factor (issue 24 item 2): each MPC family x10 and
    /10 in one case per rig and limit kind.
    """
    study = load_study(CONFIGS / "section4b.yaml")
    assert len(study.runs) == 99
    detuned = {f"{fam} {k}" for fam in FAMILIES for k in ("x10", "/10")}
    tuned = [r for r in study.runs if r.label in detuned]
    assert len(tuned) == 24
    assert {r.case for r in tuned} == {"two_printed", "four_feasible", "two_torque", "four_torque"}
    by = {(r.label, r.case): r.scenario for r in study.runs}
    weights = ("q_pos", "q_vel")
    for r in tuned:
        family, _, level = r.label.rpartition(" ")
        frozen, detuned_here = by[(family, r.case)], r.scenario
        f, d = frozen["controller"]["params"], detuned_here["controller"]["params"]
        for w in weights:
            assert d[w] == pytest.approx((10.0 if level == "x10" else 0.1) * f[w])
        # everything else equal: the other parameters, the controller, the scenario
        assert {k: v for k, v in d.items() if k not in weights} == {
            k: v for k, v in f.items() if k not in weights
        }
        assert detuned_here["controller"]["name"] == frozen["controller"]["name"]
        assert {**detuned_here, "controller": None} == {**frozen, "controller": None}
    runs = [r for r in study.runs if r.label not in detuned]
    assert len(runs) == 75
    cases = {r.case for r in runs}
    assert cases == {
        "two_printed",
        "two_printed_wh",
        "four_printed",
        "four_feasible",
        "four_feasible_wh",
        "two_torque",
        "four_torque",
        "two_head_0.1",
        "two_head_0.45",
        "two_head_1",
        "two_head_4",
    }
    labels = {r.label for r in runs}
    assert labels == {
        "ENV 1 ms",
        "ENV 10 ms",
        "MPC (preview)",
        "MPC (no preview)",
        "tension MPC",
        "PID",
        "LQR",
    }
    # Each MPC family runs once per case (at its frozen weight): no weight sweep here.
    per = {}
    for r in runs:
        per[(r.label, r.case)] = per.get((r.label, r.case), 0) + 1
    assert set(per.values()) == {1}
    env = [r for r in runs if r.label == "ENV 1 ms"]
    uppers = {
        r.case: r.scenario["limits"]["box"]["upper"][1]
        for r in env
        if r.scenario["limits"]["box"] is not None
    }
    assert uppers == {
        "two_printed": 29.42,
        "two_printed_wh": 29.42,
        "four_printed": 29.34,
        "four_feasible": 29.60,
        "four_feasible_wh": 29.60,
        "two_head_0.1": 29.5,
        "two_head_0.45": 29.85,
        "two_head_1": 30.4,
        "two_head_4": 33.4,
    }
    for r in runs:
        box = r.scenario["limits"]["box"]
        if box is not None:
            assert box["upper"][0] is None  # x is never limited by the box
    # The torque cases: the paper's indices, no box, the bench effects, the same drum as the
    # winch's.
    torque = {r.case: r.scenario for r in env if r.case.endswith("_torque")}
    assert torque["two_torque"]["limits"]["tension"]["torque_index"] == [36.0, 36.0]
    assert torque["four_torque"]["limits"]["tension"]["torque_index"][:2] == [36.0, 48.0]
    for sc in torque.values():
        assert sc["limits"]["box"] is None
        ten, eff = sc["limits"]["tension"], sc["effects"]
        assert ten["rated_torque"] == 1.01
        assert eff["drive"]["winch"]["drum_radius"] == ten["drum_radius"]
        assert eff["sensor"]["position_std"] > 0
    # The frozen weights (configs/section4b/tuning.yaml): one per family, rig and limit kind,
    # the same under both holds; q_vel = q_pos / 100.
    weights = {
        (r.label, r.case): r.scenario["controller"]["params"]["q_pos"]
        for r in runs
        if "MPC" in r.label
    }
    for (label, case), q in weights.items():
        twin = weights.get((label, case.removesuffix("_wh")))
        assert twin == q
    assert weights[("MPC (preview)", "two_printed")] == 1e2
    assert weights[("MPC (no preview)", "two_printed")] == 1e4
    assert weights[("MPC (no preview)", "four_torque")] == 1e6
    for r in runs:
        if "MPC" in r.label:
            prm = r.scenario["controller"]["params"]
            assert prm["q_vel"] == pytest.approx(prm["q_pos"] / 100)
    # The hold is explicit: the *_wh cases (and the headroom cases, as headroom.yaml) hold the
    # generalised force, the others the tensions.
    for r in runs:
        # (the tension MPC keeps the tension hold: it commands tensions)
        wh = r.case.endswith("_wh") or (r.case.startswith("two_head_") and "tension" not in r.label)
        assert r.scenario["hold"] == ("wrench" if wh else "tension")
    # The linear MPCs use the exact default QP solve (condensed, active set); preview as named.
    for r in runs:
        if r.scenario["controller"]["name"] == "mpc_linear":
            prm = r.scenario["controller"]["params"]
            assert (prm["formulation"], prm["solver"]) == ("condensed", "active_set")
            assert prm["preview"] is (r.label == "MPC (preview)")
    # The envelope controller keeps the paper's planar parameters, at 1 ms and at 10 ms.
    for r in runs:
        if r.label.startswith("ENV"):
            prm = r.scenario["controller"]["params"]
            assert prm["d1"] == 500.0 and prm["lam1_plus"] == 20.0 and prm["bB"] == [0.04, 0.06]
            assert prm.get("period") == (0.01 if r.label == "ENV 10 ms" else None)


def test_hold_cases_pair_with_the_default_hold():
    """Each wrench-hold run has a tension-hold twin that differs only in ``hold``.

    The tension MPC commands tensions, to which the hold does not apply: its wrench-hold runs
    are the tension-hold ones (one id, run once), so it has no run in the *_wh cases.
    """
    study = load_study(CONFIGS / "section4b.yaml")
    by_scenario = {
        json.dumps({**r.scenario, "hold": None}, sort_keys=True): r
        for r in study.runs
        if r.scenario["hold"] == "tension"
    }
    wh = [r for r in study.runs if r.case.endswith("_wh")]
    assert wh and all(r.label != "tension MPC" for r in wh)
    for r in wh:
        twin = by_scenario[json.dumps({**r.scenario, "hold": None}, sort_keys=True)]
        assert twin.case == r.case.removesuffix("_wh")
    assert {r.case for r in study.runs if r.label == "tension MPC"} == {
        "two_printed",
        "four_printed",
        "four_feasible",
        "two_torque",
        "four_torque",
        # the headroom cases have no tension-hold twin (their boxes are their own), so the
        # tension MPC's (tension-hold) runs there are new runs
        "two_head_0.1",
        "two_head_0.45",
        "two_head_1",
        "two_head_4",
    }


def test_rate_study_matches_the_main_study():
    """configs/section4b/rate_2ms.yaml repeats the main study's scenario and box cases."""
    main = yaml.safe_load((CONFIGS / "section4b.yaml").read_text())
    rate = yaml.safe_load((CONFIGS / "section4b" / "rate_2ms.yaml").read_text())
    assert rate["scenario"] == main["scenario"]
    labels = {c["label"] for c in rate["controllers"]}

    def own(cases):  # drop keys scoped to a controller the rate study does not have
        return [
            {
                **c,
                "set": {
                    k: v
                    for k, v in c["set"].items()
                    if k.partition(":")[0] in labels or ":" not in k
                },
            }
            for c in cases
        ]

    rate_cases = {c["label"] for c in rate["sweep"]["cases"]}
    torque = {"two_torque", "four_torque"}  # the bench cases: the rate study has none
    # nor the headroom cases (page 1's headroom axis, configs/section4b/headroom.yaml's levels)
    head = {c["label"] for c in main["sweep"]["cases"] if c["label"].startswith("two_head_")}
    assert rate_cases == {c["label"] for c in main["sweep"]["cases"]} - torque - head
    main_cases = [c for c in main["sweep"]["cases"] if c["label"] in rate_cases]
    assert rate["sweep"]["cases"] == own(main_cases)
    # The shared row (ENV 1 ms) resolves to the same runs but for the study's name.
    runs = {(r.label, r.case): r.scenario for r in load_study(CONFIGS / "section4b.yaml").runs}
    for r in load_study(CONFIGS / "section4b" / "rate_2ms.yaml").runs:
        if r.label == "ENV 1 ms":
            assert {**r.scenario, "name": ""} == {**runs[(r.label, r.case)], "name": ""}
