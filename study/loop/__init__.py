"""The closed loop and its seams.

* :mod:`study.loop.run` - :func:`simulate`: set a run up once, run it, assemble the record;
  the readable loop (numpy, the reference);
* :mod:`study.loop.compiled` and :mod:`study.loop.kernels` - the compiled loop (numba);
* :mod:`study.loop.seams` - sensor, disturbance, hold policy (the model is ``ctx.model``);
* :mod:`study.loop.state` - when a run stops and why; :mod:`study.loop.timing` - the period
  and hold rules.

See ``docs/architecture.md``.

The names below are imported on first use (PEP 562, :func:`plants._lazy.lazy_exports`):
``from study.loop.timing import SimulationError`` does not compile or load the kernels.
"""

from __future__ import annotations

from plants._lazy import lazy_exports

#: public name -> the submodule that defines it
_LAZY = {
    "simulate": ".run",
    **dict.fromkeys(
        (
            "ConstantForce",
            "Disturbance",
            "HoldPolicy",
            "NoisySensor",
            "Sensor",
            "TensionHold",
            "WrenchHold",
        ),
        ".seams",
    ),
    **dict.fromkeys(
        (
            "DEFAULT_HOLD",
            "HOLDS",
            "SimulationError",
            "check_timing",
            "control_period",
            "control_ratio",
        ),
        ".timing",
    ),
}

__all__ = list(_LAZY)
__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
