"""What ``cdr-study run`` says as it goes: compile time, notes at load, failure lines, the bar.

Each test is written against a problem a new user met: the last line left out the compiles of
the load (the tension distribution's and an MPC's kernels), a note did not name the case it
was about, a failure line was cut inside a number, the bar's failure count lagged one behind
the failure line written above it.
"""

from __future__ import annotations

import numpy as np
import yaml
from scenarios import tiny_study

from plants import compile_note
from study.cli import main
from study.runs import console, runner
from study.runs.demand import DemandBook
from study.runs.tasks import Result
from study.schemas import scenario as scenario_mod
from study.schemas.study import load_study


def test_compile_seconds_count_real_compiles_only():
    import numba

    compile_note.track_compiles()
    compile_note.track_compiles()  # a second call adds no second timer
    before = compile_note.compile_seconds()

    @numba.njit(cache=False)
    def affine(x):
        return 2.0 * x + 1.0

    assert affine(1.0) == 3.0  # compiles (float64)
    once = compile_note.compile_seconds()
    assert once > before
    assert affine(2.0) == 5.0  # the same signature: no compile
    assert compile_note.compile_seconds() == once
    assert affine(np.int64(3)) == 7.0  # a new signature compiles
    assert compile_note.compile_seconds() > once


def test_the_last_line_counts_the_compiles_of_the_load(tmp_path, monkeypatch, capsys):
    # As if the load's checks had compiled for 5 s (the clock of numba's compiles says so
    # from the load on; the loop's kernels are cached, so the pass compiles nothing).
    monkeypatch.setattr(compile_note, "compile_seconds", lambda: 5.0)
    out = tmp_path / "out"
    assert main(["run", tiny_study(tmp_path), "--out", str(out), "--no-report", "--jobs", "1"]) == 0
    counts = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("tiny: "))
    assert counts.endswith(" s (plus 5 s compiling the kernels once)"), counts


def test_the_note_of_a_run_cut_mid_move_names_its_case(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(scenario_mod, "_WARNED", set())
    doc = {
        "name": "cut",
        "scenario": {
            "rig": "one_cable",
            "reference": {"kind": "quintic", "start": 0.5, "end": 0.6, "t0": 0.1, "t1": 3.0},
            "duration": 1.0,
        },
        "controllers": [{"name": "pd"}],
        "sweep": {
            "cases": [{"label": "short", "set": {}}, {"label": "long", "set": {"duration": 3.5}}]
        },
    }
    path = tmp_path / "cut.yaml"
    path.write_text(yaml.safe_dump(doc))
    load_study(path)
    notes = [ln for ln in capsys.readouterr().err.splitlines() if "last move" in ln]
    assert len(notes) == 1, notes
    assert "runs of 1 s (case short) end before the reference's last move" in notes[0]
    # cut in every case (they set a gain): one note, no case named
    monkeypatch.setattr(scenario_mod, "_WARNED", set())
    doc["sweep"]["cases"] = [
        {"label": f"kp{k}", "set": {"controller.params.kp": float(k)}} for k in (100, 200, 300)
    ]
    path.write_text(yaml.safe_dump(doc))
    load_study(path)
    notes = [ln for ln in capsys.readouterr().err.splitlines() if "last move" in ln]
    assert notes == [
        f"note: {path}: runs of 1 s end before the reference's last move does (t=3 s): "
        "recovery and settling after it are not measured"
    ], notes


def test_a_long_reason_is_cut_at_a_space_not_inside_a_number():
    text = "t=0.26 s: platform left the frame at [-0.585536, 0.595873] (frame [-0.5554, 0.0] .. m)"
    for width in range(30, len(text)):  # every word is shorter than half of these
        cut = console._cut(text, width)
        assert len(cut) <= width and cut.endswith("...")
        kept = cut[:-3]
        assert text.startswith(kept) and text[len(kept)] in " ,;:", (width, cut)
    assert console._cut(text, len(text)) == text


class _Bar:
    """A progress bar that records what it is asked to show, in order."""

    total, n = 10, 0

    def __init__(self):
        self.shown: list[tuple[str, str]] = []
        self.postfix = ""

    def set_postfix_str(self, text, refresh=True):
        self.postfix = text

    def write(self, line):
        self.shown.append(("line", self.postfix))  # the bar is drawn again under the line

    def update(self, k):
        self.n += k
        self.shown.append(("update", self.postfix))


def test_the_bar_counts_a_failure_when_it_names_it(tmp_path):
    resolved = load_study(yaml.safe_load(open(tiny_study(tmp_path))))
    (tmp_path / "o" / "runs").mkdir(parents=True)
    p = runner._Pass(resolved, tmp_path / "o", DemandBook(), {}, {})
    run = resolved.runs[0]
    bar = _Bar()
    res = Result(run.id, None, "diverged", "t=0.2 s: the platform left the frame", 0.1, {})
    runner._receive(p, iter([res]), bar, runner._BarCount(bar, 0))
    assert bar.shown == [("line", "failed 1"), ("update", "failed 1")]
