"""Budgets, rig geometry, the time grid and numerics: the runtime side of the four rules.

The bad-input side (exit 2, one message) is in the catalogue ``tests/bad_inputs/`` (the
``budget_*``, ``anchors_*``, ``inertia_*``, ``duration_not_whole_steps``, ``sample_time_*``,
``mass_huge`` and ``gain_huge`` cases); here: the real command line under a memory cap, the
budget's setting, the memory estimate against what a run allocates, the loop's own checks
(``simulate`` called directly), and a blow-up of the inputs at the first step.
"""

from __future__ import annotations

import resource
import subprocess
import sys
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
import pytest

from controllers.registry import resolve
from plants import Constant, Rig, one_cable, two_cable
from plants.rig import RigError, check_wrench_rank
from plants.rigid import RigidRig
from plants.rigid_presets import make_rigid_rig
from study import simulate
from study.loop.timing import SimulationError
from study.schemas import budget
from study.schemas.scenario import validate_scenario

BAD = Path(__file__).resolve().parent / "bad_inputs"


def _cap() -> None:
    # 1.5 GiB of address space: the imports fit, a 15 GiB allocation (the bug) does not
    resource.setrlimit(resource.RLIMIT_AS, (3 << 29, 3 << 29))


def _cli(args, tmp_path, env=None, timeout=120):
    import os

    return subprocess.run(
        [sys.executable, "-m", "study", *args],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=timeout,
        preexec_fn=_cap,
        env={**os.environ, **(env or {})},
    )


def _scenario_file(tmp_path: Path, case: str) -> Path:
    """The catalogue case's scenario (its study's ``scenario`` with the controller) as a
    scenario file, for ``cdr-study simulate``."""
    import yaml

    doc = yaml.safe_load((BAD / case).read_text())
    scen = dict(doc["scenario"], name="s", controller={"name": doc["controllers"][0]["name"]})
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(scen))
    return path


