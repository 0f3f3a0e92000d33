"""Benchmarks: measured on this machine, compared in one run, written where the user says.

``cdr-study bench [--quick] [--out FILE] [--docs]`` runs every registered item and prints
Markdown (the machine, the versions and one table per item) to standard output, or writes it to
``--out FILE``; ``--docs`` regenerates ``docs/benchmarks.md`` (only then: a user's bench never
edits the docs). ``--only WORD`` runs the items whose title contains WORD. Speed is measured
here, never in timed tests.

Items are registered in :data:`BENCH_ITEMS` with the :func:`bench_item` decorator, in the order
they run; each takes ``quick`` and returns a list of row dicts (one table) or a dict of titled
tables. To add one, decorate a function in this module (or in a module imported below):

    @bench_item("My item: what it measures")
    def bench_mine(quick: bool) -> list[dict]: ...

Items include the compiled loop's gates (:mod:`study.bench.loop`): the 20 s envelope
run, compile time, the loop's overhead for a Python controller.
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path

import numpy as np

from controllers.base import Command, Controller
from controllers.registry import resolve
from plants import BoxLimit, Limits, Quintic, Sinusoid, Stack, four_cable, one_cable, two_cable

from ..loop import simulate
from .loop import bench_loop_gates

__all__ = [
    "BENCH_ITEMS",
    "bench_item",
    "run_benchmarks",
    "render_markdown",
    "write_markdown",
    "table_markdown",
]

#: The registry: title -> function(quick) returning rows (list of dicts) or titled tables.
BENCH_ITEMS: dict[str, Callable[[bool], list[dict] | dict[str, list[dict]]]] = {}
#: What a table measures, printed under its title (by the table's title), when given.
BENCH_NOTES: dict[str, str] = {}


def bench_item(title: str, note: str = ""):
    """Register a benchmark item under ``title`` (run in registration order); ``note``, if
    given, is printed under the title: what the table measures and how to read it."""

    def register(fn):
        if title in BENCH_ITEMS:
            raise ValueError(f"bench item {title!r} registered twice")
        BENCH_ITEMS[title] = fn
        if note:
            BENCH_NOTES[title] = note
        return fn

    return register


class _Idle(Controller):
    """Commands the hover wrench: measures the loop, not a controller."""

    name = "idle"

    def reset(self, ctx):
        self.w = ctx.rig.hover_wrench

    def step(self, obs):
        return Command(self.w)


def _ref(n_dof: int):
    if n_dof == 1:
        return Quintic([1.0], [1.5], 1.0, 4.0)
    return Stack((Sinusoid([0.0], [0.1], [0.2]), Quintic([0.78], [0.88], 1.0, 3.0)))


def _scenarios():
    two, four = two_cable(), four_cable()
    return {
        "two_cable": (two, Limits(box=BoxLimit([-np.inf, 28.9], [np.inf, 29.42]))),
        "four_cable": (four, Limits(box=BoxLimit([-np.inf, 28.34], [np.inf, 29.60]))),
    }


def _stats(x: np.ndarray) -> dict:
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return {"median": float(np.median(x)), "p95": float(np.percentile(x, 95)), "n": int(x.size)}


CONTROLLERS: dict[str, dict] = {
    "envelope": {},
    "mpc_linear": {},
    "mpc_tension": {},
    "mpc_nonlinear": {},
    "pid": {},
    "lqr": {"period": 0.01},
    "pd": {},
}


def bench_controllers(duration: float, repeats: int) -> list[dict]:
    """Per-step controller cost (wall time of ``step``) and whole-run wall time."""
    rows = []
    for scen, (rig, limits) in _scenarios().items():
        for name, params in CONTROLLERS.items():
            try:
                cls = resolve(name)
            except Exception as exc:  # a controller not built yet must not stop the bench
                rows.append({"item": f"{name} on {scen}", "error": str(exc)})
                continue
            steps, walls, status = [], [], ""
            for _ in range(repeats):
                ctrl = cls(params)
                t0 = time.perf_counter()
                rec = simulate(rig, limits, ctrl, _ref(rig.n_dof), duration)
                walls.append(time.perf_counter() - t0)
                steps.append(rec.solve_time)
                status = rec.status
            rows.append(
                {
                    "item": f"{name} on {scen}",
                    "period_ms": rec.meta["period"] * 1e3,
                    "step_us": _stats(np.concatenate(steps) * 1e6),
                    "run_s": _stats(np.array(walls)),
                    "rtf": duration / float(np.median(walls)),
                    "status": status,
                }
            )
    return rows


def bench_loop(duration: float, repeats: int) -> list[dict]:
    """The simulator's own per-step overhead and real-time factor, with an idle controller."""
    rows = []
    for rig in (one_cable(), two_cable(), four_cable()):
        walls = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            rec = simulate(rig, None, _Idle(), _ref(rig.n_dof), duration)
            walls.append(time.perf_counter() - t0)
        K = rec.t.size
        per_step = np.array(walls) / K * 1e6 - np.median(rec.solve_time) * 1e6
        rows.append(
            {
                "item": f"loop overhead on {rig.name}",
                "step_us": _stats(per_step),
                "rtf": duration / float(np.median(walls)),
            }
        )
    return rows


