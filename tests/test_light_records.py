"""Lighter records: a controller's signals declared ``record="on_request"`` are kept only when
the run asks for them (``simulate(signals=...)``, the scenario key ``signals``).

The default record must hold everything a figure or a metric of the package reads: the report's
quick look and the run's metrics are drawn from a default record and from a record with every
signal, and must come out the same (a signal a figure or a metric reads, left out, changes one
of them: a missing envelope band, an ``env_violations`` of NaN, ``fallbacks`` of 0). The truth
of "the same values as before" is a record written by the code of format 4, which recorded
every signal (``tests/data/make_fixtures.py``).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from controllers.base import Signal, signals_left_out
from controllers.registry import BUILTINS, make_controller, resolve
from plants import BoxLimit, Constant, Limits, Quintic, one_cable, two_cable
from reports.quicklook import quicklook
from study.core.record import Record
from study.loop import simulate
from study.loop.timing import SimulationError
from study.runs.metrics import run_metrics
from study.schemas.scenario import validate_scenario
from study.schemas.yamlio import ConfigError

DATA = Path(__file__).parent / "data"
#: Wall times: a property of the machine, not of the run (they differ between two runs).
WALL = {"step_time", "solver_time", "sig_qp_solver_time"}
WALL_METRICS = {"solve_median", "solve_p95", "solve_max"}

LIFT2 = Quintic([0.0, 0.78], [0.0, 0.88], 0.05, 0.3)
#: The printed two-cable box, 0.02 N above the weight: the lift saturates (violations, excess).
BOX2 = Limits(box=BoxLimit([-np.inf, 28.9], [np.inf, 29.42]))
BOX2_TENSION = Limits(box=BoxLimit([-2.0, 20.0], [2.0, 29.42]))
#: Each built-in controller that declares a signal on request: (params, rig, limits, reference,
#: duration s), short runs in which the limits bind.
CASES = {
    "envelope": ({"preset": "one_cable"}, one_cable, Limits(box=BoxLimit([-np.inf], [5.2])),
                 Quintic([0.5], [1.4], 0.02, 0.2), 0.3),
    "funnel": ({}, two_cable, BOX2, LIFT2, 0.3),
    "ppc": ({}, two_cable, BOX2, LIFT2, 0.3),
    "ppc_sat": ({}, two_cable, BOX2, LIFT2, 0.3),
    "backstepping_aux": ({}, two_cable, BOX2, LIFT2, 0.3),
    # QPs cut short by an iteration limit: fallbacks (the metric ``fallbacks`` counts them)
    "cbf_qp": ({"band": 0.05, "solver_options": {"max_iter": 1}, "period": 0.005}, one_cable,
               Limits(box=BoxLimit([0.0], [4.7])), Quintic([1.0], [1.3], 0.05, 0.3), 0.4),
    "reference_governor": ({}, two_cable, BOX2_TENSION, LIFT2, 0.3),
    "mpc_tension": ({"horizon": 10, "solver_options": {"max_iter": 3}}, two_cable, BOX2_TENSION,
                    LIFT2, 0.1),
}  # fmt: skip
#: What a case exercises: the metric a signal recorded always feeds is not zero in it.
EXERCISED = {"cbf_qp": "fallbacks", "mpc_tension": "fallbacks"}


def _declared(name: str) -> tuple[Signal, ...]:
    return tuple(resolve(name).signals)


def test_every_builtin_declaring_a_signal_on_request_is_covered():
    asked = {n for n in BUILTINS if any(s.record == "on_request" for s in _declared(n))}
    assert asked == set(CASES)


def _run(name: str, signals):
    params, rig, limits, ref, duration = CASES[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a QP's solver warnings on a box that binds
        return simulate(
            rig(), limits, make_controller(name, params), ref, duration, signals=signals
        )


def _image(rec: Record) -> np.ndarray:
    fig = quicklook(rec)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba()).copy()


def _same_metrics(a: dict, b: dict) -> list[str]:
    """The metrics that differ (NaN equals NaN), the wall times aside."""
    keys = (set(a) | set(b)) - WALL_METRICS
    return sorted(
        k
        for k in keys
        if not (k in a and k in b and (a[k] == b[k] or (math.isnan(a[k]) and math.isnan(b[k]))))
    )


@pytest.fixture(scope="module", params=sorted(CASES))
def both(request, tmp_path_factory):
    """A controller's run with the default signals (saved and loaded) and with all of them."""
    name = request.param
    light, full = _run(name, "default"), _run(name, "all")
    path = light.save(tmp_path_factory.mktemp(name) / "light.npz")
    return name, Record.load(path), full, path


def test_the_default_record_draws_and_measures_as_the_full_one(both):
    """The quick look (trajectory, error with the envelope band, forces, tensions) and every
    metric of a default record are those of the record with every signal. Planted bug:
    ``env_lower`` on request (the quick look has no band, ``env_outside_time`` is NaN);
    ``violation`` on request (``env_violations`` NaN); ``fallback`` on request (``fallbacks``
    0 where the full record counts them)."""
    name, light, full, _ = both
    assert light.status == full.status, (light.status, light.message)
    metrics = run_metrics(full)
    assert _same_metrics(run_metrics(light), metrics) == []
    if name in EXERCISED:
        assert metrics[EXERCISED[name]] > 0, EXERCISED[name]
    assert np.array_equal(_image(light), _image(full)), f"{name}: the quick look differs"


