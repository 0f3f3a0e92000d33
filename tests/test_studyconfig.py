"""Study files: schema errors naming their key, extends/--set, sweep expansion and run ids."""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path
from typing import Annotated

import numpy as np
import pytest
import yaml
from pydantic import Field

from controllers.base import Command, Controller, ControllerParams
from study.schemas.study import apply_overrides, load_study, parse_key_path, run_id
from study.schemas.yamlio import ConfigError

ROOT = Path(__file__).resolve().parent.parent


class EpsGamParams(ControllerParams):
    eps: Annotated[float, Field(gt=0)] = 0.1
    gam: Annotated[float, Field(gt=0, le=1)] = 0.5


class EpsGam(Controller):
    """A controller with the envelope controller's kind of constrained parameters."""

    name = "epsgam"
    Params = EpsGamParams

    def reset(self, ctx):
        self._w = ctx.rig.mass * -ctx.rig.g_vec

    def step(self, obs):
        return Command(self._w)


EPSGAM = f"{__name__}:EpsGam"


def base() -> dict:
    return {
        "name": "t",
        "scenario": {
            "rig": "one_cable",
            "reference": {"kind": "constant", "position": 1.0},
            "duration": 0.2,
        },
        "controllers": [
            {"name": "pd", "label": "A"},
            {"name": "pd", "label": "B", "params": {"kp": 900.0}},
        ],
    }


def write(tmp_path: Path, doc: dict | str, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else yaml.safe_dump(doc, sort_keys=False))
    return path


# ---------------------------------------------------------------------------- bad files
def _set(path, value):
    def edit(d):
        node = d
        for p in path[:-1]:
            node = node[p]
        node[path[-1]] = value

    return edit


CATALOGUE = [
    # (edit of the base document, key the message must name, words it must contain)
    (_set(("sweeep",), {}), "sweeep", "unknown key"),
    (_set(("scenario", "rig"), {"preset": "two_cable", "mas": 3}), "scenario.rig.mas", "unknown"),
    (
        _set(("scenario", "rig"), {"preset": "one_cable", "mass": -1.0}),
        "scenario.rig.mass",
        "greater than 0",
    ),
    (
        _set(("scenario", "limits"), {"box": {"lower": [6.0], "upper": [5.0]}}),
        "scenario.limits.box",
        "exceeds upper",
    ),
    (_set(("scenario", "duration"), "long"), "scenario.duration", "valid number"),
    (_set(("scenario", "duration"), 0.0), "scenario.duration", "greater than 0"),
    (_set(("scenario", "period"), 0.0025), "scenario", "whole multiple"),  # of dt = 1 ms
    (_set(("controllers", 1, "name"), "nope"), "controllers[1].name", "unknown controller"),
    (_set(("controllers", 1, "params"), {"kq": 1}), "controllers[1].params.kq", "unknown key"),
    (_set(("controllers", 0, "name"), EPSGAM), None, None),  # valid: the defaults are fine
    (
        lambda d: d["controllers"].append({"name": EPSGAM, "label": "E", "params": {"eps": 0}}),
        "controllers[2].params.eps",
        "greater than 0",
    ),
    (
        lambda d: d["controllers"].append({"name": EPSGAM, "label": "E", "params": {"gam": 1.5}}),
        "controllers[2].params.gam",
        "less than or equal to 1",
    ),
    (_set(("controllers", 1, "label"), "A"), "controllers[1].label", "used twice"),
    (lambda d: d.pop("controllers"), "controllers", "missing"),
    (_set(("metrics",), {"band": 0}), "metrics.band", "greater than 0"),
    (_set(("name",), "a b/c"), "name", "pattern"),
    (
        _set(("sweep",), {"grid": {"controller.params.kpp": [1, 2]}}),
        "sweep.grid.controller.params.kpp",
        "unknown key",
    ),
    (
        _set(("sweep",), {"grid": {"rig.mass": [1.0, -2.0]}}),
        "sweep.grid.rig.mass",
        "greater than 0",
    ),
    (_set(("sweep",), {"grid": {"nosuch.key": [1]}}), "sweep.grid.nosuch.key", "unknown key"),
    (
        _set(("sweep",), {"grid": {"X:controller.params.kp": [1]}}),
        "sweep.grid.X:controller.params.kp",
        "label 'X'",
    ),
    (_set(("sweep",), {"grid": {"rig.mass": []}}), "sweep.grid.rig.mass", "at least 1"),
    (
        _set(("sweep",), {"zip": {"rig.mass": [1.0, 2.0], "duration": [1.0]}}),
        "sweep.zip.duration",
        "equal lengths",
    ),
    (
        _set(("sweep",), {"cases": [{"label": "c", "set": {"rig.mass": -1}}]}),
        "sweep.cases[0].set.rig.mass",
        "greater than 0",
    ),
    (_set(("sweep",), {"cases": [{"label": "c"}, {"label": "c"}]}), "sweep.cases", "unique"),
    (_set(("sweep",), {"seeds": [0, -1]}), "sweep.seeds[1]", "greater than or equal to 0"),
    (
        _set(("sweep",), {"grid": {"limits.box.upper[0]": [5.0]}}),
        "sweep.grid.limits.box.upper[0]",
        "not set",
    ),
    (
        _set(("sweep",), {"grid": {"reference.position": [1.0, 3.0]}}),
        "sweep.grid.reference.position",
        "outside the frame",
    ),
]


