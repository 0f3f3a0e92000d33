"""The first run says that it compiles the kernels, for about how long, and states it apart.

A cold compile takes tens of seconds per configuration: the decision (is this configuration's
kernel in numba's disk cache) is checked for real in a fresh process with empty caches, and the
line and the run's ending with the cache check mocked.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from scenarios import tiny_study

from plants import compile_note
from study.cli import main
from study.loop import generate, warmup
from study.loop.generate import KernelConfig
from study.runs.console import counts_line

ROOT = Path(__file__).resolve().parents[1]
LINE = "compiling the simulation kernels (first run only, ~"
CONFIG = ROOT / "configs" / "section4a" / "one_cable_limit2.yaml"


@pytest.fixture
def fresh(monkeypatch):
    """This process as one that has not loaded any kernel nor said the line yet (restored
    after the test)."""
    monkeypatch.setitem(warmup._STATE, "announced", False)
    monkeypatch.setitem(warmup._STATE, "said", set())
    monkeypatch.setattr(generate, "_LOADED", {})


def _cold(monkeypatch):
    """The cache check answering "not cached"; the compile does happen (the kernels are cached
    for real, so it takes milliseconds: the 'compile' is then that)."""
    monkeypatch.setattr(warmup, "is_cached", lambda kernel: False)
    monkeypatch.setattr(warmup, "busy_factor", lambda: 1.0)  # an idle machine's estimate


POINT = warmup.CONFIG_COMPILE_S["plants.point_kernel"]
SHARED = warmup.SHARED_COMPILE_S
#: The line before a point-mass kernel with a controller in Python compiles, the shared
#: kernels with it (the first compile on a machine) or not.
FIRST = warmup.config_line(KernelConfig(), 1.0, True)
LATER = warmup.config_line(KernelConfig(), 1.0, False)


def _said_compiles(lines: list[str]) -> bool:
    """Said once: the first kernel with the shared ones, or the shared kernels' line (the
    load-time workspace check calls them first) and then the kernel's own."""
    shared = warmup.compile_line(SHARED + warmup.QP_COMPILE_S, "the tension distribution's kernels")
    kernel = "compiling a simulation kernel (point mass, "
    own = [ln for ln in lines if ln.startswith(kernel)]
    if len(own) != 1 or len(lines) > 2:
        return False
    # the shared part said with the kernel or before it
    seconds = POINT + SHARED if len(lines) == 1 else POINT
    estimate = "~" + warmup.compile_line(seconds).rsplit("~", 1)[1]  # rounded as the line is
    return own[0].endswith(estimate) and (len(lines) == 1 or lines[0] == shared)


def test_the_estimate_is_a_constant_per_plant_kind():
    assert warmup.compile_estimate(KernelConfig()) == POINT + SHARED
    assert warmup.compile_estimate(KernelConfig(), shared=False) == POINT
    rigid = KernelConfig(plant="plants.rigid_kernels")
    assert warmup.compile_estimate(rigid, shared=False) == warmup.CONFIG_COMPILE_S[rigid.plant]
    assert warmup.compile_estimate(KernelConfig(plant="x"), shared=False) == warmup.OTHER_COMPILE_S
    assert warmup.compile_estimate(KernelConfig(), busy=3.0, shared=False) == 3 * POINT  # loaded
    assert warmup.compile_estimate(KernelConfig(), busy=0.2, shared=False) == POINT  # >= idle
    line = "compiling a simulation kernel (point mass, controller in Python)"
    assert FIRST == f"{line} (first run only, ~20 s)"
    assert warmup.busy_factor() >= 1.0


def test_the_line_and_the_note():
    assert warmup.compile_line(57.6) == f"{LINE}60 s)"
    assert warmup.compile_line(21.0) == f"{LINE}20 s)"
    assert warmup.compile_line(3.4) == f"{LINE}3 s)"
    assert warmup.compile_line(0.2) == f"{LINE}1 s)"
    assert warmup.compiling_note(52.4) == " (plus 52 s compiling the kernels once)"
    assert warmup.compiling_note(0.0) == ""


