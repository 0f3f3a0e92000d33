"""The runner and its results store.

``runner`` (a study's runs over a process pool or Dask: resumable, one lock, streamed to disk),
``tasks`` (the typed task and result of one run), ``metrics`` (``summary.csv``), ``api``
(:func:`study.run`, :class:`Results`), ``console`` (what a run prints). The record format, the
results folder's files and the interrupt rule are below, in :mod:`study.core`.
"""