def bench_study(quick: bool) -> list[dict]:
    """Whole study: wall time with 1 and with 2 workers.

    Runs ``configs/section4b.yaml`` (``configs/examples/sweep_demo.yaml`` when that is missing)
    through :func:`study.runs.runner.run_study` into fresh temporary folders (nothing resumed, no
    report), once per worker count. ``--quick`` runs the demo sweep instead.
    """
    import tempfile

    from ..runs.runner import run_study
    from ..schemas.study import load_study

    root = Path(__file__).resolve().parents[2]
    path = root / "configs" / "section4b.yaml"
    if quick or not path.is_file():
        # The main study's cases set their own durations, which a --set on the scenario cannot
        # shorten: the quick bench measures the scaling on the small demo sweep instead.
        path = root / "configs" / "examples" / "sweep_demo.yaml"
    resolved = load_study(path, ())
    rows, walls = [], {}
    for jobs in (1, 2):
        with tempfile.TemporaryDirectory(prefix="cdr-bench-") as tmp:
            t0 = time.perf_counter()
            res = run_study(resolved, Path(tmp) / "out", jobs=jobs, progress=False)
            walls[jobs] = time.perf_counter() - t0
            # the floor: the runs' own time, shared by the workers (issue 27: <= 1.2x)
            manifest = json.loads((Path(tmp) / "out" / "manifest.json").read_text())
            own = sum(r["wall_time"] for r in manifest["runs"].values()) / jobs
            report_s = _report_seconds(Path(tmp) / "out") if jobs == 2 else None
        rows.append(
            {
                "item": f"{path.name} ({len(resolved.runs)} runs), {jobs} worker(s)",
                "wall_s": walls[jobs],
                "speedup": walls[1] / walls[jobs],
                "runs_own_s": own,
                "ratio": walls[jobs] / own,
                "gate": "<= 1.2x" if jobs == 2 else "",
                "report_s": report_s,
                "report_gate": "<= 5 s" if jobs == 2 else "",
                "statuses": ", ".join(f"{n} {s}" for s, n in sorted(res.counts().items())),
            }
        )
    return rows


def _report_seconds(results: Path) -> float:
    """Wall time of ``cdr-study report`` of the study's results folder (PDF and figures, a
    fresh process: as a user waits for it), s."""
    import subprocess
    import sys

    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "study", "report", str(results)]
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t0


def bench_envelope_run(repeats: int) -> list[dict]:
    """The issue's yardstick: a 20 s envelope-controller run at 1 kHz, whole-run wall time."""
    from controllers.envelope import EnvelopeController

    rig, limits = _scenarios()["two_cable"]
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        rec = simulate(rig, limits, EnvelopeController(preset="two_cable"), _ref(2), 20.0)
        walls.append(time.perf_counter() - t0)
    return [
        {
            "item": "envelope, two_cable, 20 s at 1 kHz (20000 steps)",
            "run_s": _stats(np.array(walls)),
            "rtf": 20.0 / float(np.median(walls)),
            "status": rec.status,
        }
    ]


def _durations(quick: bool) -> tuple[float, int]:
    """Simulated seconds per run and repeats."""
    return (3.0, 1) if quick else (10.0, 3)


