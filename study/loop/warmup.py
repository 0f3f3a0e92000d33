"""The compiled loop's first use: say that it compiles and for about how long, and time it.

numba compiles the loop's kernel (:func:`study.loop.kernels.advance` and the plant, sensor and
law kernels it calls) on its first call after an install, an upgrade or an edit of a kernel,
and keeps the machine code in its disk cache: later processes load it in about a second.
:func:`warm_kernels` loads or compiles it up front, and on a cache miss first says so in one
line (:func:`compile_line`), so that a first run's silent minute is not taken for a hang; it
returns the seconds spent compiling, which the command line states apart from the run's own.
:func:`announce_compile` says the line alone, earlier, where a step before the warm-up calls a
few kernels (a rigid platform's workspace check at load); the line is said once per process.
"""

from __future__ import annotations

import os
import sys
import time
import types

__all__ = [
    "ADVANCE_COMPILE_S",
    "KERNEL_COMPILE_S",
    "announce_compile",
    "busy_factor",
    "compile_estimate",
    "compile_line",
    "compiling_note",
    "is_cached",
    "loop_kernels",
    "uncached_kernels",
    "warm_kernels",
]

# The estimate is a constant per kernel, measured here (2-core x86_64, numba 0.68, Python 3.11):
# with an empty cache the first call took 57 s on a quiet machine (docs/benchmarks.md,
# compile_s) and 68 s of CPU time on a busy one; with only ``advance`` (and its two helpers)
# uncached, 24 s of CPU time. The rest, over the 36 other kernels, is about 1.2 s each; scaled
# to the quiet machine's 57 s: 20 s for ``advance`` and 1 s for each other kernel. The
# kernels' sizes differ (the QP solvers take longer than the small helpers) and a busy
# machine takes longer (:func:`busy_factor`): the line says "~".
#: Seconds numba takes to compile ``advance`` when the kernels it calls are cached.
ADVANCE_COMPILE_S = 20.0
#: Seconds for each other kernel (a plant, sensor, law or QP kernel) it has to compile too.
KERNEL_COMPILE_S = 1.0

#: What this process has done: the kernels are loaded once, the line said once.
_STATE = {"done": False, "announced": False}


def loop_kernels() -> list:
    """The numba kernels the compiled loop runs: :func:`~study.loop.kernels.advance` and every
    kernel its code refers to, transitively (by the global names of their code).

    Kernels inlined into their callers (``inline="always"``) are left out: numba neither
    compiles nor caches them on their own.
    """
    from numba.core.registry import CPUDispatcher

    from . import kernels

    found: dict = {kernels.advance: None}  # insertion-ordered: advance first
    todo = [kernels.advance]
    while todo:
        fn = todo.pop().py_func
        for code in _code_objects(fn.__code__):
            for name in code.co_names:
                obj = fn.__globals__.get(name)
                if isinstance(obj, CPUDispatcher) and obj not in found:
                    found[obj] = None
                    todo.append(obj)
    return [k for k in found if k.targetoptions.get("inline") != "always"]


def _code_objects(code: types.CodeType):
    """``code`` and the code objects nested in it (comprehensions, inner functions)."""
    yield code
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _code_objects(const)


def is_cached(kernel) -> bool:
    """Whether numba's disk cache holds machine code of ``kernel`` for this machine and this
    source (any signature: the loop calls each kernel with one). Reads numba's cache index,
    as numba does before it compiles; True when that cannot be read (numba's internals
    moved): then nothing is announced, as before this check existed."""
    try:
        cache = kernel._cache
        index = cache._cache_file._load_index()  # {} when missing, stale or another numba's
        # The index key is (signature, CPU and OS, hashes of the bytecode): all but the first.
        want = cache._index_key(None, kernel.targetctx.codegen())[1:]
        return any(key[1:] == want for key in index)
    except Exception:
        return True


def uncached_kernels() -> list[str]:
    """Names (``module.function``) of the loop's kernels that a first call would compile;
    empty when ``advance`` is cached (its machine code holds its callees': none is compiled).
    """
    kernels = loop_kernels()
    if is_cached(kernels[0]):
        return []
    return [f"{k.py_func.__module__}.{k.__name__}" for k in kernels if not is_cached(k)]


def compile_estimate(names: list[str], busy: float = 1.0) -> float:
    """Seconds to compile ``names`` (from :func:`uncached_kernels`): a constant per kernel,
    :data:`ADVANCE_COMPILE_S` for the loop's entry and :data:`KERNEL_COMPILE_S` for each other,
    times ``busy`` (:func:`busy_factor`: how much slower a loaded machine compiles)."""
    if not names:
        return 0.0
    n_other = sum(not n.endswith(".advance") for n in names)
    return (ADVANCE_COMPILE_S + KERNEL_COMPILE_S * n_other) * max(1.0, busy)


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


def compile_line(seconds: float) -> str:
    """The one line said before a compile: ``compiling the simulation kernels (first run
    only, ~55 s)``; the estimate rounded to 5 s (to 1 s below 10 s)."""
    step = 5 if seconds >= 10 else 1
    return (
        "compiling the simulation kernels "
        f"(first run only, ~{max(1, round(seconds / step) * step)} s)"
    )


def compiling_note(seconds: float) -> str:
    """What a run's last line adds for a compile: `` (plus 52 s compiling the kernels once)``,
    or ``""`` when nothing was compiled."""
    if not seconds > 0:
        return ""
    return f" (plus {seconds:.0f} s compiling the kernels once)"


def announce_compile() -> None:
    """Say :func:`compile_line` on stderr, once per process, when the loop's kernels are not
    cached; compile nothing. For a step that calls a few kernels before the warm-up (a rigid
    platform's workspace check at load calls the QP kernels): the line comes before them."""
    if _STATE["announced"] or _STATE["done"]:
        return
    try:
        names = uncached_kernels()
    except ImportError:  # no numba: nothing to compile
        return
    if names:
        _STATE["announced"] = True
        print(compile_line(compile_estimate(names, busy_factor())), file=sys.stderr, flush=True)


def warm_kernels(announce: bool = True) -> float:
    """Load the compiled loop's kernels into this process, compiling them first when numba's
    disk cache does not hold them; once per process.

    Parameters
    ----------
    announce : bool
        Print :func:`compile_line` on stderr before a compile (a terminal or not, as the
        command line's other progress lines).

    Returns
    -------
    float
        Seconds spent compiling (the warm-up's wall time on a cache miss), 0.0 when the
        kernels were cached or already loaded.
    """
    if _STATE["done"]:
        return 0.0
    _STATE["done"] = True
    try:
        names = uncached_kernels()
    except ImportError:  # no numba: nothing to compile (the run says the compiled loop is off)
        return 0.0
    if names and announce and not _STATE["announced"]:
        estimate = compile_estimate(names, busy_factor())
        print(compile_line(estimate), file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    _run_once()
    return time.perf_counter() - t0 if names else 0.0


def _run_once() -> None:
    """A two-step run on the compiled loop: its first call compiles or loads the kernel (whose
    one signature serves every run)."""
    from controllers.registry import resolve
    from plants import Constant, one_cable

    from .run import simulate

    simulate(one_cable(), None, resolve("pd")(), Constant([1.0]), 0.002)
