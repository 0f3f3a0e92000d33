"""Controllers behind one interface (:class:`Controller`), found through a registry."""

from .base import Command, ControlContext, Controller, ControllerParams, Observation
from .registry import BUILTINS, ControllerLookupError, available, make_controller, resolve

__all__ = [
    "Command",
    "ControlContext",
    "Controller",
    "ControllerParams",
    "Observation",
    "BUILTINS",
    "ControllerLookupError",
    "available",
    "make_controller",
    "resolve",
]
