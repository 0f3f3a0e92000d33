"""Controllers behind one interface (:class:`Controller`), found through a registry.

The names below are imported on first use (PEP 562): the registry's list of controllers
(``cdr-study list``) needs neither pydantic's models nor the plants' solvers.
"""

from __future__ import annotations

from plants._lazy import lazy_exports

#: public name -> the submodule that defines it
_LAZY = {
    **dict.fromkeys(
        ("Command", "ControlContext", "Controller", "ControllerParams", "Observation"), ".base"
    ),
    **dict.fromkeys(
        ("BUILTINS", "ControllerLookupError", "available", "make_controller", "resolve"),
        ".registry",
    ),
}

__all__ = list(_LAZY)
__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