# ---------------------------------------------------------------------------- the registry
# One decorated function per item, in the order they run. Keep each registration to its own
# small block so that branches adding items merge without conflicts.


@bench_item("Simulator")
def _item_simulator(quick: bool) -> list[dict]:
    duration, repeats = _durations(quick)
    return bench_loop(duration, repeats) + bench_envelope_run(repeats)


@bench_item("Controllers (per control step)")
def _item_controllers(quick: bool) -> list[dict]:
    return bench_controllers(*_durations(quick))


@bench_item("MPC")
def _item_mpc(quick: bool) -> dict[str, list[dict]]:
    from .mpc import bench_mpc

    return bench_mpc(quick=quick)


MPC_STEP_NOTE = (
    "The linear MPC of configs/section4b.yaml on its two-cable case two_printed (the printed "
    "z box, its reference, 10 ms, N = 30, frozen weights): the two rows the study runs "
    "(condensed QP, exact active set) and the same QP on OSQP, condensed and sparse. "
    "`step_median_us` is the median wall time of `step` in the simulation loop, "
    "`solve_median_us` the median of the QP solver's call alone in the same run (the active "
    "set's `BoxQP.solve`, or OSQP's `solve()`), `outside_us` their difference (the QP's "
    "vectors, OSQP's `warm_start` and `update`, the warm start's shift, the command). The "
    "gate (issue 27) is the ratio of the medians, `step_over_solve <= 1.5`, on the rows the "
    "study runs; the OSQP rows are for comparison."
)


@bench_item(
    "MPC step against its QP solve (issue 27's gate: step <= 1.5x solve)", note=MPC_STEP_NOTE
)
def _item_mpc_step(quick: bool) -> list[dict]:
    from .mpc import bench_mpc_step

    return bench_mpc_step(quick=quick)


@bench_item("Whole study: wall time with 1 and with 2 workers")
def _item_study(quick: bool) -> list[dict]:
    return bench_study(quick)


@bench_item("Compiled loop: 20 s envelope run, compile time, Python-controller overhead")
def _item_loop_gates(quick: bool) -> list[dict]:
    return bench_loop_gates(quick)


# ---------------------------------------------------------------------------- running
def run_benchmarks(
    quick: bool = False,
    only: str | None = None,
    extra: dict[str, Callable[[bool], list[dict] | dict[str, list[dict]]]] | None = None,
) -> dict:
    """Run the registered items (those whose title contains ``only``, if given).

    ``extra`` adds items after the registered ones (the CLI adds the report's timing, so that
    study does not import reports). Returns ``{"machine", "quick", "sections": {title: rows}}``.
    An item that fails becomes a one-row table with its error, so one broken item never loses
    the others.
    """
    sections: dict[str, list[dict]] = {}
    for title, fn in {**BENCH_ITEMS, **(extra or {})}.items():
        if only and only.lower() not in title.lower():
            continue
        try:
            out = fn(quick)
        except Exception as exc:  # a missing optional piece must not stop the bench
            out = [{"item": title, "error": f"{type(exc).__name__}: {exc}"}]
        if isinstance(out, dict):
            sections.update(out)
        else:
            sections[title] = out
    return {"machine": _machine(), "quick": quick, "sections": sections}


def _machine() -> dict:
    versions = {}
    for dist in (
        "cdr-study",
        "numpy",
        "scipy",
        "osqp",
        "casadi",
        "qpsolvers",
        "clarabel",
        "do-mpc",
    ):
        try:
            versions[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    try:
        import os

        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = None
    return {
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cores": cores,
        "versions": versions,
    }


def _fmt(v) -> str:
    if isinstance(v, dict) and "median" in v:
        return f"{v['median']:.4g} / {v['p95']:.4g}"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def table_markdown(rows: list[dict]) -> str:
    """Rows (dicts) as one Markdown table; the columns are the union of the keys, in order."""
    cols: list[str] = []
    for r in rows:
        cols += [c for c in r if c not in cols]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(c, "")) for c in cols) + " |")
    return "\n".join(lines)


