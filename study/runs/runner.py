"""Running a resolved study: executors, the results folder, resume, lock, timeouts, summary.

Results layout under the output folder::

    config.resolved.yaml   the study after extends and --set (itself a valid study file)
    demand.json            the demand check of each distinct (rig, limits, reference, timing)
    manifest.json          versions, git commit, host, start/end, per-run status and wall time,
                           the runs merged into another case's (no run of their own there)
    runs/<run id>.npz      one Record per run (written atomically by Record.save); with the
                           study's ``records: failed`` only the runs that did not end ok,
                           with ``records: none`` none (the summary has every run's row)
    journal.jsonl          while a pass runs: the rows of finished runs that keep no record
                           (:mod:`study.runs.journal`), so that a kill loses none of them
    summary.csv            one row per run: id, label, controller, case, rig, seed, status,
                           message, the swept keys, wall_time, every metric, demand columns
    .lock                  while a runner works in the folder (an OS-level flock)

A folder belongs to one resolved study: a runner refuses a folder whose
``config.resolved.yaml`` differs from its study (other ``--set`` values, an edited file), a
non-empty folder of something else, or a folder holding a symbolic link anywhere inside, and
says why; ``force=True`` (``--force``) takes such a folder over and lists what it discards.
Every file is written atomically (temporary file, fsync, rename) and never through a link;
temporary files a killed writer left are removed when the next runner takes the lock.

Resume: a run whose ``runs/<id>.npz`` exists, loads, and carries the same ``run_id`` in its
metadata is not run again; its metrics are recomputed from the file. A run the study keeps no
record of (``records``) is not run again when an earlier pass's summary row or journal holds
its result; ``records`` is not part of what a folder's study must match, so a sweep first run
with ``records: none`` can be rerun with ``records: all`` to get its records. A run that raised
outside the simulation loop (status ``error``), whose worker process died (``crashed``) or that
ran past the run timeout (``timeout``) has no file, so a rerun tries it again (its earlier
summary row is kept until then). A record whose status is in :data:`RETRIED_STATUSES`
(``controller_error``: the controller raised or answered something malformed) is a fault of the
code, not a result, and is run again too; runs whose record says ``diverged``, ``hit_floor``,
``solver_failed`` ... are results of the physics and are kept.

Executors: ``local`` (a :class:`~concurrent.futures.ProcessPoolExecutor` of at most ``jobs``
workers, never more than there are tasks, forked after the compiled loop's kernels are loaded
here so that they start warm; short runs go in chunks of about :data:`CHUNK_STEPS` plant steps,
at most ``jobs`` chunks in flight, and a board shared with the workers says which run of each
chunk is going on and since when (so the progress bar moves per run, not per chunk). When a
worker dies, the run each chunk in flight was on is a
suspect: each is rerun alone in a fresh one-worker pool, the one that kills it again is
recorded ``crashed``, the pool is rebuilt and the sweep goes on; a run past the timeout is
recorded ``timeout``, its pool killed and rebuilt and the other runs in flight started again.
The runs of a stopped chunk that had finished are read back from their records) and
``dask`` (``dask.distributed``; a cluster by scheduler address, or a ``LocalCluster`` on
loopback). Local workers write their runs' records; Dask workers return them and this process
writes them, so a Dask cluster needs no shared file system.

Stopping: local workers ignore Ctrl-C and die with their runner (``PR_SET_PDEATHSIG`` on Linux,
and a thread watching the parent), so kill -9 of the runner leaves no worker behind. Each
worker is its own session and process group, and a keeper process in it kills the group when
the worker dies (:func:`_start_group_keeper`): a controller's child processes end with their
worker. The runner kills the groups of the workers it stops, never waits on them without a
bound and never with SIGINT/SIGTERM blocked (:func:`_kill_pool`; docs/reliability.md,
"Processes"). With the
handlers of :mod:`study.core.interrupts` (the command line installs them) Ctrl-C and SIGTERM raise
``KeyboardInterrupt`` in the runner: the workers are killed, the summary holds what finished
and the manifest says ``"interrupted": true``. A ``SystemExit`` or ``KeyboardInterrupt`` a
controller raises is only that run's failure.
"""

from __future__ import annotations

import contextlib
import csv
import errno
import gc
import io
import json
import math
import multiprocessing
import os
import platform
import signal
import socket
import subprocess
import sys
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures import TimeoutError as FutureTimeout
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from datetime import UTC, datetime
from functools import cached_property
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..core import interrupts
from ..core.record import Record, RecordError, json_default
from ..core.resultsio import (
    ResultsError,
    atomic_write,
    check_target,
    clean_temporary_files,
    read_manifest,
    read_resolved_config,
    read_summary_table,
    refuse_symlinks,
)
from ..core.text import csv_cell
from ..schemas.scenario import validate_scenario
from ..schemas.study import ResolvedStudy, StudyRun
from ._threads import single_threaded_blas
from .defaults import DEFAULT_RUN_TIMEOUT, MAX_JOBS
from .demand import DemandBook, scenario_demand
from .journal import (
    JOURNAL,
    Journal,
    read_journal,
    read_worker_rows,
    remove_worker_rows,
    write_worker_row,
)
from .metrics import run_metrics
from .tasks import Result, Task, keeps_record, run_scenario, worker_parts

__all__ = [
    "run_study",
    "execute_run",
    "Results",
    "LockError",
    "RunnerError",
    "StudyLock",
    "EXECUTORS",
    "BASE_COLUMNS",
    "DEFAULT_RUN_TIMEOUT",
    "MAX_JOBS",
    "ResultsError",
    "saved_rows",
]

EXECUTORS = ("local", "dask")
#: The first columns of summary.csv; the swept keys, wall_time and the metrics follow.
BASE_COLUMNS = ("id", "label", "controller", "case", "rig", "seed", "status", "message")
_TEXT_COLUMNS = set(BASE_COLUMNS) - {"seed"}
_DEPENDENCIES = (
    "numpy",
    "scipy",
    "casadi",
    "osqp",
    "qpsolvers",
    "clarabel",
    "pydantic",
    "PyYAML",
    "tqdm",
    "dask",
    "distributed",
)


class RunnerError(RuntimeError):
    """A study that cannot be run as asked (folder locked, executor not installed)."""


class LockError(RunnerError):
    """Another runner is working in the same output folder."""


# ---------------------------------------------------------------------------- worker side
def execute_run(task: Task) -> Result:
    """Run one resolved scenario; never raises (an exception becomes status ``error``).

    Anything raised outside the simulation loop is caught, ``SystemExit`` and
    ``KeyboardInterrupt`` included (a user's controller may raise them while being built):
    only a real interrupt of the user (:func:`study.core.interrupts.is_user_interrupt`) goes on.

    Parameters
    ----------
    task : Task
        The run, its scenario validated at load.

    Returns
    -------
    Result
        The record (None if the run failed before making one), status, message, wall time (s).
    """
    single_threaded_blas()  # in a pool or Dask worker: one BLAS thread per process
    t0 = time.perf_counter()
    try:
        meta = {"run_id": task.id, "study": task.study, "label": task.label}
        if task.case:
            meta["case"] = task.case
        # A task's scenario was built at load (load_study): its checks are not made again.
        rec = run_scenario(task.scenario, meta=meta, checked=True)
        wall = time.perf_counter() - t0
        res = _result(task, rec, wall)
    except BaseException as exc:  # anything in a user's controller or in our code: a failed run
        if interrupts.is_user_interrupt(exc):
            raise
        msg = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=-4)}"
        return Result.failed(task, "error", msg, time.perf_counter() - t0)
    return res


def _result(task: Task, rec: Record, wall: float) -> Result:
    """A finished run's result: its record saved here (``Task.save_to``), sent back or not
    kept (``Task.records``), with its metrics and its demand check computed here."""
    res = Result(task.id, None, rec.status, rec.message, wall)
    saved = False
    if not keeps_record(task.records, rec.status):
        pass  # a Monte Carlo sweep's run: its row's worth only
    elif task.save_to is None:
        res.record = rec
    else:  # stream: the record goes to disk from here; the runner gets its row's worth
        try:
            rec.save(task.save_to, sync=False)  # see Record.save: an fsync costs more than a run
            saved = True
        except (OSError, RecordError):
            # Not the run's fault (a full disk): the runner saves it again and stops the
            # study on the error, naming the file, as for a record it saves itself.
            res.record = rec
    if res.record is None or saved:
        res.metrics = run_metrics(rec, task.band, task.band_angle)
    with contextlib.suppress(Exception):  # no demand is no reason to lose the run
        res.demand_key, res.demand = scenario_demand(task.scenario, worker_parts())
    if res.record is None and not saved and task.save_to is not None:
        # No record holds it: its row goes to disk now, as a record would (journal.py).
        write_worker_row(Path(task.save_to).parent, _as_row(res))
        # A fault's row is no result (a later pass runs it again): the runner journals it
        # as before, where the next pass counts it as one to run again and keeps its row
        # until then; a result's row the worker's file alone keeps.
        res.row_saved = res.status not in RETRIED_STATUSES
    return res


