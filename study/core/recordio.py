"""A record's arrays as the members of an ``.npz`` file, each stored once (record format 3).

A run's record holds many arrays that are not new data: the tension bounds of a constant limit
repeat one row 5000 times, ``env_lower`` is the plant-rate copy of the controller's
``sig_env_lower``, ``t`` is ``k dt``. :func:`encode` keeps each such array as a rule (and at
most one row of data) and :func:`decode` rebuilds it. A rule is used only when rebuilding it
gives the array back bit for bit (NaN payloads and signed zeros included), so no recorded
value changes. The rules (``_layout`` in the file, JSON, name -> rule):

=========================================  =================================================
rule                                       the array is
=========================================  =================================================
``{"const": rows}``                        its one stored row, repeated ``rows`` times
``{"same": other}``                        a copy of the array ``other``
``{"held": src, "ratio": r, "rows": K}``   ``src[k // r]`` for ``k < K`` (a control-rate
                                           signal held over each plant step)
``{"every": src, "ratio": r}``             ``src[::r]`` (``t_ctrl`` from ``t``)
``{"arange": dt, "rows": K}``              ``arange(K) * dt`` (``t``)
``{"labels": labels, "dtype": d}``         ``array(labels, d)[codes]``: the stored member
                                           holds the codes (``ctrl_status``)
=========================================  =================================================

``_layout`` is ``{"order": [names], "rules": {name: rule}}``: the arrays in the record's own
order, and a rule only names arrays before it, so a file cannot make :func:`decode` loop. The file
is still a plain ``.npz`` (``np.load`` reads every member); :meth:`Record.load
<study.core.record.Record.load>` applies the rules.

Members are written with :mod:`zipfile`: float arrays of more than :data:`STORE_ABOVE` values
uncompressed (deflate gains about a third on a run's trajectories and costs more CPU than the
run itself) and handed to it as their own buffers; everything else is deflated when its ``.npy``
is larger than :data:`DEFLATE_ABOVE` bytes (a constant's one row is mostly its header).
``compress=True`` deflates every member.
"""

from __future__ import annotations

import functools
import io
import json
import zipfile
from typing import Any, BinaryIO

import numpy as np

__all__ = [
    "encode",
    "decode",
    "write_npz",
    "write_npz_to",
    "npz_buffer",
    "npy_header",
    "rows_equal",
    "LayoutError",
    "STORE_ABOVE",
    "DEFLATE_ABOVE",
    "MAX_ROWS",
]

#: Float arrays with more values than this are stored, not deflated (unless ``compress``).
STORE_ABOVE = 1024
#: Other members are deflated when their ``.npy`` has more bytes than this (unless ``compress``).
DEFLATE_ABOVE = 512
#: The most rows a rule may ask for (a study's longest run, ``schemas.scenario.MAX_STEPS``):
#: a hostile ``_layout`` must not make the reader allocate without bound.
MAX_ROWS = 10_000_000


