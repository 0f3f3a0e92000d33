"""Plants: the general m-cable point-mass CDR, the paper's rigs, limits and references."""

from .actuator import Actuation, Actuator, Limits
from .limits import BoxLimit, LimitError, Schedule, TensionLimit
from .presets import PRESETS, four_cable, make_rig, one_cable, two_cable
from .references import Constant, Quintic, Reference, RefSample, Sinusoid, Stack, Sum, Waypoints
from .rig import Rig, RigError, RigGeometryError
from .tension import Distribution, TensionDistributor

__all__ = [
    "Actuation",
    "Actuator",
    "Limits",
    "BoxLimit",
    "LimitError",
    "Schedule",
    "TensionLimit",
    "PRESETS",
    "four_cable",
    "make_rig",
    "one_cable",
    "two_cable",
    "Constant",
    "Quintic",
    "RefSample",
    "Reference",
    "Sinusoid",
    "Stack",
    "Sum",
    "Waypoints",
    "Rig",
    "RigError",
    "RigGeometryError",
    "Distribution",
    "TensionDistributor",
]