def _as_row(res: Result) -> dict:
    """A result without its record, as a worker's row file holds it."""
    keys = ("id", "status", "message", "wall", "metrics", "demand_key", "demand")
    return {k: getattr(res, k) for k in keys}


def _from_row(entry: dict) -> Result | None:
    """The result a worker's row file holds (None for an unusable entry)."""
    try:
        res = Result(entry["id"], None, str(entry["status"]), str(entry.get("message") or ""),
                     _float(entry.get("wall")), dict(entry.get("metrics") or {}))  # fmt: skip
    except (KeyError, TypeError, ValueError):
        return None
    res.demand_key, res.demand = str(entry.get("demand_key") or ""), entry.get("demand")
    return res


def _crashed(task: Task, why: str) -> Result:
    return Result.failed(task, "crashed", why)


def _timed_out(task: Task, timeout: float, wall: float) -> Result:
    return Result.failed(
        task,
        "timeout",
        f"the run took longer than the run timeout of {timeout:g} s and was stopped "
        "(raise it with --timeout)",
        wall,
    )


_PR_SET_PDEATHSIG = 1
#: File descriptors of the study locks this process holds (closed in forked workers).
_HELD_LOCKS: set[int] = set()


#: In a local worker: the runner's progress board (see :func:`_run_chunk`), None elsewhere.
_BOARD = None


def _worker_init(runner_pid: int, board=None) -> None:
    """Initializer of each local worker: it dies with its runner, ignores Ctrl-C, and what it
    starts dies with it.

    Ctrl-C goes to the whole foreground process group; only the runner acts on it (it saves
    what finished, then stops the workers). The kernel kills the worker when the runner dies
    (``PR_SET_PDEATHSIG`` on Linux); a watcher thread does the same elsewhere, or if the
    runner was gone before the worker got here.

    Each worker is its own session and process group (``os.setsid``: its group id is its
    pid), so that whatever a controller starts in it (a ``subprocess.Popen``) is in the
    worker's group: the runner ends the group of a worker it kills or that dies
    (:func:`_kill_pool`), and the worker's keeper (:func:`_start_group_keeper`) ends it when
    the worker dies however it dies, the runner's kill -9 included.
    """
    global _BOARD
    _BOARD = board
    # What the worker inherits from the runner (a study's every resolved run) is never its
    # garbage: frozen, it is out of the collector's sight (a 10,000-run sweep's worker spent
    # 0.5 s of 800 runs' time in collections walking it, 0.3 s frozen).
    gc.freeze()
    if hasattr(os, "setsid"):
        with contextlib.suppress(OSError):
            os.setsid()  # a new session: no controlling terminal, so no SIGTTOU either
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    interrupts.in_worker()
    # A forked worker shares the runner's lock (flock belongs to the open file): drop this
    # copy, or a worker outliving its runner for a moment would keep the folder locked.
    for fd in list(_HELD_LOCKS):
        with contextlib.suppress(OSError):
            os.close(fd)
    _HELD_LOCKS.clear()
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != runner_pid:
        os._exit(1)  # the runner died before the death signal was armed
    _start_group_keeper()

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != runner_pid:
                _end_own_group()
                os._exit(1)

    threading.Thread(target=watch, name="cdr-study-runner-watch", daemon=True).start()


def _end_own_group() -> None:
    """SIGKILL this process's group, when it leads one (a worker: its controller's children)."""
    with contextlib.suppress(OSError, AttributeError):
        if os.getpgid(0) == os.getpid():
            os.killpg(os.getpid(), signal.SIGKILL)


def _start_group_keeper() -> None:
    """Fork this worker's keeper: a small process of the worker's group that waits for the
    worker to die (``PR_SET_PDEATHSIG``: SIGTERM) and then SIGKILLs the whole group, itself
    included, so that a controller's child process never outlives its worker.

    The worker itself cannot do it when it dies by SIGKILL (the runner's timeout, the
    kernel's death signal after the runner's kill -9, the OOM killer) or by a signal such as
    SIGXFSZ. The keeper holds no file of the worker's (all but 0-2 closed) and blocks every
    other signal; it costs a forked page table and a sleeping process per worker. Linux only
    (elsewhere the runner's :func:`_kill_pool` ends the groups it knows).
    """
    if not sys.platform.startswith("linux") or os.getpgid(0) != os.getpid():
        return
    worker = os.getpid()
    try:
        pid = os.fork()
    except OSError:
        return
    if pid:
        return
    try:  # the keeper: syscalls only, never back into the worker's code
        signal.pthread_sigmask(signal.SIG_BLOCK, signal.valid_signals())
        os.closerange(3, 1 << 16)
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        if os.getppid() == worker:  # else the worker died before the signal was armed
            signal.sigwait({signal.SIGTERM})
    finally:
        with contextlib.suppress(BaseException):
            os.killpg(worker, signal.SIGKILL)
        os._exit(0)


def _warm_kernels(announce: bool = True, tasks=()) -> float:
    """Compile (or load) here, once, before the workers start, the loop kernels of ``tasks``
    (one short run per kernel signature: :func:`study.runs.tasks.warm_ups`); returns the
    seconds spent compiling them (0.0 when numba's disk cache held them).

    Forked workers inherit what the runner has loaded: they start warm, a pool rebuilt after
    a timeout or a crash too. Workers that are not forked from here (spawned, or Dask's on
    this machine) load from the disk cache the runner compiled into, instead of each worker
    compiling at once. ``announce``: say on stderr that they compile,
    with an estimate (:func:`study.loop.warmup.compile_line`), before a compile.
    """
    from ..loop import warmup
    from .tasks import warm_ups

    try:
        return warmup.warm_kernels(warm_ups(tasks), announce)
    except Exception:  # only an optimisation: a worker loads (or compiles) them anyway
        return 0.0


def _new_pool(jobs: int, board=None) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(
        max_workers=jobs, initializer=_worker_init, initargs=(os.getpid(), board)
    )


# ---------------------------------------------------------------------------- chunks
#: Plant steps of the runs handed to a local worker in one call (a chunk): about a second of
#: short runs, so that the round trip to the runner (pickling, IPC, waking two processes on a
#: busy machine) is paid once per chunk, not once per run. A run longer than this is a chunk.
CHUNK_STEPS = 200_000
#: Most runs in one chunk.
CHUNK_MAX = 64


def _run_chunk(fn: Callable, tasks: list, slot: int) -> list:
    """A worker's entry for a chunk: run the tasks in turn, noting each start on the board.

    The board (two shared numbers per chunk in flight: the index of the run going on and when
    it started, ``time.monotonic``, which is system-wide) tells the runner which run of a
    chunk is late or killed its worker, and that the runs before it finished.

    The board has no lock: a worker killed while it held one (the run timeout's SIGKILL)
    would leave it held, and the runner would wait for it for ever. The time is written
    before the index, so a reader that catches the two between writes sees the earlier run
    with the later time: never a run late too soon (see ``where`` in :func:`_run_local`).
    """
    out = []
    for i, task in enumerate(tasks):
        if _BOARD is not None:
            _BOARD[2 * slot + 1] = time.monotonic()
            _BOARD[2 * slot] = i
        out.append(fn(task))
    return out