@pytest.mark.parametrize("edit, key, words", CATALOGUE)
def test_bad_study_names_its_key(tmp_path, edit, key, words):
    doc = base()
    edit(doc)
    path = write(tmp_path, doc)
    if key is None:
        load_study(path)
        return
    with pytest.raises(ConfigError) as info:
        load_study(path)
    err = info.value
    assert err.file == str(path)
    assert err.key == key, str(err)
    assert words in err.message, str(err)
    assert err.line is not None, "the YAML loader knows every key's line"


def test_error_line_is_the_keys_line(tmp_path):
    text = (
        "name: t\n"
        "scenario:\n"
        "  rig: one_cable\n"
        "  reference: {kind: constant, position: 1.0}\n"
        "  duration: -1\n"
        "controllers: [{name: pd}]\n"
    )
    with pytest.raises(ConfigError) as info:
        load_study(write(tmp_path, text))
    assert info.value.key == "scenario.duration" and info.value.line == 5
    assert str(info.value).startswith(f"{tmp_path / 'study.yaml'}:5: scenario.duration: ")


def test_yaml_tags_are_never_constructed(tmp_path):
    text = "name: !!python/object/apply:os.getcwd []\nscenario: {}\n"
    with pytest.raises(ConfigError) as info:
        load_study(write(tmp_path, text))
    assert "YAML" in info.value.message


def test_error_in_an_extended_file_names_that_file(tmp_path):
    b = base()
    b["scenario"]["rig"] = {"preset": "one_cable", "mass": -1.0}
    base_path = write(tmp_path, b, "base.yaml")
    top = write(tmp_path, {"extends": "base.yaml", "name": "top"}, "top.yaml")
    with pytest.raises(ConfigError) as info:
        load_study(top)
    assert info.value.file == str(base_path.resolve())
    assert info.value.key == "scenario.rig.mass" and info.value.line is not None


def test_two_problems_are_both_named_with_file_key_line_and_expected(tmp_path):
    # One problem in the extended file, one in the extending file: each is named where it is.
    b = base()
    b["scenario"]["rig"] = {"preset": "one_cable", "mass": -1.0}
    base_path = write(tmp_path, b, "base.yaml")
    text = "extends: base.yaml\nname: top\nscenario:\n  duration: fast\n"
    top = write(tmp_path, text, "top.yaml")
    with pytest.raises(ConfigError) as info:
        load_study(top)
    err = info.value
    problems = [err, *err.also]
    assert err.more == 0 and len(problems) == 2, str(err)
    by_key = {p.key: p for p in problems}
    assert set(by_key) == {"scenario.duration", "scenario.rig.mass"}, str(err)
    dur, mass = by_key["scenario.duration"], by_key["scenario.rig.mass"]
    assert dur.file == str(top) and dur.line == 4 and "valid number" in dur.message
    assert mass.file == str(base_path.resolve()) and mass.line is not None
    assert "greater than 0" in mass.message
    lines = str(err).splitlines()  # a heading naming the study file, then one line each
    assert lines[0] == f"{top}: 2 problems", str(err)
    # the file the user named first, then the one it extends
    assert lines[1] == f"  {top}:4: scenario.duration: {dur.message}", str(err)
    assert lines[2] == f"  {base_path.resolve()}:{mass.line}: scenario.rig.mass: {mass.message}"
    assert "more" not in str(err)


