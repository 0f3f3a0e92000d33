"""The schemas: what a scenario and a study file may say, read from YAML with line numbers.

``scenario`` (one run: rig, limits, reference, controller, noise, effects), ``study`` (a study
file: cases, sweeps, ``extends``, ``--set``, claims), ``effects`` (the realism effects' keys),
``yamlio`` (safe YAML, errors naming the file and key), ``doc`` (docs/config-reference.md).
"""

# ``scenario`` and ``effects`` import each other (``effects`` builds on the scenario's base
# types; ``scenario`` names the effects' keys at its end): importing ``scenario`` first makes
# either order of first use work.
from . import scenario as _scenario  # noqa: E402, F401