def _take_chunk(pending: deque, jobs: int) -> list:
    """The next chunk: runs up to :data:`CHUNK_STEPS` plant steps, never more than a fair
    share of what is left (a quarter of it per worker), so that the workers end together."""
    fair = max(1, min(CHUNK_MAX, len(pending) // (4 * jobs)))
    chunk, steps = [], 0
    while pending and len(chunk) < fair:
        s = getattr(pending[0], "steps", CHUNK_STEPS)
        if chunk and steps + s > CHUNK_STEPS:
            break
        chunk.append(pending.popleft())
        steps += s
    return chunk


def _salvage(task, since: float, rows: dict | None = None) -> Result | None:
    """The result of a task of a lost chunk whose worker wrote its record after ``since``
    (``time.time``), read back from the disk; None if there is no such record. ``rows``: the
    workers' row files of its folder, read once for a chunk (:func:`read_worker_rows`)."""
    path = getattr(task, "save_to", None)
    if path is None:
        return None
    if not keeps_record(getattr(task, "records", "all"), "ok"):
        # a run that may keep no record: its row, if its worker wrote one
        rows = read_worker_rows(Path(path).parent) if rows is None else rows
        entry = rows.get(task.id)
        res = None if entry is None else _from_row(entry)
        if res is not None:
            return res
    try:
        if Path(path).stat().st_mtime < since:
            return None  # a record of an earlier pass: not this run's
    except OSError:
        return None
    rec = _load_existing(Path(path), task.id)
    if rec is None:
        return None
    try:
        metrics = run_metrics(rec, task.band, task.band_angle)
    except Exception:
        return None
    return Result(task.id, None, rec.status, rec.message, math.nan, metrics)


#: Seconds :func:`_kill_pool` waits for a killed pool's manager thread to end.
POOL_STOP_WAIT = 5.0


def _kill_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a pool now: kill its workers' process groups (a run may never return, a
    controller may have started processes), then shut it down, waiting a bounded time.

    ``shutdown(wait=True)`` after a kill can hang for ever: a worker killed while it sent a
    large result (a record handed back) leaves half a message in the result pipe, and the
    pool's manager thread waits in ``recv`` for the rest, since this process holds the pipe's
    write end open too. Closing that end once the workers are dead gives it end-of-file.
    """
    procs = list((getattr(pool, "_processes", None) or {}).values())
    for proc in procs:
        pid = getattr(proc, "pid", None)
        if pid:  # the worker leads its group (_worker_init): its children die with it
            with contextlib.suppress(OSError):
                os.killpg(pid, signal.SIGKILL)
        with contextlib.suppress(Exception):
            proc.kill()  # a worker that had not made its group yet
    for proc in procs:
        with contextlib.suppress(Exception):
            proc.join(POOL_STOP_WAIT)
    writer = getattr(getattr(pool, "_result_queue", None), "_writer", None)
    if writer is not None:
        with contextlib.suppress(Exception):
            writer.close()  # the manager thread's recv of a half message ends (EOFError)
    with contextlib.suppress(Exception):
        pool.shutdown(wait=False, cancel_futures=True)
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(POOL_STOP_WAIT)


# ---------------------------------------------------------------------------- executors
#: Seconds between two looks at the board for the progress bar (when one is shown).
PROGRESS_POLL = 0.25


class _Flight:
    """The chunks in flight on a pool, and the board their workers write (see :func:`_run_local`).

    ``inflight`` maps a future to (its chunk, its board slot, the monotonic and the wall time it
    was submitted); ``free`` holds the board slots no chunk has.
    """

    def __init__(self, jobs: int, board) -> None:
        self.jobs, self.board = jobs, board
        self.inflight: dict = {}
        self.free = list(range(jobs))

    def submit(self, pool: ProcessPoolExecutor, fn: Callable, chunk: list) -> None:
        slot = self.free.pop()
        self.board[2 * slot], self.board[2 * slot + 1] = -1.0, -1.0  # no worker has the slot
        fut = pool.submit(_run_chunk, fn, chunk, slot)
        # (wall time less a kernel tick: file times lag the clock by up to one)
        self.inflight[fut] = (chunk, slot, time.monotonic(), time.time() - 0.02)

    def where(self, fut) -> tuple[int, float, bool]:
        """(index of the run going on in the chunk, since when (monotonic), started?)."""
        chunk, slot, t_sub, _ = self.inflight[fut]
        board = self.board
        for _ in range(8):  # the index again after the time: the two of one run
            i, t0 = int(board[2 * slot]), board[2 * slot + 1]
            if int(board[2 * slot]) == i:
                break
        return (i, t0, True) if i >= 0 else (0, t_sub, False)

    def finished(self, skip=()) -> int:
        """Runs finished in the chunks in flight (less ``skip``): the index of the run each
        is on (-1 before its first)."""
        return sum(
            max(0, int(self.board[2 * self.inflight[f][1]])) for f in self.inflight if f not in skip
        )

    def lost(self, fut, finished: int) -> tuple[list[Result], list]:
        """A chunk that will not return: results read back for its first ``finished`` runs,
        and the tasks to run again (a run whose record is not there is run again)."""
        chunk, _, _, since = self.inflight[fut]
        back, again = [], []
        folder = next((Path(t.save_to).parent for t in chunk if getattr(t, "save_to", None)), None)
        rows = read_worker_rows(folder) if folder is not None else {}  # once, not per run
        for task in chunk[:finished]:
            res = _salvage(task, since, rows)
            (back.append(res) if res is not None else again.append(task))
        return back, again + chunk[finished:]

    def wait_limit(self, timeout: float | None, polled: bool) -> float | None:
        """How long to wait for a chunk, s: until the oldest run's timeout, at most a poll."""
        limit = None
        if timeout:
            first = min(self.where(f)[1] for f in self.inflight) + timeout
            limit = max(0.0, first - time.monotonic())
        if polled:
            limit = PROGRESS_POLL if limit is None else min(limit, PROGRESS_POLL)
        return limit

    def receive(self, done) -> Iterator[Result]:
        """Yield the results of the chunks ``done``; returns whether the pool broke."""
        broken = False
        for fut in done:
            try:
                results = fut.result()
            except BrokenProcessPool:
                broken = True
                continue  # handled by stop() with the other chunks in flight
            except Exception as exc:  # e.g. a result that cannot be pickled
                back, again = self.lost(fut, len(self.inflight[fut][0]))
                why = f"{type(exc).__name__}: {exc}"
                results = back + [Result.failed(t, "error", why) for t in again]
            self.free.append(self.inflight.pop(fut)[1])
            yield from results
        return broken

    def stop(self, pool, broken: bool, late: set, now: float, timeout: float | None):
        """Kill the pool and yield what the chunks in flight finished; returns the runs to rerun
        alone (suspects) and the ones to start again.

        Its finished runs are read back from their records; a late run is a timeout; when a
        worker died, the run each chunk was on is a suspect, rerun alone; the other runs are
        started again.
        """
        stop = {f: self.where(f) for f in self.inflight}
        _kill_pool(pool)
        suspects, again = [], []
        for fut, (i, t0, started) in stop.items():
            chunk = self.inflight[fut][0]
            try:  # a chunk may have returned since the wait
                results = fut.result(timeout=0) if fut.done() else None
            except Exception:
                results = None
            if results is not None:
                yield from results
                continue
            back, rest = self.lost(fut, i)
            yield from back
            current = chunk[i]
            if fut in late:
                yield _timed_out(current, timeout, now - t0)
                rest = [t for t in rest if t is not current]
            elif broken and started:
                # The worker may have died just after this run wrote its record.
                res = _salvage(current, self.inflight[fut][3])
                yield from [res] if res is not None else []
                suspects += [current] if res is None else []
                rest = [t for t in rest if t is not current]
            again += rest
        if broken and not suspects and again:  # no run had started: blame the first
            suspects.append(again.pop(0))
        self.inflight.clear()
        self.free = list(range(self.jobs))
        return suspects, again


def _run_local(
    tasks: list[Task],
    jobs: int,
    fn: Callable = execute_run,
    timeout: float | None = None,
    progress: Callable[[int], None] | None = None,
) -> Iterator[Result]:
    """Run tasks on a process pool; yields results as they finish (see the module doc).

    ``progress`` (for a progress bar) is called with the number of runs that have finished
    in the chunks still in flight (read from the board, which the workers write at each run
    anyway: nothing more crosses the processes), at most every :data:`PROGRESS_POLL` s
    and before the results of a chunk are yielded, so that a bar can move per run though
    the results come per chunk.

    Short runs go to the workers in chunks (:func:`_take_chunk`), at most ``jobs`` chunks in
    flight; a board shared with the workers says which run of each chunk is going on and
    since when. ``timeout`` (s) bounds each run: one still running after it is recorded
    ``timeout``; its pool is killed and rebuilt, the runs of the chunks in flight that had
    finished are read back from their records and the others started again. When a worker
    dies, the run each chunk in flight was on is a suspect (rerun alone in a fresh pool).
    """
    pending = deque(tasks)
    jobs = max(1, min(jobs, len(tasks)))  # never more workers than tasks
    # no lock (see _run_chunk): aligned doubles, each read and written whole
    board = multiprocessing.Array("d", [-1.0] * (2 * jobs), lock=False) if tasks else None
    pool = _new_pool(jobs, board) if tasks else None
    flight = _Flight(jobs, board)
    try:
        while pending or flight.inflight:
            while pending and len(flight.inflight) < jobs:
                flight.submit(pool, fn, _take_chunk(pending, jobs))
            limit = flight.wait_limit(timeout, progress is not None)
            done, _ = wait(list(flight.inflight), timeout=limit, return_when=FIRST_COMPLETED)
            if progress is not None:
                progress(flight.finished(done))  # those done count by their results, next
            broken = yield from flight.receive(done)
            now = time.monotonic()
            late = set()
            if timeout and not broken:
                late = {f for f in flight.inflight if now - flight.where(f)[1] >= timeout}
            if not (broken or late):
                continue
            # The pool is dead, or is killed for the late runs: every chunk in flight stops.
            suspects, again = yield from flight.stop(pool, broken, late, now, timeout)
            pending.extendleft(reversed(again))
            for task in suspects:
                yield _run_isolated(task, fn, timeout)
            pool = _new_pool(jobs, board)
    finally:
        if pool is not None:
            _kill_pool(pool)


def _budget(task: Task, timeout: float | None) -> float | None:
    """A task's time budget: the run timeout (None or 0: none)."""
    return timeout or None


def _run_isolated(task: Task, fn: Callable, timeout: float | None = None) -> Result:
    pool = _new_pool(1)
    t0 = time.monotonic()
    try:
        return pool.submit(fn, task).result(timeout=_budget(task, timeout))
    except BrokenProcessPool:
        return _crashed(
            task,
            "the worker process died during this run (killed, out of "
            "memory, or a crash in native code)",
        )
    except FutureTimeout:
        return _timed_out(task, timeout, time.monotonic() - t0)
    finally:
        _kill_pool(pool)


def _run_dask(
    tasks: list[Task],
    jobs: int,
    scheduler: str | None,
    cluster_kwargs: dict | None,
    fn: Callable = execute_run,
    timeout: float | None = None,
) -> Iterator[Result]:
    """Run tasks on a dask.distributed cluster (imported here: dask is optional).

    The runs go in batches (:func:`_dask_batches`). ``timeout`` (s) gives the study
    ``timeout`` per run and worker: the runs not done by then are recorded ``timeout`` and
    cancelled (Dask cannot stop a running task; a LocalCluster's workers are closed with the
    cluster).
    """
    try:
        import dask
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise RunnerError(
            "the dask executor needs dask.distributed: pip install 'cdr-study[dask]'"
        ) from None
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        kw = {
            "n_workers": max(1, min(jobs, len(tasks))),
            "threads_per_worker": 1,
            "host": "127.0.0.1",
            "dashboard_address": None,
            "processes": True,
        }
        kw.update(cluster_kwargs or {})
        if not kw["processes"]:
            kw.pop("host")  # threads in this process talk over inproc://, no network at all
        # A worker's event loop wakes for its tick (20 ms by default) and its system and
        # memory monitors (0.5 s, 0.1 s) and takes the GIL from the run's thread, whose kernel
        # holds it for milliseconds a call: measured, each run took 2-3x its time
        # (docs/dask.md). The nannies hand this config to their workers.
        with dask.config.set(DASK_QUIET):
            cluster = LocalCluster(**kw)
        client = Client(cluster)
    try:
        yield from _dask_batches(client, tasks, max(1, min(jobs, len(tasks))), fn, timeout)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


#: The periodic callbacks of the workers of a LocalCluster the runner starts, slowed from
#: Dask's defaults (see :func:`_run_dask`). A cluster given by ``--scheduler`` keeps its own.
DASK_QUIET = {
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}

#: Batches in flight per Dask worker: enough to keep each busy while results come back,
#: few enough that the tasks not yet sent stay in this process, not in the scheduler.
DASK_IN_FLIGHT = 3


def _dask_batches(client, tasks: list[Task], n_workers: int, fn: Callable, timeout):
    """The tasks' results as they come, sent in batches (:func:`_take_chunk`: about
    :data:`CHUNK_STEPS` plant steps each) with at most :data:`DASK_IN_FLIGHT` per worker
    outstanding, so that a million-run sweep is a few thousand Dask tasks and the scheduler
    never holds them all. A batch that fails (``KilledWorker``) is sent again a run at a
    time, so that only the run that fails alone is recorded ``crashed``."""
    from dask.distributed import wait as dask_wait

    pending, futures = deque(tasks), {}
    t_start = time.monotonic()
    # Every run may take up to ``timeout`` once a worker is free: with n workers the
    # study as a whole gets timeout * ceil(runs / n) before the rest are declared late.
    deadline = t_start + timeout * -(-len(tasks) // n_workers) if timeout else math.inf

    def submit(batch: list[Task]) -> None:
        key = f"runs-{batch[0].id}-{len(batch)}-{os.getpid()}-{time.time_ns()}"
        futures[client.submit(_dask_entry, fn, batch, key=key)] = batch

    while pending or futures:
        while pending and len(futures) < DASK_IN_FLIGHT * n_workers:
            submit(_take_chunk(pending, n_workers))
        left = None if deadline == math.inf else max(deadline - time.monotonic(), 0.0)
        try:
            done, _ = dask_wait(list(futures), timeout=left, return_when="FIRST_COMPLETED")
        except TimeoutError:  # dask's wait raises at its timeout, even on a done future
            done = {f for f in futures if f.done()}
        if not done:  # past the study's budget: every run not done is late
            for fut, batch in futures.items():
                fut.cancel()
                for task in batch:
                    yield _timed_out(task, timeout, time.monotonic() - t_start)
            for task in pending:
                yield _timed_out(task, timeout, time.monotonic() - t_start)
            return
        for fut in done:
            batch = futures.pop(fut)
            try:
                yield from fut.result()
            except Exception as exc:  # KilledWorker and friends
                if len(batch) == 1:
                    yield _crashed(batch[0], f"{type(exc).__name__}: {exc}")
                else:
                    for task in batch:
                        submit([task])


def _dask_entry(fn: Callable, batch: list[Task]) -> list[Result]:
    """A Dask worker's entry, a batch of runs in turn: no ``KeyboardInterrupt`` there is the
    user's (see _worker_init)."""
    interrupts.in_worker()
    return [fn(task) for task in batch]


# ---------------------------------------------------------------------------- files
def _atomic_write(path: Path, text: str) -> None:
    try:
        atomic_write(path, text)
    except ResultsError as exc:
        raise RunnerError(str(exc)) from None


def _try_lock(fd: int) -> None:
    """Take an exclusive OS-level lock on ``fd`` without waiting; BlockingIOError if held."""
    try:
        import fcntl
    except ImportError:  # Windows: a byte-range lock on the first byte (untested here)
        import msvcrt

        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            raise BlockingIOError(errno.EAGAIN, "locked") from None
        return
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)


class StudyLock:
    """``<out>/.lock`` held with an OS-level lock (``flock``) while a runner works in a folder.

    The kernel releases the lock when its holder dies, however it dies (kill -9, a full disk),
    so a lock is never stale and two runners never hold it at once; the file's content (pid,
    host, time) only serves the message of a runner that finds the folder busy. An empty or
    truncated ``.lock`` is taken as it is; a ``.lock`` that is not a regular file is refused.
    """

    def __init__(self, out: Path):
        self.path = Path(out) / ".lock"
        self._fd: int | None = None

    def __enter__(self) -> StudyLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(20):
            try:
                check_target(self.path)
            except ResultsError as exc:
                raise LockError(f"{exc}: remove it, or use another --out") from None
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644)
            try:
                _try_lock(fd)
            except BlockingIOError:
                other = self._read()
                os.close(fd)
                raise LockError(
                    f"{self.path.parent} is in use by another runner (pid {other.get('pid', '?')}"
                    f" on {other.get('host', '?')}, since {other.get('since', '?')}). Wait for it "
                    "to finish, or use another --out."
                ) from None
            except OSError as exc:
                os.close(fd)
                raise LockError(f"{self.path}: cannot take the lock: {exc.strerror}") from None
            # The previous holder may have removed the file between our open and our lock:
            # then we hold a lock on a file nobody else sees. Take the one on disk instead.
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if not same:
                os.close(fd)
                continue
            info = {"pid": os.getpid(), "host": socket.gethostname(), "since": _now()}
            with contextlib.suppress(OSError):  # the text only helps messages (disk full)
                os.ftruncate(fd, 0)
                os.write(fd, json.dumps(info).encode())
            self._fd = fd
            _HELD_LOCKS.add(fd)
            return self
        raise LockError(f"cannot take the lock {self.path}")

    def _read(self) -> dict:
        try:
            doc = json.loads(self.path.read_text())
        except (OSError, ValueError):
            return {}
        return doc if isinstance(doc, dict) else {}

    def __exit__(self, *exc) -> None:
        if self._fd is None:
            return
        # Remove the file while still holding the lock (see the inode check in __enter__).
        with contextlib.suppress(OSError):
            self.path.unlink()
        _HELD_LOCKS.discard(self._fd)
        os.close(self._fd)
        self._fd = None


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _versions() -> dict[str, str | None]:
    out = {}
    for name in ("cdr-study", *_DEPENDENCIES):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _git_commit() -> dict[str, Any]:
    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5
        )
        dirty = subprocess.run(
            # --no-optional-locks: status never writes the index (a git killed while it
            # wrote it, by SIGXFSZ under `ulimit -f`, left index.lock behind, blocking git)
            ["git", "--no-optional-locks", "-C", str(root), "status", "--porcelain"],
            capture_output=True,
            text=True,
            timeout=5,
        )
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}
    if head.returncode != 0:
        return {"commit": None, "dirty": None}
    return {"commit": head.stdout.strip(), "dirty": bool(dirty.stdout.strip())}


