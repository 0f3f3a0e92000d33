"""The report's setup section as tables: the cases (reference, box, tension limits, effects,
headroom), the controllers with the parameters the study sets, the sweep on top of the cases,
and the verdict table of the claims.
"""

from __future__ import annotations

import json
from collections.abc import Mapping

from . import claims as C
from .jobs import _weight
from .studyfacts import (
    case_scenarios,
)


def verdict_table(claims) -> tuple[list[str], list[list[str]]]:
    """The verdict table: claim | holds in k of n | where it holds | where it fails | margins."""
    headers = ["claim", "holds in", "where it holds", "where it fails", "margins"]
    rows = []
    for res in claims:
        s = C.summary_row(res)
        where_fail = s["fails"]
        if s["ties"]:
            where_fail += f". Ties: {s['ties']}"
        for key in ("missing", "no_value", "excluded"):
            if s[key]:
                where_fail += f". {key.replace('_', ' ').capitalize()}: {s[key]}"
        for key in ("failures_brief", "limits_brief"):  # the runs: cdr-study run's verdict
            if s[key]:
                where_fail += f". {s[key][0].upper()}{s[key][1:]}"
        if s["not_applicable"]:  # by the study's definition: no run of its own there
            where_fail += f". Not applicable (no run of its own): {s['not_applicable']}"
        rows.append([s["claim"], s["count"], s["holds"], where_fail, s["margins"]])
    return headers, rows


