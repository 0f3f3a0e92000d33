"""The controller conformance check (:func:`controllers.check.check_controller`) on this loop."""

from __future__ import annotations

from collections.abc import Iterable
from functools import partial

from controllers.base import Controller
from controllers.check import CheckReport
from controllers.check import check_controller as _check
from plants import Rig

from .run import simulate

__all__ = ["check_controller"]


def check_controller(
    controller: type[Controller] | Controller,
    rigs: Iterable[Rig] | None = None,
    duration: float = 0.3,
    params: dict | None = None,
) -> CheckReport:
    """Check ``controller`` against the interface through :func:`study.loop.simulate`.

    See :func:`controllers.check.check_controller` (the same arguments, the loop given).
    """
    # Every declared signal recorded, those on request too: the check looks at each one.
    return _check(controller, rigs, duration, params, simulate=partial(simulate, signals="all"))
