"""What ``cdr-study run`` prints about its runs: short run names, one line per run, the ending
(and, for a study without claims, a short table of the tracking results).

A run is named by what a reader can tell apart: its controller label, its sweep case and the
swept values that are not already named by the case (a case that sets a four-cable reference is
called by its label, not by the 300-character JSON of that reference). Long values are cut.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from ..loop.warmup import compiling_note
from .chatter import CHATTER_RATE

__all__ = [
    "case_only_keys",
    "counts_line",
    "result_table",
    "run_line",
    "run_lines",
    "run_name",
    "short_value",
    "sweep_key_names",
]

#: Longest shown value of one swept key, and of a failure's reason (characters).
VALUE_WIDTH = 24
REASON_WIDTH = 120


def _cut(text: str, width: int) -> str:
    """``text`` in at most ``width`` characters: cut at a space (not inside a number) when
    one is in the second half, with ``...``."""
    if len(text) <= width:
        return text
    head = text[: width - 3]
    space = head.rfind(" ")
    if space >= width // 2:
        head = head[:space]
    return head.rstrip(" ,;:") + "..."


def short_value(v: Any, width: int = VALUE_WIDTH) -> str:
    """A swept value as a few characters: numbers with 4 significant digits, JSON for the rest."""
    if isinstance(v, bool) or v is None:
        return json.dumps(v)
    if isinstance(v, int | float):
        return f"{v:.4g}"
    if isinstance(v, str):
        return _cut(v, width)
    if isinstance(v, list) and all(x is None or isinstance(x, int | float) for x in v):
        inner = ",".join("null" if x is None else f"{x:.4g}" for x in v)
        return _cut(f"[{inner}]", width)
    return _cut(json.dumps(v, separators=(",", ":")), width)


def sweep_key_names(keys: Sequence[str]) -> dict[str, str]:
    """A short name per sweep key: its last path part, or more parts where two would collide.

    ``"MPC:controller.params.q_pos"`` -> ``"q_pos"``; ``limits.box.upper`` and
    ``limits.tension.upper`` -> ``box.upper`` and ``tension.upper``. Keys that differ only in
    their controller label (``MPC:...q_pos``, ``MPC-np:...q_pos``) share a name: a run has one.
    """
    paths = {k: k.rpartition(":")[2] for k in keys}
    parts = {p: p.split(".") for p in dict.fromkeys(paths.values())}
    depth = dict.fromkeys(parts, 1)
    for _ in range(max((len(p) for p in parts.values()), default=1)):
        names = {p: ".".join(parts[p][-depth[p] :]) for p in parts}
        clash = {p for p in parts if list(names.values()).count(names[p]) > 1}
        if not clash:
            break
        for p in clash:
            depth[p] = min(depth[p] + 1, len(parts[p]))
    return {k: ".".join(parts[paths[k]][-depth[paths[k]] :]) for k in keys}


def case_only_keys(sweep: Mapping | None) -> set[str]:
    """The keys a study's ``sweep:`` sets only in its cases (not also in its grid or zip)."""
    sweep = sweep or {}
    keys = {k for case in sweep.get("cases") or () for k in (case.get("set") or {})}
    return keys - set(sweep.get("grid") or {}) - set(sweep.get("zip") or {})


def run_name(row: dict, sweep_keys: Sequence[str], case_keys: Iterable[str] = ()) -> str:
    """``label / case / key=value ...`` for one summary row.

    Parameters
    ----------
    row : dict
        A row of ``summary.csv`` (:attr:`study.runs.runner.Results.rows`).
    sweep_keys : sequence of str
        The swept columns of the summary.
    case_keys : iterable of str
        Keys set only by the sweep's cases: the case label already names their values.
    """
    skip = set(case_keys)
    names = sweep_key_names([k for k in sweep_keys if k not in skip])
    parts = [str(row.get("label") or row.get("controller") or "?")]
    if row.get("case"):
        parts.append(str(row["case"]))
    for key, name in names.items():
        value = row.get(key)
        if value is None:  # a key aimed at another controller's label: not this run's
            continue
        parts.append(f"{name}={short_value(value)}")
    return " / ".join(parts)


#: A rigid platform's Euler angles: their errors are in radians, the other DOFs' in metres.
ANGLE_NAMES = ("phi", "theta", "psi")


