"""The runner's limits that the command line shows in its ``--help``.

Here, not in :mod:`study.runs.runner`, so that building the parser (``cdr-study --version``)
does not import the runner, the schemas and the loop.
"""

from __future__ import annotations

__all__ = ["DEFAULT_RUN_TIMEOUT", "MAX_JOBS"]

#: Default run timeout, s: a run (one simulation) still going after this is stopped.
DEFAULT_RUN_TIMEOUT = 3600.0
#: Most worker processes a study may ask for (more would only thrash a machine).
MAX_JOBS = 256