def test_the_run_ending_states_the_compile_apart():
    line = counts_line("demo", {"ok": 93}, 0, 93.5, 52.0)
    assert line == "demo: 93 runs (93 ok), 0 resumed, 41.5 s (plus 52 s compiling the kernels once)"
    assert counts_line("demo", {"ok": 3}, 0, 4.0) == "demo: 3 runs (3 ok), 0 resumed, 4.0 s"
    assert counts_line("demo", {"ok": 3}, 0, 4.0, 9.0).endswith(", 4.0 s")  # not more than all


def test_a_kernel_holds_only_its_configurations_components():
    """A point-mass study's kernel imports the point mass's stages, never the rigid
    platform's or the winches' (so it never compiles them); two configurations are two
    generated files."""
    _, point = generate._text(KernelConfig())
    _, rigid = generate._text(KernelConfig(plant="plants.rigid_kernels"))
    assert "from plants.point_kernel import step as plant_step" in point
    assert "rigid_kernels" not in point and "driven_kernel" not in point
    assert "from plants.rigid_kernels import step as plant_step" in rigid
    env = KernelConfig(law="controllers.envelope_kernel:envelope_law")
    assert generate._text(KernelConfig())[0] != generate._text(env)[0]


def test_an_empty_cache_is_seen_as_one_to_compile(tmp_path):
    """In a fresh process with numba's cache and the kernels' folder empty (nothing compiled),
    and in one that finds the kernel compiled before."""
    env = {
        **os.environ,
        "NUMBA_CACHE_DIR": str(tmp_path / "numba"),
        "CDR_STUDY_KERNEL_DIR": str(tmp_path / "kernels"),
        "PYTHONPATH": os.pathsep.join(filter(None, (str(ROOT), os.environ.get("PYTHONPATH")))),
    }
    code = (
        "from study.loop import generate, warmup; c = generate.KernelConfig(); "
        "print(warmup.is_cached(generate.load(c)))"
    )
    run = lambda: subprocess.run(  # noqa: E731
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert run().stdout.strip() == "False"
    assert warmup.is_cached(generate.kernel_for(KernelConfig()))  # this process's (cached)


def test_warming_says_it_compiles_only_on_a_cache_miss(fresh, monkeypatch, capsys):
    warm = [lambda: generate.kernel_for(KernelConfig(), warmup.announce_config)]
    assert warmup.warm_kernels(warm) == 0.0  # cached: loaded, nothing said
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(generate, "_LOADED", {})
    _cold(monkeypatch)
    assert warmup.warm_kernels(warm) > 0.0
    assert capsys.readouterr().err == FIRST + "\n"
    monkeypatch.setattr(generate, "_LOADED", {})
    assert warmup.warm_kernels(warm) > 0.0  # said once per configuration
    assert capsys.readouterr().err == ""


def test_simulate_says_it_compiles_first_and_states_the_run_apart(
    fresh, monkeypatch, tmp_path, capsys
):
    _cold(monkeypatch)
    # numba's clock of compiles (the kernels are cached for real: their load is no compile):
    # 3 s of compiles during the run
    clock = iter([0.0, 3.0])
    monkeypatch.setattr(compile_note, "compile_seconds", lambda: next(clock))
    assert main(["simulate", str(CONFIG), "--out", str(tmp_path / "r.npz")]) == 0
    captured = capsys.readouterr()
    lines = captured.err.splitlines()  # stderr, not a terminal
    assert _said_compiles(lines), lines
    last = captured.out.splitlines()[-1]
    assert last.startswith("  run in ") and last.endswith(" (plus 3 s compiling the kernels once)")


def test_simulate_on_a_warm_cache_says_nothing_of_compiling(fresh, tmp_path, capsys):
    assert main(["simulate", str(CONFIG), "--out", str(tmp_path / "r.npz")]) == 0
    captured = capsys.readouterr()
    assert "compil" not in captured.err + captured.out


def test_run_says_it_compiles_before_the_runs(fresh, monkeypatch, tmp_path, capsys):
    _cold(monkeypatch)
    out = tmp_path / "out"
    assert main(["run", tiny_study(tmp_path), "--out", str(out), "--no-report", "--jobs", "1"]) == 0
    captured = capsys.readouterr()
    err = captured.err.splitlines()
    # once, at load (the workspace check comes first) or before the runs, a terminal or not
    assert _said_compiles([ln for ln in err if ln.startswith("compiling")]), err
    assert err[-1].startswith("compiling") or err[0].startswith("compiling"), err
    counts = next(ln for ln in captured.out.splitlines() if ln.startswith("tiny: 1 runs"))
    assert counts.endswith(" s compiling the kernels once)")


def test_a_step_before_the_warm_up_says_it_first_and_once(fresh, monkeypatch, capsys):
    """A rigid platform's workspace check at load calls the compiled QPs before the runner's
    warm-up: the line comes before them, and the warm-up does not say it again."""
    _cold(monkeypatch)
    warmup.announce_compile()
    warmup.announce_compile()
    shared = warmup.compile_line(SHARED + warmup.QP_COMPILE_S, "the tension distribution's kernels")
    assert capsys.readouterr().err == shared + "\n"
    warm = [lambda: generate.kernel_for(KernelConfig(), warmup.announce_config)]
    assert warmup.warm_kernels(warm) > 0.0
    assert capsys.readouterr().err == LATER + "\n"  # its own part only: the shared were said


def test_the_workspace_check_announces_before_it_runs(fresh, monkeypatch):
    from study.schemas import scenario

    calls = []
    monkeypatch.setattr(warmup, "announce_compile", lambda: calls.append("announce"))
    monkeypatch.setattr(scenario, "_WORKSPACE_CACHE", {})
    monkeypatch.setattr("plants.workspace.limits_warnings", lambda *a: calls.append("check") or [])
    spec, _ = scenario.load_scenario(CONFIG)
    spec.workspace_warnings(None, None, None)
    assert calls[-2:] == ["announce", "check"]


def test_the_kernel_folder_keeps_one_kernel_per_configuration(tmp_path, monkeypatch):
    """A kernel made from other sources (an edit, an upgrade) is removed with its numba cache
    files when its configuration's new one is written; other configurations' stay."""
    monkeypatch.setenv("CDR_STUDY_KERNEL_DIR", str(tmp_path))
    stem, _ = generate._text(KernelConfig())
    prefix = stem[: stem.rindex("_") + 1]
    (tmp_path / "__pycache__").mkdir()
    stale = tmp_path / f"{prefix}0123456789abcdef.py"
    cached = tmp_path / "__pycache__" / f"{stale.stem}.advance-1.py311.nbi"
    other = tmp_path / "advance_ffffffffff_0123456789abcdef.py"
    for f in (stale, cached, other):
        f.write_text("")
    generate.load(KernelConfig())
    assert (tmp_path / f"{stem}.py").is_file()
    assert not stale.exists() and not cached.exists() and other.exists()


def test_the_runner_warms_only_the_packages_controllers():
    """The warm-up runs in the runner's own process: a user's controller (which may hang, exit
    or raise anything there) never runs in it; its kernel compiles in its worker."""
    from types import SimpleNamespace

    from study.runs.tasks import warm_ups
    from study.schemas.scenario import validate_scenario

    def task(name):
        doc = {"rig": "one_cable", "reference": {"kind": "constant", "position": 1.0},
               "duration": 0.01, "controller": {"name": name}}  # fmt: skip
        return SimpleNamespace(scenario=validate_scenario(doc))

    user = "fault_controllers:InterruptInWorker"
    assert len(warm_ups([task(user)])) == 0
    assert len(warm_ups([task("pd"), task(user), task("pd")])) == 1