def _errors(row: dict) -> str:
    errs = [
        (c[len("max_err_") :], row[c])
        for c in row
        if c.startswith("max_err_") and isinstance(row[c], float) and not math.isnan(row[c])
    ]
    if not errs:
        return ""
    return "max|e| " + ", ".join(
        f"{d} {v:.3g} {'rad' if d in ANGLE_NAMES else 'm'}" for d, v in errs
    )


def run_line(row: dict, name: str, width: int = 0) -> str:
    """``status  name  [id]  reason`` (a failed run) or ``max|e| ...`` (an ok run).

    ``width`` pads the name so that the ids of consecutive lines line up.
    """
    detail = _errors(row) if row["status"] == "ok" else (row.get("message") or "").strip()
    detail = _cut(detail.splitlines()[0] if detail else "", REASON_WIDTH)
    head = f"  {row['status']:<16} {name:<{width}}  [{row['id']}]"
    return head + (f"  {detail}" if detail else "")


#: Names longer than this are not padded to (one long name does not push every line right).
NAME_PAD = 56


def run_lines(
    rows: Sequence[dict],
    sweep_keys: Sequence[str],
    case_keys: Iterable[str] = (),
    *,
    verbose: bool = False,
) -> list[str]:
    """One line per run that is not ok (every run with ``verbose``), in the study's order."""
    case_keys = list(case_keys)
    shown = [r for r in rows if verbose or r["status"] != "ok"]
    names = [run_name(r, sweep_keys, case_keys) for r in shown]
    width = max((len(n) for n in names if len(n) <= NAME_PAD), default=0)
    return [run_line(r, n, width) for r, n in zip(shown, names, strict=True)]


def counts_line(
    name: str, counts: dict[str, int], n_resumed: int, elapsed: float, compile_s: float = 0.0
) -> str:
    """``study: 93 runs (90 ok, 3 diverged), 0 resumed, 55.2 s``; ``ok`` first.

    ``compile_s``, the part of ``elapsed`` spent compiling the loop's kernels (a first run),
    is stated apart: ``..., 41.5 s (plus 52 s compiling the kernels once)``.
    """
    order = sorted(counts, key=lambda s: (s != "ok", s))
    total = sum(counts.values())
    text = ", ".join(f"{counts[s]} {s}" for s in order)
    tail = ""
    if isinstance(elapsed, float) and math.isfinite(elapsed):
        if not (isinstance(compile_s, float) and 0 < compile_s <= elapsed):
            compile_s = 0.0  # none, or an old manifest's
        tail = f", {elapsed - compile_s:.1f} s{compiling_note(compile_s)}"
    return f"{name}: {total} runs ({text}), {n_resumed} resumed{tail}"


#: A study with up to this many runs gets one table line each; a larger one its best and worst.
TABLE_ROWS = 12
#: Runs shown at each end (best, worst) of a larger study's table.
TABLE_EXTREMES = 3


def _worst(row: Mapping, prefix: str, dofs: Sequence[str]) -> tuple[float, str]:
    """The largest finite ``<prefix><d>`` over ``dofs`` and its DOF, or (NaN, "")."""
    best = (math.nan, "")
    for d in dofs:
        v = row.get(prefix + d)
        if isinstance(v, int | float) and math.isfinite(v) and not v <= best[0]:
            best = (float(v), d)
    return best


def _result_cells(r: Mapping, groups: Mapping[str, list[str]], n_heads: int) -> list[str]:
    """A run's cells: per unit the worst DOF's max |e| and RMS e, with the DOF named."""
    if r.get("status") != "ok":  # measured over what it recorded before it stopped: not shown
        return ["-"] * n_heads
    out = []
    for ds in groups.values():
        for prefix in ("max_err_", "rms_err_"):
            v, d = _worst(r, prefix, ds)
            out.append(f"{v:.3g} {d}" if d else "-")
    return out