class LayoutError(ValueError):
    """A ``_layout`` that does not describe the file's arrays."""


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Bit-for-bit equality: shape, dtype and every byte (NaN == NaN, -0.0 != 0.0)."""
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _sample(a: np.ndarray) -> bytes:
    """A few rows of ``a`` (first, middle, last): a cheap key for finding equal arrays."""
    if a.ndim == 0 or a.shape[0] == 0:
        return a.tobytes()
    n = a.shape[0]
    return a[0].tobytes() + a[n // 2].tobytes() + a[n - 1].tobytes()


def _is_const(a: np.ndarray, sample: bytes | None = None) -> bool:
    """Whether every row of ``a`` has the first row's bytes (NaN payloads, signed zeros).

    ``sample`` is ``_sample(a)`` when the caller has it: its three rows settle most arrays.
    """
    if a.ndim == 0 or a.shape[0] < 2:
        return False
    if sample is None:
        sample = _sample(a)
    third = len(sample) // 3  # a row's bytes, as _sample saw it (a text scalar's are trimmed)
    if sample != sample[:third] * 3:
        return False  # most arrays change: first, middle and last rows already differ
    return rows_equal(a)


def rows_equal(a: np.ndarray) -> bool:
    """Whether every row of ``a`` (at least 1-D, one row or more) has the first row's bytes
    (bit for bit: NaN payloads and signed zeros count)."""
    if a.strides and a.strides[0] == 0:
        return True  # a broadcast row (e.g. a bound constant in time): one row in memory
    if a.nbytes > _MEMCMP_BELOW:
        # The rows as unsigned words, each compared with the first: no copy of the array,
        # where tobytes() and the repeated row of the memcmp below would copy it twice.
        words = _words(a)
        if words is not None:
            rows = words.reshape(a.shape[0], -1)
            return bool((rows == rows[0]).all())
    # One comparison of the bytes with the first row repeated (a memcmp; comparing the rows
    # with numpy costs ten times as much for a small array).
    data = a.tobytes()  # C order whatever the strides
    width = len(data) // a.shape[0]
    return data == data[:width] * a.shape[0]


#: Arrays of at most this many bytes are compared by one memcmp of their bytes (the fastest
#: up to about a megabyte: a 5000-step run's 480 kB of text statuses take 50 us); larger ones
#: as words, without the two copies of that many bytes.
_MEMCMP_BELOW = 1 << 20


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
    """Split a record's arrays into the members to store and the rules for the rest.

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
    by_bytes: dict[tuple, list[str]] = {}  # (shape, dtype, a few rows) -> names, checked in full
    ratio = _ratio(arrays)
    K = len(arrays["t"]) if ratio is not None else -1
    for name, a in arrays.items():
        a = np.asarray(a)
        sample = _sample(a)
        key = (a.shape, a.dtype.str, sample)
        rule = None
        twins = by_bytes.get(key)
        twin = next((n for n in twins if _same_bits(done[n], a)), None) if twins else None
        if twin is not None:
            rule = {"same": twin}
        elif _is_const(a, sample):
            rule, a_store = {"const": a.shape[0]}, a[:1]
        elif ratio is not None and a.ndim >= 1:
            rule = _derived(name, a, done, ratio, K)
        if rule is None and a.ndim == 1 and a.dtype == np.float64 and len(a) >= 2 and a[0] == 0:
            if _same_bits(np.arange(len(a)) * a[1], a):
                rule = {"arange": float(a[1]), "rows": len(a)}
        if rule is None and a.dtype.kind == "U" and a.ndim == 1 and len(a) >= 2:
            labels, codes = np.unique(a, return_inverse=True)
            if len(labels) <= 2**16:
                rule = {"labels": labels.tolist(), "dtype": a.dtype.str}
                a_store = codes.astype(np.uint8 if len(labels) <= 256 else np.uint16)
        if rule is None:
            members[name] = a
        else:
            layout[name] = rule
            if "const" in rule or "labels" in rule:
                members[name] = a_store
        done[name] = a
        by_bytes.setdefault(key, []).append(name)
    return members, {"order": list(arrays), "rules": layout}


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
        return np.repeat(stored, n, axis=0)
    if "same" in rule:
        return _source(name, rule["same"], out).copy()
    if "held" in rule:
        b, r, n = _source(name, rule["held"], out), int(rule["ratio"]), _rows(rule["rows"])
        if r < 1 or (n + r - 1) // r > len(b):
            raise LayoutError(f"the rule of {name!r} holds {rule['held']!r} past its end")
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
        labels = np.array(rule["labels"], dtype=rule["dtype"])
        if labels.dtype.kind != "U":
            raise LayoutError(f"the labels of {name!r} are not text")
        if stored.size and int(stored.max()) >= len(labels):
            raise LayoutError(f"a code of {name!r} has no label")
        return labels[stored]
    raise LayoutError(f"the rule of {name!r} is unknown: {sorted(rule)}")


def write_npz(members: dict[str, np.ndarray], compress: bool = False) -> bytes:
    """The bytes of an ``.npz`` holding ``members`` (``np.load`` reads it; never pickles).

    See :func:`write_npz_to`.
    """
    return bytes(npz_buffer(members, compress))


def npz_buffer(members: dict[str, np.ndarray], compress: bool = False) -> memoryview:
    """:func:`write_npz`'s bytes as a view of the buffer they were written into (no copy;
    what :meth:`Record.save <study.core.record.Record.save>` hands to the file). Writing the
    zip straight into the file was slower: zipfile seeks back to every member's header."""
    buf = io.BytesIO()
    write_npz_to(buf, members, compress)
    return buf.getbuffer()


def write_npz_to(fh: BinaryIO, members: dict[str, np.ndarray], compress: bool = False) -> None:
    """Write an ``.npz`` holding ``members`` into the seekable binary file ``fh``.

    Float arrays of more than :data:`STORE_ABOVE` values are stored uncompressed unless
    ``compress``; the rest is deflated when its ``.npy`` is larger than :data:`DEFLATE_ABOVE`
    bytes (a member of a few numbers is mostly its header, which deflate does not shrink).
    Members carry a fixed time stamp, so the same arrays give the same bytes. Written by
    :mod:`zipfile` (ZIP64 where sizes need it); a stored array goes to it as its own buffer
    (no copy). Laying the zip out by hand saved about 1 ms a record, not worth a second zip
    writer to maintain.
    """
    with zipfile.ZipFile(fh, "w", allowZip64=True) as zf:
        for name, a in members.items():
            a = np.asarray(a)
            if a.dtype.hasobject:
                raise ValueError(f"array {name!r} holds Python objects; records never pickle")
            head = npy_header(a)
            size = len(head) + a.nbytes
            big_float = a.dtype.kind in "fc" and a.size > STORE_ABOVE
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = _MODE
            if compress or (not big_float and size > DEFLATE_ABOVE):
                info.compress_type = zipfile.ZIP_DEFLATED
                zf.writestr(info, head + np.ascontiguousarray(a).tobytes(), compresslevel=1)
                continue
            info.compress_type = zipfile.ZIP_STORED
            info.file_size = size  # zipfile decides on ZIP64 from it when the member opens
            with zf.open(info, "w") as out:
                out.write(head)
                if a.nbytes:
                    out.write(_buffer(a))


def _buffer(a: np.ndarray) -> memoryview:
    """``a``'s bytes in C order as a flat buffer (a view when ``a`` is C-contiguous)."""
    return memoryview(np.ascontiguousarray(a).reshape(-1).view(np.uint8))


_MODE = 0o644 << 16  # external attributes: a regular file, rw-r--r-- (as zipfile on Unix)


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
    return json.dumps(layout, separators=(",", ":"), allow_nan=False)
