"""Saying that numba compiles, before it does: one line on stderr, the first time only.

numba compiles a kernel on its first use after an install, an upgrade or an edit, and keeps
the machine code in its disk cache (later processes load it in well under a second). A first
run's silent quarter minute must not be taken for a hang: :func:`announce_kernels` says
``compiling ... (first run only, ~15 s)`` when a kernel is not in the cache. It lives in
:mod:`plants`, the lowest layer, so that the loop (:mod:`study.loop.warmup`) and the
controllers' own kernels (the linear MPC's) say it the same way.
"""

from __future__ import annotations

import os
import sys

__all__ = [
    "announce_kernels",
    "busy_factor",
    "compile_line",
    "compile_seconds",
    "is_cached",
    "track_compiles",
]

#: What this process has said (one line per kind of kernel).
_SAID: set[str] = set()


def is_cached(kernel) -> bool:
    """Whether numba's disk cache holds machine code of ``kernel`` for this machine and this
    source (any signature). Reads numba's cache index, as numba does before it compiles;
    True when that cannot be read (numba's internals moved): then nothing is announced."""
    try:
        cache = kernel._cache
        index = cache._cache_file._load_index()  # {} when missing, stale or another numba's
        # The index key is (signature, CPU and OS, hashes of the bytecode): all but the first.
        want = cache._index_key(None, kernel.targetctx.codegen())[1:]
        return any(key[1:] == want for key in index)
    except Exception:
        return True


def busy_factor() -> float:
    """How many times slower than on an idle machine a compile (one thread) runs now: the
    1-minute load average over the cores, at least 1; 1 where the load is not known.

    A compile is one busy thread: with more runnable threads than cores it gets about a
    core's ``cores / load`` (a compile measured at 57 s idle took 166 s at a load of 7 on
    2 cores: 2.9x, the load said 3.5x).
    """
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    try:
        return max(1.0, os.getloadavg()[0] / cores)
    except (AttributeError, OSError):  # no load average (Windows)
        return 1.0


def compile_line(seconds: float, what: str = "the simulation kernels") -> str:
    """The one line said before a compile: ``compiling the simulation kernels (first run
    only, ~55 s)``; the estimate rounded to 5 s (to 1 s below 10 s)."""
    step = 5 if seconds >= 10 else 1
    return f"compiling {what} (first run only, ~{max(1, round(seconds / step) * step)} s)"


def announce_kernels(kernels, what: str, seconds: float) -> None:
    """Say :func:`compile_line` for ``what`` on stderr when one of ``kernels`` (numba
    dispatchers) is not in the disk cache: once per process; ``seconds`` is the estimate on
    an idle machine (scaled by :func:`busy_factor`)."""
    if what in _SAID:
        return
    _SAID.add(what)
    if all(is_cached(k) for k in kernels):
        return
    print(compile_line(seconds * busy_factor(), what), file=sys.stderr, flush=True)


#: numba's compile timer in this process (:func:`track_compiles`); None before it starts.
_TIMER = None


def track_compiles() -> None:
    """Time every numba compile in this process from now on (numba's ``numba:compile``
    event: a kernel loaded from the disk cache is no compile), for :func:`compile_seconds`.
    Imports numba; a second call does nothing."""
    global _TIMER
    if _TIMER is None:
        from numba.core import event

        timer = event.TimingListener()  # nested compiles (a kernel's callees) count once
        event.register("numba:compile", timer)
        _TIMER = timer


def compile_seconds() -> float:
    """Wall seconds this process has spent in numba compiles since :func:`track_compiles`
    (0.0 before it, or when nothing compiled)."""
    return _TIMER.duration if _TIMER is not None and _TIMER.done else 0.0