def test_many_problems_list_ten_then_count_the_rest(tmp_path):
    doc = base()
    doc["scenario"].update({f"typo{i}": 1 for i in range(12)})  # twelve unknown keys
    with pytest.raises(ConfigError) as info:
        load_study(write(tmp_path, doc))
    err = info.value
    assert len(err.also) == 9 and err.more == 2 and err.count == 12, str(err)
    lines = str(err).splitlines()
    assert lines[0] == f"{tmp_path / 'study.yaml'}: 12 problems" and len(lines) == 12
    assert lines[-1].startswith("  ... and 2 more")
    assert [p.key for p in (err, *err.also)] == [f"scenario.typo{i}" for i in range(10)]


def test_extends_errors(tmp_path):
    write(tmp_path, {"extends": "b.yaml", "name": "a"}, "a.yaml")
    write(tmp_path, {"extends": "a.yaml", "name": "b"}, "b.yaml")
    with pytest.raises(ConfigError, match="circular extends"):
        load_study(tmp_path / "a.yaml")
    with pytest.raises(ConfigError) as info:
        load_study(write(tmp_path, {"extends": "missing.yaml"}, "c.yaml"))
    assert info.value.key == "extends" and "no such file" in info.value.message


# ---------------------------------------------------------------------------- composition
def test_extends_deep_merges_and_the_extending_file_wins(tmp_path):
    sub = tmp_path / "sub"
    sub.mkdir()
    b = base()
    b["scenario"]["limits"] = {"box": {"upper": [5.2]}}
    write(sub, b, "base.yaml")
    top = {
        "extends": "sub/base.yaml",
        "name": "top",
        "scenario": {"duration": 0.3, "limits": {"box": {"lower": [4.0]}}},
    }
    res = load_study(write(tmp_path, top, "top.yaml"))
    assert res.name == "top"
    s = res.runs[0].scenario
    assert s["duration"] == 0.3 and s["rig"]["preset"] == "one_cable"
    assert s["limits"]["box"]["upper"] == [5.2] and s["limits"]["box"]["lower"] == [4.0]
    assert "extends" not in res.document


def test_overrides_edit_the_study_document(tmp_path):
    path = write(tmp_path, base())
    res = load_study(
        path,
        [
            "scenario.duration=0.4",
            "controllers[1].params.kp=100",
            "sweep.grid.controller.params.kd=[10, 20]",
            "sweep.seeds=[3]",
        ],
    )
    assert len(res.runs) == 4  # 2 controllers x 2 kd x 1 seed
    assert {r.scenario["duration"] for r in res.runs} == {0.4}
    assert {r.scenario["seed"] for r in res.runs} == {3}
    b = [r for r in res.runs if r.label == "B"]
    assert {r.scenario["controller"]["params"]["kp"] for r in b} == {100.0}
    assert sorted(r.params["controller.params.kd"] for r in b) == [10, 20]


def test_override_errors_name_the_override():
    with pytest.raises(ConfigError) as info:
        load_study(base(), ["scenario.durration=3"])
    assert info.value.file == "--set" and info.value.key == "scenario.durration"
    with pytest.raises(ConfigError, match="key.path=value"):
        apply_overrides(base(), ["scenario.duration"])
    with pytest.raises(ConfigError, match="out of range"):
        apply_overrides(base(), ["controllers[5].params.kp=1"])


def test_override_values_are_yaml_never_code():
    doc = apply_overrides(base(), ["description=__import__('os').getcwd()", "scenario.x0=[1, 0]"])
    assert doc["description"] == "__import__('os').getcwd()"
    assert doc["scenario"]["x0"] == [1, 0]


def test_parse_key_path():
    assert parse_key_path("limits.box.upper[1]") == ("limits", "box", "upper", 1)
    assert parse_key_path("limits.box.upper.1") == ("limits", "box", "upper", 1)
    for bad in ("", "a..b", ".a", "a[x]"):
        with pytest.raises(ValueError):
            parse_key_path(bad)


