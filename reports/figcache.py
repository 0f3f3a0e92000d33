"""The report's figure cache: a figure whose inputs have not changed since the last report of
the same results folder is not drawn again; its files are kept.

A figure is a pure function of its job (:class:`reports.jobs.FigJob`: kind and payload, the
plain data it draws), the report's palette, the records its payload names, and the code and
style that draw it (:func:`reports.draw.figure_of`). Its *key* is a SHA-256 of all of them:

- the job's kind and payload (as JSON, in its order: the summary rows, labels, captions it
  draws),
- the **content** (bytes) of every record file its payload names, in place of its path (a
  re-run run, a record written again, another record copied in its place: a new key; the
  results folder moved or copied elsewhere: the same key),
- the palette (label -> colour),
- the drawing code: the source of the packages a figure can import (``reports``, ``plants``,
  ``controllers``, ``study``), the matplotlib and numpy versions, the matplotlib settings in
  force (a ``matplotlibrc``) and the font file the paper style resolves to (:func:`code_key`).

``report/figure_cache.json`` keeps, per figure name, its key, its width and height (in) and the
SHA-256 of each file written (SVG, and PNG/PDF with ``--formats``). A figure is taken from the
cache only when its key is the one stored *and* every file the report asks for is there with
the stored digest (a file edited, deleted or cut short is drawn again) *and* each of its
records is still its folder's run (the check :meth:`study.core.record.Record.load` makes).
Anything else draws it: a stale entry is never used, it is overwritten. Deleting
``figure_cache.json`` (or the report folder) draws every figure again.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
from collections.abc import Mapping, Sequence
from pathlib import Path

__all__ = [
    "CACHE_FILE",
    "code_key",
    "figure_key",
    "file_digest",
    "read_cache",
    "cache_text",
    "cached_size",
    "new_entry",
]

#: The cache's index, in the report folder.
CACHE_FILE = "figure_cache.json"

#: Bumped when the index's layout changes (an index of another version is ignored).
_VERSION = 1

#: The packages whose source draws a figure (their .py files are hashed into every key).
_PACKAGES = ("reports", "plants", "controllers", "study")


def file_digest(path: Path | str) -> str:
    """SHA-256 (hex) of a file's bytes."""
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


@functools.lru_cache(maxsize=1)
def _source_digest() -> str:
    """SHA-256 of the .py files of :data:`_PACKAGES` (relative path and bytes, sorted)."""
    h = hashlib.sha256()
    for name in _PACKAGES:
        spec = importlib.util.find_spec(name)
        for root in (spec.submodule_search_locations or []) if spec else []:
            root = Path(root)
            for p in sorted(root.rglob("*.py")):
                h.update(f"{name}/{p.relative_to(root).as_posix()}\0".encode())
                h.update(p.read_bytes())
    return h.hexdigest()


def code_key() -> str:
    """What every figure's look depends on besides its own inputs: the drawing code's source,
    the matplotlib and numpy versions, matplotlib's settings in force under the paper style
    (:func:`reports.style.style`) and the font file its text is set in."""
    import matplotlib as mpl
    import numpy as np
    from matplotlib.font_manager import FontProperties, findfont

    from .style import style

    with style():
        rc = sorted((k, repr(v)) for k, v in mpl.rcParams.items())
        font = findfont(FontProperties())
    parts = [_source_digest(), mpl.__version__, np.__version__, repr(rc), font]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()


def _canonical(obj) -> str:
    """A job's payload as one string: JSON, its mappings' keys in their order (the order of
    a figure's runs is the order of its legend: not sorted), NaN and infinities as JSON's
    ``NaN``, ``Infinity``; a numpy scalar or any other value JSON lacks by its ``repr``
    (deterministic for plain data), and a mapping with keys JSON refuses (tuples) with its
    keys by their ``repr``."""
    try:
        return json.dumps(obj, default=repr)
    except TypeError:  # keys that are neither str nor numbers

        def plain(v):
            if isinstance(v, Mapping):
                return {repr(k): plain(x) for k, x in v.items()}
            if isinstance(v, list | tuple):
                return [plain(x) for x in v]
            return v

        return json.dumps(plain(obj), default=repr)


def figure_key(
    base: str, kind: str, payload: Mapping, colors: Mapping[str, str], records: Mapping[str, str]
) -> str:
    """The cache key of one figure (SHA-256 hex).

    Parameters
    ----------
    base : str
        :func:`code_key` (one per report).
    kind : str
        The job's figure kind.
    payload : mapping
        The job's plain data.
    colors : mapping str -> str
        The report's palette (label -> colour).
    records : mapping str -> str
        The record files the payload names (its paths, as written there) -> their digests
        (:func:`file_digest`). A record enters the key by its content, not by where it lies:
        in the payload's text each path is replaced by its digest, so a results folder moved
        or copied elsewhere keeps its figures (a figure never shows a record's path).
    """
    text = _canonical(payload)
    # each path replaced whole: quoted, as JSON writes it (no path inside another string)
    for path in records:
        text = text.replace(json.dumps(path), json.dumps(f"<record {records[path]}>"))
    h = hashlib.sha256()
    for part in (base, kind, text, _canonical(colors)):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


def read_cache(out: Path) -> dict[str, dict]:
    """The index of the report folder ``out`` (figure name -> entry); {} when there is none,
    it cannot be read, or it is of another version (every figure is then drawn)."""
    try:
        data = json.loads((Path(out) / CACHE_FILE).read_text())
    except (OSError, ValueError):
        return {}
    if not isinstance(data, dict) or data.get("version") != _VERSION:
        return {}
    figs = data.get("figures")
    return {k: v for k, v in figs.items() if isinstance(v, dict)} if isinstance(figs, dict) else {}


def cache_text(entries: Mapping[str, dict]) -> str:
    """The index's text for ``entries`` (figure name -> entry)."""
    return json.dumps({"version": _VERSION, "figures": dict(entries)}, indent=1) + "\n"


def cached_size(
    entry: Mapping | None, key: str, svg: Path, formats: Sequence[str]
) -> tuple[float, float] | None:
    """The (width, height) in inches of a figure the cache holds for ``key``, or None when it
    must be drawn: no entry, another key, or a file of ``formats`` (beside ``svg``) missing
    or not the one written (its digest)."""
    if not entry or entry.get("key") != key:
        return None
    files = entry.get("files")
    if not isinstance(files, dict):
        return None
    for fmt in ("svg", *formats):
        path = svg.with_suffix(f".{fmt}")
        if fmt not in files or not path.is_file() or file_digest(path) != files[fmt]:
            return None
    try:
        return float(entry["width"]), float(entry["height"])
    except (KeyError, TypeError, ValueError):
        return None


def new_entry(key: str, svg: Path, formats: Sequence[str], size: tuple[float, float]) -> dict:
    """The index entry of a figure just written as ``svg`` (and ``formats`` beside it)."""
    files = {fmt: file_digest(svg.with_suffix(f".{fmt}")) for fmt in ("svg", *formats)}
    return {"key": key, "width": size[0], "height": size[1], "files": files}
