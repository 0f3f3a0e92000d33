"""The runner's journal: every finished run's summary row, appended as it arrives.

A run whose record is kept (``runs/<id>.npz``) is safe on disk the moment its worker writes
it; a run of a study that keeps no record (``records: none`` or ``failed``) has only its
summary row, and ``summary.csv`` is written at the end of a pass. The journal
(``journal.jsonl`` in the results folder, one JSON object a line: ``{"id", "row", "info"}``)
holds those rows in between, so that a runner killed mid-sweep (``kill -9``, a lost machine)
loses no finished run: the next pass reads the journal back before it decides what to run,
and removes it once ``summary.csv`` and ``manifest.json`` hold what it held.

Each line is flushed to the operating system as it is written (one write a run, no fsync: a
crash of the runner's process loses nothing; a crash of the machine may lose the last lines,
which then simply run again). A line cut short by a kill is skipped when read back.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import IO

from ..core.record import json_default

__all__ = [
    "JOURNAL",
    "Journal",
    "read_journal",
    "read_worker_rows",
    "remove_worker_rows",
    "write_worker_row",
]

#: The journal's file name in a results folder.
JOURNAL = "journal.jsonl"


class Journal:
    """Appends rows to ``<out>/journal.jsonl`` (a context manager; opened on first write)."""

    def __init__(self, out: Path) -> None:
        self.path = Path(out) / JOURNAL
        self._fh: IO[str] | None = None

    def write(self, run_id: str, row: dict, info: dict, demand: tuple = ("", None)) -> None:
        """Append one finished run's row, manifest entry and ``(set-up key, demand)``
        (:mod:`study.runs.demand`), flushed."""
        if self._fh is None:
            cut = _cut_short(self.path)
            self._fh = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 (closed in close)
            if cut:  # a kill cut the last line: end it, or this one would be glued to it
                self._fh.write("\n")
        entry = {"id": run_id, "row": row, "info": info, "demand": list(demand)}
        line = json.dumps(entry, default=json_default)
        self._fh.write(line + "\n")
        self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def remove(self) -> None:
        """Close and delete the journal: the summary and manifest now hold its rows."""
        self.close()
        self.path.unlink(missing_ok=True)

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _cut_short(path: Path) -> bool:
    """Whether the file at ``path`` exists and does not end with a newline."""
    try:
        with open(path, "rb") as fh:
            fh.seek(0, 2)
            if fh.tell() == 0:
                return False
            fh.seek(-1, 2)
            return fh.read(1) != b"\n"
    except OSError:
        return False


def read_journal(out: Path) -> tuple[dict[str, dict], dict[str, dict], dict[str, tuple]]:
    """The rows, manifest entries and ``(set-up key, demand)`` a journal in ``out`` holds, by
    run id (empty without one). A later line for a run replaces an earlier one; a line that
    does not parse (cut short by a kill) is skipped."""
    rows: dict[str, dict] = {}
    info: dict[str, dict] = {}
    demands: dict[str, tuple] = {}
    path = Path(out) / JOURNAL
    if not path.is_file():
        return rows, info, demands
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            try:
                entry = json.loads(line)
                rid, row, entry_info = entry["id"], entry["row"], entry["info"]
            except (ValueError, KeyError, TypeError):
                continue
            if isinstance(rid, str) and isinstance(row, dict) and isinstance(entry_info, dict):
                rows[rid], info[rid] = row, entry_info
                demand = entry.get("demand")
                if isinstance(demand, list) and len(demand) == 2 and isinstance(demand[1], dict):
                    demands[rid] = (str(demand[0]), demand[1])
    return rows, info, demands


# ---------------------------------------------------------------------------- workers' rows
#: A local worker's file of the results it did not keep a record of, in the ``runs/`` folder.
WORKER_ROWS = "rows-{pid}.jsonl"


def write_worker_row(folder: Path, result: dict) -> None:
    """Append a finished run's result (``id``, ``status``, ``message``, ``wall``, ``metrics``,
    ``demand_key``, ``demand``) to this worker's file in ``folder``: a run that keeps no
    record is safe on disk as soon as it ends, as a record is, before its chunk comes back
    to the runner (an interrupt, a killed chunk, a ``kill -9`` of the runner lose nothing)."""
    import os

    path = Path(folder) / WORKER_ROWS.format(pid=os.getpid())
    cut = _cut_short(path)
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(("\n" if cut else "") + json.dumps(result, default=json_default) + "\n")


def read_worker_rows(folder: Path) -> dict[str, dict]:
    """The results the workers' files in ``folder`` hold, by run id (a later line wins; a
    line cut short is skipped)."""
    out: dict[str, dict] = {}
    for path in sorted(Path(folder).glob(WORKER_ROWS.format(pid="*"))):
        try:
            lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
        except OSError:
            continue
        for line in lines:
            try:
                entry = json.loads(line)
            except ValueError:
                continue
            if isinstance(entry, dict) and isinstance(entry.get("id"), str):
                out[entry["id"]] = entry
    return out


def remove_worker_rows(folder: Path) -> None:
    """Delete the workers' files: the summary holds their rows now."""
    for path in Path(folder).glob(WORKER_ROWS.format(pid="*")):
        path.unlink(missing_ok=True)