#: Statuses of a stored run that a rerun of the study runs again: faults of the code or the
#: machine, not outcomes of the physics (``diverged``, ``hit_floor``, ... are results and stay).
#: ``crashed`` (the worker died) has no record, so it is run again anyway; it is listed so
#: that it counts as a fault (the command line's exit code 1).
RETRIED_STATUSES = frozenset({"controller_error", "error", "timeout", "crashed"})


def _record_names(folder: Path) -> set[str]:
    """The names of the records (``*.npz``) in ``folder`` (empty when there is none)."""
    try:
        with os.scandir(folder) as entries:
            return {e.name for e in entries if e.name.endswith(".npz")}
    except OSError:
        return set()


def _load_existing(path: Path, rid: str) -> Record | None:
    if not path.is_file():
        return None
    try:
        rec = Record.load(path)
    except Exception:  # a truncated or foreign file: run again (it will be replaced)
        return None
    return rec if rec.meta.get("run_id") == rid else None


# ---------------------------------------------------------------------------- summary rows
def _cell(v: Any) -> str:
    if type(v) is float:  # most cells: metrics (a sweep's summary has ~10^6 of them)
        return repr(v)
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, float | np.floating):
        return repr(float(v))
    if isinstance(v, str):
        return csv_cell(v)  # a formula-like text is prefixed; read_summary_table undoes it
    if isinstance(v, int | np.integer):
        return str(v)
    return json.dumps(v, separators=(",", ":"))


