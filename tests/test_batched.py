"""The batched simulation against the single run, case by case, and the runner's batched path."""

from __future__ import annotations

import json

import numpy as np
import pytest

from controllers.envelope import EnvelopeController
from controllers.pd import ComputedTorquePD as PDController
from plants import (
    BoxLimit,
    Limits,
    Quintic,
    Schedule,
    Sinusoid,
    Stack,
    TensionLimit,
    four_cable,
    one_cable,
    two_cable,
)
from study.batched import (
    BatchCase,
    _schedule_grid,
    batchable,
    expand_results,
    plan_tasks,
    simulate_batch,
    simulate_many,
)
from study.record import Record
from study.runner import run_study
from study.simulate import SimulationError, simulate
from study.studyconfig import load_study


def _single(c: BatchCase, duration, dt=1e-3, period=None, hold="tension") -> Record:
    # A fresh controller with the same parameters: the batch never steps the case's own one.
    ctrl = type(c.controller)(c.controller.params)
    return simulate(
        c.rig,
        c.limits,
        ctrl,
        c.reference,
        duration,
        dt,
        period=period,
        hold=hold,
        x0=c.x0,
        noise=c.noise,
        seed=c.seed,
        meta=c.meta,
    )


def assert_same(single: Record, batched: Record, tol: float = 1e-9) -> None:
    """Same status, message, metadata and arrays (shapes, dtypes, values to ``tol``)."""
    assert batched.status == single.status
    assert batched.message == single.message
    assert json.dumps(batched.meta, sort_keys=True) == json.dumps(single.meta, sort_keys=True)
    assert set(batched.arrays) == set(single.arrays)
    for key, a in single.arrays.items():
        b = batched.arrays[key]
        assert b.shape == a.shape, key
        assert b.dtype.kind == a.dtype.kind, key
        if key == "solve_time":  # wall time: a share of the batched step, not comparable
            continue
        if a.dtype.kind in "fc":
            np.testing.assert_allclose(b, a, rtol=0, atol=tol, equal_nan=True, err_msg=key)
        else:
            np.testing.assert_array_equal(b, a, err_msg=key)


ONE_REF = Quintic([0.5], [1.5], 1.0, 2.0)


def test_one_cable_sweep_matches_single_runs():
    """Gains, envelopes, boxes, mass and noise differ per case; one case cannot hold its weight
    (box below 0.51 kg * 9.8 = 4.998 N), falls to the floor and diverges while the others go on.
    """
    rig = one_cable()
    cases = [
        BatchCase(
            rig,
            Limits(box=BoxLimit([-np.inf], [5.2])),
            EnvelopeController(preset="one_cable"),
            ONE_REF,
        ),
        BatchCase(
            one_cable(mass=0.6),
            Limits(box=BoxLimit([4.0], [6.5])),
            EnvelopeController(preset="one_cable", d1=6.0, bA=0.2),
            ONE_REF,
            noise=(1e-4, 1e-3),
            seed=3,
        ),
        BatchCase(
            rig,
            Limits(box=BoxLimit([-np.inf], [4.5])),
            EnvelopeController(preset="one_cable"),
            ONE_REF,
        ),
        BatchCase(
            rig, None, EnvelopeController(preset="one_cable", d2=8.0), ONE_REF, meta={"i": 3}
        ),
    ]
    assert batchable(cases) == ""
    recs = simulate_batch(cases, 3.0)
    singles = [_single(c, 3.0) for c in cases]
    for s, b in zip(singles, recs, strict=True):
        assert_same(s, b)
    assert recs[2].status == "diverged" and recs[2].t.size < 3000
    assert recs[0].status == "ok" and recs[0].limit_active.any()


def test_one_cable_nearest_wrench_closed_form():
    """A downward step asks for negative tension: the single run's OSQP nearest-wrench solve
    and the batch's closed form must agree (flagged unreachable on the same steps)."""
    ref = Quintic([1.5], [0.6], 0.2, 0.6)  # a fast descent: commands below zero
    cases = [
        BatchCase(one_cable(), None, EnvelopeController(preset="one_cable", d1=k), ref)
        for k in (10.0, 14.0)
    ]
    recs = simulate_batch(cases, 1.5)
    for c, b in zip(cases, recs, strict=True):
        s = _single(c, 1.5)
        assert s.unreachable.any()
        assert_same(s, b)


def test_time_varying_tension_limit_and_hold_modes():
    """Scheduled tension caps (a sagging battery), the controller at 5 ms, both holds."""
    sched = Schedule([0.0, 1.0, 2.0], [[6.0], [5.6], [5.1]])
    lims = [
        Limits(tension=TensionLimit(0.0, sched, n_cables=1)),
        Limits(tension=TensionLimit(0.5, 5.3, n_cables=1)),
    ]
    for hold in ("tension", "wrench"):
        cases = [
            BatchCase(
                one_cable(), lim, EnvelopeController(preset="one_cable", period=0.005), ONE_REF
            )
            for lim in lims
        ]
        recs = simulate_batch(cases, 2.5, hold=hold)
        for c, b in zip(cases, recs, strict=True):
            assert_same(_single(c, 2.5, hold=hold), b)


def test_schedule_on_grid_equals_schedule_calls():
    s = Schedule([0.5, 1.0, 3.0], [[1.0, np.inf], [2.0, np.inf], [0.5, 3.0]])
    t = np.linspace(-1.0, 4.0, 1001)
    grid = _schedule_grid(s, t)
    np.testing.assert_array_equal(grid, np.array([s(tk) for tk in t]))