def render_markdown(result: dict) -> str:
    """The benchmark result as Markdown (median / p95 where a cell is a distribution)."""
    m = result["machine"]
    lines = [
        "# Benchmarks",
        "",
        "Written by `cdr-study bench" + (" --quick" if result["quick"] else "") + "`; "
        "do not edit by hand. Cells with two numbers are median / p95 over repeats. Measured "
        "on a shared machine: other processes' load shows in the p95 columns.",
        "",
        f"- date: {m['date']}",
        f"- machine: {m['platform']}, {m['processor']}, {m['cores']} cores, Python {m['python']}",
        "- versions: " + ", ".join(f"{k} {v}" for k, v in m["versions"].items()),
        "",
    ]
    for title, rows in result["sections"].items():
        note = BENCH_NOTES.get(title)
        lines += [f"## {title}", ""] + ([note, ""] if note else []) + [table_markdown(rows), ""]
    return "\n".join(lines)


def write_markdown(result: dict, path: str | Path) -> Path:
    """Write :func:`render_markdown` to ``path`` atomically (folders created)."""
    from ..core.resultsio import atomic_write

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(path, render_markdown(result))


# ---------------------------------------------------------------------------- a large sweep
def _tree_rss(pid: int) -> int:
    """Resident memory of ``pid`` and all its descendants, bytes (0 once it is gone)."""
    return _tree_memory(pid)[0]


def _tree_memory(pid: int) -> tuple[int, int]:
    """``(RSS, PSS)`` of ``pid`` and all its descendants, bytes.

    The RSS sum counts every page a forked worker shares with its parent (the loaded
    kernels, the libraries) once per process; the PSS (proportional set size, Linux's
    ``smaps_rollup``) counts a shared page's share in each, so its sum is the memory the
    tree uses. Where ``smaps_rollup`` is missing the PSS is the RSS.
    """
    import os

    rss = pss = 0
    todo = [pid]
    while todo:
        p = todo.pop()
        try:
            with open(f"/proc/{p}/statm") as fh:
                own = int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
            rss += own
            pss += _pss(p, own)
            for task in os.listdir(f"/proc/{p}/task"):
                with open(f"/proc/{p}/task/{task}/children") as fh:
                    todo += [int(c) for c in fh.read().split()]
        except (OSError, ValueError):
            continue
    return rss, pss


