"""The actuation's QP completion, compiled apart from the kernels and bound on first need.

A kernel calls the tension distribution's QPs through an address (``cfg[C_QP]``,
:mod:`study.loop.actuation`); a kernel without one stops with ``NEED_QP``, the driver binds it
and the step is taken again from its wrench matrix on. Taking the step again must change
nothing: a run that binds the QPs midway is the run of a process that had them from its start,
bit for bit, and both are the readable loop's to rounding (``tests/crossimpl.py``).
"""

from __future__ import annotations

import numpy as np
import pytest
from crossimpl import assert_same_run

from controllers.envelope import EnvelopeController
from controllers.pd import ComputedTorquePD
from plants import BoxLimit, Limits, Quintic, Sinusoid, Stack, TensionLimit, four_cable, two_cable
from study import simulate as sim
from study.loop import actuation, compiled, generate

REF = Stack((Sinusoid([0.0], [0.05], [0.5]), Quintic([0.74], [0.80], 0.2, 1.0)))


def _runs(monkeypatch, rig, limits, make, duration):
    """The run of a process without the QPs bound (they are bound at its first QP step), the
    same run once they are, and how many times the driver bound them."""
    binds = []
    real = compiled._bind_qp

    def counted():
        binds.append(1)
        return real()

    monkeypatch.setattr(compiled, "_bind_qp", counted)
    actuation.address()  # compiled (or loaded) before the runs: the first one then unbinds it
    monkeypatch.setattr(actuation, "_BOUND", {})
    midway = sim(rig, limits, make(), REF, duration)
    first_binds = len(binds)
    bound = sim(rig, limits, make(), REF, duration)
    return midway, bound, first_binds, len(binds) - first_binds


def _identical(a, b):
    for name in a.arrays:
        if name in ("step_time", "solve_time"):
            continue  # wall times
        x, y = np.asarray(a.arrays[name]), np.asarray(b.arrays[name])
        nan = x.dtype.kind == "f"
        assert x.shape == y.shape and np.array_equal(x, y, equal_nan=nan), name
    assert a.status == b.status and a.meta["loop"] == b.meta["loop"]


@pytest.mark.cross_impl
def test_a_compiled_law_that_binds_the_qps_midway_is_the_run_bound_from_the_start(monkeypatch):
    # The envelope law runs in the kernel at every plant step: taken again from the start of
    # the step, its state would be integrated twice and the run would differ.
    rig = two_cable()
    limits = Limits(
        box=BoxLimit([-np.inf, 28.9], [np.inf, 29.42]),
        tension=TensionLimit([1.0, 1.0], [22.0, 22.0]),  # binds: the nearest-tension QP
    )

    def make():
        return EnvelopeController(preset="two_cable")

    midway, bound, binds, later = _runs(monkeypatch, rig, limits, make, 1.5)
    assert binds == 1 and later == 0, "bound once, at the first QP step, then kept"
    _identical(midway, bound)
    assert bound.unreachable.any(), "the QP must answer some steps"
    assert "readable_steps" not in midway.meta["loop"]
    assert_same_run(sim(rig, limits, make(), REF, 1.5, compiled=False), bound)


def test_a_python_controller_on_a_redundant_rig_binds_the_qps_midway(monkeypatch):
    rig = four_cable()
    limits = Limits(tension=TensionLimit([0.0] * 4, [12.0] * 4))  # the redundant QP binds
    midway, bound, binds, later = _runs(monkeypatch, rig, limits, ComputedTorquePD, 0.5)
    assert binds == 1 and later == 0
    _identical(midway, bound)


def test_the_qp_completion_is_compiled_from_a_copy_named_by_its_modules(monkeypatch):
    """numba keys a function's cache by its file alone: the copy compiled must change its name
    with an edit of any module compiled into it (the QPs, the tolerances they freeze in), or
    stale machine code would run."""
    stem = generate._leaf_text("study.loop.actuation")[0]
    real = generate._source
    for name in ("study.loop.actuation", "plants.kernels", "plants.tension", "plants.actuator"):
        monkeypatch.setattr(
            generate, "_source", lambda n, name=name: real(n) + (b"#" if n == name else b"")
        )
        assert generate._leaf_text("study.loop.actuation")[0] != stem, name
    monkeypatch.setattr(generate, "_source", real)
    assert generate._leaf_text("study.loop.actuation")[0] == stem


def test_the_kernels_are_named_by_the_qp_call_they_compile_in(monkeypatch):
    """The kernels compile in call_qp (study.loop.actuation): an edit of it is a new kernel."""
    from study.loop.generate import KernelConfig

    stem = generate._text(KernelConfig())[0]
    real = generate._source
    monkeypatch.setattr(
        generate, "_source", lambda n: real(n) + (b"#" if n == "study.loop.actuation" else b"")
    )
    assert generate._text(KernelConfig())[0] != stem


def test_a_qp_completion_that_does_not_compile_leaves_its_steps_to_the_readable_actuator(
    monkeypatch, capsys
):
    """A compile error of the QP completion is said once and the run goes on: the steps that
    need the QPs are the readable actuator's (never a crash nor a call of address 0)."""
    rig = four_cable()
    limits = Limits(tension=TensionLimit([0.0] * 4, [12.0] * 4))

    def broken():
        raise RuntimeError("planted compile error")

    monkeypatch.setattr(actuation, "_BOUND", {})
    monkeypatch.setattr(actuation, "address", broken)
    run = sim(rig, limits, ComputedTorquePD(), REF, 0.3)
    assert run.meta["loop"]["readable_steps"] > 0
    assert capsys.readouterr().err.count("planted compile error") == 1
    assert_same_run(sim(rig, limits, ComputedTorquePD(), REF, 0.3, compiled=False), run)


def test_a_study_that_may_need_the_qps_warms_them_before_its_workers_fork(monkeypatch):
    """The runner's warm-up binds the QP completion for a study with a redundant rig or
    tension limits (its forked workers inherit it: one compile, not one per worker), and
    not for a square rig under a box alone."""
    from study.runs.tasks import Task, warm_ups
    from study.schemas.scenario import validate_scenario

    def tasks(rig, limits):
        spec = validate_scenario(
            {
                "rig": rig,
                "limits": limits,
                "reference": {"kind": "constant", "position": [0.0, 0.8]},
                "controller": {"name": "pd"},
                "duration": 0.01,
            }
        )
        return [Task("t", spec, "s", "PD")]

    box = {"box": {"lower": [None, None], "upper": [None, 6.0]}}
    assert compiled.warm_qp not in warm_ups(tasks("two_cable", box))
    assert compiled.warm_qp in warm_ups(tasks("four_cable", box))
    tension = {"tension": {"upper": 30.0}}
    assert compiled.warm_qp in warm_ups(tasks("two_cable", tension))
    monkeypatch.setattr(actuation, "_BOUND", {})
    for fn in warm_ups(tasks("four_cable", box)):
        fn()
    assert actuation.is_bound()