def _row(
    run: StudyRun,
    keys: list[str],
    status: str,
    message: str,
    wall: float,
    metrics: dict,
    demand: dict,
) -> dict:
    rig = run.scenario["rig"]
    row = {
        "id": run.id,
        "label": run.label,
        "controller": run.scenario["controller"]["name"],
        "case": run.case,
        "rig": rig.get("name") or rig.get("preset") or "custom",
        "seed": run.scenario["seed"],
        "status": status,
        "message": (message or "").strip().splitlines()[0] if message else "",
    }
    for k in keys:
        # A swept key named like a fixed column (a case setting "rig") is already there, as
        # its resolved value; writing the swept value would blank it for the other cases.
        if k not in row:
            row[k] = run.params.get(k)
    row["wall_time"] = wall
    row.update(metrics)
    row["demand_time"] = demand.get("infeasible_time", float("nan"))
    row["demand_intervals"] = demand.get("n_intervals", 0)
    return row


def _write_summary(path: Path, rows: list[dict]) -> None:
    columns: list[str] = list(BASE_COLUMNS)  # a header even when no run finished
    for r in rows:
        columns += [c for c in r if c not in columns]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in columns])
    _atomic_write(path, buf.getvalue())


# ---------------------------------------------------------------------------- the runner
#: Files the runner writes at the top of a results folder.
_OWN_FILES = (
    "config.resolved.yaml", "demand.json", "manifest.json", "summary.csv", JOURNAL, ".lock",
)  # fmt: skip


@dataclass
class _Pass:
    """One pass of :func:`run_study` over its folder: the rows and manifest entries so far.

    ``old`` and ``old_rows`` are what an earlier pass left (the manifest's runs, the summary's
    rows); ``rows`` and ``info`` what this one knows (resumed, run or read back).
    """

    resolved: ResolvedStudy
    out: Path
    demand: DemandBook
    old: dict
    old_rows: dict[str, dict]
    rows: dict[str, dict] = field(default_factory=dict)
    info: dict[str, dict] = field(default_factory=dict)
    started: str = field(default_factory=_now)
    t0: float = field(default_factory=time.perf_counter)
    journal: Journal | None = None
    #: The records (file names) in ``runs/`` when this pass started running (:func:`_resume`).
    records_found: set[str] = field(default_factory=set)

    @cached_property
    def runs_dir(self) -> Path:
        return self.out / "runs"

    def metrics(self, rec: Record) -> dict:
        metrics = self.resolved.study.metrics
        return run_metrics(rec, metrics.band, metrics.band_angle)

    def failure_line(self, run_id: str) -> str:
        """A run that did not end ok, named as the end of the run names it (label, case,
        swept values: :func:`study.runs.console.run_line`), not by its full title."""
        from .console import case_only_keys, run_line, run_name

        row = self.rows[run_id]
        case_keys = case_only_keys(self.resolved.document.get("sweep"))
        return run_line(row, run_name(row, self.resolved.sweep_keys, case_keys))

    def keep(self, run: StudyRun, status: str, message, wall: float, metrics, /, **info) -> None:
        """The run's summary row and its manifest entry (``info``: after title and status)."""
        self.rows[run.id] = _row(
            run, self.resolved.sweep_keys, status, message, wall, metrics, self.demand.of(run)
        )
        self.info[run.id] = {"title": run.title, "status": status, **info}


def _check_arguments(executor: str, jobs: int, timeout: float | None) -> None:
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, got {executor!r}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or not 1 <= jobs <= MAX_JOBS:
        raise ValueError(f"jobs must be a whole number from 1 to {MAX_JOBS}, got {jobs!r}")
    if timeout is not None and not (timeout >= 0 and math.isfinite(timeout)):
        raise ValueError(f"timeout must be a finite number of seconds >= 0, got {timeout!r}")


def _out_folder(resolved: ResolvedStudy, out_dir: str | Path | None) -> Path:
    out = Path(out_dir) if out_dir is not None else Path("results") / resolved.name
    if str(out_dir) == "":
        raise RunnerError("the output folder is an empty path; give a folder name")
    if out.exists() and not out.is_dir():
        raise RunnerError(f"{out}: exists and is not a folder; give another --out")
    return out


def _open_pass(out: Path, resolved: ResolvedStudy, force: bool) -> _Pass:
    """Claim the (locked) folder for the study and write its resolved study file first."""
    try:
        refuse_symlinks(out)
    except ResultsError as exc:
        raise RunnerError(str(exc)) from None
    clean_temporary_files(out)
    old_manifest, old_rows = _claim(out, resolved, force)
    header = (
        f"# Resolved study {resolved.name!r} from {resolved.file} "
        "(extends and --set applied); runnable as a study file.\n"
    )
    # The study first: a folder is never left holding runs of no known study.
    _atomic_write(
        out / "config.resolved.yaml",
        header + yaml.safe_dump(resolved.document, sort_keys=False),
    )
    (out / "runs").mkdir(parents=True, exist_ok=True)
    demand = DemandBook()  # the workers compute it; an earlier pass's for the runs it ran
    ids = {r.id for r in resolved.runs}
    demand.read(out / "demand.json", ids)
    for rid, (key, d) in read_journal(out)[2].items():  # a killed pass's, newer
        if rid in ids:
            demand.add(rid, key, d)
    return _Pass(resolved, out, demand, old_manifest.get("runs", {}), old_rows)


