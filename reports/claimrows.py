"""Reading a claim's runs from ``summary.csv`` rows: a row's label, case, status and values,
and its *setting* (the swept columns besides the case that a comparison holds equal), named
short (``q_pos=1e+04``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence


def _label(row: Mapping) -> str:
    for k in ("label", "controller_label", "controller"):
        if row.get(k) not in (None, ""):
            return str(row[k])
    return "run"


def _case(row: Mapping) -> str:
    v = row.get("case")
    return "" if v is None else str(v)


def _ok(row: Mapping) -> bool:
    s = row.get("status")
    return s is None or str(s) == "ok"


def _num(v) -> float:
    if isinstance(v, bool) or v is None:
        return math.nan
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def setting_columns(rows: Sequence[Mapping]) -> list[str]:
    """Swept columns other than ``case`` and the metrics: those that vary over the rows.

    The study runner writes the swept keys between ``message`` and ``wall_time``; without that
    layout, none are known and every run of a label in a case is a setting of its own.
    """
    if not rows:
        return []
    names = list(rows[0].keys())
    low = [n.lower() for n in names]
    if "message" in low and "wall_time" in low:
        cand = names[low.index("message") + 1 : low.index("wall_time")]
    else:
        cand = []
    cand = [c for c in cand if c.lower() not in ("case", "label", "seed", "rig")]
    if "rig" in names:  # first: the keys zipped with a swept rig then read as "rig=..."
        cand.insert(0, "rig")
    if any(n.lower() == "seed" for n in names):
        cand.append(next(n for n in names if n.lower() == "seed"))
    return [c for c in cand if len({repr(r.get(c)) for r in rows}) > 1]


def case_setting_columns(rows: Sequence[Mapping], cols: Sequence[str]) -> list[str]:
    """Of ``cols``, those that vary over one case's rows, less the ones moving in lock-step
    with an earlier one (a ``sweep.zip``: ``q_vel`` with ``q_pos``)."""
    kept: list[str] = []
    for c in cols:
        if len({repr(r.get(c)) for r in rows}) < 2:
            continue
        if any(_lockstep(rows, k, c) for k in kept):
            continue
        kept.append(c)
    return kept


def _lockstep(rows: Sequence[Mapping], a: str, b: str) -> bool:
    fwd: dict[str, str] = {}
    for r in rows:
        va, vb = repr(r.get(a)), repr(r.get(b))
        if fwd.setdefault(va, vb) != vb:
            return False
    return True


def short_key(col: str) -> str:
    """A swept column as a short name: ``MPC:controller.params.q_pos`` -> ``q_pos``."""
    col = col.split(":", 1)[-1]
    return col.rsplit(".", 1)[-1]


def fmt_value(v, big: float = 1e3) -> str:
    """A swept value as short text (numbers to 6 significant digits, 1e+04 as 1e4; a float
    from ``big`` up, or below 1e-3, in e-notation)."""
    if isinstance(v, float):
        if v != 0 and (abs(v) >= big or abs(v) < 1e-3):
            m, e = f"{v:.2e}".split("e")
            m = m.rstrip("0").rstrip(".")
            return f"{m}e{int(e)}"
        return f"{v:.6g}"
    return str(v)


def own_sweep_labels(rows: Sequence[Mapping], label: str, params: Sequence[str]) -> list[str]:
    """Names of one label's runs at one point of a study: the label, and where the label's
    own sweep (``"grav PD:controller.params.kp": [100, 400]``) gives it several runs there,
    the swept values that tell them apart (``"grav PD kp=100"``), so that no figure or
    sentence speaks of two runs as one.

    Parameters
    ----------
    rows : the label's rows at the point (a panel, a sweep point), in order
    label : its label
    params : the summary's swept columns (``classify_columns(rows)["params"]``)
    """
    keys: list[str] = []
    for p in params:
        if p.partition(":")[0] != label or ":" not in p or len({repr(r.get(p)) for r in rows}) < 2:
            continue
        if not any(_lockstep(rows, k, p) for k in keys):  # a zip's q_vel goes with q_pos
            keys.append(p)
    if not keys:
        return [label] * len(rows)

    def value(v) -> str:
        x = _num(v)
        return fmt_value(x) if math.isfinite(x) else str(v)

    return [
        f"{label} " + ", ".join(f"{short_key(p)}={value(r.get(p))}" for p in keys) for r in rows
    ]


def run_setting(row: Mapping, cols: Sequence[str]) -> str:
    """The setting of one run: its values of the swept columns it has (``q_pos=1e4``)."""
    parts = []
    for c in cols:
        v = row.get(c)
        if v is None or v == "":
            continue
        parts.append(f"{short_key(c)}={fmt_value(v)}")
    return ", ".join(parts)
