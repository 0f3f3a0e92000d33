"""A run's numerics: warnings kept as the run's notes, and a blow-up of the inputs told apart.

* numpy's floating-point ``RuntimeWarning`` s (overflow, invalid value, divide by zero) raised
  while a run is set up and runs are captured (:func:`captured_warnings`), never printed raw
  with their source lines: the record keeps them in ``meta["notes"]`` (counted, one line each)
  and its message ends with them;
* a state or command that is not finite at the very first step, when a number of the inputs
  is beyond the physical-sanity bound :data:`MAX_MAGNITUDE`, is the inputs' fault, not the
  physics': the run is recorded ``error`` with the parameter named (:func:`first_step_verdict`),
  not ``diverged`` (an outcome of the physics, kept as a result). A study refuses such numbers
  at load (``study.schemas.scenario``: exit 2); this is for runs made through the API.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import warnings
from collections.abc import Callable, Iterator
from typing import Any

__all__ = [
    "MAX_MAGNITUDE",
    "captured_warnings",
    "warning_notes",
    "notes_from_warnings",
    "blame_inputs",
]

#: The physical-sanity bound on the numbers of a run's inputs (rig, limits, controller
#: parameters, effects): products and squares of such numbers stay far from overflow.
MAX_MAGNITUDE = 1e15


@contextlib.contextmanager
def captured_warnings() -> Iterator[list[warnings.WarningMessage]]:
    """Collect the ``RuntimeWarning`` s raised inside the block (every one, not once per
    line); other warnings go on as they would."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        yield caught
    for w in caught:  # give back what is not ours to keep
        if not issubclass(w.category, RuntimeWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno, source=w.source)


def warning_notes(caught: list[warnings.WarningMessage]) -> list[str]:
    """One line per distinct runtime warning, with its count: ``numpy: overflow encountered
    in multiply (x3)``."""
    counts: dict[str, int] = {}
    for w in caught:
        if issubclass(w.category, RuntimeWarning):
            text = " ".join(str(w.message).split())
            counts[text] = counts.get(text, 0) + 1
    return [f"RuntimeWarning: {t}" + (f" (x{c})" if c > 1 else "") for t, c in counts.items()]


def notes_from_warnings(run: Callable[..., Any]) -> Callable[..., Any]:
    """Wrap a function that returns a run's ``Record``: the runtime warnings raised inside it
    go into the record (``meta["notes"]``, and a short ``numerics: ...`` in its message), not
    to the terminal."""

    @functools.wraps(run)
    def wrapped(*args, **kwargs):
        with captured_warnings() as caught:
            rec = run(*args, **kwargs)
        notes = warning_notes(caught)
        if not notes:
            return rec
        rec.meta["notes"] = notes
        said = "; ".join(notes[:3]) + (f"; {len(notes) - 3} more" if len(notes) > 3 else "")
        msg = f"{rec.message} (numerics: {said})" if rec.message else f"numerics: {said}"
        return dataclasses.replace(rec, message=msg)

    return wrapped


def _largest(value: Any, path: str = "") -> tuple[str, float] | None:
    """The number of largest magnitude in a nested dict/list, with its dotted path."""
    best: tuple[str, float] | None = None
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return (path, float(value))
    if isinstance(value, dict):
        items = ((f"{path}.{k}" if path else str(k), v) for k, v in value.items())
    elif isinstance(value, list | tuple):
        items = ((f"{path}[{i}]", v) for i, v in enumerate(value))
    else:
        return None
    for p, v in items:
        found = _largest(v, p)
        if found and math.isfinite(found[1]):
            if best is None or abs(found[1]) > abs(best[1]):
                best = found
    return best


def blame_inputs(parts: dict[str, Any]) -> str:
    """The likely input behind a first-step blow-up: the number of largest magnitude among
    ``parts`` (name -> description), when it is beyond :data:`MAX_MAGNITUDE`; else ""."""
    best = _largest(parts)
    if best is None or abs(best[1]) <= MAX_MAGNITUDE:
        return ""
    return (
        f"likely {best[0]} = {best[1]:g}, beyond the physical-sanity bound "
        f"|value| <= {MAX_MAGNITUDE:g} (from the inputs, not the physics)"
    )