def test_the_signals_on_request_are_absent_and_named_and_the_rest_unchanged(both):
    name, light, full, path = both
    on_request = [s.name for s in _declared(name) if s.record == "on_request"]
    assert light.meta["signals_left_out"] == on_request and full.meta["signals_left_out"] == []
    gone = {f"sig_{s}" for s in on_request}
    assert set(full.arrays) - set(light.arrays) == gone
    assert set(light.arrays) <= set(full.arrays)
    with np.load(path) as data:  # numpy alone: by name, none of the left-out ones
        assert not gone & {f[: -len(".npy")] for f in data.files}
    for k, a in light.arrays.items():
        if k not in WALL:
            assert a.tobytes() == full.arrays[k].tobytes(), (name, k)
    # what the record keeps of every declared signal: its description (units, meaning)
    assert light.meta["signals"] == full.meta["signals"]


def test_all_brings_back_the_signals_the_format_4_code_recorded():
    """The envelope run of ``tests/data/make_fixtures.py`` (recorded by the code of format 4,
    every signal in it): ``signals="all"`` gives every signal back with its values, the default
    the ones recorded always with theirs and none of the others."""
    with np.load(DATA / "envelope_one_cable.v4.arrays.npz") as plain:
        truth = {k: plain[k] for k in plain.files if k.startswith("sig_")}
    ctrl = lambda: make_controller("envelope", {"preset": "one_cable", "period": 0.004})  # noqa: E731
    args = (Limits(box=BoxLimit([-np.inf], [5.2])), Quintic([0.5], [1.4], 0.02, 0.1), 0.12)
    full = simulate(one_cable(), args[0], ctrl(), *args[1:], signals="all")
    light = simulate(one_cable(), args[0], ctrl(), *args[1:])
    picked = simulate(one_cable(), args[0], ctrl(), *args[1:], signals=["rho", "z1"])
    assert len(truth) == 15 and sorted(k for k in full.arrays if k.startswith("sig_")) == sorted(
        truth
    )
    for k, want in truth.items():
        np.testing.assert_allclose(full.arrays[k], want, rtol=1e-12, atol=1e-15, err_msg=k)
    kept = {"sig_env_lower", "sig_env_upper", "sig_violation"}
    assert {k for k in light.arrays if k.startswith("sig_")} == kept
    assert {k for k in picked.arrays if k.startswith("sig_")} == kept | {"sig_rho", "sig_z1"}
    for k in kept | {"sig_rho", "sig_z1"}:
        np.testing.assert_allclose(picked.arrays[k], truth[k], rtol=1e-12, atol=1e-15, err_msg=k)


def test_a_controllers_own_undeclared_signals_are_always_recorded():
    class Tagged(type(make_controller("pd"))):
        signals = (Signal("a", "scalar", record="on_request"),)

        def step(self, obs):
            cmd = super().step(obs)
            cmd.signals = {"a": float(obs.k), "b": 2.0 * obs.k}
            return cmd

    rec = simulate(two_cable(), None, Tagged(), Constant([0.0, 0.7]), 0.01)
    assert "sig_b" in rec.arrays and "sig_a" not in rec.arrays
    assert rec.meta["signals_left_out"] == ["a"]
    np.testing.assert_array_equal(rec.arrays["sig_b"], 2.0 * np.arange(10))


SCENARIO = {
    "rig": "one_cable",
    "limits": {"box": {"lower": [None], "upper": [5.2]}},
    "reference": {"kind": "quintic", "start": 0.5, "end": 1.4, "t0": 0.02, "t1": 0.1},
    "controller": {"name": "envelope", "params": {"preset": "one_cable"}},
    "duration": 0.05,
}


@pytest.mark.parametrize(
    "value, words",
    [
        ("rho", ["scenario.yaml", "signals", "expected 'default', 'all' or a list", "[rho]"]),
        (3, ["scenario.yaml", "signals", "expected 'default', 'all' or a list", "got 3"]),
        ([1, "rho"], ["scenario.yaml", "signals", "expected 'default', 'all' or a list"]),
        (
            ["rho", "nope"],
            ["scenario.yaml", "signals", "controller 'envelope'", "unknown signal(s) 'nope'",
             "env_lower, env_upper, violation (always)", "rho, g1m", "clamped (on request)"],
        ),
    ],
)  # fmt: skip
def test_a_bad_signals_value_names_the_file_the_key_and_what_was_expected(value, words):
    with pytest.raises(ConfigError) as info:
        scenario = validate_scenario({**SCENARIO, "signals": value}, "scenario.yaml")
        scenario.build("scenario.yaml")
    for w in words:
        assert w in str(info.value), (w, str(info.value))


def test_the_scenario_key_reaches_the_record_and_keeps_the_default_run_id():
    from study.runs.tasks import run_scenario

    default = validate_scenario(dict(SCENARIO), "s.yaml")
    assert "signals" not in default.model_dump(mode="json")  # the run ids of old studies hold
    rec = run_scenario(validate_scenario({**SCENARIO, "signals": ["u"]}, "s.yaml"))
    assert "sig_u" in rec.arrays and "sig_rho" not in rec.arrays
    assert "u" not in rec.meta["signals_left_out"] and "rho" in rec.meta["signals_left_out"]
    assert rec.meta["scenario"]["signals"] == ["u"]


def test_simulate_refuses_an_unknown_signal_naming_the_controller():
    with pytest.raises(SimulationError, match=r"controller 'envelope'.*unknown signal\(s\) 'x'"):
        simulate(
            one_cable(), None, make_controller("envelope", {"preset": "one_cable"}),
            Constant([1.0]), 0.01, signals=["x"],
        )  # fmt: skip
    assert signals_left_out((), "all") == () and signals_left_out((), []) == ()
    with pytest.raises(ValueError, match="expected 'default', 'all'"):
        signals_left_out((), "everything")
    with pytest.raises(ValueError, match="record must be 'always' or 'on_request'"):
        Signal("x", record="sometimes")
