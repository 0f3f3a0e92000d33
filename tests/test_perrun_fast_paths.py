"""The per-run fast paths give what the general computations give, bit for bit.

The worker's per-run path skips work it can prove redundant (a copy when there is no NaN, a
comparison per step of a status that never changes, a bound that does not vary compared as
one row). Each shortcut is checked here against the plain numpy computation it replaces.
"""

from __future__ import annotations

import numpy as np
import pytest
from scenarios import one_cable_lift

from plants import BoxLimit, Limits, Quintic, one_cable
from study.loop import simulate
from study.runs import metrics as M


def _recovery_loop(err, active, band, dt):
    """The recovery metric step by step (the definition in study.runs.metrics' table): walk
    the steps, remembering the last release of the limit and the last step outside the band;
    the return for good is the end of that step, the recovery what of it lies after the
    release."""
    K = len(err)
    bound, release, last_out = False, None, None
    for k in range(K):
        if active[k]:
            bound = True
            release = None  # binding again: the release still to come
        elif bound and release is None:
            release = k * dt  # the first free step after a binding
        if abs(err[k]) > band:
            last_out = k
    if not bound:
        return float("nan")
    if release is None:  # binds to the end: released when the run ends
        release = K * dt
    if last_out == K - 1:
        return float("nan")  # outside at the end: not back
    settle = 0.0 if last_out is None else last_out * dt + dt  # the end of that step
    return float(settle - release) if settle > release else 0.0


def _same(a: float, b: float) -> bool:
    return (np.isnan(a) and np.isnan(b)) or a == b