def _resume(p: _Pass, executor: str) -> tuple[list[Task], int]:
    """Keep the runs whose records are there; returns the tasks to run, longest first, and
    how many records were set aside to run again (:data:`RETRIED_STATUSES`)."""
    metrics, records = p.resolved.study.metrics, p.resolved.study.records
    todo, retried = [], 0
    side = read_worker_rows(p.runs_dir)  # runs a killed pass's workers finished
    p.records_found = _record_names(p.runs_dir)  # one listing, not a look-up per run
    for run in p.resolved.runs:
        if _keep_worker_row(p, run, side.get(run.id), records, resumed=True):
            continue
        name = f"{run.id}.npz"
        rec = _load_existing(p.runs_dir / name, run.id) if name in p.records_found else None
        old = p.old_rows.get(run.id, {}).get("status")
        if rec is None and old in RETRIED_STATUSES and not keeps_record(records, str(old)):
            retried += 1  # a fault without a record (records: none): run again, counted
        if rec is not None and rec.status in RETRIED_STATUSES:
            # A fault of the code (a controller that raised, a run that timed out) is not
            # a result: after the user fixes it, rerunning the study must run it again.
            rec, retried = None, retried + 1
        elif rec is None and _row_only(p, run.id, records):
            # Its row is its result: the study keeps no record of such a run.
            p.rows[run.id] = p.old_rows[run.id]
            p.info[run.id] = {**p.old.get(run.id, {}), "resumed": True}
            continue
        if rec is None:
            spec = run.spec if run.spec is not None else validate_scenario(run.scenario)
            # Local workers write their records themselves; Dask's may be elsewhere.
            save_to = p.runs_dir / f"{run.id}.npz" if executor == "local" else None
            todo.append(
                Task(
                    run.id, spec, p.resolved.name, run.label, save_to,
                    metrics.band, metrics.band_angle, records, run.case,
                )
            )  # fmt: skip
            continue
        wall = _float(p.old.get(run.id, {}).get("wall_time"))
        p.keep(run, rec.status, rec.message, wall, p.metrics(rec), wall_time=wall, resumed=True)
    # Longest runs first (plant steps, the one cost known before running): with a few
    # workers, a long run started last would leave the others idle at the end. The
    # summary keeps the study's order whatever the completion order.
    todo.sort(key=lambda t: -t.steps)
    return todo, retried


def _keep_worker_row(p: _Pass, run: StudyRun, entry, records: str, resumed: bool) -> bool:
    """Keep the run's row from its worker's row file (a run that kept no record and whose
    result never reached the runner); False when there is none to keep."""
    res = None if entry is None else _from_row(entry)
    if res is None or res.status in RETRIED_STATUSES or keeps_record(records, res.status):
        return False
    p.demand.add(run.id, res.demand_key, res.demand)
    p.keep(run, res.status, res.message, res.wall, res.metrics or {},
           message=res.message, wall_time=res.wall, resumed=resumed)  # fmt: skip
    return True


def _row_only(p: _Pass, run_id: str, records: str) -> bool:
    """Whether an earlier pass's row is the run's whole result: a run that ended (not a
    fault to retry) whose record the study does not keep (``records: none`` or ``failed``)."""
    row = p.old_rows.get(run_id)
    if row is None:
        return False
    status = str(row.get("status", ""))
    return status not in RETRIED_STATUSES and not keeps_record(records, status)


def _say_resumed(p: _Pass, retried: int, n_todo: int, progress: bool | None, shown) -> None:
    name, n_resumed = p.resolved.name, len(p.rows)
    if retried and progress:
        print(
            f"{name}: running again {retried} run(s) that ended in "
            f"{'/'.join(sorted(RETRIED_STATUSES))} before",
            file=sys.stderr,
        )
    if n_resumed and shown:
        print(
            f"{name}: {n_resumed} of {len(p.resolved.runs)} run(s) already done "
            f"(resumed), {n_todo} to run",
            file=sys.stderr,
        )


def _receive(p: _Pass, results: Iterator[Result], bar, count: _BarCount) -> None:
    """Save each result's record and keep its row; name each failure on the bar as it comes."""
    by_id = {r.id: r for r in p.resolved.runs}
    records = p.resolved.study.records
    failed = sum(r["status"] != "ok" for r in p.rows.values())
    for res in results:
        run = by_id[res.id]
        rec = res.record
        metrics = res.metrics or {}
        kept = keeps_record(records, res.status)
        p.demand.add(run.id, res.demand_key, res.demand)
        if not kept and f"{run.id}.npz" in p.records_found:
            # an earlier pass's record of it (a fault since fixed) is stale now
            (p.runs_dir / f"{run.id}.npz").unlink(missing_ok=True)
        if rec is not None:
            if kept:
                rec.save(p.runs_dir / f"{run.id}.npz", sync=False)  # as the workers do
            metrics = p.metrics(rec)
        p.keep(
            run, res.status, res.message, res.wall, metrics,
            message=res.message, wall_time=res.wall, resumed=False,
        )  # fmt: skip
        if not kept and p.journal is not None and not res.row_saved:
            # No record holds this run (nor its worker's row file: Dask's, a crash's): its
            # row is journaled until the summary is written.
            demand = p.demand.key.get(run.id, ""), p.demand.demand.get(run.id)
            p.journal.write(run.id, p.rows[run.id], p.info[run.id], demand)
        failed += res.status != "ok"
        if bar is not None:
            # the count first: the bar is drawn again under a line written above it, and
            # when the run is counted (it would show the count before this run's failure)
            bar.set_postfix_str(f"failed {failed}", refresh=False)
            if res.status != "ok":  # named as it happens: an interrupt must not lose it
                bar.write(p.failure_line(run.id))
            count.received_one()


def _read_back_finished(p: _Pass) -> None:
    """After an interrupt: keep the runs whose records are on disk though no result came.

    A worker writes its record before the runner hears of it: a run whose record is on disk
    is finished, and its row is kept too.
    """
    side, records = read_worker_rows(p.runs_dir), p.resolved.study.records
    for run in p.resolved.runs:
        if run.id in p.rows or _keep_worker_row(p, run, side.get(run.id), records, False):
            continue
        rec = _load_existing(p.runs_dir / f"{run.id}.npz", run.id)
        if rec is None or rec.status in RETRIED_STATUSES:
            continue
        with contextlib.suppress(Exception):
            p.keep(
                run, rec.status, rec.message, math.nan, p.metrics(rec),
                wall_time=math.nan, resumed=False,
            )  # fmt: skip


def _write_summary_rows(p: _Pass) -> None:
    # Runs not finished this time keep the row an earlier pass gave them (an 'error' or
    # 'crashed' run has no record, only its row).
    ordered = [
        p.rows.get(r.id) or p.old_rows[r.id]
        for r in p.resolved.runs
        if r.id in p.rows or r.id in p.old_rows
    ]
    if ordered or not (p.out / "summary.csv").exists():
        _write_summary(p.out / "summary.csv", ordered)


