"""The Monte Carlo sweep's gate: a sweep through ``cdr-study run`` against its kernel floor.

The sweep: one-cable envelope runs, 5 s at 1 kHz, each with its own platform mass and box
(a grid of both, so that no two runs share a rig or a limit), ``records: none``. Its floor is
the same runs' kernel calls alone: the runs are split over two processes as the runner's two
workers get them, each process times only its kernel calls (the loop's compiled entry point),
and the floor is the larger of the two sums. Both are measured in the same bench run, one
after the other, so that the ratio is the machine's load's less than either number is.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["monte_carlo_study", "bench_monte_carlo"]

#: A process of the floor: loads the study, then runs its share of the runs (every other
#: run, from its offset) timing only the kernel's calls; prints the kernel seconds.
_FLOOR = r"""
import json, sys, time
from study.runs.runner import execute_run
from study.runs.tasks import Task
from study.schemas.study import load_study
import study.loop.compiled as compiled
resolved = load_study(sys.argv[1])
share = resolved.runs[int(sys.argv[2])::2]
tasks = [Task(r.id, r.spec, resolved.name, r.label, None, records="none") for r in share]
execute_run(tasks[0])  # loads the kernel: not the floor's
kernel = [0.0]
entry = compiled._entry_point
def timed(dispatcher):
    call = entry(dispatcher)
    def run(*args):
        t0 = time.perf_counter()
        out = call(*args)
        kernel[0] += time.perf_counter() - t0
        return out
    return run
compiled._entry_point = timed
for task in tasks:
    execute_run(task)
print(json.dumps({"kernel_s": kernel[0], "runs": len(tasks)}))
"""


def monte_carlo_study(n_runs: int, records: str = "none") -> dict:
    """A one-cable envelope sweep of about ``n_runs`` runs, each with its own mass (0.45-0.55
    kg) and upper z box (5.6-6.5 N, above every mass's weight)."""
    from .suite import sweep_study

    side = max(1, int(round(n_runs**0.5)))
    doc = sweep_study(4)  # the large sweep's run (one-cable lift, 5 s at 1 kHz, ENV)
    doc["scenario"]["rig"] = {"preset": "one_cable", "mass": 0.51}
    doc["scenario"]["limits"]["box"]["upper"] = [5.9]
    doc["scenario"]["reference"]["end"] = 1.5
    masses = np.linspace(0.45, 0.55, side).round(6).tolist()
    uppers = [[u] for u in np.linspace(5.6, 6.5, side).round(6).tolist()]
    doc["sweep"] = {"grid": {"rig.mass": masses, "limits.box.upper": uppers}}
    return {**doc, "name": f"monte_carlo_{side * side}", "records": records}


def _floor(path: Path) -> float:
    """The kernel seconds of the study's runs over two processes (the larger share)."""
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _FLOOR, str(path), str(i)], stdout=subprocess.PIPE, text=True
        )
        for i in (0, 1)
    ]
    outs = [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]
    return max(o["kernel_s"] for o in outs)


def _sweep(path: Path, out: Path) -> tuple[float, int, int]:
    """``cdr-study run --jobs 2 --no-report`` of the study: wall time, s, and the peaks of
    the RSS sum and of the PSS sum of the runner and its processes (workers, their group
    keepers), bytes, sampled every 0.1 s (:func:`study.bench.suite._tree_memory`)."""
    from .suite import _tree_memory

    cmd = [sys.executable, "-m", "study", "run", str(path), "--out", str(out)]
    t0 = time.perf_counter()
    proc = subprocess.Popen([*cmd, "--jobs", "2", "--no-report", "--quiet"])
    peak_rss = peak_pss = 0
    while proc.poll() is None:
        rss, pss = _tree_memory(proc.pid)
        peak_rss, peak_pss = max(peak_rss, rss), max(peak_pss, pss)
        time.sleep(0.1)
    if proc.returncode:
        raise RuntimeError(f"cdr-study run failed ({proc.returncode})")
    return time.perf_counter() - t0, peak_rss, peak_pss


def bench_monte_carlo(n_runs: int) -> list[dict]:
    """The sweep's wall time against its kernel floor (gate 1.5x) and its peak memory (gate
    1 GB, on the PSS sum), the two measured one after the other."""
    import yaml

    with tempfile.TemporaryDirectory(prefix="cdr-bench-mc-") as tmp:
        path = Path(tmp) / "mc.yaml"
        doc = monte_carlo_study(n_runs)
        path.write_text(yaml.safe_dump(doc, sort_keys=False))
        floor = _floor(path)
        wall, peak_rss, peak_pss = _sweep(path, Path(tmp) / "out")
        n = sum(1 for _ in open(Path(tmp) / "out" / "summary.csv")) - 1
        kept = len(list((Path(tmp) / "out" / "runs").glob("*.npz")))
    return [
        {
            "item": f"{n:,} one-cable 5 s envelope runs, own mass and box, records: none",
            "kernel_floor_s": floor,
            "wall_s": wall,
            "ratio": wall / floor,
            "gate": "<= 1.5x",
            # forked processes share most pages: their PSS sum is the memory used; the RSS
            # sum counts each shared page once per process (both shown)
            "peak_pss_mb": peak_pss / 2**20,
            "peak_gate": "<= 1024 MB",
            "peak_rss_sum_mb": peak_rss / 2**20,
            "records_kept": kept,
        }
    ]
