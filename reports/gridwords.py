"""The heat map's sentences: where the metric is lowest, how it trends along each key, and which
grid points failed (:func:`grid_sentences`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from .heatmap import _value_text


def _at(payload: Mapping, i: int, j: int) -> str:
    ax_x, ax_y = payload["x"], payload["y"]
    return f"{_point(ax_x, j)}, {_point(ax_y, i)}"


def _point(axis: Mapping, k: int) -> str:
    unit = f" {axis['unit']}" if axis["unit"] and axis["numeric"] else ""
    return f"{axis['short']} = {axis['ticks'][k]}{unit}"


def _fmt(v: float, unit: str) -> str:
    """A value for a sentence: 3 significant digits, never in e-notation above 1e-4."""
    text = f"{v:.0f}" if abs(v) >= 1e3 else f"{v:.3g}" if abs(v) >= 1e-4 else _value_text(v)
    return f"{text} {unit}".strip()


#: Steps along a key smaller than this share of the line's largest value are ties ("flat").
FLAT = 0.01


def _trend(lines: list[list[float]]) -> tuple[int, int, int, int]:
    """Over lines of values along one key: how many fall, rise, stay flat (every step within
    :data:`FLAT` of the line's largest value) and are none of these (up and down), of the
    lines with two finite values or more. A line falls when no step rises beyond the
    tolerance and one falls beyond it."""
    falls = rises = flat = mixed = 0
    for line in lines:
        v = [x for x in line if math.isfinite(x)]
        if len(v) < 2:
            continue
        tol = FLAT * max(abs(x) for x in v)
        d = np.diff(v)
        down, up = bool((d < -tol).any()), bool((d > tol).any())
        if down and up:
            mixed += 1
        elif down:
            falls += 1
        elif up:
            rises += 1
        else:
            flat += 1
    return falls, rises, flat, mixed


def _trend_words(axis: Mapping, other: Mapping, lines: list[list[float]]) -> str:
    """How the values move as ``axis``' key grows, over the lines at each value of the other
    key: "falls as kp grows at each of the 3 upper values" (empty for a non-numeric key)."""
    falls, rises, flat, mixed = _trend(lines)
    total = falls + rises + flat + mixed
    if total == 0 or not axis["numeric"]:
        return ""
    where = f"{other['short']} value{'s' * (total != 1)}"
    grows = f"as {axis['short']} grows"
    for n, word in ((falls, "falls"), (rises, "rises")):
        if n == total:
            return f"{word} {grows} at each of the {total} {where}"
    if flat == total:
        return f"stays within {100 * FLAT:g} % {grows} at each of the {total} {where}"
    parts = [
        f"{word} at {n}"
        for n, word in (
            (falls, "falls"),
            (rises, "rises"),
            (flat, f"stays within {100 * FLAT:g} %"),
            (mixed, "goes up and down"),
        )
        if n
    ]
    return f"{grows}, it " + ", ".join(parts[:-1]) + f" and {parts[-1]} of the {total} {where}"


def _failed_words(payload: Mapping, p: Mapping) -> str:
    """The failed cells of a panel: a whole row or column named by its value, else the
    cells (up to 3)."""
    ax_x, ax_y = payload["x"], payload["y"]
    st = p["status"]
    ny, nx = len(st), len(st[0])
    bad = [(i, j) for i in range(ny) for j in range(nx) if st[i][j] not in ("ok", "")]
    if not bad:
        return ""
    kinds = list(dict.fromkeys(st[i][j] for i, j in bad))
    runs = sum(p["runs"][i][j] for i, j in bad)
    rows_full = [i for i in range(ny) if all(st[i][j] not in ("ok", "") for j in range(nx))]
    cols_full = [j for j in range(nx) if all(st[i][j] not in ("ok", "") for i in range(ny))]
    places = [f"{_point(ax_y, i)} (every {ax_x['short']})" for i in rows_full]
    places += [f"{_point(ax_x, j)} (every {ax_y['short']})" for j in cols_full]
    rest = [(i, j) for i, j in bad if i not in rows_full and j not in cols_full]
    places += [_at(payload, i, j) for i, j in rest[:3]]
    if len(rest) > 3:
        places.append(f"{len(rest) - 3} more")
    n = len(bad)
    return (
        f"{n} cell{'s' * (n != 1)} ({runs} run{'s' * (runs != 1)}) did not finish "
        f"({', '.join(k.replace('+', ' / ') for k in kinds)}): " + "; ".join(places)
    )


def grid_sentences(payload: Mapping, unit: str) -> list[str]:
    """What the heat map shows, one sentence per panel and one across panels.

    Parameters
    ----------
    payload : as :func:`heatmap_payload` returns it
    unit : the display unit of the values ("mm")

    Returns
    -------
    list of str
        Per panel: where the metric is lowest and highest (the values and the grid points),
        how it moves along each key, the cells whose runs did not finish; then, with two or
        more controllers in a setting, which is lowest in how many of the cells where each
        has a value.
    """
    met = payload["metric"]["label"].split(" (")[0]
    ax_x, ax_y = payload["x"], payload["y"]
    out = []
    for p in payload["panels"]:
        v = np.asarray(p["values"], float)
        parts = []
        if np.isfinite(v).any():
            flat = np.where(np.isfinite(v), v, np.inf)
            i_lo, j_lo = np.unravel_index(int(np.argmin(flat)), v.shape)
            flat = np.where(np.isfinite(v), v, -np.inf)
            i_hi, j_hi = np.unravel_index(int(np.argmax(flat)), v.shape)
            lo, hi = v[i_lo, j_lo], v[i_hi, j_hi]
            parts.append(
                f"{met} is lowest at {_at(payload, i_lo, j_lo)} ({_fmt(lo, unit)}) and highest "
                f"at {_at(payload, i_hi, j_hi)} ({_fmt(hi, unit)})"
            )
            tx = _trend_words(ax_x, ax_y, [list(row) for row in v])
            ty = _trend_words(ax_y, ax_x, [list(col) for col in v.T])
            parts += [t if t.startswith("as ") else f"it {t}" for t in (tx, ty) if t]
        else:
            parts.append(f"no cell has a value of {met}")
        failed = _failed_words(payload, p)
        if failed:
            parts.append(failed)
        out.append(f"{p['title']}: " + "; ".join(parts) + ".")
    out += _lowest_sentences(payload, met)
    return [s for s in out if s]


def _lowest_sentences(payload: Mapping, met: str) -> list[str]:
    """Per setting (case, other swept keys) with two controllers or more: which controller
    has the lowest value in how many cells (of those where each of them has one)."""
    by_setting: dict[tuple, list[Mapping]] = {}
    for p in payload["panels"]:
        by_setting.setdefault(tuple(p.get("setting", ())), []).append(p)
    out = []
    for panels in by_setting.values():
        if len(panels) < 2:
            continue
        stack = np.array([np.asarray(p["values"], float) for p in panels])
        every = np.isfinite(stack).all(axis=0)
        n = int(every.sum())
        if n == 0:
            continue
        vals = stack[:, every]  # (controllers, cells)
        best = np.argmin(vals, axis=0)
        two = np.sort(vals, axis=0)[:2]
        tie = two[1] - two[0] <= FLAT * np.abs(two[1])  # the next within 1 %: no winner
        counts = [(p["label"], int(((best == k) & ~tie).sum())) for k, p in enumerate(panels)]
        counts.sort(key=lambda c: -c[1])
        shown = [f"{t} in {c}" for t, c in counts if c]
        if tie.any():
            shown.append(f"tied within {100 * FLAT:g} % in {int(tie.sum())}")
        where = panels[0]["title"][len(panels[0]["label"]) :].lstrip(", ")
        cells = f"{n} cell{'s' * (n != 1)}"
        out.append(
            f"Lowest {met} per cell{f' ({where})' if where else ''}, of the {cells} where "
            f"every controller has one: {', '.join(shown)}."
        )
    return out
