"""A package's public names imported on first use (PEP 562), so that importing it stays cheap.

``import plants`` (or ``controllers``, ``study``) then costs the package's ``__init__`` alone:
``from plants import Rig`` loads :mod:`plants.rig` and what it imports, not the tension
distributor's OSQP and SciPy nor the compiled kernels' numba. ``cdr-study --version`` and
``cdr-study list`` start in a fraction of a second because of it.

It lives in :mod:`plants`, the lowest layer, so that every package above can use it.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping

__all__ = ["lazy_exports"]


def lazy_exports(
    package: str, table: Mapping[str, str]
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of a package whose public names load on first use.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    table : Mapping[str, str]
        Public name -> the submodule defining it, relative to the package (``".rig"``); a
        static table in the package's code (an absolute name is refused).

    Returns
    -------
    tuple of callable
        ``(__getattr__, __dir__)``, to assign at the package's top level.

    Examples
    --------
    In a package's ``__init__.py``::

        _LAZY = {"Rig": ".rig", "TensionDistributor": ".tension"}
        __all__ = list(_LAZY)
        __getattr__, __dir__ = lazy_exports(__name__, _LAZY)
    """
    outside = sorted({where for where in table.values() if not where.startswith(".")})
    if outside:  # only the package's own modules: never a name from elsewhere (or from data)
        raise ValueError(f"{package}: lazy names must come from its submodules, not {outside}")

    def __getattr__(name: str) -> object:
        where = table.get(name)
        if where is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(where, package), name)
        # Kept on the package: the next lookup is an ordinary attribute, not this function.
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(table))

    return __getattr__, __dir__