@pytest.mark.parametrize("seed", range(40))
def test_recovery_matches_the_step_by_step_definition(seed):
    rng = np.random.default_rng(seed)
    K = int(rng.integers(2, 400))
    # Bindings in bursts (so that releases, re-bindings before the return and a binding to the
    # end all occur), and an error that leaves and re-enters the band.
    active = np.repeat(rng.random(K // 5 + 1) < rng.uniform(0.1, 0.6), 5)[:K]
    err = np.cumsum(rng.normal(0, 0.01, K)) * rng.choice([0.2, 1.0, 5.0])
    band = float(rng.choice([0.005, 0.01, 0.05]))
    got = M._recovery(err, active, band, 1e-3)
    assert _same(got, _recovery_loop(err, active, band, 1e-3)), (got, seed)


def test_recovery_edge_cases():
    dt = 1e-3
    cases = [
        (np.zeros(5), np.zeros(5, bool)),  # never binds
        (np.ones(5), np.array([0, 1, 1, 0, 0], bool)),  # never returns: NaN
        (np.array([0, 0, 1, 1, 0.0]), np.array([1, 0, 0, 1, 0], bool)),  # rebinds first
        (np.array([1, 1, 0, 0, 0.0]), np.array([1, 0, 0, 0, 0], bool)),  # returns after 1
        (np.zeros(4), np.array([1, 1, 1, 1], bool)),  # binds to the end
        (np.array([0, 1, 1, 1, 0.0]), np.array([1, 0, 0, 0, 0], bool)),  # back after 3 steps
        (np.array([1, 0, 0, 0, 0.0]), np.array([0, 0, 1, 0, 0], bool)),  # back before release
    ]
    for err, active in cases:
        assert _same(M._recovery(err, active, 0.5, dt), _recovery_loop(err, active, 0.5, dt))


@pytest.mark.parametrize("nan", [False, True])
def test_nan_reductions_match_numpy(nan):
    rng = np.random.default_rng(1)
    F = rng.normal(20.0, 5.0, (20_000, 3))  # longer than numpy's reduction buffer
    if nan:
        F[rng.integers(0, 20_000, 30), 1] = np.nan
    for j in range(3):  # strided columns, as a record's tension columns are
        assert _same(M._nanmean(F[:, j]), float(np.nanmean(F[:, j])))
    w = rng.normal(0, 3.0, (20_000, 2))
    if nan:
        w[5, 0] = np.nan
    assert _same(M._nansum(w**2), float(np.nansum(w**2)))
    assert _same(M._nansum((w + 3.0) ** 2), float(np.nansum((w + 3.0) ** 2)))


@pytest.mark.parametrize(
    "status",
    [
        np.full(300, "ok", "<U24"),
        np.zeros(300, "<U24"),  # no step taken
        np.full(300, "violation", "<U24"),
        np.array(["ok"] * 150 + ["violation"] + ["ok"] * 149, "<U24"),
        np.array(["ok", ""] * 150, "<U24"),
        np.array(["violation", "violation"], "<U24")[::1],
        np.full(601, "ok", "<U24")[::2],  # not contiguous: the general path
        np.array(["x"], "<U24"),
        np.zeros(0, "<U2"),
    ],
)
def test_status_count_matches_the_elementwise_count(status):
    want = int(np.count_nonzero((status != "ok") & (status != "")))
    assert M._count_not_ok(status) == want


@pytest.mark.cross_impl
def test_statuses_of_the_compiled_loop_match_the_readable_one():
    # A run with two statuses (a tight envelope under sensor noise: the gather) and one with
    # one status throughout (the fill) give the readable loop's ctrl_status and limit flags.
    from controllers.envelope import EnvelopeController

    rig = one_cable()
    ref = Quintic([1.0], [1.5], 0.2, 0.9)
    tight = {"bA": 1e-4, "bB": 1e-4}
    box = Limits(box=BoxLimit([-np.inf], [5.2]))
    seen = []
    for params, limits, noise in ((tight, None, 1e-3), ({}, box, 0.0)):
        recs = [
            simulate(rig, limits, EnvelopeController(preset="one_cable", **params), ref, 0.5,
                     noise=(noise, 0.0), compiled=c)
            for c in (True, False)
        ]  # fmt: skip
        a, b = (r.arrays for r in recs)
        assert recs[0].meta["loop"]["controller"] == "compiled"
        assert recs[0].status == recs[1].status
        assert a["ctrl_status"].tobytes() == b["ctrl_status"].tobytes()
        np.testing.assert_array_equal(a["limit_active"], b["limit_active"])
        seen.append(set(a["ctrl_status"].tolist()))
    assert seen == [{"ok", "violation"}, {"ok"}]


def test_a_command_on_a_time_varying_bound_is_flagged_at_every_step():
    # at_limit (in finish) compares the delivered force with the bound of each step. A
    # controller that commands exactly the box's upper bound at each step (the actuator leaves
    # it unchanged) is on the limit at every step, before and after the bound moves.
    from controllers.base import Command, Controller
    from plants.limits import Schedule

    class OnTheBound(Controller):
        name = "on_the_bound"

        def reset(self, ctx):
            self.upper = ctx.limits.box.upper

        def step(self, obs):
            return Command(np.array(self.upper(obs.t), float))

    upper = Schedule(np.array([0.0, 0.3, 0.6]), np.array([[5.6], [5.3], [5.3]]))
    limits = Limits(box=BoxLimit(Schedule.constant([-np.inf]), upper))
    for compiled in (True, False):
        rec = simulate(one_cable(), limits, OnTheBound(), Quintic([1.0], [1.0], 0.0, 1.0), 0.8,
                       compiled=compiled)  # fmt: skip
        assert rec.status == "ok"
        assert rec.box_upper[0, 0] != rec.box_upper[-1, 0]  # the bound moved
        np.testing.assert_array_equal(rec.w_applied, rec.box_upper)
        assert rec.limit_active.all(), np.flatnonzero(~rec.limit_active[:, 0])[:5]


def test_constant_check_of_a_large_array_sees_every_row():
    # Arrays above a megabyte are compared row by row as words (no copies): one row that
    # differs, away from the first, middle and last rows the cheap look checks, or a row that
    # differs only in the sign of a zero or a NaN payload, must keep the array stored.
    from study.core.recordio import _MEMCMP_BELOW, decode, encode

    K = _MEMCMP_BELOW // 16 + 1000  # (K, 2) float64: above the memcmp size
    const = np.full((K, 2), 0.25)
    odd = const.copy()
    odd[K // 3, 1] = np.nextafter(0.25, 1.0)
    zero = np.zeros((K, 2))
    zero[7, 0] = -0.0
    nan = np.full((K, 2), np.nan)
    nan[K // 5, 1] = np.float64(np.uint64(0x7FF8000000000001).view(np.float64))
    text = np.full(K // 2, "ok", "<U24")
    text_odd = text.copy()
    text_odd[11] = "okay"
    arrays = {"const": const, "odd": odd, "zero": zero, "nan": nan, "text": text, "t2": text_odd}
    assert all(a.nbytes > _MEMCMP_BELOW for a in arrays.values())
    members, layout = encode(arrays)
    rules = layout["rules"]
    assert rules["const"] == {"const": K} and rules["text"] == {"const": K // 2}
    assert all(rules.get(k, {}).get("const") is None for k in ("odd", "zero", "nan", "t2"))
    back = decode(members, layout)
    for k, a in arrays.items():
        assert back[k].tobytes() == a.tobytes(), k


def test_a_study_run_built_at_load_gives_the_same_record_without_its_checks():
    # The runner's workers run each task with checked=True (its scenario was built at load):
    # the record must be the one an unchecked build gives, bit for bit, for runs with effects,
    # a start state and a swept controller parameter.
    from study.runs.tasks import run_scenario
    from study.schemas.study import load_study

    doc = {
        "name": "checked_same",
        "scenario": one_cable_lift(
            1.0,
            0.1,
            0.6,
            0.8,
            0.001,
            x0=[0.51, 0.0],
            effects={"sensor": {"position_std": 1e-4, "delay": 1}},
        ),  # fmt: skip
        "controllers": [
            {"name": "envelope", "label": "ENV", "params": {"preset": "one_cable"}},
            {"name": "pid", "label": "PID", "params": {"kp": 400.0, "kd": 40.0, "ki": 100.0}},
        ],
        "sweep": {"grid": {"reference.end": [1.0, 1.2]}},
    }
    runs = load_study(doc).runs
    assert len(runs) == 4
    for run in runs:
        meta = {"run_id": run.id}
        a, b = (run_scenario(run.spec, meta=meta, checked=c) for c in (True, False))
        assert a.status == b.status and a.message == b.message
        assert list(a.arrays) == list(b.arrays)
        for k in a.arrays:
            if k != "step_time":  # wall-clock timing
                assert a.arrays[k].tobytes() == b.arrays[k].tobytes(), (run.label, k)
        assert {k: v for k, v in a.meta.items() if k != "loop"} == {
            k: v for k, v in b.meta.items() if k != "loop"
        }


def test_a_worker_reuses_parts_only_for_equal_values(tmp_path):
    """A worker keeps the rigs, limits and references it built (study.runs.tasks): runs of
    different values in one process each get their own, and the store starts again when full."""
    from study.runs import tasks as T
    from study.runs.runner import execute_run
    from study.schemas.scenario import validate_scenario

    def task(mass, upper, end):
        spec = validate_scenario(
            {
                "rig": {"preset": "one_cable", "mass": mass},
                "limits": {"box": {"lower": [None], "upper": [upper]}},
                "reference": {"kind": "quintic", "start": 0.5, "end": end, "t0": 0.1, "t1": 0.4},
                "controller": {"name": "envelope", "params": {"preset": "one_cable"}},
                "duration": 0.5,
            }
        )
        return T.Task(f"m{mass}u{upper}e{end}", spec, "s", "ENV")

    combos = [(0.5, 5.2, 1.2), (0.6, 5.2, 1.2), (0.5, 6.0, 1.2), (0.5, 5.2, 1.3), (0.5, 5.2, 1.2)]
    for mass, upper, end in combos:
        rec = execute_run(task(mass, upper, end)).record
        assert rec.meta["rig"]["mass"] == mass
        assert rec.box_upper[0, 0] == upper
        assert rec.xd[-1, 0] == end
    old = T.PARTS_MAX
    try:
        T.PARTS_MAX = 2
        first = T.worker_parts()
        execute_run(task(0.7, 5.2, 1.2))
        assert T.worker_parts() is not first  # more than PARTS_MAX parts: a new store
    finally:
        T.PARTS_MAX = old


def test_a_workers_demand_check_takes_the_objects_its_run_built(monkeypatch):
    """The demand check of a run in a worker uses the rig, limits and reference the run built
    (so the reference's samples on the run's grid are the run's), and gives the demand an
    independent build of the same scenario gives."""
    from study.runs import demand as D
    from study.runs import tasks as T
    from study.runs.runner import execute_run
    from study.schemas.scenario import validate_scenario

    spec = validate_scenario(
        {
            "rig": {"preset": "one_cable", "mass": 0.53},
            "limits": {"box": {"lower": [None], "upper": [5.3]}},  # below the lift's demand
            "reference": {"kind": "quintic", "start": 0.5, "end": 1.5, "t0": 0.1, "t1": 0.6},
            "controller": {"name": "envelope", "params": {"preset": "one_cable"}},
            "duration": 0.8,
        }
    )
    seen = []
    check = M.demand_check
    monkeypatch.setattr(M, "demand_check", lambda *a, **k: seen.append(a) or check(*a, **k))
    D._CACHE.clear()
    res = execute_run(T.Task("demand_parts", spec, "s", "ENV", records="none"))
    assert res.status == "ok" and len(seen) == 1
    built = spec.shared_parts(T.worker_parts())  # what the run built, from the worker's store
    assert all(a is b for a, b in zip(seen[0][:3], built, strict=True))
    rig = spec.rig.build()  # an independent build: the same demand
    alone = check(rig, spec.limits.build(rig), spec.reference.build(), spec.duration, spec.dt)
    assert res.demand["infeasible_time"] == alone.infeasible_time > 0
    assert res.demand["intervals"] == alone.intervals


def test_the_sanity_walk_tells_what_a_plain_walk_over_every_value_tells():
    """``_all_sane`` (types told by ``type`` first) against the definition: no int or float
    (not a bool) beyond MAX_MAGNITUDE and finite, among all values of nested containers."""
    import math
    import random
    from collections import OrderedDict

    from study.core.nested import leaves
    from study.schemas.scenario import MAX_MAGNITUDE, _all_sane

    def plain(value) -> bool:
        return not any(
            isinstance(v, int | float)
            and not isinstance(v, bool)
            and abs(v) > MAX_MAGNITUDE
            and math.isfinite(v)
            for v in leaves(value)
        )

    big = MAX_MAGNITUDE * 2
    values = [1.0, -big, big, float("inf"), float("nan"), True, None, "x", 7, 10**16,
              np.float64(big), np.int64(5), MAX_MAGNITUDE, -MAX_MAGNITUDE - 1]  # fmt: skip
    rng = random.Random(0)

    def nested(depth: int = 0):
        r = rng.random()
        if depth < 4 and r < 0.3:
            return {f"k{i}": nested(depth + 1) for i in range(rng.randint(0, 4))}
        if depth < 4 and r < 0.5:
            return [nested(depth + 1) for _ in range(rng.randint(0, 4))]
        if depth < 4 and r < 0.55:
            return tuple(nested(depth + 1) for _ in range(rng.randint(0, 3)))
        if depth < 4 and r < 0.58:
            return OrderedDict(a=nested(depth + 1))  # a dict subclass
        return rng.choice(values)

    told = [plain(v := nested()) == _all_sane(v) or v for _ in range(5000)]
    assert all(t is True for t in told), [t for t in told if t is not True][:3]