@pytest.mark.parametrize(
    "case, key, word",
    [
        ("budget_sample_time_tiny.yaml", "effects.disturbances[0].sample_time", "sub-steps"),
        ("budget_drive_substep.yaml", "effects.drive.substep", "sub-steps"),
        ("budget_memory.yaml", "", "GiB"),
    ],
)
def test_simulate_refuses_an_over_budget_run_fast_and_small(case, key, word, tmp_path):
    # Before the rule: sample_time 1e-9 never returned, the substep one spun for hours, and
    # the memory one asked for gigabytes with a traceback.
    path = _scenario_file(tmp_path, case)
    proc = _cli(["simulate", str(path), "--out", str(tmp_path / "r.npz")], tmp_path, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr
    assert f"{path}:" in proc.stderr and word in proc.stderr
    assert f": {key}: " in proc.stderr if key else ": " in proc.stderr
    assert not (tmp_path / "r.npz").exists()


def test_the_memory_budget_is_settable(tmp_path, monkeypatch):
    small = {
        "name": "s",
        "rig": "one_cable",
        "reference": {"kind": "constant", "position": 1.0},
        "duration": 1.0,
        "controller": {"name": "pd"},
    }
    scen = validate_scenario(small)
    scen.build()  # about 0.4 MB: within 2 GiB
    monkeypatch.setenv(budget.MEMORY_ENV, "100kB")
    with pytest.raises(Exception, match="more than the 97.7 KiB a run may"):
        scen.build()
    monkeypatch.setenv(budget.MEMORY_ENV, "lots")
    with pytest.raises(Exception, match=r"CDR_STUDY_MAX_RUN_BYTES: expected a positive .*'lots'"):
        scen.build()
    monkeypatch.setenv(budget.MEMORY_ENV, "4GiB")
    assert budget.max_run_bytes() == 4 << 30
    # ... and the budget_memory case (3.4 GiB) runs its load under a larger one
    import yaml

    doc = yaml.safe_load((BAD / "budget_memory.yaml").read_text())
    big = validate_scenario(dict(doc["scenario"], controller={"name": "pd"}))
    big.build()


def test_the_memory_estimate_is_what_a_run_allocates():
    from study.runs.tasks import run_scenario

    cases = [
        {"rig": "four_cable", "reference": {"kind": "constant", "position": [0.0, 0.7]}},
        {
            "rig": "four_cable",
            "reference": {"kind": "constant", "position": [0.0, 0.7]},
            "effects": {
                "disturbances": [{"kind": "band_limited", "std": 0.1, "cutoff": 5.0}],
                "sensor": {"position_std": 1e-4},
            },
        },
        {
            "rig": "one_cable",
            "reference": {"kind": "constant", "position": 1.0},
            "limits": {"tension": {"upper": 6.0}},
            "effects": {
                "drive": {
                    "winch": {"drum_radius": 0.02, "inertia": 1e-4, "torque_index": 12},
                    "cable": {"EA": 2000.0},
                }
            },
        },
    ]
    for case in cases:
        scen = validate_scenario(dict(case, name="m", duration=20.0, controller={"name": "pd"}))
        run_scenario(scen)  # compiled and warm
        rig, _, controller, _ = scen.build()
        est = budget.run_cost(scen, rig, controller.period or scen.dt).bytes
        tracemalloc.start()
        run_scenario(scen)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert 0.67 * peak <= est <= 1.5 * peak, (case["rig"], est, peak)


def test_every_sub_step_is_counted():
    base = {
        "name": "s",
        "rig": "one_cable",
        "limits": {"tension": {"upper": 6.0}},
        "reference": {"kind": "constant", "position": 1.0},
        "duration": 10.0,
        "controller": {"name": "pd"},
    }
    drive = {
        "winch": {"drum_radius": 0.02, "inertia": 1e-4, "torque_index": 12},
        "cable": {"EA": 2000.0},
        "substep": 1e-5,
    }
    scen = validate_scenario(dict(base, effects={"drive": drive}))
    rig = scen.rig.build()
    cost = budget.run_cost(scen, rig, scen.dt)
    assert cost.steps == 10_000 and cost.substeps == 10_000 * 100
    scen = validate_scenario(
        dict(
            base,
            effects={
                "disturbances": [
                    {"kind": "band_limited", "std": 0.1, "cutoff": 5.0, "sample_time": 0.002}
                ]
            },
        )
    )
    assert budget.run_cost(scen, rig, scen.dt).substeps == 10_000 + 5_001


# ---------------------------------------------------------------------------- the time grid
def test_simulate_refuses_a_duration_off_the_grid():
    pd = resolve("pd")
    with pytest.raises(SimulationError, match=r"nearest valid durations are 1 or 1\.001 s"):
        simulate(one_cable(), None, pd(), Constant([1.0]), 1.0005, dt=0.001)
    rec = simulate(one_cable(), None, pd(), Constant([1.0]), 0.05, dt=0.001)  # 50 steps exactly
    assert rec.t.size == 50


# ---------------------------------------------------------------------------- rig geometry
def test_rig_errors_name_the_rig_key():
    with pytest.raises(RigError) as err:
        Rig("r", [[0.0, 1.0], [1.0, 1.0], [0.0, 1.0]], 1.0, dof_names=("x", "z"))
    assert err.value.key == ("anchors", 2) and "rig.anchors[0]" in str(err.value)
    for inertia, key_word in ((np.diag([1.0, 1.0, -1.0]), "positive definite"),
                              (np.diag([1.0, 1.0, 1e-9]), "condition number")):  # fmt: skip
        with pytest.raises(RigError, match=key_word) as err:
            make_rigid_rig("cogiro", inertia=inertia)
        assert err.value.key == ("inertia",)
    make_rigid_rig("cogiro", inertia=np.diag([1.0, 1.0, 1e-7]))  # condition 1e7: allowed


def test_wrench_rank_over_the_path():
    rig = Rig(
        "line",
        [[0.0, 0.0], [0.0, 1.0], [0.0, 3.0]],
        1.0,
        dof_names=("x", "z"),
        frame_lower=[-1.0, 0.0],
        frame_upper=[1.0, 3.0],
    )
    check_wrench_rank(rig, [[0.5, 2.0]])  # off the line: rank 2
    with pytest.raises(RigError, match="rank 1 < 2 DOF at t=0.5 s of the reference") as err:
        check_wrench_rank(rig, [[0.5, 2.0], [0.2, 2.0], [0.0, 2.0]], np.array([0.0, 0.5]))
    assert err.value.key == ("anchors",)
    check_wrench_rank(two_cable(), [[0.0, 0.7]])
    rigid = make_rigid_rig("cogiro")
    check_wrench_rank(rigid, [[0.0, 0.0, 2.264, 0.0, 0.0, 0.0]])
    # the attachments pointing at their anchors: no cable makes a moment
    p0 = np.array([0.0, 0.0, 2.264])
    radial = 0.1 * (rigid.anchors - p0) / np.linalg.norm(rigid.anchors - p0, axis=1)[:, None]
    bad = RigidRig("radial", rigid.anchors, radial, rigid.mass, rigid.inertia)
    with pytest.raises(RigError, match="rank 3 < 6") as err:
        check_wrench_rank(bad, [[*p0, 0.0, 0.0, 0.0]])
    assert err.value.key == ("attachments",)


# ---------------------------------------------------------------------------- numerics
@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("gain", ["kp", "kd"])
def test_a_first_step_blow_up_from_a_huge_gain_is_error_naming_it(gain, compiled):
    pd = resolve("pd")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing printed raw: every RuntimeWarning captured
        rec = simulate(
            two_cable(),
            None,
            pd({gain: 1e308}),
            Constant([0.0, 0.7]),
            0.05,
            x0=np.array([0.05, 0.65, 0.1, 0.0]),
            compiled=compiled,
        )
    assert rec.status == "error"  # the inputs' fault (retried), not the physics' 'diverged'
    assert f"likely controller.params.{gain} = 1e+308" in rec.message
    assert "at the first step" in rec.message and rec.t.size == 1
    if not compiled:  # the readable loop's numpy overflowed: kept as the run's notes
        assert rec.meta["notes"] == ["RuntimeWarning: overflow encountered in multiply"]
        assert "numerics: RuntimeWarning: overflow" in rec.message


def test_a_huge_gain_is_refused_at_load_and_a_modest_one_runs():
    from study.schemas.yamlio import ConfigError

    doc = {
        "name": "s",
        "rig": "one_cable",
        "reference": {"kind": "constant", "position": 1.0},
        "duration": 0.05,
        "controller": {"name": "pd", "params": {"kp": 1e16}},
    }
    with pytest.raises(ConfigError, match="physical-sanity bound"):
        validate_scenario(doc).build()
    doc["controller"]["params"]["kp"] = 1e6
    validate_scenario(doc).build()


def test_a_huge_disturbance_at_the_first_step_is_blamed_on_it():
    from plants.disturbances import StepForce

    pd = resolve("pd")
    rec = simulate(
        two_cable(), None, pd(), Constant([0.0, 0.7]), 0.05, disturbance=StepForce([0.0, 1e300])
    )
    assert rec.status == "error" and "likely disturbance.force[1] = 1e+300" in rec.message
    # within the bound, a blow-up is the physics
    rec = simulate(
        two_cable(), None, pd(), Constant([0.0, 0.7]), 0.05, disturbance=StepForce([0.0, 1e14])
    )
    assert rec.status == "diverged"