# ---------------------------------------------------------------------------- sweeps and ids
def test_grid_zip_cases_seeds_counts():
    doc = base()
    doc["sweep"] = {
        "grid": {"controller.params.kd": [10.0, 20.0, 30.0], "rig.mass": [0.5, 0.6]},
        "zip": {"duration": [0.2, 0.3], "reference.position": [1.0, 1.2]},
        "cases": [{"label": "c1"}, {"label": "c2", "set": {"hold": "wrench"}}],
        "seeds": [0, 1],
    }
    res = load_study(doc)
    assert len(res.runs) == 2 * 2 * 3 * 2 * 2 * 2  # controllers, cases, grid, zip, seeds
    assert len({r.id for r in res.runs}) == len(res.runs)
    assert res.sweep_keys == [
        "controller.params.kd",
        "rig.mass",
        "duration",
        "reference.position",
        "hold",
        "seed",
    ]
    # zip is lock-step: duration and position always pair up the same way
    pairs = {(r.scenario["duration"], r.scenario["reference"]["position"]) for r in res.runs}
    assert pairs == {(0.2, 1.0), (0.3, 1.2)}
    assert {r.case for r in res.runs} == {"c1", "c2"}
    assert {r.scenario["hold"] for r in res.runs if r.case == "c2"} == {"wrench"}


def test_label_targeted_key_and_identical_runs_share_an_id():
    doc = base()
    doc["sweep"] = {"grid": {"B:controller.params.kp": [100.0, 900.0]}}
    res = load_study(doc)
    a = [r for r in res.runs if r.label == "A"]
    b = [r for r in res.runs if r.label == "B"]
    assert len(a) == 1 and a[0].params == {}  # A ignores the key: its two points are one run
    assert sorted(r.scenario["controller"]["params"]["kp"] for r in b) == [100.0, 900.0]


def test_run_id_is_a_hash_of_the_resolved_scenario():
    res = load_study(base())
    for r in res.runs:
        text = json.dumps(r.scenario, sort_keys=True, separators=(",", ":"))
        assert r.id == hashlib.sha256(text.encode()).hexdigest()[:12]
        assert len(r.id) == 12 and all(c in "0123456789abcdef" for c in r.id)
    assert run_id({"b": 1, "a": 2.0}) == run_id({"a": 2.0, "b": 1})


def test_run_ids_are_stable_and_depend_on_values_only(tmp_path):
    ids = [r.id for r in load_study(base()).runs]
    assert ids == [r.id for r in load_study(write(tmp_path, base())).runs]
    # A default written out is the same run as a default left out (controller defaults filled).
    doc = base()
    doc["controllers"][0]["params"] = {"kp": 400.0, "kd": 40}
    assert [r.id for r in load_study(doc).runs] == ids
    # Key order does not matter; a changed value does.
    doc = base()
    doc["scenario"] = dict(reversed(list(doc["scenario"].items())))
    assert [r.id for r in load_study(doc).runs] == ids
    doc["scenario"]["duration"] = 0.25
    assert not set(r.id for r in load_study(doc).runs) & set(ids)


def test_scenario_controller_form():
    doc = base()
    del doc["controllers"]
    doc["scenario"]["controller"] = {"name": "pd", "params": {"kp": 50.0}}
    res = load_study(doc)
    assert len(res.runs) == 1 and res.runs[0].label == "pd"
    both = copy.deepcopy(doc)
    both["controllers"] = [{"name": "pd"}]
    with pytest.raises(ConfigError) as info:
        load_study(both)
    assert info.value.key == "scenario.controller"


def test_example_study_loads():
    res = load_study(ROOT / "configs" / "examples" / "sweep_demo.yaml")
    assert len(res.runs) == 8
    assert {r.label for r in res.runs} == {"PD-soft", "PD-stiff"}
    uppers = {tuple(r.scenario["limits"]["box"]["upper"]) for r in res.runs}
    assert uppers == {(None, 29.42), (None, 31.0)}
    assert np.isclose(res.study.metrics.band, 0.01)