def _write_manifest(p: _Pass, interrupted: bool, compile_s: float, counts, settings) -> None:
    """``manifest.json``: the pass (``counts``: resumed, retried), its ``settings`` (executor,
    jobs, scheduler, timeout), the versions and machine, and each run's entry."""
    resolved, (n_resumed, retried) = p.resolved, counts
    executor, jobs, scheduler, timeout = settings
    manifest = {
        "study": resolved.name,
        "file": resolved.file,
        "out": str(p.out),
        "started": p.started,
        "ended": _now(),
        "interrupted": interrupted,
        "elapsed": time.perf_counter() - p.t0,
        "compile_s": compile_s,  # of the elapsed: compiling the loop's kernels
        "executor": executor,
        "jobs": jobs,
        "scheduler": scheduler,
        "timeout": timeout,
        "n_runs": len(resolved.runs),
        "n_resumed": n_resumed,
        "n_retried": retried,
        "versions": _versions(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "host": socket.gethostname(),
        "git": _git_commit(),
        "runs": {
            r.id: {"label": r.label, **(p.info.get(r.id) or p.old[r.id])}
            for r in resolved.runs
            if r.id in p.info or r.id in p.old
        },
        # a controller's runs in a case that are another case's (no run of its own there):
        # its comparisons there are not applicable (reports.claims)
        "merged": [
            {"label": lab, "case": case, "runs_of": other} for lab, case, other in resolved.merged
        ],
    }
    _atomic_write(
        p.out / "manifest.json",
        json.dumps(manifest, indent=1, default=json_default, allow_nan=True) + "\n",
    )


def _ready(p: _Pass, todo: list[Task], retried: int, progress: bool | None, settings):
    """Say what is resumed, warm the loop's kernels, start the bar: (compile time, s; the bar
    or None; its count)."""
    executor, _, scheduler, _ = settings
    n_resumed = len(p.rows)
    shown = sys.stderr.isatty() if progress is None else progress
    _say_resumed(p, retried, len(todo), progress, shown)
    compile_s = 0.0
    if todo and (executor == "local" or scheduler is None):
        # Loaded (or compiled, said on stderr, a terminal or not) before the bar starts,
        # so that its rate and ETA are the runs' own, not a first-use compile's. A Dask
        # cluster elsewhere (--scheduler) has its own disk cache: not warmed from here.
        compile_s = _warm_kernels(progress is not False, todo)
    bar = _progress(len(p.resolved.runs), n_resumed, shown)
    return compile_s, bar, _BarCount(bar, n_resumed)


def _start_runs(todo: list[Task], settings, cluster_kwargs, in_flight) -> Iterator[Result]:
    """The results of the tasks as they come, from the executor ``settings`` name (executor,
    jobs, scheduler, timeout); ``in_flight`` moves the bar per finished run (local)."""
    executor, jobs, scheduler, timeout = settings
    # Every run is one run of the fast loop (study.loop); a sweep spreads them over the
    # workers.
    if executor == "local":
        # the bar moves per finished run, though the results come per chunk
        return _run_local(todo, jobs, execute_run, timeout, in_flight)
    return _run_dask(todo, jobs, scheduler, cluster_kwargs, execute_run, timeout)


def run_study(
    resolved: ResolvedStudy,
    out_dir: str | Path | None = None,
    *,
    jobs: int = 2,
    executor: str = "local",
    scheduler: str | None = None,
    progress: bool | None = None,
    cluster_kwargs: dict | None = None,
    timeout: float | None = DEFAULT_RUN_TIMEOUT,
    force: bool = False,
) -> Results:
    """Run every run of a resolved study that is not already in ``out_dir``.

    Parameters
    ----------
    resolved : ResolvedStudy
        From :func:`study.schemas.study.load_study` (validated and built already).
    out_dir : path, optional
        Default ``results/<study name>``. A results folder belongs to one resolved study:
        another one is refused (:class:`RunnerError`) unless ``force``.
    jobs : int
        Worker processes (local) or LocalCluster workers (dask); 1 to :data:`MAX_JOBS`, and
        never more than there are runs to do.
    executor : {"local", "dask"}
    scheduler : str, optional
        A Dask scheduler address; without one a LocalCluster on 127.0.0.1 is started.
    progress : bool, optional
        Show a progress bar on stderr; default only when stderr is a terminal.
    cluster_kwargs : dict, optional
        Extra keyword arguments of ``dask.distributed.LocalCluster`` (e.g. ``processes=False``).
    timeout : float or None
        Run timeout, s: a run still going after it is stopped and recorded ``timeout`` (its
        worker is replaced). None or 0: no limit.
    force : bool
        Take over a folder holding another study: its summary rows and the records of runs
        that are not in this study are discarded (and listed on stderr).

    Returns
    -------
    Results
        The summary (read back from ``summary.csv``) and access to each run's record.

    Raises
    ------
    RunnerError
        The folder is locked, holds another study, holds a symbolic link, or a file in it
        cannot be read; nothing is run then.
    KeyboardInterrupt
        On the user's Ctrl-C or SIGTERM (with the handlers of :mod:`study.core.interrupts`): what
        finished is in ``summary.csv`` and ``manifest.json`` (``"interrupted": true``).
    """
    _check_arguments(executor, jobs, timeout)
    out = _out_folder(resolved, out_dir)
    with StudyLock(out):
        p = _open_pass(out, resolved, force)
        p.journal = Journal(out)
        todo, retried = _resume(p, executor)
        n_resumed = len(p.rows)
        settings = (executor, jobs, scheduler, timeout)
        compile_s, bar, count = _ready(p, todo, retried, progress, settings)
        results = _start_runs(todo, settings, cluster_kwargs, count.in_flight if bar else None)
        interrupted = True
        try:
            _receive(p, results, bar, count)
            interrupted = False
        finally:
            # Stop the workers now (on an interrupt: mid-run), with SIGINT/SIGTERM NOT held
            # back: waiting on workers is never done with the signals blocked (a wait that
            # hung there would need kill -9). A second Ctrl-C during it only cuts the wait.
            with contextlib.suppress(Exception, KeyboardInterrupt):
                results.close()
            with _signals_deferred():  # a second Ctrl-C must not cut the summary short
                if bar is not None:
                    bar.close()
                if interrupted:
                    _read_back_finished(p)
                _write_summary_rows(p)
                p.demand.write(out / "demand.json", [r.id for r in resolved.runs], _atomic_write)
                _write_manifest(p, interrupted, compile_s, (n_resumed, retried), settings)
                p.journal.remove()  # the summary and the manifest hold its rows now
                remove_worker_rows(p.runs_dir)
    return Results.load(out)


def _float(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


@contextlib.contextmanager
def _signals_deferred():
    """Hold SIGINT/SIGTERM back while the summary and manifest are written (main thread)."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    blocked = threading.current_thread() is threading.main_thread() and hasattr(
        signal, "pthread_sigmask"
    )
    if blocked:
        signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        if blocked:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, sigs)


def _canonical(doc: Any) -> str:
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), default=str)


def _claim(out: Path, resolved: ResolvedStudy, force: bool) -> tuple[dict, dict[str, dict]]:
    """Check that ``out`` is new or holds this very study; returns its manifest and rows.

    A folder holding another resolved study (other ``--set`` values, an edited study file),
    or files of no study at all, is refused unless ``force``: then what is discarded is
    listed on stderr and the records of runs not in this study are removed.
    """
    config = out / "config.resolved.yaml"
    entries = [p for p in out.iterdir() if p.name != ".lock"] if out.is_dir() else []
    if not entries:
        return {}, {}
    problem = None
    if not config.exists():
        problem = (
            f"{out} is not empty and holds no study (no config.resolved.yaml); "
            "use a new or empty folder"
        )
    else:
        try:
            mine = yaml.safe_load(yaml.safe_dump(resolved.document, sort_keys=False))
            theirs = read_resolved_config(config)
        except ResultsError as exc:
            problem = f"{exc}; the folder's study is unknown"
        else:
            # Claims are questions asked of the results, not part of what is run: a study
            # that only restates its claims is the same study (its report is re-made).
            mine, theirs = _runs_part(mine), _runs_part(theirs)
            if _canonical(mine) != _canonical(theirs):
                diff = _first_difference(theirs, mine)
                problem = (
                    f"{out} holds another study ({theirs.get('name')!r}, resolved differently"
                    f"{': ' + diff if diff else ''}); use another --out"
                )
    manifest, rows = {}, {}
    if problem is None:
        try:
            if (out / "manifest.json").exists():
                manifest = read_manifest(out / "manifest.json")
            if (out / "summary.csv").exists():
                rows = _read_rows(out / "summary.csv")
        except ResultsError as exc:
            problem = str(exc)
    if problem is None:
        # A pass killed before it wrote its summary left its finished rows in the journal.
        j_rows, j_info, _ = read_journal(out)
        rows.update(j_rows)
        if j_info:
            manifest["runs"] = {**manifest.get("runs", {}), **j_info}
        return manifest, rows
    if not force:
        raise RunnerError(f"{problem}, or --force to discard what it holds")
    # --force: say what goes. Records of this study's runs stay (they resume).
    keep = {f"{r.id}.npz" for r in resolved.runs}
    runs_dir = out / "runs"
    orphans = (
        sorted(p for p in runs_dir.glob("*.npz") if p.name not in keep) if runs_dir.is_dir() else []
    )
    others = [p.name for p in entries if p.name not in (*_OWN_FILES, "runs")]
    ids = {r.id for r in resolved.runs}
    rows, info = _rows_of(out, ids)  # a run id fixes its scenario: these rows are results
    # and the rows of its workers' files (a killed pass's), which the pass keeps (_resume)
    kept = len(rows.keys() | (read_worker_rows(out / "runs").keys() & ids))
    print(
        f"--force: {problem}; discarding its summary and manifest"
        + (f", keeping the rows of its {kept} run(s) that are this study's" if kept else "")
        + (f", {len(orphans)} record(s) of runs not in this study" if orphans else "")
        + (f" (left in place, not the runner's: {', '.join(sorted(others))})" if others else ""),
        file=sys.stderr,
    )
    for p in orphans:
        p.unlink(missing_ok=True)
    for name in ("summary.csv", "manifest.json", JOURNAL):
        with contextlib.suppress(OSError):
            (out / name).unlink()
    return {"runs": info}, rows


def _rows_of(out: Path, ids: set[str]) -> tuple[dict[str, dict], dict[str, dict]]:
    """The summary rows and manifest entries (the journal's too) of the runs ``ids`` that a
    folder holds, whatever study it holds them for (unreadable files: none)."""
    rows: dict[str, dict] = {}
    info: dict[str, dict] = {}
    with contextlib.suppress(ResultsError, OSError):
        if (out / "summary.csv").exists():
            rows = _read_rows(out / "summary.csv")
        if (out / "manifest.json").exists():
            info = dict(read_manifest(out / "manifest.json").get("runs") or {})
    j_rows, j_info, _ = read_journal(out)
    rows.update(j_rows)
    info.update(j_info)
    return {i: r for i, r in rows.items() if i in ids}, {i: e for i, e in info.items() if i in ids}


def _runs_part(doc: Any) -> Any:
    """The resolved document without the keys that change no run: ``claims`` (questions
    asked of the results) and ``records`` (which records are kept: a sweep run with
    ``records: none`` resumes with ``records: all``, running again the runs it has no
    record of)."""
    if isinstance(doc, dict):
        return {k: v for k, v in doc.items() if k not in ("claims", "records")}
    return doc


def _first_difference(a: Any, b: Any, path: str = "") -> str:
    """The first key path where two documents differ, e.g. ``scenario.duration: 2.0 -> 3.0``."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in list(dict.fromkeys([*a, *b])):
            if k not in a or k not in b or _canonical(a[k]) != _canonical(b[k]):
                sub = f"{path}.{k}" if path else str(k)
                if k in a and k in b:
                    return _first_difference(a[k], b[k], sub)
                return f"{sub} {'added' if k in b else 'removed'}"
        return ""

    def short(v):
        text = _canonical(v)
        return text if len(text) <= 40 else text[:37] + "..."

    return f"{path or '<top level>'}: {short(a)} -> {short(b)}"


def _read_rows(path: Path) -> dict[str, dict]:
    """An existing summary.csv as ``{run id: {column: cell text}}``."""
    columns, table = read_summary_table(path)
    return {row[columns.index("id")]: dict(zip(columns, row, strict=True)) for row in table}


class _BarCount:
    """What the progress bar shows: the runs done, as the results received (resumed ones
    included) and the runs finished in the chunks still in flight (:func:`_run_local`'s
    ``progress``). The bar never moves back: a chunk's runs leave the in-flight count a
    moment before its results arrive."""

    def __init__(self, bar, received: int):
        self.bar, self.received, self.ahead = bar, received, 0

    def received_one(self) -> None:
        self.received += 1
        self._show()

    def in_flight(self, n: int) -> None:
        self.ahead = n
        self._show()

    def _show(self) -> None:
        if self.bar is None:
            return
        target = min(self.bar.total, self.received + self.ahead)
        if target > self.bar.n:
            self.bar.update(target - self.bar.n)


def _progress(total: int, initial: int, enabled: bool | None):
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return None
    from tqdm import tqdm

    # A pseudo-terminal that reports no size (some CI runners, editors' shells) gets an empty
    # bar from dynamic_ncols: draw 80 columns there.
    try:
        width = os.get_terminal_size(sys.stderr.fileno()).columns
    except (OSError, ValueError):
        width = 0
    size = {"dynamic_ncols": True} if width > 0 else {"ncols": 80, "nrows": 24}
    return tqdm(total=total, initial=initial, unit="run", file=sys.stderr, **size)


def saved_rows(out: Path) -> set[str]:
    """Ids of the runs whose summary row (``summary.csv`` or the journal) is a result a rerun
    keeps (not a fault it retries): what an interrupted sweep that keeps no records saved."""
    rows: dict[str, dict] = {}
    if (out / "summary.csv").is_file():
        with contextlib.suppress(ResultsError):
            rows = _read_rows(out / "summary.csv")
    rows.update(read_journal(out)[0])
    rows.update(read_worker_rows(out / "runs"))  # a killed pass's workers' (the only copy)
    policy = _records_policy(out)
    return {
        i
        for i, r in rows.items()
        if (status := str(r.get("status", ""))) not in RETRIED_STATUSES
        and not keeps_record(policy, status)
    }


def _records_policy(out: Path) -> str:
    """The ``records`` of the study in results folder ``out`` (``all`` when unknown)."""
    try:
        return str(read_resolved_config(out / "config.resolved.yaml").get("records", "all"))
    except (ResultsError, AttributeError):
        return "all"


def _read_json(path: Path) -> dict:
    """A manifest for display: {} when it is missing or unusable (never a traceback)."""
    try:
        return read_manifest(path)
    except ResultsError:
        return {}


# ---------------------------------------------------------------------------- results
class Results:
    """A study's results folder: the summary as a table and each run's record.

    Attributes
    ----------
    out : Path
        The results folder.
    rows : list of dict
        ``summary.csv``, one dict per run (numbers as float, swept values as parsed JSON).
    """

    def __init__(self, out: Path, rows: list[dict], columns: list[str]):
        self.out, self.rows, self.columns = Path(out), rows, columns

    @classmethod
    def load(cls, out: str | Path) -> Results:
        """Read a results folder written by :func:`run_study`.

        Raises
        ------
        ResultsError
            If ``summary.csv`` is missing, not text, not CSV or its rows do not match its
            header (the message names the file).
        """
        out = Path(out)
        columns, raw = read_summary_table(out / "summary.csv")
        metric_start = columns.index("wall_time") if "wall_time" in columns else len(columns)
        params = set(columns[len(BASE_COLUMNS) : metric_start])
        rows = []
        for values in raw:
            row = {}
            for c, v in zip(columns, values, strict=True):  # lengths checked by the reader
                row[c] = _parse(v, c in _TEXT_COLUMNS, c in params)
            rows.append(row)
        return cls(out, rows, columns)

    def __len__(self) -> int:
        return len(self.rows)

    def __repr__(self) -> str:
        return f"Results({str(self.out)!r}, {len(self)} runs, {self.counts()})"

    @property
    def ids(self) -> list[str]:
        return [r["id"] for r in self.rows]

    @property
    def failed(self) -> list[dict]:
        """Rows whose status is not ``ok``."""
        return [r for r in self.rows if r["status"] != "ok"]

    def counts(self) -> dict[str, int]:
        """Number of runs per status."""
        out: dict[str, int] = {}
        for r in self.rows:
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out

    def column(self, name: str) -> np.ndarray:
        """One summary column as an array (floats where the column is numeric)."""
        vals = [r.get(name) for r in self.rows]
        try:
            return np.array([np.nan if v is None else v for v in vals], dtype=float)
        except (TypeError, ValueError):
            return np.array(vals, dtype=object)

    def record(self, key: str) -> Record:
        """The record of a run, by id (or by the label of a study with one run per label)."""
        ids = [r["id"] for r in self.rows if key in (r["id"], r["label"])]
        if len(ids) != 1:
            raise KeyError(f"{key!r} matches {len(ids)} runs; give a run id")
        path = self.out / "runs" / f"{ids[0]}.npz"
        if not path.is_file():
            row = next(r for r in self.rows if r["id"] == ids[0])
            policy = _records_policy(self.out)
            why = (
                f"the study keeps records: {policy}"
                if policy != "all"
                else "the run failed before it made one"
            )
            raise FileNotFoundError(
                f"{path}: run {ids[0]} ({row['status']}) has no record: {why}; its summary "
                "row holds its metrics (rerun with records: all to get the records)"
            )
        return Record.load(path)

    def to_pandas(self):
        """The summary as a ``pandas.DataFrame``.

        pandas is an optional dependency: ``pip install 'cdr-study[pandas]'``.
        """
        try:
            import pandas as pd
        except ModuleNotFoundError as exc:
            raise ModuleNotFoundError(
                "Results.to_pandas() needs pandas, which is an optional dependency of "
                "cdr-study: pip install 'cdr-study[pandas]' (or pip install pandas)",
                name=exc.name,
            ) from exc

        return pd.DataFrame(self.rows, columns=self.columns)

    def manifest(self) -> dict:
        return _read_json(self.out / "manifest.json")

    def describe(self, verbose: bool = False) -> str:
        """A few lines for the end of a run: counts, the runs not ok, where the summary is.

        Runs are named by label, case and swept values (long values cut), as
        ``cdr-study run`` prints them; ``verbose`` lists every run.
        """
        from .console import case_only_keys, counts_line, run_lines

        man = self.manifest()
        try:
            doc = yaml.safe_load((self.out / "config.resolved.yaml").read_text()) or {}
        except (OSError, yaml.YAMLError):
            doc = {}
        metric_start = self.columns.index("wall_time") if "wall_time" in self.columns else 0
        sweep_keys = self.columns[len(BASE_COLUMNS) : metric_start]
        lines = [
            counts_line(
                man.get("study", self.out.name),
                self.counts(),
                man.get("n_resumed", 0),
                man.get("elapsed", float("nan")),
            )
        ]
        lines += run_lines(self.rows, sweep_keys, case_only_keys(doc.get("sweep")), verbose=verbose)
        lines.append(f"summary: {self.out / 'summary.csv'}")
        return "\n".join(lines)


def _parse(v: str, text: bool, param: bool) -> Any:
    if text:
        return v
    if v == "":
        return None
    if param:
        try:
            return json.loads(v)
        except ValueError:
            return v
    try:
        return float(v)
    except ValueError:
        return v
