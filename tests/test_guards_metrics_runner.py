"""Per-DOF metrics on 2-DOF records, and resume refusing a record of another run.

* ``max_err_<d>``, ``rms_err_<d>``, ``iae_<d>``, ``limit_time_<d>``, ``recovery_<d>`` and
  ``settle_<d>`` on a hand-made two-DOF record whose DOF differ in every one of them, against
  values worked out by hand; and on a real two-cable run against numpy on its own arrays;
* resume: a file in ``runs/`` that carries another run's ``run_id`` (copied from another
  run or another study) is not taken as this run's result: the run is run again.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

import study
from controllers.pd import ComputedTorquePD
from plants import BoxLimit, Limits, Quintic, Sinusoid, Stack, two_cable
from study import simulate
from study.core.record import Record
from study.runs.metrics import run_metrics

DT = 0.1  # s: a coarse grid keeps the hand computations readable


def _two_dof_record() -> Record:
    # Six plant steps. Error (m) and limit flags differ between the DOF in every metric.
    e = np.array(
        [
            [3.0, 1.0],
            [-4.0, 1.0],
            [0.0, -1.0],
            [0.0, 1.0],
            [0.0, 0.7],
            [0.0, 0.1],
        ]
    )
    active = np.array(
        [
            [True, False],
            [True, False],
            [True, False],
            [False, True],
            [False, False],
            [False, False],
        ]
    )
    K = len(e)
    xd = np.tile([0.3, 0.8], (K, 1))
    arrays = {
        "t": np.arange(K) * DT,
        "x": xd + e,
        "xd": xd,
        "limit_active": active,
        "unreachable": np.zeros(K, bool),
        "env_lower": np.full((K, 2), np.nan),
        "env_upper": np.full((K, 2), np.nan),
        "tension": np.full((K, 2), 10.0),
        "w_applied": np.tile([0.0, 29.4], (K, 1)),
        "solve_time": np.full(K, 1e-5),
    }
    meta = {"dt": DT, "rig": {"dof_names": ["x", "z"], "mass": 3.0, "gravity": 9.8}}
    return Record(arrays, "ok", "", meta)


def test_per_dof_metrics_of_a_two_dof_record_by_hand():
    m = run_metrics(_two_dof_record(), band=0.5)
    want = {
        "max_err_x": 4.0,
        "max_err_z": 1.0,
        "rms_err_x": np.sqrt((9 + 16) / 6),
        "rms_err_z": np.sqrt((1 + 1 + 1 + 1 + 0.49 + 0.01) / 6),
        "iae_x": (3 + 4) * DT,
        "iae_z": (1 + 1 + 1 + 1 + 0.7 + 0.1) * DT,
        "limit_time_x": 3 * DT,
        "limit_time_z": 1 * DT,
        "limit_time": 4 * DT,  # any DOF: steps 0-3
        # The limit (on any DOF) is released at step 4: x is inside the 0.5 m band already,
        # z first at step 5.
        "recovery_x": 0.0,
        "recovery_z": 1 * DT,
        # Back inside the band for good: x after step 1, z after step 4.
        "settle_x": 2 * DT,
        "settle_z": 5 * DT,
    }
    for key, value in want.items():
        assert m[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key


def test_per_dof_metrics_of_a_two_cable_run_are_each_dofs_own():
    # A box on z only: z is limited and lags, x is free and tracks; the DOF differ clearly.
    rig = two_cable()
    ref = Stack((Sinusoid([0.0], [0.05], [1.0]), Quintic([0.78], [0.84], 0.1, 0.6)))
    box = Limits(box=BoxLimit([-np.inf, 28.9], [np.inf, 29.42]))
    rec = simulate(rig, box, ComputedTorquePD(), ref, 1.5, hold="wrench")
    assert rec.status == "ok"
    m = run_metrics(rec, band=0.005)
    e = rec.x - rec.xd
    dt = rec.meta["dt"]
    for i, d in enumerate(("x", "z")):
        assert m[f"max_err_{d}"] == np.abs(e[:, i]).max()
        assert m[f"rms_err_{d}"] == pytest.approx(np.sqrt(np.mean(e[:, i] ** 2)), rel=1e-12)
        assert m[f"iae_{d}"] == pytest.approx(np.abs(e[:, i]).sum() * dt, rel=1e-12)
        assert m[f"limit_time_{d}"] == pytest.approx(rec.limit_active[:, i].sum() * dt)
    assert m["max_err_z"] > 3 * m["max_err_x"]  # not vacuous: the DOF differ
    assert m["limit_time_z"] > 0.1 and m["limit_time_z"] > 20 * m["limit_time_x"]


# ---------------------------------------------------------------------------- resume
def _two_run_study() -> dict:
    return {
        "name": "foreign",
        "scenario": {
            "rig": "one_cable",
            "reference": {"kind": "sinusoid", "offset": 1.0, "amplitude": 0.05, "frequency": 1.0},
            "duration": 0.3,
        },
        "controllers": [
            {"name": "pd", "label": "soft", "params": {"kp": 100.0, "kd": 20.0}},
            {"name": "pd", "label": "stiff", "params": {"kp": 900.0, "kd": 60.0}},
        ],
    }


def test_resume_reruns_a_record_that_carries_another_runs_id(tmp_path):
    out = tmp_path / "out"
    first = study.run(_two_run_study(), out=out, jobs=1)
    assert first.counts() == {"ok": 2}
    soft, stiff = (next(r for r in first.rows if r["label"] == lab) for lab in ("soft", "stiff"))
    assert soft["max_err_z"] != stiff["max_err_z"]  # the two runs are told apart by metrics
    # Put the soft run's record where the stiff run's belongs (a file copied across).
    runs = out / "runs"
    shutil.copyfile(runs / f"{soft['id']}.npz", runs / f"{stiff['id']}.npz")
    assert Record.load(runs / f"{stiff['id']}.npz").meta["run_id"] == soft["id"]

    again = study.run(_two_run_study(), out=out, jobs=1)
    man = json.loads((out / "manifest.json").read_text())
    assert man["runs"][soft["id"]]["resumed"] is True
    assert man["runs"][stiff["id"]]["resumed"] is False  # rerun, not accepted
    assert man["n_resumed"] == 1
    # The file now holds the stiff run again, and the summary its own metrics.
    assert Record.load(runs / f"{stiff['id']}.npz").meta["run_id"] == stiff["id"]
    row = next(r for r in again.rows if r["id"] == stiff["id"])
    assert row["max_err_z"] == stiff["max_err_z"]
    assert row["rms_err_z"] == stiff["rms_err_z"]
