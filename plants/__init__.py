"""Plants: the general m-cable point-mass CDR, the 6-DOF rigid-platform CDR, the paper's rigs,
spatial lab rigs, limits, references and the wrench-feasible workspace.

The names below are imported on first use (PEP 562): ``from plants import Rig`` loads
:mod:`plants.rig` alone, not the tension distributor's OSQP and SciPy, so that a command that
only lists the rigs (``cdr-study list``) starts fast.
"""

from __future__ import annotations

from ._lazy import lazy_exports

#: public name -> the submodule that defines it
_LAZY = {
    **dict.fromkeys(("Actuation", "Actuator"), ".actuator"),
    **dict.fromkeys(("BoxLimit", "LimitError", "Limits", "Schedule", "TensionLimit"), ".limits"),
    **dict.fromkeys(("PRESETS", "four_cable", "make_rig", "one_cable", "two_cable"), ".presets"),
    **dict.fromkeys(
        ("Constant", "Quintic", "Reference", "RefSample", "Sinusoid", "Stack", "Sum", "Waypoints"),
        ".references",
    ),
    **dict.fromkeys(("Rig", "RigError", "RigGeometryError"), ".rig"),
    **dict.fromkeys(("RigidRig", "planar_rigid"), ".rigid"),
    **dict.fromkeys(("RIGID_PRESETS", "cogiro", "ipanema3", "make_rigid_rig"), ".rigid_presets"),
    **dict.fromkeys(("Distribution", "TensionDistributor"), ".tension"),
}

__all__ = list(_LAZY)
__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
