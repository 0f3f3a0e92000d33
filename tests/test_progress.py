"""The progress bar moves per finished run, though the workers return their runs per chunk.

The runner reads the board the workers write at the start of each run (which run of the chunk
is going on); nothing more crosses the processes. The first test lets each run of a chunk
finish only once the runner has reported the one before it, so it passes only if progress is
reported within a chunk, run by run (no timing is measured).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from study.runs import runner
from study.schemas.study import load_study

#: Longest a gated run waits for its gate (s): far more than a poll of the board takes.
GATE_WAIT = 30.0


@dataclass(frozen=True)
class GatedTask:
    id: str
    gate: str | None  # a file that must exist before the run ends (None: no wait)
    steps: int = 1  # tiny: many runs fit in one chunk


def gated_run(task: GatedTask) -> str:
    """A worker's "run": wait for its gate file, then return its id."""
    if task.gate is not None:
        end = time.monotonic() + GATE_WAIT
        while not Path(task.gate).exists():
            if time.monotonic() > end:
                raise TimeoutError(f"{task.id}: the runner never reported the run before it")
            time.sleep(0.002)
    return task.id


def test_progress_is_reported_per_run_within_a_chunk(tmp_path):
    n, gated = 40, 10  # 40 tasks on one worker: the first chunk is a fair share, 10 runs
    tasks = [
        GatedTask(f"t{i}", str(tmp_path / f"go{i}") if 0 < i < gated else None) for i in range(n)
    ]
    seen: list[int] = []

    def progress(finished_in_flight: int) -> None:
        if not seen or seen[-1] != finished_in_flight:
            seen.append(finished_in_flight)
        # run k of the first chunk may end once the runner reports the k before it finished
        (tmp_path / f"go{finished_in_flight}").touch()

    out = list(runner._run_local(tasks, 1, gated_run, timeout=None, progress=progress))
    assert out == [t.id for t in tasks], out  # none failed (a gate never opened)
    # 1, 2, ..., 9 finished in the chunk, one run at a time (0 too if looked at early)
    assert [v for v in seen if v > 0][: gated - 1] == list(range(1, gated)), seen


def test_no_progress_callback_no_polling(tmp_path):
    # Without a bar, the runner waits for chunks as before (nothing is called).
    tasks = [GatedTask(f"t{i}", None) for i in range(12)]
    out = list(runner._run_local(tasks, 2, gated_run, timeout=None, progress=None))
    assert sorted(out) == sorted(t.id for t in tasks)


class FakeBar:
    def __init__(self, total: int, n: int = 0):
        self.total, self.n, self.updates = total, n, []

    def update(self, k: int) -> None:
        self.updates.append(k)
        self.n += k


def test_bar_count_adds_the_runs_in_flight_and_never_moves_back():
    bar = FakeBar(10, n=2)
    count = runner._BarCount(bar, 2)  # 2 resumed
    count.in_flight(3)
    assert bar.n == 5
    # the chunk returns: it leaves the in-flight count before its 3 results arrive
    count.in_flight(0)
    assert bar.n == 5
    for _ in range(3):
        count.received_one()
    assert bar.n == 5 and bar.updates == [3]
    count.in_flight(4)
    count.received_one()  # a result of a chunk counted in flight a moment ago
    assert bar.n == 10  # capped at the total
    count.in_flight(9)
    assert bar.n == 10
    runner._BarCount(None, 0).in_flight(3)  # no bar: nothing to move


def test_run_study_hands_the_bar_to_the_local_executor(tmp_path, monkeypatch):
    got = {}
    real = runner._run_local

    def spy(tasks, jobs, fn, timeout, progress=None):
        got["progress"] = progress
        return real(tasks, jobs, fn, timeout, progress)

    monkeypatch.setattr(runner, "_run_local", spy)
    doc = {
        "name": "bar",
        "scenario": {
            "rig": "one_cable",
            "reference": {"kind": "constant", "position": 1.0},
            "controller": {"name": "pd"},
            "duration": 0.02,
        },
        "sweep": {"grid": {"controller.params.kp": [100.0, 200.0, 300.0]}},
    }
    runner.run_study(load_study(doc), tmp_path / "on", jobs=1, progress=True)
    assert callable(got["progress"])
    runner.run_study(load_study(doc), tmp_path / "off", jobs=1, progress=False)
    assert got["progress"] is None  # no bar, no polling of the board