def _fmt_num(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _describe_ref(ref) -> str:
    """A reference spec in a few words (per DOF for a stack)."""
    if not isinstance(ref, Mapping):
        return str(ref)
    kind = ref.get("kind")
    if kind == "stack":
        return "; ".join(_describe_ref(p) for p in ref.get("parts", []))
    if kind == "sum":
        return " + ".join(_describe_ref(p) for p in ref.get("parts", []))
    if kind == "sinusoid":
        return f"sine {ref.get('amplitude')} m at {ref.get('frequency')} Hz"
    if kind == "quintic":
        return (
            f"quintic {_fmt_num(ref.get('start'))} to {_fmt_num(ref.get('end'))} m "
            f"over {_fmt_num(ref.get('t0'))}-{_fmt_num(ref.get('t1'))} s"
        )
    if kind == "constant":
        return f"hold at {ref.get('position')} m"
    return str(kind)


def _box_text(box) -> str:
    if not isinstance(box, Mapping):
        return "none"
    lo, hi = box.get("lower") or [], box.get("upper") or []
    parts = []
    for i in range(max(len(lo), len(hi))):
        a = lo[i] if i < len(lo) else None
        b = hi[i] if i < len(hi) else None
        if a is None and b is None:
            continue
        parts.append(
            f"{_fmt_num(a) if a is not None else '-inf'} to "
            f"{_fmt_num(b) if b is not None else 'inf'} (DOF {i + 1})"
        )
    return "; ".join(parts) or "none"


def _tension_text(tl) -> str:
    """A tension limit in a few words: its bounds, or the torque and drum they come from."""
    if not isinstance(tl, Mapping):
        return "none"
    parts = []
    if tl.get("torque_max") is not None:
        parts.append(f"torque {_fmt_num(tl['torque_max'])} N m")
        if tl.get("drum_radius") is not None:
            parts.append(f"drum {_fmt_num(tl['drum_radius'])} m")
    for key in ("lower", "upper"):
        v = tl.get(key)
        if isinstance(v, int | float) or (isinstance(v, list) and v and not isinstance(v[0], list)):
            parts.append(f"{key} {_fmt_num(v)} N")
        elif v is not None:
            parts.append(f"{key} scheduled")
    if tl.get("battery"):
        volts = (tl["battery"] or {}).get("voltage") or []
        parts.append(
            f"battery {_fmt_num(volts[0])}-{_fmt_num(volts[-1])} V" if volts else "battery"
        )
    return ", ".join(parts) or "default"


def _effects_text(effects) -> str:
    """The realism effects a case switches on, each with its scalar settings (a few)."""
    if not isinstance(effects, Mapping):
        return "none"
    out = []
    for name, spec in effects.items():
        if spec in (None, [], {}):
            continue
        if isinstance(spec, Mapping):
            flat = dict(spec)
            for v in spec.values():  # one level down: the drive's winch and cable numbers
                if isinstance(v, Mapping):
                    flat.update(v)
            nums = [f"{k} {_fmt_num(v)}" for k, v in flat.items() if isinstance(v, int | float)]
            out.append(f"{name} ({', '.join(nums[:3])})" if nums else name)
        elif isinstance(spec, list):
            kinds = [str(d.get("kind")) for d in spec if isinstance(d, Mapping)]
            out.append(f"{name} ({', '.join(kinds)})" if kinds else name)
        else:
            out.append(f"{name} {_fmt_num(spec)}")
    return "; ".join(out) or "none"


#: Column widths of the case table, by header (a column the study lacks drops its width).
#: The cases table's columns: the labels and the short ones as wide as their longest value
#: (a case label is one word: in a narrow column it would run into the next), the rest share.
CASE_WIDTHS = {
    "case": "auto",
    "rig": "auto",
    "box on the generalised force (N)": "1.5fr",
    "headroom (N)": "auto",
    "tension limit": "1.2fr",
    "effects": "2fr",
    "reference (per DOF)": "2.4fr",
    "duration (s)": "auto",
    "hold": "auto",
}


def case_table(config: Mapping) -> tuple[list[str], list[list[str]]]:
    """One line per case: rig, box (N), headroom above the weight (N), the tension limit and
    the realism effects, reference, duration, hold; the long values (references, boxes)
    appear here once, named by the case label. A column no case has a value of (a box, a
    tension limit, effects) is left out."""
    headers = list(CASE_WIDTHS)
    out = []
    for label, s in case_scenarios(config):
        rig = s.get("rig")
        rig = rig.get("preset", "custom") if isinstance(rig, Mapping) else str(rig)
        box = (s.get("limits") or {}).get("box")
        head = "-"
        if isinstance(box, Mapping) and box.get("upper"):
            up = [u for u in box["upper"] if u is not None]
            if up:
                head = f"{up[-1] - _weight(rig):+.3g}"
        out.append(
            [
                label,
                rig,
                _box_text(box),
                head,
                _tension_text((s.get("limits") or {}).get("tension")),
                _effects_text(s.get("effects")),
                _describe_ref(s.get("reference")),
                _fmt_num(s.get("duration")),
                str(s.get("hold", "tension")),
            ]
        )
    empty = {2: "none", 3: "-", 4: "none", 5: "none"}  # what a column without a value says
    for col in sorted(empty, reverse=True):
        if all(row[col] == empty[col] for row in out):
            del headers[col]
            for row in out:
                del row[col]
    return headers, out


def controller_table(config: Mapping) -> tuple[list[str], list[list[str]]]:
    """One line per controller: label, registry name, the parameters the study sets (and the
    cases it runs in, where its ``cases`` names some)."""
    ctrls = config.get("controllers") or [((config.get("scenario") or {}).get("controller")) or {}]
    rows = []
    for c in ctrls:
        params = c.get("params") or {}
        ptxt = ", ".join(f"{k} {_fmt_num(v)}" for k, v in params.items()) or "defaults"
        label = str(c.get("label") or c.get("name"))
        only = c.get("cases") or []
        per_case = _per_case_text(_every_case(config, label, only, params))
        if per_case:  # the weights a case sets (section IV-B's frozen and detuned ones)
            ptxt = per_case if ptxt == "defaults" else f"{ptxt}; {per_case}"
        if only:
            ptxt += "; only in " + ", ".join([only] if isinstance(only, str) else map(str, only))
        rows.append([label, str(c.get("name")), ptxt])
    return ["label", "controller", "parameters set by the study"], rows


def _leaves(value, prefix: str = "") -> dict[str, object]:
    """A ``set:`` mapping's leaves by dotted path (lists are leaves: a value as a whole)."""
    if not isinstance(value, Mapping):
        return {prefix: value}
    out: dict[str, object] = {}
    for k, v in value.items():
        out.update(_leaves(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def _case_params(config: Mapping, label: str) -> dict[str, list[tuple[str, object]]]:
    """``{param: [(case, value), ...]}``: the controller parameters the study's cases set for
    ``label`` (keys ``"<label>:controller.params.<param>"``), in the cases' order."""
    head = f"{label}:controller.params."
    out: dict[str, list[tuple[str, object]]] = {}
    for case in (config.get("sweep") or {}).get("cases") or ():
        for key, v in _leaves(case.get("set") or {}).items():
            if key.startswith(head):
                out.setdefault(key.removeprefix(head), []).append((str(case.get("label")), v))
    return out


def _every_case(
    config: Mapping, label: str, only, base: Mapping
) -> dict[str, list[tuple[str, object]]]:
    """:func:`_case_params` with every case ``label`` runs in (``only``: its ``cases``, else
    all): a case that does not set a parameter some case sets runs with the controller's
    value (``base``), else its default, and is said so; "the other N" then counts every case
    that runs with that value, never only those that set it."""
    set_by = _case_params(config, label)
    cases = [str(c.get("label")) for c in (config.get("sweep") or {}).get("cases") or ()]
    if only:
        keep = {only} if isinstance(only, str) else set(map(str, only))
        cases = [c for c in cases if c in keep]
    out: dict[str, list[tuple[str, object]]] = {}
    for name, pairs in set_by.items():
        own = dict(pairs)
        fallback = base[name] if name in base else "its default"
        out[name] = [(c, own.get(c, fallback)) for c in cases] if cases else pairs
    return out


def _per_case_text(params: Mapping[str, list[tuple[str, object]]]) -> str:
    """The per-case parameters in words: ``"per case: q_pos 1e4 (two_torque), 1e5
    (four_torque), 100 (the other 9)"``, a value most cases share said last and counted."""
    parts = []
    for name, pairs in params.items():
        by: dict[str, list[str]] = {}
        for case, v in pairs:
            by.setdefault(C.fmt_value(v) if isinstance(v, float) else _fmt_num(v), []).append(case)
        common = max(by, key=lambda k: len(by[k]))
        many = len(by) > 1 and len(by[common]) > 2
        named = [f"{v} ({', '.join(cs)})" for v, cs in by.items() if not (many and v == common)]
        if many:
            named.append(f"{common} (the other {len(by[common])})")
        parts.append(f"{name} " + ", ".join(named))
    return ("per case: " + "; ".join(parts)) if parts else ""


def sweep_lines(config: Mapping) -> list[str]:
    sweep = config.get("sweep") or {}
    out = []
    for kind in ("grid", "zip"):
        for k, v in (sweep.get(kind) or {}).items():
            vals = ", ".join(C.fmt_value(x) if isinstance(x, float) else json.dumps(x) for x in v)
            out.append(f"{kind}: {k} = {vals}")
    return out
