"""A conformance check for controllers, built-in or a user's own (like Gymnasium's check_env).

``check_controller(MyController)`` runs it briefly on each rig through the real loop and raises
:class:`ControllerCheckError` with a precise message when it breaks the interface: wrong
output shape or kind, non-finite commands, signals that change shape, a crash.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from plants import Constant, Rig, four_cable, one_cable, two_cable

from .base import Controller

__all__ = ["ControllerCheckError", "check_controller"]


class ControllerCheckError(AssertionError):
    """A controller that does not honour the interface."""


def _start(rig: Rig) -> np.ndarray:
    return np.array([1.2]) if rig.n_dof == 1 else np.array([0.0, 0.7])


def check_controller(
    controller: type[Controller] | Controller,
    rigs: Iterable[Rig] | None = None,
    duration: float = 0.3,
    params: dict | None = None,
) -> None:
    """Run ``controller`` on each rig holding a constant reference and check the interface.

    Parameters
    ----------
    controller : Controller subclass or instance
        A class is instantiated with ``params`` for each rig (a fresh instance per run).
    rigs : iterable of Rig, optional
        Default: the paper's one-, two- and four-cable rigs.
    duration : float, s
        Length of each run.
    """
    from study.simulate import simulate  # the loop lives in study; import late (no cycle)

    for rig in rigs or (one_cable(), two_cable(), four_cable()):
        if isinstance(controller, type):
            if not issubclass(controller, Controller):
                raise ControllerCheckError(f"{controller!r} is not a controllers.Controller")
            inst = controller(params or {})
        else:
            inst = controller
        label = f"{type(inst).__name__} on {rig.name}"
        if inst.output not in ("wrench", "tension"):
            raise ControllerCheckError(f"{label}: output must be 'wrench' or 'tension'")
        p0 = _start(rig)
        rec = simulate(rig, None, inst, Constant(p0), duration)
        if rec.status != "ok":
            raise ControllerCheckError(f"{label}: run ended {rec.status}: {rec.message}")
        if not np.all(np.isfinite(rec.w_cmd)):
            raise ControllerCheckError(f"{label}: non-finite commands")
        for name, sig in rec.signals.items():
            if np.isnan(sig).all():
                raise ControllerCheckError(f"{label}: signal {name!r} never recorded")
        drift = np.abs(rec.x[-1] - p0).max()
        if drift > 0.05:
            raise ControllerCheckError(
                f"{label}: holding a constant reference, the platform drifted {drift:.3g} m"
            )