def _planar_ref(z0):
    return Stack((Sinusoid([0.0], [0.05], [0.2]), Quintic([z0], [z0 + 0.1], 0.5, 1.5)))


def test_two_and_four_cable_match_single_runs():
    """Square 2x2 distribution (vectorised) and the redundant rig, whose steps with an active
    tension bound go through each case's own OSQP distributor."""
    box2 = Limits(box=BoxLimit([-np.inf, 28.9], [np.inf, 29.42]))
    two = [
        BatchCase(two_cable(), box2, EnvelopeController(preset="two_cable"), _planar_ref(0.78)),
        BatchCase(
            two_cable(), None, EnvelopeController(preset="two_cable", d1=5.0), _planar_ref(0.7)
        ),
    ]
    tl = Limits(tension=TensionLimit(1.0, [40.0, 40.0, 12.0, 12.0], n_cables=4))
    four = [
        BatchCase(four_cable(), tl, EnvelopeController(preset="four_cable"), _planar_ref(0.6)),
        BatchCase(
            four_cable(),
            Limits(box=BoxLimit([-np.inf, 28.34], [np.inf, 29.60])),
            EnvelopeController(preset="four_cable"),
            _planar_ref(0.6),
            noise=(1e-4, 1e-3),
            seed=1,
        ),
    ]
    for cases in (two, four):
        recs = simulate_batch(cases, 2.0)
        for c, b in zip(cases, recs, strict=True):
            assert_same(_single(c, 2.0), b)


def test_not_batchable_falls_back():
    pd = [BatchCase(two_cable(), None, PDController(), _planar_ref(0.7)) for _ in range(2)]
    assert "no batched form" in batchable(pd)
    with pytest.raises(SimulationError):
        simulate_batch(pd, 0.5)
    recs = simulate_many(pd, 0.5)  # one by one
    assert_same(_single(pd[0], 0.5), recs[0])
    mixed = [pd[0], BatchCase(one_cable(), None, EnvelopeController(), ONE_REF)]
    assert batchable(mixed)


def test_bad_case_is_named():
    cases = [
        BatchCase(one_cable(), None, EnvelopeController(preset="one_cable"), ONE_REF),
        BatchCase(one_cable(), None, EnvelopeController(preset="one_cable"), ONE_REF, x0=[0.5]),
    ]
    with pytest.raises(SimulationError, match="case 1"):
        simulate_batch(cases, 0.5)


# ---------------------------------------------------------------------------- runner
STUDY = """
name: batch_demo
scenario:
  rig: one_cable
  limits: {box: {lower: [null], upper: [5.2]}}
  reference: {kind: quintic, start: 0.5, end: 1.5, t0: 0.5, t1: 1.5}
  controller: {name: envelope, params: {preset: one_cable}}
  duration: 2.0
  noise: {position_std: 1.0e-4, velocity_std: 1.0e-3}
sweep:
  grid:
    controller.params.d1: [6.0, 10.0, 14.0]
    limits.box.upper: [[5.2], [4.0]]
  seeds: [0, 1]
"""


def test_runner_batched_equals_one_by_one(tmp_path):
    path = tmp_path / "study.yaml"
    path.write_text(STUDY)
    resolved = load_study(path)
    tasks = [
        {"id": r.id, "scenario": r.scenario, "study": resolved.name, "label": r.label}
        for r in resolved.runs
    ]
    plan = plan_tasks(tasks, jobs=2)
    assert len(plan) == 2 and all("batch" in t for t in plan)  # 12 runs in two chunks
    res_b = run_study(resolved, tmp_path / "b", jobs=2, progress=False)
    res_s = run_study(resolved, tmp_path / "s", jobs=2, progress=False, batch=False)
    assert len(res_b) == 12
    assert res_b.counts() == res_s.counts()
    assert "diverged" in res_b.counts()  # a 4 N box cannot hold the 4.998 N weight
    for rid in res_s.ids:
        assert_same(res_s.record(rid), res_b.record(rid))
    rows_b = {r["id"]: r for r in res_b.rows}
    for r in res_s.rows:
        assert rows_b[r["id"]]["max_err_z"] == pytest.approx(r["max_err_z"], abs=1e-9, nan_ok=True)
    # Resume works per run id: nothing is run again, a deleted run is redone.
    again = run_study(resolved, tmp_path / "b", jobs=2, progress=False)
    assert again.manifest()["n_resumed"] == 12
    (tmp_path / "b" / "runs" / f"{res_s.ids[3]}.npz").unlink()
    again = run_study(resolved, tmp_path / "b", jobs=1, progress=False)
    assert again.manifest()["n_resumed"] == 11
    assert_same(res_s.record(res_s.ids[3]), again.record(res_s.ids[3]))


def test_expand_results_of_a_crashed_batch():
    tasks = [{"id": "batch:a", "batch": [{"id": "a"}, {"id": "b"}]}, {"id": "c"}]
    results = iter(
        [
            {"id": "batch:a", "record": None, "status": "crashed", "message": "died", "wall": 1.0},
            {"id": "c", "record": None, "status": "ok", "message": "", "wall": 2.0},
        ]
    )
    out = list(expand_results(results, tasks))
    assert [r["id"] for r in out] == ["a", "b", "c"]
    assert [r["status"] for r in out] == ["crashed", "crashed", "ok"]
