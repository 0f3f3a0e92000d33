"""How config errors read: a block of problems in reading order, and "did you mean" guesses.

The catalogue of single mistakes is ``tests/bad_inputs/`` (``test_reliability``); these are the
files with several mistakes and the guesses from the known names.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from controllers.registry import ControllerLookupError, resolve
from study.cli import main
from study.schemas.scenario import Scenario, known_keys, load_scenario, validate_scenario
from study.schemas.study import load_study
from study.schemas.yamlio import ConfigError, did_you_mean

STUDY = """\
name: demo
scenario:
  rig: two_cable
  reference: {kind: constant, position: [0.0, 0.78]}
  duration: 0.05
controllers:
  - {name: pd, label: A}
  - {name: mpc_linear, label: B, params: {period: 0.01, horizon: 5}}
"""


def write(tmp_path: Path, text: str, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def load_error(path: Path) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        load_study(path)
    return info.value


def line_numbers(text: str) -> list[int]:
    return [int(m) for m in re.findall(r"^  \S+?:(\d+): ", text, re.MULTILINE)]


# ---------------------------------------------------------------------------- the block
def test_several_problems_are_a_block_in_line_order(tmp_path):
    # pydantic reports unknown keys first (line 9 here), then the bad value (line 5): the
    # block reads in the file's order whatever the order they were found in.
    text = STUDY.replace("duration: 0.05", "duration: -1") + "metrics: {band: 0.01, bnad: 1}\n"
    text = text.replace("  rig: two_cable\n", "  rig: {preset: two_cable, mas: 3}\n")
    path = write(tmp_path, text)
    err = load_error(path)
    lines = str(err).splitlines()
    assert lines[0] == f"{path}: 3 problems", str(err)
    assert line_numbers(str(err)) == [3, 5, 9], str(err)
    assert lines[1] == f"  {path}:3: scenario.rig.mas: unknown key; did you mean 'mass'?"
    assert lines[2].startswith(f"  {path}:5: scenario.duration: Input should be greater than 0")
    assert lines[3] == f"  {path}:9: metrics.bnad: unknown key; did you mean 'band'?"
    # the error's own attributes are the first problem as printed
    assert (err.file, err.key, err.line) == (str(path), "scenario.rig.mas", 3)


def test_the_cli_prints_the_block_as_it_is(tmp_path, capsys):
    text = STUDY.replace("duration: 0.05", "durration: 0.05").replace("name: pd", "name: pdd")
    path = write(tmp_path, text)
    assert main(["run", str(path), "--no-report", "--quiet", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.splitlines() == [
        f"error: {path}: 2 problems",
        f"  {path}:5: scenario.durration: unknown key; did you mean 'duration'? "
        "(a required key, not given)",
        f"  {path}:7: controllers[0].name: unknown controller 'pdd'; did you mean 'pd' or "
        "'pid'? (or give 'module:Class')",
    ]


def test_one_message_names_the_top_level_scenario_and_every_controllers_problems(tmp_path):
    # Each stage used to stop the load: the study's keys, then the scenario, then one
    # controller after the other. One run of each controller is still built.
    text = (
        STUDY.replace("horizon: 5", "horizn: 5")
        .replace("duration: 0.05", "duration: 0.05\n  hold: wrenh")
        .replace("name: demo", "name: demo\nmetrics: {bnad: 1}")
    )
    text += "  - {name: envelop, label: C}\n"
    err = load_error(write(tmp_path, text))
    keys = [p.key for p in (err, *err.also)]
    assert keys == [
        "metrics.bnad",
        "scenario.hold",
        "controllers[1].params.horizn",
        "controllers[2].name",
    ], str(err)
    assert "did you mean 'wrench'?" in err.also[0].message
    assert "did you mean 'horizon'?" in err.also[1].message
    assert "did you mean 'envelope'?" in err.also[2].message


def test_a_misspelt_required_key_is_one_problem(tmp_path):
    err = load_error(write(tmp_path, STUDY.replace("duration: 0.05", "durration: 0.05")))
    assert err.count == 1 and not err.also, str(err)
    assert err.key == "scenario.durration"
    assert err.message == "unknown key; did you mean 'duration'? (a required key, not given)"


def test_one_line_given_to_several_keys_is_one_line(tmp_path):
    text = STUDY.replace(
        "  - {name: mpc_linear, label: B, params: {period: 0.01, horizon: 5}}\n",
        "  - {name: mpc_linear, label: B, params: &m {period: 0.01, horizn: 5}}\n"
        "  - {name: mpc_linear, label: C, params: {<<: *m, r: 0.1}}\n"
        "  - {name: mpc_linear, label: D, params: *m}\n",
    )
    path = write(tmp_path, text)
    err = load_error(path)
    assert [p.key for p in (err, *err.also)] == [
        f"controllers[{i}].params.horizn" for i in (1, 2, 3)
    ]
    assert str(err).splitlines() == [
        f"{path}: 1 problems",
        f"  {path}:8: controllers[1].params.horizn: unknown key; did you mean 'horizon'? "
        "(also controllers[2], controllers[3], from this line)",
    ]


def test_an_extended_files_problems_come_after_the_named_files(tmp_path):
    write(
        tmp_path,
        STUDY.replace("  rig: two_cable\n", "  rig: {preset: two_cable, mas: 3}\n"),
        "b.yaml",
    )
    top = write(tmp_path, "extends: b.yaml\nname: top\nmetrics: {bnad: 1}\n", "top.yaml")
    err = load_error(top)
    lines = str(err).splitlines()
    assert lines[0] == f"{top}: 2 problems"
    assert lines[1].startswith(f"  {top}:3: metrics.bnad: ")
    assert lines[2].startswith(f"  {(tmp_path / 'b.yaml').resolve()}:3: scenario.rig.mas: ")


# ---------------------------------------------------------------------------- guesses
@pytest.mark.parametrize(
    "edit, key, guess",
    [
        (("rig: two_cable", "rig: two_cabel"), "scenario.rig.preset", "'two_cable'"),
        (("{kind: constant,", "{kind: constnt,"), "scenario.reference.kind", "'constant'"),
        (("name: pd,", "name: PD,"), "controllers[0].name", "'pd'"),
        (
            ("horizon: 5", "horizon: 5, formulaton: sparse"),
            "controllers[1].params.formulaton",
            "'formulation'",
        ),
        (
            ("horizon: 5", "horizon: 5, formulation: sprse"),
            "controllers[1].params.formulation",
            "'sparse'",
        ),
        (("label: B", "label: B, lable: x"), "controllers[1].lable", "'label'"),
    ],
)
def test_a_misspelt_name_gets_the_closest_known_one(tmp_path, edit, key, guess):
    err = load_error(write(tmp_path, STUDY.replace(*edit)))
    assert err.key == key and err.count == 1, str(err)
    assert f"did you mean {guess}?" in err.message, str(err)


def test_a_sweep_label_and_a_trend_case_get_a_guess(tmp_path):
    sweep = STUDY + "sweep:\n  grid: {'b:controller.params.horizon': [5, 6]}\n"
    err = load_error(write(tmp_path, sweep))
    assert "did you mean 'B'?" in err.message and err.key.startswith("sweep.grid"), str(err)
    trend = STUDY + (
        "sweep:\n  cases: [{label: slow, set: {duration: 0.05}}, {label: fast, set: {}}]\n"
        "claims:\n  - {name: t, metric: max_err_z, subject: A, trend: increasing,"
        " over: [slow, fsat]}\n"
    )
    err = load_error(write(tmp_path, trend))
    assert "no case 'fsat'" in err.message and "did you mean 'fast'?" in err.message, str(err)


def test_nothing_close_lists_the_keys_or_names_instead(tmp_path):
    err = load_error(
        write(tmp_path, STUDY.replace("name: pd, label: A", "name: pd, label: A, params: {zz: 1}"))
    )
    assert err.message == "unknown key; the keys here are period, kp, kd", str(err)
    err = load_error(write(tmp_path, STUDY.replace("name: pd,", "name: zzz,")))
    assert "did you mean" not in err.message and "known: " in err.message
    known = err.message.split("known: ")[1]
    assert "envelope" in known and "lqr" in known


def test_did_you_mean():
    assert did_you_mean("durration", ["duration", "description", "dt"]) == (
        "did you mean 'duration'?"  # description is far less close: not offered
    )
    assert did_you_mean("pdi", ["pd", "pid", "lqr"]) == "did you mean 'pd' or 'pid'?"
    assert did_you_mean("Kp", ["kp", "kd"]) == "did you mean 'kp'?"
    assert did_you_mean("xyz", ["kp", "kd"]) == ""
    assert did_you_mean("x", []) == ""


def test_known_keys_follow_the_schema_through_unions_and_lists():
    loc = ("reference", "stack", "parts", 1, "quintic")
    assert known_keys(Scenario, loc) == ["kind", "start", "end", "t0", "t1"]
    assert known_keys(Scenario, ("effects", "sensor"))[:2] == ["position_std", "bias"]
    assert known_keys(Scenario, ("rig",))[:2] == ["preset", "name"]
    assert known_keys(Scenario, ("controller", "params")) == []  # free-form here
    assert known_keys(None, ("rig",)) == []


def test_a_scenario_file_gets_the_guesses_too(tmp_path):
    doc = {
        "rig": "one_cable",
        "reference": {"kind": "sinusiod", "offset": 1.0, "amplitude": 0.1, "frequency": 1.0},
        "controller": {"name": "pd"},
        "duration": 1.0,
    }
    with pytest.raises(ConfigError) as info:
        validate_scenario(doc, "s.yaml")
    assert info.value.key == "reference.kind"
    assert info.value.message == "unknown kind 'sinusiod'; did you mean 'sinusoid'?"


def test_the_registry_guesses_a_controller_and_a_class():
    with pytest.raises(ControllerLookupError, match="did you mean 'envelope'"):
        resolve("envelop")
    with pytest.raises(ControllerLookupError, match="did you mean 'ComputedTorquePD'"):
        resolve("controllers.pd:ComputedTorquePd")


def test_a_scenario_files_controller_problems_come_with_its_schema_problems(tmp_path):
    text = (
        "rig: one_cable\n"
        "reference: {kind: constant, position: 1.0}\n"
        "controller: {name: pd, params: {kq: 1}}\n"
        "duration: 1.0\n"
        "hold: wrnch\n"
    )
    path = write(tmp_path, text, "scenario.yaml")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert str(info.value).splitlines() == [
        f"{path}: 2 problems",
        f"  {path}:3: controller.params.kq: unknown key; the keys here are period, kp, kd",
        f"  {path}:5: hold: Input should be 'tension' or 'wrench', got 'wrnch'; "
        "did you mean 'wrench'?",
    ]


def test_an_unknown_parameter_of_a_controller_with_many_lists_some_of_them(tmp_path):
    # the envelope controller has 17 parameters: none close to "k1", all of them listed
    text = STUDY.replace("{name: pd, label: A}", '{name: envelope, label: A, params: {k1: "x"}}')
    err = load_error(write(tmp_path, text))
    assert err.path == ("controllers", 0, "params", "k1")
    assert "unknown key; the keys here are period, preset, " in err.message
    assert "theta_margin" in err.message and "spelling" not in err.message


def test_a_list_given_for_a_number_is_shown(tmp_path):
    text = STUDY.replace("{name: pd, label: A}", "{name: pd, label: A, params: {period: [1, 2]}}")
    err = load_error(write(tmp_path, text))
    assert err.path == ("controllers", 0, "params", "period")
    assert err.message.endswith("got a list [1, 2]"), err.message
    long = list(range(40))
    params = f"{{name: pd, label: A, params: {{period: {long}}}}}"
    text = STUDY.replace("{name: pd, label: A}", params)
    err = load_error(write(tmp_path, text))
    assert err.message.endswith(", got a list"), err.message  # too long to show


def test_a_bad_value_every_run_overrides_is_warned_of(tmp_path, capsys, monkeypatch):
    from study.schemas import scenario as scenario_mod

    monkeypatch.setattr(scenario_mod, "_WARNED", set())
    text = STUDY.replace("{name: pd, label: A}", '{name: pd, label: A, params: {kd: "fast"}}')
    text += 'sweep:\n  grid:\n    "A:controller.params.kd": [30.0, 40.0]\n'
    assert len(load_study(write(tmp_path, text)).runs) == 3  # every run is valid
    err = capsys.readouterr().err
    assert "study.yaml:7: controllers[0].params.kd: Input should be a valid number" in err, err
    assert "(as written; every run sets it from the sweep)" in err
    fine = text.replace('kd: "fast"', "kd: 35.0")
    load_study(write(tmp_path, fine, "fine.yaml"))
    assert "as written" not in capsys.readouterr().err