def _pss(pid: int, rss: int) -> int:
    """The proportional set size of ``pid``, bytes (``rss`` where Linux does not say it)."""
    try:
        with open(f"/proc/{pid}/smaps_rollup") as fh:
            for line in fh:
                if line.startswith("Pss:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError):
        pass
    return rss


def sweep_study(n_cases: int) -> dict:
    """A one-cable envelope sweep of ``n_cases`` runs, 5 s at 1 kHz each (Limit 1, quintic lift).

    The grid crosses the lift's end height with the envelope's lam1 (both sides), so that
    every run is a different run of the same law.
    """
    side = max(1, int(round(n_cases**0.5)))
    other = -(-n_cases // side)
    ends = np.linspace(1.2, 1.5, side).round(6).tolist()
    lams = np.linspace(1.0, 4.0, other).round(6).tolist()
    return {
        "name": f"bench_sweep_{side * other}",
        "scenario": {
            "rig": "one_cable",
            "limits": {"box": {"lower": [None], "upper": [5.2]}},
            "reference": {"kind": "quintic", "start": 0.5, "end": 1.5, "t0": 1.0, "t1": 3.05},
            "duration": 5.0,
            "dt": 0.001,
        },
        "controllers": [{"name": "envelope", "label": "ENV", "params": {"preset": "one_cable"}}],
        "sweep": {
            "grid": {"reference.end": ends, "controller.params.lam1_plus": lams},
        },
    }


def bench_sweep(n_cases: int, jobs: int = 2) -> list[dict]:
    """``cdr-study run`` of :func:`sweep_study` on ``jobs`` workers: wall time and peak memory.

    The run is a subprocess (a fresh results folder, no report); its memory is the resident
    set of the runner and its workers together, sampled every 0.1 s, and the largest single
    process (``getrusage`` of the children); the disk, the mean size of a run's record.
    """
    import resource
    import subprocess
    import sys
    import tempfile

    import yaml

    with tempfile.TemporaryDirectory(prefix="cdr-bench-sweep-") as tmp:
        doc = sweep_study(n_cases)
        path = Path(tmp) / "sweep.yaml"
        path.write_text(yaml.safe_dump(doc, sort_keys=False))
        cmd = [sys.executable, "-m", "study", "run", str(path), "--out", str(Path(tmp) / "out")]
        cmd += ["--jobs", str(jobs), "--no-report", "--quiet"]
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        peak = 0
        while proc.poll() is None:
            peak = max(peak, _tree_rss(proc.pid))
            time.sleep(0.1)
        wall = time.perf_counter() - t0
        err = proc.stderr.read()
        if proc.returncode:
            raise RuntimeError(f"cdr-study run failed ({proc.returncode}): {err[-500:]}")
        largest = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
        records = list((Path(tmp) / "out" / "runs").glob("*.npz"))
        disk = sum(p.stat().st_size for p in records) / max(1, len(records))
        import csv

        with open(Path(tmp) / "out" / "summary.csv", newline="") as fh:
            statuses: dict[str, int] = {}
            for row in csv.DictReader(line for line in fh if not line.startswith("#")):
                statuses[row["status"]] = statuses.get(row["status"], 0) + 1
    n = sum(statuses.values())
    return [
        {
            "item": f"{n} cases x 5 s at 1 kHz, one_cable envelope, cdr-study run --jobs {jobs}",
            "wall_s": wall,
            "per_case_ms": wall / n * 1e3,
            "peak_rss_mb": peak / 2**20,
            "largest_process_mb": largest / 2**20,
            "record_mb_per_run": disk / 1e6,
            "statuses": ", ".join(f"{c} {s}" for s, c in sorted(statuses.items())),
        }
    ]


@bench_item("Large sweep: 10,000 one-cable envelope runs through cdr-study run, 2 workers")
def _item_sweep(quick: bool) -> list[dict]:
    return bench_sweep(500 if quick else 10_000)


def bench_load(n_cases: int) -> dict:
    """``load_study`` of :func:`sweep_study` from a file: what ``cdr-study run`` spends in the
    parent before any worker starts (every run validated and built, the set-up and workspace
    checks within their budgets)."""
    import tempfile

    import yaml

    from ..schemas.study import load_study

    load_study(sweep_study(4))  # imports and first-use costs are not the load's
    with tempfile.TemporaryDirectory(prefix="cdr-bench-load-") as tmp:
        path = Path(tmp) / "sweep.yaml"
        path.write_text(yaml.safe_dump(sweep_study(n_cases), sort_keys=False))
        cpu, t0 = time.process_time(), time.perf_counter()
        n = len(load_study(path).runs)
        wall, cpu = time.perf_counter() - t0, time.process_time() - cpu
    return {
        "item": f"load_study of {n:,} one-cable envelope runs",
        "wall_s": wall,
        "per_run_ms": wall / n * 1e3,
        "cpu_per_run_ms": cpu / n * 1e3,
    }


@bench_item("Monte Carlo sweep: 10,000 runs, records: none, against the kernel floor (issue 27)")
def _item_monte_carlo(quick: bool) -> list[dict]:
    from .montecarlo import bench_monte_carlo

    return bench_monte_carlo(1_000 if quick else 10_000)


@bench_item("Study load: load_study of the large sweep (issue 14's gate: <= 0.5 ms a run)")
def _item_load(quick: bool) -> list[dict]:
    return [bench_load(n) for n in ((1_000,) if quick else (1_000, 10_000))]


# ---------------------------------------------------------------------------- a record file
def bench_record(repeats: int) -> list[dict]:
    """``Record.save``, ``Record.load`` and ``Record.read_meta`` of one run of the large sweep
    (5 s, 5000 plant steps): wall time a call, ms (median and 95th percentile over ``repeats``),
    mean CPU time a call, and the file's size.

    Each save writes a new file, as a sweep's workers do (replacing a file costs the freeing of
    the old one's pages too); the files are removed in rounds of 100, outside the timing.
    """
    import os
    import tempfile

    from ..core.record import Record
    from ..runs.tasks import run_scenario
    from ..schemas.study import load_study

    study = load_study(sweep_study(4))
    run = study.runs[0]
    meta = {"run_id": run.id, "study": study.name, "label": run.label}
    rec = run_scenario(run.spec, meta=meta, checked=True)
    rows = []
    with tempfile.TemporaryDirectory(prefix="cdr-bench-record-") as tmp:
        path = rec.save(Path(tmp) / "r.npz", sync=False)

        def timed(call, n: int) -> tuple[list[float], list[float]]:
            wall, cpu = [], []
            for i in range(n):
                c0, t0 = time.process_time(), time.perf_counter()
                call(i)
                wall.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
            return wall, cpu

        def saves(n: int) -> tuple[list[float], list[float]]:
            wall, cpu = [], []
            for start in range(0, n, 100):
                k = min(100, n - start)
                w, c = timed(lambda i: rec.save(Path(tmp) / f"s{i}.npz", sync=False), k)
                wall, cpu = wall + w, cpu + c
                for i in range(k):
                    os.unlink(Path(tmp) / f"s{i}.npz")
            return wall, cpu

        saves(20)  # first-use costs (header caches, imports) are not a record's
        calls = {
            "save": saves,
            "load": lambda n: timed(lambda i: Record.load(path), n),
            "read_meta": lambda n: timed(lambda i: Record.read_meta(path), n),
        }
        for what, measure in calls.items():
            wall, cpu = measure(repeats)
            s = _stats(np.array(wall) * 1e3)
            rows.append(
                {
                    "item": f"Record.{what}, one-cable envelope, 5000 steps",
                    "median_ms": s["median"],
                    "p95_ms": s["p95"],
                    "cpu_mean_ms": float(np.mean(cpu) * 1e3),
                    "n": s["n"],
                    "file_mb": path.stat().st_size / 1e6,
                }
            )
    return rows


@bench_item("Record file: save, load, read_meta of a large-sweep run (gate: save <= 1.5 ms)")
def _item_record(quick: bool) -> list[dict]:
    return bench_record(100 if quick else 1000)


# ---------------------------------------------------------------------------- start-up
#: The console script's own call (``[project.scripts]`` in pyproject.toml), run as ``-c`` so
#: that the bench times the tree it runs from, installed or not.
_CLI = "import sys; from study.cli import main; sys.exit(main())"

#: What is timed: label -> (arguments after the interpreter, goal as a multiple of numpy's).
STARTUP_COMMANDS: dict[str, tuple[tuple[str, ...], float | None]] = {
    'python -c "import numpy"': (("-c", "import numpy"), None),
    "cdr-study --version": (("-c", _CLI, "--version"), 2.0),
    "cdr-study list": (("-c", _CLI, "list"), 3.0),
}


def bench_startup(repeats: int) -> list[dict]:
    """Wall time of a fresh process for each of :data:`STARTUP_COMMANDS`, side by side.

    Each command runs ``repeats`` times, the commands taking turns (one round each at a time)
    so that a change in the machine's load falls on all of them alike; the ratio is each
    median over ``import numpy``'s, the floor any command of this package pays.
    """
    import os
    import subprocess
    import sys

    root = str(Path(__file__).resolve().parents[2])
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, (root, os.environ.get("PYTHONPATH")))),
    }
    walls: dict[str, list[float]] = {label: [] for label in STARTUP_COMMANDS}
    for _ in range(repeats + 1):  # round 0 warms the file cache and is not counted
        for label, (args, _goal) in STARTUP_COMMANDS.items():
            t0 = time.perf_counter()
            subprocess.run([sys.executable, *args], env=env, capture_output=True, check=True)
            walls[label].append(time.perf_counter() - t0)
    base = float(np.median(walls['python -c "import numpy"'][1:]))
    rows = []
    for label, (_args, goal) in STARTUP_COMMANDS.items():
        s = _stats(np.array(walls[label][1:]) * 1e3)
        ratio = s["median"] / 1e3 / base
        rows.append(
            {
                "item": label,
                "wall_ms": s,
                "x_numpy": ratio,
                "goal": f"<= {goal:g}x" if goal else "",
                "met": ("yes" if ratio <= goal else "no") if goal else "",
            }
        )
    return rows


@bench_item("Start-up: a fresh process's wall time against import numpy (issue 23)")
def _item_startup(quick: bool) -> list[dict]:
    return bench_startup(5 if quick else 21)
