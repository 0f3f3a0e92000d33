"""A record's arrays as the members of an ``.npz`` file, each under its own name (record
format 5), and the readers of the formats before it.

The file (format 5)
-------------------
A record is a plain ``.npz``, the layout of ``np.savez``: one stored (not deflated) zip
member ``<name>.npy`` for each array, in the record's order, between three members of its
own. ``np.load(path)["x"]`` reads the array ``x``, and nothing of this package is needed to
read any array:

=================  ==========================================================================
member             holds
=================  ==========================================================================
``_format.npy``    the format, ``5`` (int64, 0-d)
``_layout.npy``    JSON text (0-d bytes, UTF-8): ``order`` (every array's name, in the record's
                   order), ``rules`` (name -> rule, below), ``status`` and ``message`` (the
                   run's)
``<name>.npy``     the array ``name``, of the shape :mod:`study.core.record` documents for it
                   (``(K, n_dof)`` for ``x``...), with one exception: a constant (below)
``_meta.npy``      the metadata, JSON text (0-d bytes, UTF-8); read alone by
                   :meth:`Record.read_meta <study.core.record.Record.read_meta>`
=================  ==========================================================================

Two things are stored more compactly than the record holds them, each named by its rule in
``_layout`` so that :meth:`Record.load <study.core.record.Record.load>` (:func:`join`) gives
the record's arrays back bit for bit (NaN payloads and signed zeros included):

=================================  ===========================================================
rule                               the member is
=================================  ===========================================================
``{"const": rows}``                the array's one row, shape ``(1, ...)`` in place of
                                   ``(rows, ...)``: every row of the array is that row, bit
                                   for bit (a constant tension bound, ``ctrl_status`` of a run
                                   without events). The row broadcasts against the arrays of
                                   its rate: ``data["xd"] + data["env_lower"]`` works either
                                   way, and ``np.broadcast_to(row, (rows, *row.shape[1:]))`` is
                                   the full array (a view)
``{"text": dtype}``                unicode text in the width of its widest value (``<U8`` for
                                   ``"fallback"``), the values the same; the record's array is
                                   ``dtype`` (e.g. ``<U24``)
=================================  ===========================================================

A constant's text has both (``{"const": 5000, "text": "<U24"}``). An array of one row or
none, or of no axis, is stored as it is; an array equal to another one (``tension`` of a
one-cable rig is ``w_applied``) is stored again under its own name. Array names are printable
text (stored as UTF-8 when not ASCII, as :mod:`zipfile` does) and do not start with ``_``
(:func:`member_name`; the file's own members do). :func:`join` refuses a rule it does not
know, a rule of no array, a member the layout's order does not name, and a constant whose
member is not one row, so a damaged or hostile layout is a :class:`LayoutError`, never an
array of another shape.

Every member is stored: deflate gains about a third on a run's trajectories and costs more
CPU than the run itself; ``compress=True`` deflates every member (``np.load`` reads both).
:func:`zip_pieces` lays the zip out itself (local headers, central directory: the bytes
:mod:`zipfile` writes for the same members) as a list of buffers, the arrays' own among them,
so that the file is written with one ``writev`` and the data is copied once, into the file;
:mod:`zipfile` writes the rare record of 2 GiB or more (ZIP64). :func:`read_npy` reads a
stored member straight into a new array and checks its CRC-32, as :mod:`zipfile` does. A 5 s
one-cable envelope run with every signal (36 arrays, 5000 steps: 0.9 MB) saves in about
1.2 ms.

Formats 3 and 4: arrays kept by rule
------------------------------------
Formats 3 and 4 kept each array that is not new data as a rule, and at most one row of data:
:func:`encode` finds the rules (each checked bit for bit), :func:`decode` rebuilds the arrays.
The rules (name -> rule, in ``_layout``):

=========================================  =================================================
rule                                       the array is
=========================================  =================================================
``{"const": rows}``                        its one stored row, repeated ``rows`` times
``{"same": other}``                        a copy of the array ``other``
``{"held": src, "ratio": r, "rows": K}``   ``src[k // r]`` for ``k < K`` (a control-rate
                                           signal held over each plant step)
``{"every": src, "ratio": r}``             ``src[::r]`` (``t_ctrl`` from ``t``)
``{"arange": dt, "rows": K}``              ``arange(K) * dt`` (``t``)
``{"labels": labels, "dtype": d}``         ``array(labels, d)[codes]``: the stored array
                                           holds the codes (``ctrl_status``)
=========================================  =================================================

A rule only names arrays before it in the record's order, so a file cannot make
:func:`decode` loop. Format 3 stored one member per stored array (read by ``np.load``).
Format 4 laid what is stored into one flat block per dtype (:func:`pack`), a handful of zip
members whatever the number of arrays: ``_format`` (4), ``_layout`` (the rules, ``blocks``:
the dtype of each block, ``stored``: name -> ``[block, offset, shape]``, the array being
``block[offset:offset + prod(shape)]`` reshaped; ``status``, ``message``), ``_block<i>`` (a
1-D array of dtype ``blocks[i]``) and ``_meta``. :func:`read_record4` reads it, :func:`unpack`
checking that every offset is where the arrays before it end and that every value of a block
belongs to an array; :func:`format4_pieces` (its writer) is kept to write the files its
reader is tested on. Formats 1 to 3 are read by
:meth:`Record.load <study.core.record.Record.load>` through ``np.load``.
"""

from __future__ import annotations

import functools
import io
import json
import math
import os
import struct
import sys
import zipfile
import zlib
from collections.abc import Sequence
from typing import Any, BinaryIO

import numpy as np

__all__ = [
    "split",
    "join",
    "member_name",
    "record_pieces",
    "read_record",
    "encode",
    "decode",
    "pack",
    "unpack",
    "format4_pieces",
    "read_record4",
    "zip_pieces",
    "read_npy",
    "check_sizes",
    "check_heads",
    "text_of",
    "npy_header",
    "rows_equal",
    "layout_text",
    "LayoutError",
    "FORMAT",
    "MAX_ROWS",
    "MAX_VALUES",
    "ZIP64_ABOVE",
]

