"""What a study has, read from its resolved config, so that the report's captions and
sentences say only that: the limit kinds its cases set (a box on the generalised force, a
tension limit, a motor torque limit), and whether it is the paper's study (its rigs are the
paper's, so the paper's figure numbers mean something beside it).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping

from .paper import PAPER_VALUES

__all__ = [
    "LIMIT_KINDS",
    "case_scenarios",
    "limit_kinds",
    "rig_names",
    "is_paper_study",
    "binding_words",
]

#: The limit kinds a case can set, in the order captions name them.
LIMIT_KINDS = ("box", "tension", "torque")

#: How a caption says that a limit of each kind binds.
_BINDS = {
    "box": "its force is on the box",
    "tension": "a cable tension is on its limit",
    "torque": "a motor is at its torque limit",
}


def _set(doc: dict, path: str, value) -> None:
    keys = path.split(".")
    for k in keys[:-1]:
        doc = doc.setdefault(k, {}) if isinstance(doc.get(k), dict) or k not in doc else doc[k]
    doc[keys[-1]] = value


def case_scenarios(config: Mapping) -> list[tuple[str, dict]]:
    """``(case label, scenario)`` per case of the study: the scenario with the case's ``set``
    applied (a study without cases is one case, "(the scenario)")."""
    scen = config.get("scenario") or {}
    cases = ((config.get("sweep") or {}).get("cases")) or [{"label": "(the scenario)", "set": {}}]
    out = []
    for c in cases:
        s = copy.deepcopy(dict(scen))
        for k, v in (c.get("set") or {}).items():
            if ":" not in k:  # a controller's key ("ENV:params.x"), not the scenario's
                _set(s, k, v)
        out.append((str(c.get("label")), s))
    return out


def _has_bound(box) -> bool:
    if not isinstance(box, Mapping):
        return False
    return any(b is not None for side in ("lower", "upper") for b in (box.get(side) or []) or [])


def _scenario_kinds(s: Mapping) -> set[str]:
    limits = s.get("limits") or {}
    kinds = {"box"} if _has_bound(limits.get("box")) else set()
    tl = limits.get("tension")
    if isinstance(tl, Mapping):
        if tl.get("torque_max") is not None or tl.get("torque_index") is not None:
            kinds.add("torque")
        elif tl.get("upper") is not None:
            kinds.add("tension")
    winch = (((s.get("effects") or {}).get("drive") or {}).get("winch")) or {}
    if isinstance(winch, Mapping) and (winch.get("torque_max") or winch.get("torque_index")):
        kinds.add("torque")
    return kinds


def limit_kinds(config: Mapping) -> tuple[str, ...]:
    """The limit kinds some case of the study sets, in :data:`LIMIT_KINDS` order."""
    found = set().union(*(_scenario_kinds(s) for _, s in case_scenarios(config)))
    return tuple(k for k in LIMIT_KINDS if k in found)


def rig_names(config: Mapping) -> set[str]:
    """The rig presets of the study's cases (``"custom"`` for a rig given inline)."""
    out = set()
    for _, s in case_scenarios(config):
        rig = s.get("rig")
        out.add(rig.get("preset", "custom") if isinstance(rig, Mapping) else str(rig))
    return out


def is_paper_study(config: Mapping) -> bool:
    """Whether the study is on the paper's rigs only (one-, two- and four-cable): then the
    paper's figure numbers (its Figs. 13-15) name the analogues of its figures."""
    rigs = rig_names(config)
    return bool(rigs) and rigs <= {v.rig for v in PAPER_VALUES}


def binding_words(kinds: tuple[str, ...] | list[str]) -> str:
    """How a caption says "a limit binds" for the study's limit kinds ("" for none), e.g.
    ``"its force is on the box or a cable tension is on its limit"``."""
    return " or ".join(_BINDS[k] for k in kinds if k in _BINDS)