def _picked_runs(rows, first: list[str], max_rows: int, extremes: int) -> tuple[list, str]:
    """The runs shown, each with its tag ("", "best", "worst"), and the table's title: every
    run when they are few, else the best and worst finished by max |e| of ``first`` DOF."""
    ok = [r for r in rows if r.get("status") == "ok"]

    def key(r: Mapping) -> float:
        return _worst(r, "max_err_", first)[0]

    if len(rows) <= max_rows:
        return [("", r) for r in rows], "results (worst DOF of each; the study states no claims):"
    scored = sorted((r for r in ok if not math.isnan(key(r))), key=key)
    n = min(extremes, len(scored))
    low = scored[:n]
    high = [r for r in scored[-n:][::-1] if r not in low]
    picked = [("best", r) for r in low] + [("worst", r) for r in high]
    counts: dict[str, int] = {}
    for r in rows:
        counts[str(r.get("status"))] = counts.get(str(r.get("status")), 0) + 1
    by = ", ".join(f"{counts[s]} {s}" for s in sorted(counts, key=lambda s: (s != "ok", s)))
    title = (
        f"results of {len(rows)} runs ({by}); the {n} best and worst finished by max|e| "
        "(worst DOF; the study states no claims):"
    )
    return picked, title


def result_table(
    rows: Sequence[dict],
    sweep_keys: Sequence[str],
    case_keys: Iterable[str] = (),
    units: Mapping[str, str] | None = None,
    *,
    max_rows: int = TABLE_ROWS,
    extremes: int = TABLE_EXTREMES,
) -> list[str]:
    """A short table of the tracking results, for a study that states no claims.

    Per run: its name, status, and for each unit of the rig's DOF (m for positions, rad for
    a rigid platform's angles) the worst DOF's max |e| and RMS e, in that unit, with the DOF
    named (a run that did not finish shows "-": its status says why). Up to ``max_rows``
    runs one line each, in the study's order; beyond that the runs by status and the
    ``extremes`` best and worst finished runs by max |e| (of the first unit).

    Parameters
    ----------
    rows : sequence of dict
        The summary rows (``max_err_<d>``, ``rms_err_<d>`` per DOF ``d``).
    sweep_keys, case_keys
        As for :func:`run_name`.
    units : mapping DOF name -> unit, optional
        From the rig (a record's ``meta["rig"]["dof_units"]``); a DOF not in it is in m.
    """
    if not rows:
        return []
    case_keys = list(case_keys)
    dofs = list(
        dict.fromkeys(c[len("max_err_") :] for r in rows for c in r if c.startswith("max_err_"))
    )
    if not dofs:
        return []
    units = dict(units or {})
    groups: dict[str, list[str]] = {}
    for d in dofs:
        groups.setdefault(units.get(d, "m"), []).append(d)
    heads = [f"{h} ({u})" for u in groups for h in ("max|e|", "RMS e")]
    picked, title = _picked_runs(rows, next(iter(groups.values())), max_rows, extremes)
    names = [_cut(run_name(r, sweep_keys, case_keys), NAME_PAD) for _, r in picked]
    table = [
        ["", "run", "status", *heads],
        *[
            [tag, nm, str(r.get("status")), *_result_cells(r, groups, len(heads))]
            for (tag, r), nm in zip(picked, names, strict=True)
        ],
    ]
    if not any(t for t, _ in picked):
        table = [row[1:] for row in table]
    widths = [max(len(row[i]) for row in table) for i in range(len(table[0]))]
    lines = [title]
    for row in table:
        lines.append(
            "  " + "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip()
        )
    return lines


def chatter_line(
    rows: Sequence[dict], sweep_keys: Sequence[str] = (), case_keys: Iterable[str] = ()
) -> str:
    """``chattering: K of N runs ...`` when some finished run's command chatters (the
    ``chattering`` flag of :mod:`study.runs.chatter`), worst first, each named as by
    :func:`run_name`; ``""`` when none does."""
    case_keys = list(case_keys)
    flagged = []
    for row in rows:
        try:
            if row.get("status") == "ok" and float(row.get("chattering", 0.0)) >= 0.5:
                name = run_name(row, sweep_keys, case_keys)
                flagged.append((float(row.get("chatter", float("nan"))), name))
        except (TypeError, ValueError):
            continue
    if not flagged:
        return ""
    flagged.sort(key=lambda f: -f[0] if f[0] == f[0] else 0.0)
    names = ", ".join(f"{name} ({rate:.3g} weights/s)" for rate, name in flagged[:3])
    more = f" and {len(flagged) - 3} more" if len(flagged) > 3 else ""
    return (
        f"chattering: {len(flagged)} of {len(rows)} run(s), the command reverses on most control "
        f"steps and travels more than {CHATTER_RATE:g} platform weights a second "
        f"(docs/metrics.md): {names}{more}"
    )
