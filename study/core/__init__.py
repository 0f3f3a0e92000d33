"""What every layer of :mod:`study` shares, below the loop, the schemas and the runner.

* :mod:`~study.core.record` - :class:`~study.core.record.Record`, one run's arrays and metadata,
  and its format on disk (:mod:`~study.core.recordio`);
* :mod:`~study.core.interrupts` - the rule that tells a user's interrupt (Ctrl-C, SIGTERM)
  from a fault of the code, so that every layer stops on the one and records the other.

Nothing here imports another part of :mod:`study`: the loop (:mod:`study.loop`), the schemas
(:mod:`study.schemas`) and the runner (:mod:`study.runs`) import from here, never upward.
"""