#: The record format :func:`record_pieces` writes.
FORMAT = 5
#: The most rows a rule may ask for (a study's longest run, ``schemas.scenario.MAX_STEPS``):
#: a hostile layout must not make the reader allocate without bound.
MAX_ROWS = 10_000_000
#: The most values an array a rule rebuilds may have (its rows times its row's values), and
#: the widest text label, in characters: bounds on what a hostile layout can make the reader
#: allocate (a study's widest record, a rigid platform's 10^7 steps of 8 tensions, is 8e7).
MAX_VALUES = 64 * MAX_ROWS
MAX_LABEL = 1024
#: Records whose members add up to this many bytes or more are written by :mod:`zipfile`
#: (ZIP64): the zip :func:`zip_pieces` lays out has 32-bit sizes and offsets.
ZIP64_ABOVE = 1 << 31
#: The most bytes a record's members may declare in all, as a multiple of the file's size
#: (plus :data:`EXPANSION_SLACK`): a deflated record of this package holds about 1.5 times its
#: size (its constant arrays are one row already), a stored one its size; a file that declares
#: more is refused before anything is read (a 4 MB deflated member may inflate to 4 GB).
MAX_EXPANSION = 64
EXPANSION_SLACK = 1 << 20


class LayoutError(ValueError):
    """A ``_layout`` that does not describe the file's arrays."""


def _same_bits(a: np.ndarray, b: np.ndarray, raw: dict | None = None, key: str = "") -> bool:
    """Bit-for-bit equality: shape, dtype and every byte (NaN == NaN, -0.0 != 0.0).

    ``raw`` keeps ``a``'s bytes under ``key`` for the next comparison with ``a`` (the
    constant zeros of a run are the twin of several signals).
    """
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.nbytes > _MEMCMP_BELOW:
        wa, wb = _words(a), _words(b)
        if wa is not None and wb is not None:
            return bool((wa == wb).all())
    if raw is None:
        return a.tobytes() == b.tobytes()
    data = raw.get(key)
    if data is None:
        data = raw[key] = a.tobytes()
    return data == b.tobytes()


def rows_equal(a: np.ndarray) -> bool:
    """Whether every row of ``a`` (at least 1-D, one row or more) has the first row's bytes
    (bit for bit: NaN payloads and signed zeros count)."""
    if a.strides and a.strides[0] == 0:
        return True  # a broadcast row (e.g. a bound constant in time): one row in memory
    if a.nbytes > _MEMCMP_BELOW:
        # The array as unsigned words, each row compared with the next (every row equals the
        # next one: all equal the first): no copy of the array, and one pass over contiguous
        # words (broadcasting the first row costs three times as much for a wide row).
        words = _words(a)
        if words is not None:
            step = words.size // a.shape[0]
            return bool((words[step:] == words[:-step]).all())
    # One comparison of the bytes with the first row repeated (a memcmp; comparing the rows
    # with numpy costs twice as much for a small array).
    data = a.tobytes()  # C order whatever the strides
    width = len(data) // a.shape[0]
    return data == data[:width] * a.shape[0]


#: Arrays of at most this many bytes are compared by one memcmp of their bytes, larger ones as
#: words: the memcmp needs two copies of the array as Python bytes, and copies above the
#: allocator's 128 kB threshold for fresh pages cost ten times their size's share (a 5000-step
#: run's 480 kB of text statuses: 360 us by memcmp, 27 us as words; a 40 kB trajectory: 3 us
#: by memcmp, 6 us as words).
_MEMCMP_BELOW = 1 << 16


def _words(a: np.ndarray) -> np.ndarray | None:
    """The bytes of a C-contiguous ``a`` as the widest unsigned words that divide a row (a
    view), or None for an array in another layout."""
    if not a.flags.c_contiguous or a.ndim == 0 or a.shape[0] == 0:
        return None
    width = a.nbytes // a.shape[0]
    word = next(w for w in (8, 4, 2, 1) if width % w == 0)
    return a.reshape(-1).view(np.uint8).view(f"u{word}")


def _ratio(arrays: dict[str, np.ndarray]) -> int | None:
    """The control ratio the arrays imply: ``t_ctrl`` is ``t[::ratio]`` (None if not)."""
    t, tc = arrays.get("t"), arrays.get("t_ctrl")
    if t is None or tc is None or t.ndim != 1 or tc.ndim != 1 or len(t) == 0:
        return None
    if len(tc) >= 2:
        r = int(np.searchsorted(t, tc[1]))
    else:
        r = max(len(t), 1)
    if r < 1 or not _same_bits(t[::r], tc):
        return None
    return r


