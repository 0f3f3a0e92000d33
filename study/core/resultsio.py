"""Reading and writing the files of a results folder safely: clear errors, atomic writes.

Everything that reads a results folder (the runner on resume, :class:`study.runs.runner.Results`,
the report) goes through these readers, so a ``manifest.json``, ``summary.csv`` or
``config.resolved.yaml`` that was edited by hand, cut short or replaced by binary data is one
:class:`ResultsError` naming the file and what is wrong, never a traceback from ``json`` or
``csv``. The writers never leave a partial file (temporary file in the same folder, fsync,
rename) and never write through a symbolic link: a results folder must not make the package
write outside it.
"""

from __future__ import annotations

import csv
import errno
import fnmatch
import io
import itertools
import json
import os
import stat
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from .text import csv_uncell

__all__ = [
    "ResultsError",
    "read_manifest",
    "read_resolved_config",
    "read_summary_table",
    "atomic_write",
    "write_all",
    "check_target",
    "find_symlink",
    "refuse_symlinks",
    "clean_temporary_files",
]

#: Names of the temporary files the writers here and :meth:`study.core.record.Record.save` use:
#: ``.<name>.<random or pid>.tmp`` beside the file they become.
TMP_GLOB = ".*.tmp"


class ResultsError(ValueError):
    """A results-folder file that cannot be used; the message names the file (one line)."""


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _read_text(path: Path, what: str) -> str:
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise ResultsError(f"{path}: no {what} (is {path.parent} a results folder?)") from None
    except OSError as exc:
        raise ResultsError(f"{path}: cannot read the {what}: {exc.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ResultsError(f"{path}: the {what} is not a regular file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ResultsError(f"{path}: cannot read the {what}: {exc.strerror}") from None
    if b"\0" in data:
        raise ResultsError(f"{path}: the {what} holds binary data (not text); was it replaced?")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise ResultsError(f"{path}: the {what} is not UTF-8 text; was it replaced?") from None


def read_manifest(path: str | os.PathLike) -> dict[str, Any]:
    """``manifest.json`` as a dict; :class:`ResultsError` if missing, not JSON or not a mapping.

    The ``runs`` entry, when present, is checked to be a mapping of run id -> mapping.
    """
    path = Path(path)
    text = _read_text(path, "manifest")
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise ResultsError(f"{path}: the manifest is not valid JSON: {_one_line(exc)}") from None
    if not isinstance(doc, dict):
        raise ResultsError(
            f"{path}: the manifest must be a JSON object (a mapping), got {type(doc).__name__}"
        )
    runs = doc.get("runs", {})
    if not isinstance(runs, dict) or not all(isinstance(v, dict) for v in runs.values()):
        raise ResultsError(f"{path}: the manifest's 'runs' must map run ids to mappings")
    return doc


def read_resolved_config(path: str | os.PathLike) -> dict[str, Any]:
    """``config.resolved.yaml`` as a dict (safe YAML); :class:`ResultsError` if unusable."""
    path = Path(path)
    text = _read_text(path, "resolved study")
    try:
        doc = yaml.safe_load(text)
    except (yaml.YAMLError, ValueError, RecursionError) as exc:
        problem = getattr(exc, "problem", None) or exc
        raise ResultsError(
            f"{path}: the resolved study is not valid YAML: {_one_line(problem)}"
        ) from None
    if not isinstance(doc, dict):
        raise ResultsError(
            f"{path}: the resolved study must be a mapping of keys, got {type(doc).__name__}"
        )
    return doc


def read_summary_table(
    path: str | os.PathLike, required: tuple[str, ...] = ("id", "status")
) -> tuple[list[str], list[list[str]]]:
    """``summary.csv`` as (columns, rows of text cells); :class:`ResultsError` if unusable.

    Every row must have one cell per column and the ``required`` columns must be there.
    """
    path = Path(path)
    text = _read_text(path, "summary")
    try:
        table = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise ResultsError(f"{path}: the summary is not valid CSV: {_one_line(exc)}") from None
    if not table:
        raise ResultsError(f"{path}: the summary is empty (no header row)")
    columns, rows = table[0], table[1:]
    missing = [c for c in required if c not in columns]
    if missing:
        raise ResultsError(
            f"{path}: the summary has no column {', '.join(map(repr, missing))} "
            "(was it edited by hand or written by another program?)"
        )
    if len(set(columns)) != len(columns):
        dup = sorted({c for c in columns if columns.count(c) > 1})
        raise ResultsError(f"{path}: the summary repeats the column(s) {dup}")
    for i, row in enumerate(rows, start=2):
        if len(row) != len(columns):
            raise ResultsError(
                f"{path}: line {i} of the summary has {len(row)} cells for "
                f"{len(columns)} columns (truncated or edited by hand?)"
            )
    # Text cells that a spreadsheet would read as formulas were written with a leading "'"
    # (study.core.text.csv_cell): read back as the text they were.
    return columns, [[csv_uncell(c) for c in row] for row in rows]


# ---------------------------------------------------------------------------- writing
def check_target(path: str | os.PathLike) -> Path:
    """Refuse a write target that is anything but a regular file or a new path.

    A symbolic link (even to a regular file) is refused, as are FIFOs, devices, sockets and
    folders: replacing them by a regular file would destroy them, writing through them would
    write elsewhere. Raises :class:`ResultsError`.
    """
    path = Path(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return path
    except OSError as exc:
        raise ResultsError(f"{path}: cannot write here: {exc.strerror}") from None
    if stat.S_ISLNK(st.st_mode):
        raise ResultsError(f"{path}: is a symbolic link; refusing to write through or over it")
    if not stat.S_ISREG(st.st_mode):
        kind = _kind(st.st_mode)
        raise ResultsError(f"{path}: is {kind}, not a regular file; refusing to replace it")
    return path


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a special file"


# The process's umask, read once (os.umask can only be read by setting it).
_UMASK = os.umask(0o022)
os.umask(_UMASK)


def atomic_write(
    path: str | os.PathLike, data: bytes | str | Sequence, *, sync: bool = True
) -> Path:
    """Write ``data`` to ``path`` atomically: a reader sees the old file or the new one, whole.

    ``data`` is bytes or any buffer (written as it is, without a copy), text (written as
    UTF-8), or a list or tuple of buffers written one after the other, with as few ``writev``
    calls as the system allows (a record: its zip headers and its arrays' own buffers, see
    :func:`study.core.recordio.zip_pieces`).

    The target must be a regular file or new (:func:`check_target`). A failure (disk full, no
    permission) removes the temporary file and raises ``OSError`` naming ``path`` itself, not
    the temporary file. ``sync`` (default) flushes the file to the disk before the rename, so
    that it survives a power loss too; without it the rename is atomic for every process, and
    only an operating-system crash may leave the file empty or cut short.
    """
    path = check_target(path)
    if isinstance(data, str):
        pieces = [data.encode("utf-8")]
    elif isinstance(data, (list, tuple)):
        pieces = list(data)
    else:
        pieces = [data]
    tmp = None
    try:
        fd, tmp = _temporary(path)
        try:
            write_all(fd, pieces)
            if sync:
                os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except OSError as exc:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        code = exc.errno or errno.EIO
        raise OSError(code, exc.strerror or os.strerror(code), str(path)) from None
    except BaseException:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)  # never leave a partial file behind
        raise
    return path


def _temporary(path: Path) -> tuple[int, str]:
    """A new file beside ``path``, ``.<name>.<pid>-<n>.tmp`` (:data:`TMP_GLOB`), open for
    writing, with the mode a plain ``open()`` gives (0666 less the umask: results are for
    sharing, where ``tempfile.mkstemp``'s file is private). Half mkstemp's cost: no random name
    (the process id and a counter are unique among the writers, and O_EXCL refuses any file
    or link already there, when the next number is tried) and no chmod after it."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC | _BINARY
    for _ in range(1000):
        tmp = os.path.join(path.parent, f".{path.name}.{os.getpid()}-{next(_COUNTER)}.tmp")
        try:
            return os.open(tmp, flags, 0o666 & ~_UMASK), tmp
        except FileExistsError:
            continue  # left over from a process of the same id that died: take the next
    raise FileExistsError(errno.EEXIST, "no free temporary file name", str(path))


_COUNTER = itertools.count()
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_BINARY = getattr(os, "O_BINARY", 0)


def write_all(fd: int, pieces: Sequence) -> None:
    """Write every byte of the buffers ``pieces``, in order, to the file descriptor ``fd``.

    ``writev`` takes up to ``IOV_MAX`` buffers a call and may write less than asked (a signal,
    a full disk: then the next call raises); what is left is written by the next call.
    """
    views = [v for v in map(_flat, pieces) if len(v)]
    i = 0
    while i < len(views):
        batch = views[i : i + _IOV_MAX]
        n = os.writev(fd, batch) if _WRITEV else os.write(fd, batch[0])
        if n <= 0:
            raise OSError(errno.EIO, "the system wrote nothing")
        while n:  # skip what was written; a piece written in part keeps its rest
            if n >= len(views[i]):
                n -= len(views[i])
                i += 1
            else:
                views[i], n = memoryview(views[i])[n:], 0


def _flat(p) -> bytes | memoryview:
    """A buffer as bytes or a flat byte view, whose ``len`` is its size in bytes."""
    if type(p) is bytes or (type(p) is memoryview and p.ndim == 1 and p.itemsize == 1):
        return p
    return memoryview(p).cast("B")


_WRITEV = hasattr(os, "writev")  # not on Windows: one os.write a piece there


def _iov_max() -> int:
    """Buffers a ``writev`` call may take (POSIX allows as few as 16)."""
    try:
        return max(16, min(os.sysconf("SC_IOV_MAX"), 1024))
    except (AttributeError, ValueError, OSError):
        return 16


_IOV_MAX = _iov_max()


def find_symlink(root: str | os.PathLike) -> Path | None:
    """The first symbolic link or special file (FIFO, device, socket) inside ``root``, or None.

    Nothing is followed; ``root`` itself is not checked.
    """
    root = Path(root)
    if not root.is_dir():
        return None
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for name in sorted(dirnames + filenames):
            p = Path(dirpath) / name
            try:
                mode = os.lstat(p).st_mode
            except OSError:
                continue
            if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
                return p
    return None


def refuse_symlinks(root: str | os.PathLike) -> None:
    """Raise :class:`ResultsError` if ``root`` holds a symbolic link or special file inside.

    ``root`` itself may be a link (the user chose it); a link inside it could make a write
    land outside the folder, and a FIFO or device would be replaced by (or hang) a write.
    """
    found = find_symlink(root)
    if found is None:
        return
    if found.is_symlink():
        try:
            dest = os.readlink(found)
        except OSError:
            dest = "?"
        raise ResultsError(
            f"{found}: is a symbolic link (to {dest}) inside the results folder {root}; "
            "refusing to write through it: replace it by a real folder or file"
        )
    raise ResultsError(
        f"{found}: is {_kind(os.lstat(found).st_mode)} inside the results folder {root}, "
        "not a regular file; refusing to use the folder: remove it"
    )


def clean_temporary_files(root: str | os.PathLike) -> list[Path]:
    """Remove the temporary files a killed writer left in ``root`` (call with the lock held)."""
    removed = []
    root = Path(root)
    if not root.is_dir():
        return removed
    for dirpath, _, filenames in os.walk(root, followlinks=False):
        for name in filenames:
            p = Path(dirpath) / name
            if fnmatch.fnmatch(name, TMP_GLOB) and not p.is_symlink():
                if p.is_file():
                    p.unlink(missing_ok=True)
                    removed.append(p)
    return removed
