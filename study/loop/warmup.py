"""The compiled loop's first use: say that it compiles and for about how long, and time it.

numba compiles a configuration's loop kernel (:mod:`study.loop.generate`: the loop's step with
that configuration's plant, sensor and law stages) on its first use after an install, an
upgrade or an edit of a kernel, and keeps the machine code in its disk cache: later processes
load it in well under a second. On a cache miss :func:`announce_config` first says so in one
line (:func:`compile_line`), so that a first run's silent half minute is not taken for a hang;
:func:`warm_kernels` compiles given configurations up front and returns the seconds spent,
which the command line states apart from the run's own. :func:`announce_compile` says the line
alone, earlier, where a step before the warm-up calls a few kernels (a rigid platform's
workspace check at load); the line is said once per process.
"""

from __future__ import annotations

import sys

from plants.compile_note import busy_factor, compile_line, is_cached

__all__ = [
    "announce_compile",
    "announce_config",
    "announce_qp",
    "busy_factor",
    "compile_estimate",
    "compile_line",
    "config_line",
    "compiling_note",
    "is_cached",
    "warm_kernels",
]

# The estimates are constants measured here (2-core x86_64, numba 0.68, Python 3.11, empty
# caches, CPU time): a configuration's own kernel (the loop's step with its stages, about
# 12 s for the point mass; the winches' and the rigid platform's code add to it), and, once
# per machine, the kernels every configuration shares (the RK4 and the tension distribution's
# closed forms: about 8 s more; the first point-mass study's compile measured 20-22 s of CPU).
# The QPs compile apart, when a run first needs them (:data:`QP_COMPILE_S`). A busy machine
# takes longer (:func:`busy_factor`): the line says "~".
#: Seconds to compile one configuration's own kernel, by plant stage module.
CONFIG_COMPILE_S = {
    "plants.point_kernel": 12.0,
    "plants.driven_kernel": 20.0,
    "plants.rigid_kernels": 25.0,
}
#: For a plant kind not in :data:`CONFIG_COMPILE_S`.
OTHER_COMPILE_S = 20.0
#: Seconds to compile the kernels every configuration shares, when they are not cached.
SHARED_COMPILE_S = 8.0
#: Plant stage module -> the words a compile line says.
PLANT_WORDS = {
    "plants.point_kernel": "point mass",
    "plants.driven_kernel": "winches and elastic cables",
    "plants.rigid_kernels": "rigid platform",
}

#: What this process has said: the configurations announced, the shared kernels' line.
_STATE = {"announced": False, "said": set()}


def shared_cached() -> bool:
    """Whether the kernels every configuration shares (the tension QPs, compiled into
    :func:`plants.kernels.distribute_qp`) are in numba's disk cache."""
    try:
        from plants import kernels
    except ImportError:  # no numba: nothing is compiled
        return True
    return is_cached(kernels.distribute_qp)


def compile_estimate(config, busy: float = 1.0, shared: bool = True) -> float:
    """Seconds to compile ``config``'s kernel (:class:`study.loop.generate.KernelConfig`),
    and with ``shared`` the kernels every configuration shares, times ``busy``
    (:func:`busy_factor`)."""
    own = CONFIG_COMPILE_S.get(config.plant, OTHER_COMPILE_S)
    return (own + (SHARED_COMPILE_S if shared else 0.0)) * max(1.0, busy)


def config_words(config) -> str:
    """``"point mass, compiled law"``: what a configuration's kernel is, in words."""
    plant = PLANT_WORDS.get(config.plant, config.plant)
    return f"{plant}, {'compiled law' if config.law else 'controller in Python'}"


def config_line(config, busy: float = 1.0, shared: bool = True) -> str:
    """The line said before ``config``'s kernel compiles."""
    what = f"a simulation kernel ({config_words(config)})"
    return compile_line(compile_estimate(config, busy, shared), what)


def compiling_note(seconds: float) -> str:
    """What a run's last line adds for a compile: `` (plus 52 s compiling the kernels once)``,
    or ``""`` when nothing was compiled."""
    if not seconds > 0:
        return ""
    return f" (plus {seconds:.0f} s compiling the kernels once)"


def announce_config(config) -> None:
    """Say :func:`config_line` on stderr before ``config``'s kernel compiles (once per
    configuration and process)."""
    if _STATE["announced"] or config in _STATE["said"]:
        return
    shared = not _STATE["said"] and not shared_cached()  # the first compile pays for them
    _STATE["said"].add(config)
    print(config_line(config, busy_factor(), shared), file=sys.stderr, flush=True)


def announce_compile() -> None:
    """Say that the kernels every configuration shares compile, once per process, when they
    are not cached; compile nothing. For a step that calls them before any run (a rigid
    platform's workspace check at load): its line comes first."""
    if _STATE["announced"] or _STATE["said"] or shared_cached():
        return
    _STATE["said"].add("shared")
    seconds = (SHARED_COMPILE_S + QP_COMPILE_S) * busy_factor()  # the distribution with its QPs
    line = compile_line(seconds, "the tension distribution's kernels")
    print(line, file=sys.stderr, flush=True)


#: Seconds to compile the QP completion of the kernels (study.loop.actuation), when not cached.
QP_COMPILE_S = 14.0


def announce_qp() -> None:
    """Say that the kernels' QP completion compiles (a run's first step that needs the tension
    distribution's QPs, when they are not cached), once per process."""
    if _STATE["announced"] or "qp" in _STATE["said"]:
        return
    _STATE["said"].add("qp")
    line = compile_line(QP_COMPILE_S * busy_factor(), "the tension distribution's QP kernels")
    print(line, file=sys.stderr, flush=True)


def warm_kernels(warm=(), announce: bool = True) -> float:
    """Compile (or load) loop kernels before the runs that need them.

    Parameters
    ----------
    warm : iterable of callables
        Each runs something that builds a kernel (a one-step run of a configuration).
    announce : bool
        Print :func:`compile_line` on stderr before a compile.

    Returns
    -------
    float
        Seconds spent compiling (0.0 when every kernel was cached or already loaded).
    """
    from .generate import compiled_seconds

    said = _STATE["announced"]
    _STATE["announced"] = said or not announce  # silent
    before = compiled_seconds()
    try:
        for fn in warm:
            fn()
    finally:
        if not announce:
            _STATE["announced"] = said
    return compiled_seconds() - before