def encode(arrays: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Split a record's arrays into the members to store and the rules for the rest (the
    format-3 and -4 writers; format 5 is :func:`split`).

    Parameters
    ----------
    arrays : dict of str to ndarray
        The record's arrays (``Record.arrays``).

    Returns
    -------
    members : dict of str to ndarray
        What to store, by name (a constant array as its first row, codes for text).
    layout : dict
        ``{"order": names, "rules": {name: rule}}``, the rule of each array not stored as it
        is (see the module docstring).
    """
    members: dict[str, np.ndarray] = {}
    layout: dict[str, dict] = {}
    done: dict[str, np.ndarray] = {}  # arrays already placed, by name (rules point back only)
    by_key: dict[tuple, list[str]] = {}  # (shape, three rows) -> names, checked in full
    raw: dict[str, bytes] = {}  # the bytes of arrays compared as twins (a source has several)
    ratio = _ratio(arrays)
    derive = ratio is not None and ratio > 1  # ratio 1: held and every-th copies are "same"
    K = len(arrays["t"]) if ratio is not None else -1
    for name, a in arrays.items():
        if type(a) is not np.ndarray:
            a = np.asarray(a)
        if a.dtype.hasobject:
            raise ValueError(f"array {name!r} holds Python objects; records never pickle")
        shape = a.shape
        n = shape[0] if shape else 0
        if n:
            # First, middle and last rows: a cheap key for finding equal arrays (the dtype is
            # compared with the bytes), and most arrays that change already differ there.
            # (Slices: a 1-D array's a[0].tobytes() goes through a scalar, twice as slow.)
            m = n // 2
            first, middle, last = a[:1].tobytes(), a[m : m + 1].tobytes(), a[n - 1 :].tobytes()
            key = (shape, first, middle, last)
            flat = n > 1 and first == middle == last
        else:
            key, flat = (shape, a.tobytes()), False
        rule = None
        twins = by_key.get(key)
        if twins is not None:
            for other in twins:
                if _same_bits(done[other], a, raw, other):
                    rule = {"same": other}
                    break
        if rule is None:
            if flat and rows_equal(a):
                rule = {"const": n}
                members[name] = a[:1]
            elif derive and a.ndim >= 1:
                rule = _derived(name, a, done, ratio, K)
            if rule is None and a.ndim == 1:
                rule = _arange_or_labels(name, a, members)
            if rule is None:
                members[name] = a
        if rule is not None:
            layout[name] = rule
        done[name] = a
        if twins is None:
            by_key[key] = [name]
        else:
            twins.append(name)
    return members, {"order": list(arrays), "rules": layout}


@functools.lru_cache(maxsize=16)
def _arange(n: int, step: bytes) -> np.ndarray:
    """``arange(n) * dt`` for the float64 ``dt`` of the bytes ``step`` (read-only; cached by
    the bits, so that -0.0 and NaN are their own keys: a sweep's runs share a few)."""
    out = np.arange(n) * np.frombuffer(step, _F8)[0]
    out.flags.writeable = False
    return out


def _arange_or_labels(name: str, a: np.ndarray, members: dict) -> dict | None:
    """An ``arange`` rule for a 1-D float array ``k dt``; a ``labels`` rule (its codes put in
    ``members``) for 1-D text; or None."""
    n = len(a)
    if n < 2:
        return None
    if a.dtype == _F8:
        if a[0] == 0 and _same_bits(_arange(n, a[1:2].tobytes()), a):
            return {"arange": float(a[1]), "rows": n}
    elif a.dtype.kind == "U" and a.dtype.itemsize <= 4 * MAX_LABEL:
        labels, codes = np.unique(a, return_inverse=True)
        if len(labels) <= 2**16:
            members[name] = codes.astype(np.uint8 if len(labels) <= 256 else np.uint16)
            return {"labels": labels.tolist(), "dtype": a.dtype.str}
    return None


_F8 = np.dtype(np.float64)


def _derived(name: str, a: np.ndarray, done: dict, ratio: int, K: int) -> dict | None:
    """A ``held`` or ``every`` rule for ``a`` from an array placed before it, or None."""
    J = (K + ratio - 1) // ratio
    if ratio == 1 or a.shape[0] not in (K, J):
        return None  # ratio 1: held/every copies are "same"
    for src, b in done.items():
        if b.dtype != a.dtype or b.shape[1:] != a.shape[1:] or b.ndim != a.ndim:
            continue
        if a.shape[0] == K and len(b) == J and len(b) and a[:1].tobytes() == b[:1].tobytes():
            if _same_bits(b[np.arange(K) // ratio], a):
                return {"held": src, "ratio": ratio, "rows": K}
        if a.shape[0] == J and len(b) == K and len(b) and a[:1].tobytes() == b[:1].tobytes():
            if _same_bits(b[::ratio], a):
                return {"every": src, "ratio": ratio}
    return None


def decode(members: dict[str, np.ndarray], layout: Any) -> dict[str, np.ndarray]:
    """The record's arrays from the stored members and the rules of :func:`encode`.

    Raises
    ------
    LayoutError
        A rule that is malformed, names an array that is not there (or not before it), or
        asks for more than :data:`MAX_ROWS` rows.
    """
    if not isinstance(layout, dict) or not isinstance(layout.get("rules"), dict):
        raise LayoutError("_layout is not a mapping with 'order' and 'rules'")
    rules, order = layout["rules"], layout.get("order")
    if not isinstance(order, list) or not all(isinstance(k, str) for k in order):
        raise LayoutError("_layout's order is not a list of names")
    order = list(dict.fromkeys([*order, *members]))  # a member the order leaves out: last
    out: dict[str, np.ndarray] = {}
    for name in order:
        rule = rules.get(name)
        if rule is None:
            if name not in members:
                raise LayoutError(f"{name!r} is neither stored nor given a rule")
            out[name] = members[name]
            continue
        try:
            out[name] = _apply(name, rule, members.get(name), out)
        except LayoutError:
            raise
        except (KeyError, TypeError, ValueError, IndexError, OverflowError) as exc:
            why = type(exc).__name__
            raise LayoutError(f"the rule of {name!r} is not usable ({why})") from None
    return out


def _values(name: str, rows: int, width: int) -> None:
    if rows * width > MAX_VALUES:
        raise LayoutError(
            f"the rule of {name!r} asks for {rows} rows of {width} values (at most {MAX_VALUES})"
        )


def _rows(n: Any) -> int:
    if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= MAX_ROWS:
        raise LayoutError(f"a rule asks for {n!r} rows (at most {MAX_ROWS})")
    return n


def _source(name: str, src: Any, out: dict) -> np.ndarray:
    if not isinstance(src, str) or src not in out:
        raise LayoutError(f"the rule of {name!r} names {src!r}, which is not before it")
    return out[src]


def _apply(name: str, rule: Any, stored: np.ndarray | None, out: dict) -> np.ndarray:
    if not isinstance(rule, dict) or len(rule) == 0:
        raise LayoutError(f"the rule of {name!r} is not a mapping")
    if "const" in rule:
        if stored is None or stored.ndim == 0 or stored.shape[0] != 1:
            raise LayoutError(f"{name!r} is constant but its stored row is missing")
        n = _rows(rule["const"])
        _values(name, n, stored[0].size)
        return np.repeat(stored, n, axis=0)
    if "same" in rule:
        return _source(name, rule["same"], out).copy()
    if "held" in rule:
        b, r, n = _source(name, rule["held"], out), int(rule["ratio"]), _rows(rule["rows"])
        if r < 1 or (n + r - 1) // r > len(b):
            raise LayoutError(f"the rule of {name!r} holds {rule['held']!r} past its end")
        _values(name, n, b[0].size if len(b) else 0)
        return b[np.arange(n) // r]
    if "every" in rule:
        r = int(rule["ratio"])
        if r < 1:
            raise LayoutError(f"the rule of {name!r} has ratio {r}")
        return _source(name, rule["every"], out)[::r].copy()
    if "arange" in rule:
        return np.arange(_rows(rule["rows"])) * float(rule["arange"])
    if "labels" in rule:
        if stored is None or stored.dtype.kind != "u":
            raise LayoutError(f"{name!r} has labels but its codes are missing")
        dtype = _dtype(rule["dtype"]) if isinstance(rule["dtype"], str) else None
        if dtype is None or dtype.kind != "U" or dtype.itemsize > 4 * MAX_LABEL:
            raise LayoutError(f"the labels of {name!r} are not text of at most {MAX_LABEL} letters")
        labels = np.array(rule["labels"], dtype=dtype)
        if stored.size and int(stored.max()) >= len(labels):
            raise LayoutError(f"a code of {name!r} has no label")
        return labels[stored]
    raise LayoutError(f"the rule of {name!r} is unknown: {sorted(rule)}")


def npy_header(a: np.ndarray) -> bytes:
    """The ``.npy`` header (format version 1.0) of ``a``'s data in C order, as ``np.save``
    writes it, made by :mod:`numpy.lib.format`'s own helper.

    Cached by dtype and shape: a sweep's records hold the same few kinds of arrays, and the
    helper's own cost (tens of microseconds) is most of the time to write a small member.
    """
    return _header(a.dtype, a.shape)


@functools.lru_cache(maxsize=4096)
def _header(dtype: np.dtype, shape: tuple[int, ...]) -> bytes:
    fmt = np.lib.format
    head = io.BytesIO()
    descr = fmt.dtype_to_descr(dtype)
    fmt.write_array_header_1_0(head, {"descr": descr, "fortran_order": False, "shape": shape})
    return head.getvalue()


def layout_text(layout: dict) -> str:
    """The layout as the JSON text stored in ``_layout``."""
    return _LAYOUT_JSON.encode(layout)


# The layout is built here, of plain lists and dicts: no cycle to look for.
_LAYOUT_JSON = json.JSONEncoder(separators=(",", ":"), allow_nan=False, check_circular=False)


# ---------------------------------------------------------------------------- format 5
def split(arrays: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The members of a format-5 file: each array under its own name, as the record
    documents it.

    Parameters
    ----------
    arrays : dict of str to ndarray
        As for :func:`encode`.

    Returns
    -------
    members : dict of str to ndarray
        Each array as it is stored: the array itself; its first row, shape ``(1, ...)``, when
        it has two rows or more and every row is the first bit for bit (a constant over the
        run: the row broadcasts against the other arrays); unicode text in the width of its
        widest value (no trailing NUL is lost: numpy has none). An array with the bytes, dtype
        and shape of an earlier member is that member's object (checksummed once).
    layout : dict
        ``{"order": names, "rules": {name: rule}}``: ``{"const": rows}`` for a constant
        stored as its row, ``{"text": dtype}`` for narrowed text (both for constant text).

    Raises
    ------
    ValueError
        An array of Python objects, or a name no member may have (:func:`member_name`).
    """
    members: dict[str, np.ndarray] = {}
    rules: dict[str, dict] = {}
    seen: dict[tuple, np.ndarray] = {}  # (dtype, shape, sample rows) -> a member, for twins
    for name, a in arrays.items():
        member_name(name)
        if type(a) is not np.ndarray:
            a = np.asarray(a)
        if a.dtype.hasobject:
            raise ValueError(f"array {name!r} holds Python objects; records never pickle")
        rule: dict[str, Any] = {}
        if a.ndim and a.shape[0] > 1:
            key = _sample(a)
            if key[2] == key[3] == key[4] and rows_equal(a):
                rule["const"] = a.shape[0]
                a = a[:1]
            else:
                a = _twin(a, key, seen)
        if a.dtype.kind == "U":
            narrow = _narrow(a)
            if narrow is not a:
                rule["text"] = a.dtype.str
                a = narrow
        members[name] = a
        if rule:
            rules[name] = rule
    return members, {"order": list(arrays), "rules": rules}


@functools.lru_cache(maxsize=4096)  # a sweep's records repeat a few dozen names
def member_name(name: Any) -> str:
    """The zip member of the array ``name``: ``name + ".npy"`` (``np.load``'s key ``name``;
    stored as UTF-8 if it is not ASCII).

    Raises
    ------
    ValueError
        A name that is not text, is empty, is not printable (a line break, a NUL) or cannot be
        UTF-8, or starts with ``_`` (the file's own members: ``_format``, ``_layout``, ``_meta``).
    """
    if not isinstance(name, str) or not name or not name.isprintable() or _surrogates(name):
        raise ValueError(f"array name {name!r} is not printable text (a zip member's name)")
    if name[0] == "_":
        raise ValueError(f"array name {name!r} starts with '_', kept for the file's own members")
    return name + ".npy"


def _surrogates(name: str) -> bool:
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        return True
    return False


def _sample(a: np.ndarray) -> tuple:
    """``(dtype, shape, first, middle, last row's bytes)`` of ``a`` (two rows or more): a cheap
    look at whether it is constant or the twin of another array (most arrays that change
    already differ there). Slices: a 1-D array's ``a[0].tobytes()`` goes through a scalar,
    twice as slow."""
    n = a.shape[0]
    m = n // 2
    return a.dtype.str, a.shape, a[:1].tobytes(), a[m : m + 1].tobytes(), a[n - 1 :].tobytes()


def _twin(a: np.ndarray, key: tuple, seen: dict) -> np.ndarray:
    """An earlier member with ``a``'s bytes, dtype and shape (``tension`` of a one-cable rig is
    ``w_applied``), else ``a``: written from the same object, the twin's data is checksummed
    once (:func:`zip_pieces`) and still written under each name."""
    other = seen.get(key)
    if other is not None and _same_bits(other, a):
        return other
    seen.setdefault(key, a)
    return a


def _narrow(a: np.ndarray) -> np.ndarray:
    """Unicode text ``a`` in the width of its widest value (``a`` itself when that is its
    width): the characters past it are NUL in every value."""
    chars = a.dtype.itemsize // 4
    if a.size == 0 or chars <= 1:
        return a
    codes = np.ascontiguousarray(a).view(np.uint32).reshape(-1, chars)
    used = np.flatnonzero(codes.any(axis=0))
    width = int(used[-1]) + 1 if len(used) else 1
    if width == chars:
        return a
    return a.astype(f"{a.dtype.str[0]}U{width}")


def join(members: dict[str, np.ndarray], layout: Any) -> dict[str, np.ndarray]:
    """The record's arrays from a format-5 file's members and rules (:func:`split`'s
    inverse): each array in the layout's order, a constant's row repeated, text widened.

    Raises
    ------
    LayoutError
        A layout without a list of names and a mapping of rules; a rule that is not
        ``const`` or ``text``, names no array, or does not fit its member.
    """
    if not isinstance(layout, dict) or not isinstance(layout.get("rules"), dict):
        raise LayoutError("_layout is not a mapping with 'order' and 'rules'")
    order, rules = _order(layout), layout["rules"]
    stray = [k for k in rules if k not in members]
    if stray:
        raise LayoutError(f"the rule of {stray[0]!r} names no array of the file")
    out: dict[str, np.ndarray] = {}
    for name in order:
        a = members.get(name)
        if a is None:
            raise LayoutError(f"{name!r} is in the layout's order but not stored")
        rule = rules.get(name)
        out[name] = a if rule is None else _unsplit(name, rule, a)
    return out


def _order(layout: dict) -> list[str]:
    """The layout's ``order``: a list of distinct names."""
    order = layout.get("order")
    if not isinstance(order, list) or not all(isinstance(k, str) for k in order):
        raise LayoutError("_layout's order is not a list of names")
    if len(set(order)) != len(order):
        raise LayoutError("_layout's order names an array twice")
    return order


def _unsplit(name: str, rule: Any, a: np.ndarray) -> np.ndarray:
    """The array ``name`` from its member ``a`` and its format-5 rule."""
    if not isinstance(rule, dict) or not rule or not set(rule) <= {"const", "text"}:
        keys = sorted(rule) if isinstance(rule, dict) else rule
        raise LayoutError(f"the rule of {name!r} is unknown: {keys}")
    if "text" in rule:
        want = _dtype(rule["text"]) if isinstance(rule["text"], str) else None
        if want is None or want.kind != "U" or want.itemsize > 4 * MAX_LABEL:
            raise LayoutError(f"the text of {name!r} is not unicode of at most {MAX_LABEL} letters")
        if a.dtype.kind != "U" or a.dtype.itemsize > want.itemsize:
            raise LayoutError(f"{name!r} holds {a.dtype.str}, not text narrower than {want.str}")
        a = a.astype(want)
    if "const" in rule:
        if a.ndim == 0 or a.shape[0] != 1:
            raise LayoutError(
                f"{name!r} is constant but its member has shape {a.shape}, not one row"
            )
        n = _rows(rule["const"])
        _values(name, n, a[0].size)
        a = np.repeat(a, n, axis=0)
    return a


# ---------------------------------------------------------------------------- blocks
def pack(members: dict[str, np.ndarray]) -> tuple[list[tuple[np.dtype, list]], dict[str, list]]:
    """Lay the stored arrays into one flat block per dtype (format 4).

    Parameters
    ----------
    members : dict of str to ndarray
        What to store, by name (:func:`encode`'s first result).

    Returns
    -------
    blocks : list of (dtype, list of buffers)
        Each block's dtype and its arrays' bytes in C order (views where the arrays are
        C-contiguous), in the order of ``members``.
    stored : dict of str to list
        Each array's ``[block, offset, shape]``, offset in values (the layout's ``stored``).

    Raises
    ------
    ValueError
        An array of Python objects (records never pickle).
    """
    index: dict[np.dtype, int] = {}
    blocks: list[tuple[np.dtype, list]] = []
    sizes: list[int] = []
    stored: dict[str, list] = {}
    for name, a in members.items():
        if type(a) is not np.ndarray:
            a = np.asarray(a)
        dt = a.dtype
        if dt.hasobject:
            raise ValueError(f"array {name!r} holds Python objects; records never pickle")
        i = index.get(dt)
        if i is None:
            i = index[dt] = len(blocks)
            blocks.append((dt, []))
            sizes.append(0)
        stored[name] = [i, sizes[i], list(a.shape)]
        size = a.size
        if size:
            blocks[i][1].append(_buffer(a))
            sizes[i] += size
    return blocks, stored


def unpack(blocks: list[np.ndarray], layout: dict) -> dict[str, np.ndarray]:
    """The stored arrays, as views of the blocks, from the layout's ``blocks`` and ``stored``.

    Raises
    ------
    LayoutError
        A block whose dtype is not the layout's, or a place that is malformed, not where the
        arrays before it in its block end, or past the block's end; a block with values no
        array takes.
    """
    dtypes, stored = layout.get("blocks"), layout.get("stored")
    if not isinstance(dtypes, list) or len(dtypes) != len(blocks):
        raise LayoutError(f"the layout lists {_count(dtypes)} block(s), the file has {len(blocks)}")
    if not isinstance(stored, dict):
        raise LayoutError(
            "the layout's 'stored' is not a mapping of name to [block, offset, shape]"
        )
    for i, (want, block) in enumerate(zip(dtypes, blocks, strict=True)):
        if not isinstance(want, str) or _dtype(want) != block.dtype:
            raise LayoutError(f"block {i} holds {block.dtype.str}, the layout says {want!r}")
    ends = [0] * len(blocks)
    out: dict[str, np.ndarray] = {}
    for name, place in stored.items():
        b, offset, shape = _place(name, place, len(blocks))
        n = math.prod(shape)
        if offset != ends[b] or offset + n > len(blocks[b]):
            raise LayoutError(
                f"{name!r} is placed at {offset} to {offset + n} of block {b}; the arrays "
                f"before it end at {ends[b]} and the block holds {len(blocks[b])} values"
            )
        ends[b] = offset + n
        out[name] = blocks[b][offset : offset + n].reshape(shape)
    for b, block in enumerate(blocks):
        if ends[b] != len(block):
            raise LayoutError(f"block {b} holds {len(block)} values, its arrays take {ends[b]}")
    return out


def _count(x: Any) -> str:
    return str(len(x)) if isinstance(x, list) else "no"


@functools.lru_cache(maxsize=256)
def _dtype(text: str) -> np.dtype:
    try:
        return np.dtype(text)
    except (TypeError, ValueError):
        raise LayoutError(f"{text!r} is not a dtype") from None


def _place(name: str, place: Any, n_blocks: int) -> tuple[int, int, list[int]]:
    """``[block, offset, shape]`` checked: whole numbers in range (no bools)."""
    if type(place) is list and len(place) == 3:
        b, offset, shape = place
        if type(b) is int and type(offset) is int and type(shape) is list:
            if 0 <= b < n_blocks and offset >= 0 and all(_is_count(v) for v in shape):
                return b, offset, shape
    raise LayoutError(
        f"the place of {name!r} is {place!r}; expected [block, offset, shape] with a block "
        f"below {n_blocks}, an offset >= 0 and a shape of at most {MAX_ROWS} per axis"
    )


def _is_count(v: Any) -> bool:
    return type(v) is int and 0 <= v <= MAX_ROWS


# ---------------------------------------------------------------------------- writing
def record_pieces(
    members: dict[str, np.ndarray], layout: dict, meta_text: str, *, compress: bool = False
) -> list:
    """The bytes of a format-5 record file, as a list of buffers to write one after the other.

    Parameters
    ----------
    members, layout
        :func:`split`'s results; ``layout`` also carries the run's ``status`` and ``message``.
    meta_text : str
        The metadata as JSON text.
    compress : bool
        Deflate every member.
    """
    entries = [("_format.npy", [_FORMAT_NPY])]
    entries.append(("_layout.npy", [_npy(_text_array(layout_text(layout)))]))
    views: dict[int, memoryview] = {}  # one view of a member written under several names
    for name, a in members.items():
        view = views.get(id(a))
        if view is None:
            view = views[id(a)] = _buffer(a)
        entries.append((name + ".npy", [_header(a.dtype, a.shape), view]))
    entries.append(("_meta.npy", [_npy(_text_array(meta_text))]))
    return zip_pieces(entries, compress)


def format4_pieces(
    members: dict[str, np.ndarray], layout: dict, meta_text: str, *, compress: bool = False
) -> list:
    """The bytes of a format-4 record file (the writer before format 5, kept to write the
    files the format-4 reader is tested on), as a list of buffers.

    Parameters
    ----------
    members, layout
        :func:`encode`'s results; ``layout`` also carries the run's ``status`` and
        ``message``, and gets the blocks' ``blocks`` and ``stored`` (:func:`pack`).
    meta_text : str
        The metadata as JSON text.
    compress : bool
        Deflate every member.
    """
    blocks, stored = pack(members)
    layout["blocks"] = [dt.str for dt, _ in blocks]
    layout["stored"] = stored
    entries = [("_format.npy", [_npy(np.array(4, dtype=np.int64))])]
    entries.append(("_layout.npy", [_npy(_text_array(layout_text(layout)))]))
    for i, (dt, parts) in enumerate(blocks):
        count = sum(p.nbytes for p in parts) // dt.itemsize
        entries.append((f"_block{i}.npy", [_header(dt, (count,)), *parts]))
    entries.append(("_meta.npy", [_npy(_text_array(meta_text))]))
    return zip_pieces(entries, compress)


def _npy(a: np.ndarray) -> bytes:
    """A small array (0-d) as the bytes of its ``.npy``."""
    return _header(a.dtype, a.shape) + a.tobytes()


_FORMAT_NPY = _npy(np.array(FORMAT, dtype=np.int64))


def _text_array(text: str) -> np.ndarray:
    """JSON text as a 0-d bytes array of its UTF-8 (a quarter of numpy's 4-byte unicode)."""
    return np.array(text.encode("utf-8"), dtype=np.bytes_)


def text_of(a: np.ndarray) -> str:
    """The text of a 0-d text member: UTF-8 bytes (formats 4, 5) or unicode (formats 1 to 3)."""
    if a.ndim == 0 and a.dtype.kind == "S":
        return a[()].decode("utf-8")
    if a.ndim == 0 and a.dtype.kind == "U":
        return str(a[()])
    raise ValueError(f"a text member holds {a.dtype} of shape {a.shape}, not one text")


# The zip records (APPNOTE 4.3.7, 4.3.12, 4.3.16) as zipfile packs them.
_LOCAL = struct.Struct("<4s2B4HL2L2H")
_CENTRAL = struct.Struct("<4s4B4HL2L5H2L")
_END = struct.Struct("<4s4H2LH")
_VERSION = 20  # zip 2.0: deflate, no ZIP64 (zipfile's default)
_SYSTEM = 0 if sys.platform == "win32" else 3  # "made by" as zipfile says it (3: Unix)
_DOSDATE = (1 << 5) | 1  # 1980-01-01, the fixed time stamp (its time 00:00:00 is 0)
_MODE = 0o644 << 16  # external attributes: a regular file, rw-r--r-- (as zipfile on Unix)


def zip_pieces(entries: Sequence[tuple[str, Sequence]], compress: bool = False) -> list:
    """A zip of ``entries`` (name, the member's bytes as a list of buffers) as a list of
    buffers: headers, then the member's own buffers (not copied), ..., the central directory.

    The bytes are those :mod:`zipfile` writes for the same members (time stamp 1980-01-01,
    mode rw-r--r--; deflate raw at level 1 with ``compress``), which writes them itself when
    they add up to :data:`ZIP64_ABOVE` bytes or more (ZIP64 records).
    """
    total = sum(_nbytes(p) for _, parts in entries for p in parts)
    if total >= ZIP64_ABOVE or len(entries) >= 0xFFFF:
        return [_zipfile_bytes(entries, compress)]
    out: list = []
    central: list[bytes] = []
    offset = 0
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    known: dict[tuple[int, int], int] = {}  # (part, CRC before it) -> CRC after it
    for name, parts in entries:
        fname, flags = _name_bytes(name)
        crc = size = 0
        for p in parts:
            # A part given again after the same bytes (a twin member's data after its header)
            # is not checksummed again; every part lives until the end, so ids are not reused.
            after = known.get((id(p), crc))
            if after is None:
                after = known[(id(p), crc)] = zlib.crc32(p, crc)
            crc = after
            size += _nbytes(p)
        body = _deflate(parts) if compress else parts
        csize = sum(_nbytes(p) for p in body) if compress else size
        head = _LOCAL.pack(
            b"PK\x03\x04", _VERSION, 0, flags, method, 0, _DOSDATE, crc, csize, size, len(fname), 0
        )
        out += (head, fname, *body)
        central.append(
            _CENTRAL.pack(
                *(b"PK\x01\x02", _VERSION, _SYSTEM, _VERSION, 0, flags, method, 0, _DOSDATE),
                *(crc, csize, size, len(fname), 0, 0, 0, 0, _MODE, offset),
            )
            + fname
        )
        offset += len(head) + len(fname) + csize
    cdir = b"".join(central)
    n = len(entries)
    out += (cdir, _END.pack(b"PK\x05\x06", 0, 0, n, n, len(cdir), offset, 0))
    return out


@functools.lru_cache(maxsize=4096)
def _name_bytes(name: str) -> tuple[bytes, int]:
    """A member's name as the zip stores it, and its flag bits: ASCII as it is, other text as
    UTF-8 with the flag that says so (bit 11), as :mod:`zipfile` writes them."""
    if name.isascii():
        return name.encode("ascii"), 0
    return name.encode("utf-8"), 0x800


def _nbytes(p) -> int:
    return p.nbytes if type(p) is memoryview else len(p)


def _deflate(parts: Sequence) -> list[bytes]:
    z = zlib.compressobj(1, zlib.DEFLATED, -15)  # raw deflate, as zipfile's at level 1
    out = [z.compress(p) for p in parts]
    out.append(z.flush())
    return [c for c in out if c]


def _zipfile_bytes(entries: Sequence[tuple[str, Sequence]], compress: bool) -> memoryview:
    """:func:`zip_pieces`'s zip written by :mod:`zipfile` (ZIP64 where sizes need it)."""
    buf = io.BytesIO()
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(buf, "w", method, allowZip64=True, compresslevel=1) as zf:
        for name, parts in entries:
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = _MODE
            info.compress_type = method
            # The deflate level of a member opened for writing (Python 3.13 names it in public).
            setattr(
                info, "compress_level" if hasattr(info, "compress_level") else "_compresslevel", 1
            )
            info.file_size = sum(_nbytes(p) for p in parts)  # zipfile decides on ZIP64 from it
            with zf.open(info, "w") as fh:
                for p in parts:
                    fh.write(p)
    return buf.getbuffer()


def _buffer(a: np.ndarray) -> memoryview:
    """``a``'s bytes in C order as a flat buffer (a view when ``a`` is C-contiguous)."""
    try:
        return memoryview(a).cast("B")  # C-contiguous, not empty: its own bytes
    except (TypeError, ValueError):  # strided or Fortran-ordered: a C-ordered copy
        return memoryview(np.ascontiguousarray(a).reshape(-1).view(np.uint8))


# ---------------------------------------------------------------------------- reading
def read_npy(fh: BinaryIO, zf: zipfile.ZipFile, name: str) -> np.ndarray:
    """The array in member ``name`` of the zip ``zf`` open on the binary file ``fh``: a new,
    writeable array (a stored member is read straight into it), its CRC-32 checked.

    Raises
    ------
    KeyError
        No such member.
    zipfile.BadZipFile
        The member is cut short, fails its CRC, or is not where the directory says.
    ValueError
        Not a ``.npy`` of plain values (an object array is refused, never unpickled).
    """
    try:
        info = zf.getinfo(name)
    except KeyError:
        raise KeyError(name) from None  # the member's name alone (zipfile's says more)
    if info.compress_type == zipfile.ZIP_STORED and not info.flag_bits & 1:
        raw = _read_stored(fh, info)  # at most the file's size (checked before it is read)
    else:  # deflated (compress=True, or another writer): zipfile inflates and checks the CRC
        _check_head(info, _peek(fh, zf, info))  # its header fits its size, before inflating
        raw = np.frombuffer(bytearray(zf.read(info)), np.uint8)
    head = raw[: min(len(raw), _HEAD_MAX)].tobytes()
    dtype, shape, fortran, start = _npy_head(head[: _head_length(head)])
    count = math.prod(shape)
    if len(raw) - start != count * dtype.itemsize:
        raise ValueError(f"{name}: {len(raw) - start} data bytes for {count} value(s) of {dtype}")
    data = raw[start:]
    if dtype.itemsize and start % dtype.alignment:
        data = data.copy()  # another writer's header length: realign
    a = data.view(dtype) if dtype.itemsize else np.empty(count, dtype)
    return a.reshape(shape, order="F" if fortran else "C")


_HEAD_MAX = 10_016  # numpy's own limit on a header (max_header_size) and its prefix


def _read_stored(fh: BinaryIO, info: zipfile.ZipInfo) -> np.ndarray:
    """A stored member's bytes read into a new uint8 array, its local header and CRC checked."""
    size = info.file_size
    fh.seek(info.header_offset)
    local = fh.read(_LOCAL.size)
    if len(local) != _LOCAL.size or local[:4] != b"PK\x03\x04":
        raise zipfile.BadZipFile(f"{info.filename}: no local header where the directory says")
    name_len, extra_len = struct.unpack_from("<2H", local, 26)
    if fh.read(name_len) != info.orig_filename.encode("utf-8", "replace"):
        raise zipfile.BadZipFile(f"{info.filename}: the local header names another member")
    fh.seek(extra_len, os.SEEK_CUR)
    if info.compress_size != size or fh.tell() + size > os.fstat(fh.fileno()).st_size:
        raise zipfile.BadZipFile(f"{info.filename}: cut short")
    raw = np.empty(size, np.uint8)
    view, got = memoryview(raw), 0
    while got < size:  # one read for a regular file; more if a signal cuts it short
        n = fh.readinto(view[got:])
        if not n:
            raise zipfile.BadZipFile(f"{info.filename}: cut short")
        got += n
    if zlib.crc32(raw) != info.CRC:
        raise zipfile.BadZipFile(f"{info.filename}: bad CRC-32 (the file is damaged)")
    return raw


def check_sizes(fh: BinaryIO, zf: zipfile.ZipFile) -> None:
    """Refuse a zip whose directory declares more than its file holds, before any member is
    read: a member that ends past the file's end, a stored member whose size is not its
    stored size, or members declaring in all more than :data:`MAX_EXPANSION` times the
    file's size (a deflate bomb: 4 GB resident for a 4 MB file). The arrays' own sizes (a
    ``.npy`` header's shape times its dtype) are checked against their member's size by
    :func:`read_npy` before it inflates one, and by :func:`check_heads` before ``np.load``.

    Raises
    ------
    LayoutError
        Naming the member and the sizes.
    """
    size = os.fstat(fh.fileno()).st_size
    total = 0
    for info in zf.infolist():
        end = info.header_offset + _LOCAL.size + info.compress_size
        if info.header_offset < 0 or info.compress_size < 0 or end > size:
            raise LayoutError(
                f"its member {info.filename} declares {info.compress_size} bytes at offset "
                f"{info.header_offset}, past the end of the file ({size} bytes)"
            )
        stored = info.compress_type == zipfile.ZIP_STORED
        if stored and info.file_size != info.compress_size:
            raise LayoutError(
                f"its member {info.filename} is stored in {info.compress_size} bytes but "
                f"declares {info.file_size}"
            )
        total += info.file_size
    if total > MAX_EXPANSION * size + EXPANSION_SLACK:
        raise LayoutError(
            f"its members declare {total} bytes in a file of {size} bytes (more than "
            f"{MAX_EXPANSION} times its size); refused before reading"
        )


def check_heads(fh: BinaryIO, zf: zipfile.ZipFile) -> None:
    """Check every ``.npy`` member's header (shape times dtype) against its member's size,
    reading the headers only: what ``np.load`` (formats 1 to 3) allocates is then what the
    file declares, bounded by :func:`check_sizes`.

    Raises
    ------
    ValueError
        A header that is not ``.npy``, or declares another size than its member's.
    """
    for info in zf.infolist():
        if info.filename.endswith(".npy"):
            _check_head(info, _peek(fh, zf, info))


def _peek(fh: BinaryIO, zf: zipfile.ZipFile, info: zipfile.ZipInfo) -> bytes:
    """The first bytes of a member (its ``.npy`` header), without reading the rest."""
    n = min(info.file_size, _HEAD_MAX)
    if info.compress_type == zipfile.ZIP_STORED and not info.flag_bits & 1:
        fh.seek(info.header_offset)
        local = fh.read(_LOCAL.size)
        if len(local) != _LOCAL.size or local[:4] != b"PK\x03\x04":
            raise zipfile.BadZipFile(f"{info.filename}: no local header where the directory says")
        name_len, extra_len = struct.unpack_from("<2H", local, 26)
        fh.seek(name_len + extra_len, os.SEEK_CUR)
        return fh.read(n)
    with zf.open(info) as member:
        return member.read(n)


def _check_head(info: zipfile.ZipInfo, head: bytes) -> None:
    """The ``.npy`` header at the start of ``head`` declares ``info``'s size, no more."""
    dtype, shape, _, start = _npy_head(head[: _head_length(head)])
    declared = start + math.prod(shape) * dtype.itemsize
    if declared != info.file_size:
        raise ValueError(
            f"{info.filename}: its header declares {shape} of {dtype} ({declared} bytes) in a "
            f"member of {info.file_size} bytes"
        )


def _head_length(head: bytes) -> int:
    """The length of the ``.npy`` header at the start of ``head`` (magic to data)."""
    if len(head) < 10 or head[:6] != b"\x93NUMPY":
        raise ValueError("not a .npy member")
    if head[6] == 1:
        return 10 + struct.unpack_from("<H", head, 8)[0]
    if len(head) >= 12:
        return 12 + struct.unpack_from("<I", head, 8)[0]
    raise ValueError("not a .npy member")


@functools.lru_cache(maxsize=256)
def _npy_head(head: bytes) -> tuple[np.dtype, tuple[int, ...], bool, int]:
    """dtype, shape, Fortran order and data offset of a ``.npy`` header, by
    :mod:`numpy.lib.format`'s own readers (cached: a sweep's records repeat a few headers)."""
    fmt = np.lib.format
    fp = io.BytesIO(head)
    version = fmt.read_magic(fp)
    if version == (1, 0):
        shape, fortran, dtype = fmt.read_array_header_1_0(fp)
    elif version == (2, 0):
        shape, fortran, dtype = fmt.read_array_header_2_0(fp)
    else:
        raise ValueError(f".npy version {version} is not read here")
    if dtype.hasobject:
        raise ValueError("it holds Python objects (refused: allow_pickle=False)")
    if fp.tell() != len(head):
        raise ValueError("a .npy header of the wrong length")
    return dtype, shape, fortran, len(head)


def read_record(fh: BinaryIO, zf: zipfile.ZipFile) -> tuple[dict[str, np.ndarray], dict, str]:
    """The arrays, layout and metadata text of the format-5 record in the zip ``zf`` on ``fh``.

    Raises
    ------
    LayoutError
        A layout that is not JSON, or does not fit the members (:func:`join`); a member of
        an array the layout does not name.
    KeyError, ValueError, zipfile.BadZipFile
        A member missing or damaged (:func:`read_npy`).
    """
    layout = _read_layout(fh, zf)
    order = _order(layout)
    files = {f"{name}.npy" for name in order}
    stray = sorted(k for k in zf.NameToInfo if k not in files and k not in _OWN_MEMBERS)
    if stray:  # an array the layout leaves out would be silently dropped
        raise LayoutError(f"its member {stray[0]} is no array of the layout's order")
    members = {name: read_npy(fh, zf, f"{name}.npy") for name in order}
    arrays = join(members, layout)
    return arrays, layout, text_of(read_npy(fh, zf, "_meta.npy"))


_OWN_MEMBERS = frozenset({"_format.npy", "_layout.npy", "_meta.npy"})


def _read_layout(fh: BinaryIO, zf: zipfile.ZipFile) -> dict:
    """The ``_layout`` member (formats 4 and 5), a mapping."""
    try:
        layout = json.loads(text_of(read_npy(fh, zf, "_layout.npy")))
    except (ValueError, RecursionError):
        raise LayoutError("it is not valid JSON") from None
    if not isinstance(layout, dict):
        raise LayoutError("it is not a mapping")
    return layout


def read_record4(fh: BinaryIO, zf: zipfile.ZipFile) -> tuple[dict[str, np.ndarray], dict, str]:
    """The arrays, layout and metadata text of the format-4 record in the zip ``zf`` on ``fh``.

    Raises
    ------
    LayoutError
        A layout that is not JSON, or does not fit the blocks (:func:`unpack`, :func:`decode`).
    KeyError, ValueError, zipfile.BadZipFile
        A member missing or damaged (:func:`read_npy`).
    """
    layout = _read_layout(fh, zf)
    dtypes = layout.get("blocks")
    n = len(dtypes) if isinstance(dtypes, list) else 0
    names = set(zf.NameToInfo)
    missing = [f"_block{i}.npy" for i in range(n) if f"_block{i}.npy" not in names]
    if missing:
        raise LayoutError(f"the layout lists {n} block(s); {missing[0]} is not in the file")
    present = sum(1 for k in names if k.startswith("_block") and k.endswith(".npy"))
    if present != n:  # a block the layout does not place would be silently dropped
        raise LayoutError(f"the layout lists {n} block(s), the file has {present}")
    blocks = [read_npy(fh, zf, f"_block{i}.npy") for i in range(n)]
    for i, b in enumerate(blocks):
        if b.ndim != 1:
            raise LayoutError(f"block {i} has shape {b.shape}, not one axis")
    arrays = decode(unpack(blocks, layout), layout)
    return arrays, layout, text_of(read_npy(fh, zf, "_meta.npy"))
