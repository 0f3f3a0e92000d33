"""Tell a user's Ctrl-C (or SIGTERM) apart from a ``KeyboardInterrupt`` a controller raises.

The loop treats anything a controller raises as that run's ``controller_error``; only an
interrupt that really came from the user (a signal) stops a study. The command-line entry
points :func:`install` handlers that note the signal before raising ``KeyboardInterrupt``; code
that runs without them (the Python API, a notebook) keeps Python's default: every
``KeyboardInterrupt`` counts as the user's.
"""

from __future__ import annotations

import contextlib
import signal
import threading

__all__ = ["install", "requested", "is_user_interrupt", "in_worker", "handled"]

_installed = False
_requested = False


def _handler(signum, frame):  # noqa: ARG001 - the signal module's signature
    global _requested
    _requested = True
    raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")


def install() -> None:
    """Route SIGINT and SIGTERM through the noting handler (main thread only)."""
    global _installed
    signal.signal(signal.SIGINT, _handler)
    signal.signal(signal.SIGTERM, _handler)
    _installed = True


def requested() -> bool:
    """True once the user interrupted this process (through the installed handler)."""
    return _requested


def is_user_interrupt(exc: BaseException) -> bool:
    """True if ``exc`` must stop the study: a signal from the user, not a controller's raise."""
    if not isinstance(exc, KeyboardInterrupt):
        return False
    return _requested or not _installed


def in_worker() -> None:
    """Mark this process as a study's worker: no ``KeyboardInterrupt`` in it is the user's.

    Workers ignore SIGINT (the runner handles the user's Ctrl-C and stops them), so an
    interrupt raised inside one can only come from a controller.
    """
    global _installed, _requested
    _installed, _requested = True, False


@contextlib.contextmanager
def handled():
    """:func:`install` for the duration of a block, then put back what was there before.

    The command line runs inside it, so calling ``study.cli.main`` in-process (tests, a
    notebook) leaves the caller's signal handling as it was. Outside the main thread (where
    handlers cannot be set) it does nothing.
    """
    global _installed, _requested
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    saved = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM))
    state = (_installed, _requested)
    install()
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, saved[0])
        signal.signal(signal.SIGTERM, saved[1])
        _installed, _requested = state
