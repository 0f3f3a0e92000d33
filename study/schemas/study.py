"""Study files: a scenario, the controllers to compare, a sweep - resolved into validated runs.

A study file (YAML, ``yaml.safe_load`` only) looks like::

    name: demo                       # names the default output folder results/<name>/
    description: ...
    extends: base.yaml               # optional; relative to this file; deep merge, this file wins
    scenario:                        # the keys of a scenario file (study.schemas.scenario.Scenario)
      rig: two_cable
      limits: {box: {lower: [null, 28.9], upper: [null, 29.42]}}
      reference: {kind: constant, position: [0.0, 0.78]}
      duration: 2.0
    controllers:                     # each run is the scenario with one of these as controller
      - {name: pd, label: PD-soft, params: {kp: 100}}
      - {name: pd, label: PD-stiff, params: {kp: 900}, cases: [printed]}   # only there
    sweep:
      grid: {limits.box.upper: [[null, 29.42], [null, 29.6]]}   # cartesian product
      zip: {rig.mass: [3.0, 3.1], duration: [2.0, 2.5]}         # lock-step lists, equal length
      cases: [{label: printed, set: {limits.box.upper: [null, 29.42]}}]
      seeds: [0, 1]                  # sets the scenario's 'seed' (measurement noise)
    metrics: {band: 0.01, band_angle: 0.02}   # recovery bands: positions m, angles rad
    records: all                     # runs/<id>.npz of: all runs (default), failed, none

Sweep keys are key paths into one run's resolved scenario (``controller.params.kp``,
``limits.box.upper[1]`` or ``limits.box.upper.1``, ``rig.mass``); a key with brackets must be
quoted inside a YAML flow mapping (``{"limits.box.upper[1]": [...]}``), the ``.1`` form need
not. A key prefixed by a controller label, ``"PD-stiff:controller.params.kp"``, applies to
that controller's runs only; the other controllers' runs ignore it, and since identical
resolved runs get one id they run once.
Runs are the product controllers x cases x grid x zip x seeds, in that order, less the cases a
controller's ``cases`` (labels or globs of ``sweep.cases``) leaves it out of. ``scenario`` may
hold a single ``controller`` instead of the ``controllers`` list.

``--set key.path=value`` (:func:`apply_overrides`) edits the study document after ``extends``;
its values are read with ``yaml.safe_load``. Under ``sweep.grid`` / ``sweep.zip`` /
``sweep.cases[i].set`` the rest of the path is one sweep key:
``--set sweep.grid.controller.params.kp=[100,400]``.

Every run is validated with :class:`~study.schemas.scenario.Scenario` *and built* (rig, limits,
reference, controller) by :func:`load_study`, so bad input fails before anything runs with one
:class:`~study.schemas.yamlio.ConfigError` naming the file, the key path and the line (once: the
runner runs the validated scenario, ``StudyRun.spec``). What runs share is built once: the
rig, limits and reference per distinct value (:class:`~study.schemas.scenario.BuiltParts`);
each run's document copies only what its sweep values change. The controller's set-up check
and the workspace check run within time budgets (:class:`_LoadChecks`), so that loading a
10,000-run sweep costs well under a millisecond a run. A run's id is a short hash of its
fully resolved scenario (controller parameters with their defaults filled in), so it is stable
across machines and package versions and safe as a file name.
"""

from __future__ import annotations

import contextlib
import copy
import fnmatch
import gc
import hashlib
import itertools
import json
import math
import re
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from ..core.bands import BAND, BAND_ANGLE
from ..core.interrupts import is_user_interrupt
from .scenario import (
    BuiltParts,
    ControllerSpec,
    Scenario,
    Strict,
    _warn_once,
    bool_as_number,
    build_controller,
    controller_problems,
    hushed_warnings,
    pydantic_to_config_error,
)
from .yamlio import (
    ConfigError,
    KeyPath,
    combine,
    did_you_mean,
    format_path,
    load_yaml,
    parse_yaml,
)

__all__ = [
    "Study",
    "StudyRun",
    "ResolvedStudy",
    "load_study",
    "apply_overrides",
    "parse_key_path",
    "run_id",
]

#: Where a key came from: key path -> (file, line or None).
Origins = dict[KeyPath, tuple[str, int | None]]


class CaseSpec(Strict):
    """One explicit case of a sweep: a label and the key paths it sets."""

    label: str = Field(min_length=1)
    set: dict[str, Any] = Field(default_factory=dict, description="key path -> value")


class SweepSpec(Strict):
    grid: dict[str, Annotated[list[Any], Field(min_length=1)]] = Field(
        default_factory=dict, description="key path -> values; cartesian product"
    )
    zip: dict[str, Annotated[list[Any], Field(min_length=1)]] = Field(
        default_factory=dict, description="key path -> values; lock-step, equal lengths"
    )
    cases: list[CaseSpec] = Field(default_factory=list)
    seeds: Annotated[list[Annotated[int, Field(ge=0)]], Field(min_length=1)] | None = None

    @field_validator("cases")
    @classmethod
    def _unique_cases(cls, v):
        labels = [c.label for c in v]
        dup = {x for x in labels if labels.count(x) > 1}
        if dup:
            raise ValueError(f"case labels must be unique, repeated: {sorted(dup)}")
        return v


class StudyControllerSpec(ControllerSpec):
    """One of a study's ``controllers``: a controller, and the cases it runs in."""

    cases: list[str] = Field(
        default_factory=list,
        description="sweep.cases labels (or globs) it runs in; [] = every case (a controller "
        "that is a level of one factor, run where that factor is studied)",
    )

    @field_validator("cases", mode="before")
    @classmethod
    def _single(cls, v):
        return _as_list(v)

    def runs_in(self, case: str) -> bool:
        """Whether the controller runs in the case labelled ``case``."""
        return not self.cases or any(fnmatch.fnmatchcase(case, p) for p in self.cases)


class MetricsSpec(Strict):
    band: Annotated[float, Field(gt=0)] = Field(
        BAND,
        description="recovery band of a position DOF (the recovery and settle times), m",
    )
    band_angle: Annotated[float, Field(gt=0)] = Field(
        BAND_ANGLE,
        description="recovery band of an angle DOF (a rigid platform's phi, theta, psi), rad;"
        " the default moves a point 0.5 m from the centre by the position band",
    )


class LeaderboardSpec(Strict):
    """A benchmark's leaderboard (:mod:`reports.leaderboard`): per metric the controllers
    ranked in each case, ties within the claims' default margin of practical equivalence
    (``max(the metric's resolution, 1 % of the larger value)``) sharing a rank; with it the
    report's page 1 is the leaderboard and one figure."""

    metrics: Annotated[list[str], Field(min_length=1)] = Field(
        description="summary.csv columns to rank by, lower is better (e.g. max_err_z)"
    )
    cases: list[str] = Field(default_factory=list, description="case labels or globs; [] = all")
    tuning: str = Field("", description="how the controllers were tuned, in words (page 1)")

    @field_validator("metrics")
    @classmethod
    def _known_metrics(cls, v):
        from ..core.resolution import is_metric

        bad = [m for m in v if not is_metric(m)]
        if bad:
            raise ValueError(f"not a summary.csv metric: {', '.join(bad)}")
        return v


class MarginSpec(Strict):
    """A claim's practical-equivalence margin: a difference up to ``max(abs, rel * larger)``
    is a tie, where *larger* is the larger magnitude of the two values compared."""

    abs: Annotated[float, Field(ge=0)] | None = Field(
        None, description="in the metric's unit, >= 0; default the metric's resolution"
    )
    rel: Annotated[float, Field(ge=0)] | None = Field(
        None, description="fraction of the larger of the two values, >= 0; default 0.01"
    )


#: summary.csv's columns of text (study.runs.runner.BASE_COLUMNS but the seed, a number that
#: is not a metric either: is_metric refuses it).
_TEXT_COLUMNS = ("id", "label", "controller", "case", "rig", "status", "message")

#: The relative part of a claim's default margin: 1 % of the larger of the two values.
DEFAULT_REL_MARGIN = 0.01


def _as_list(v):
    """A single label or case, written without brackets, as a one-item list (null: none)."""
    if v is None:
        return []
    return [v] if isinstance(v, str) else v


class ClaimSpec(Strict):
    """One question a study asks of its ``summary.csv`` (evaluated by :mod:`reports.claims`).

    A comparison (``against``: the subject's metric beats each matching controller's, per
    case and setting), a printed number (``value``: the subject's metric is within the
    margin of it), or a trend (``trend`` with ``over``: the subject's metric rises or
    falls along the listed cases, step by step).

    The *margin* of practical equivalence: a difference of two values up to
    ``max(abs, rel * max(|a|, |b|))`` is a tie (for a printed number: a match). By default
    ``abs`` is the metric's resolution (:mod:`study.core.resolution`: 0.1 mm for a position
    error, 0.01 s for a time) and ``rel`` is 1 %; ``margin: x`` is the absolute margin ``x``
    alone; ``margin: {abs: .., rel: ..}`` sets either part (the other keeps its default).
    The older ``tolerance`` / ``rel_tolerance`` still read, as ``abs`` / ``rel`` with 0 for
    the one not given (so an old study's margins do not change).
    """

    name: str = Field(min_length=1, description="short name of the claim")
    text: str = Field("", description="the claim in words (e.g. as the paper states it)")
    metric: str = Field(min_length=1, description="a summary.csv column, e.g. max_err_z")
    subject: str = Field(min_length=1, description="controller label (or glob) the claim is about")
    against: list[str] = Field(
        default_factory=list, description="controller labels or globs to compare with"
    )
    value: float | None = Field(None, description="printed number to match, metric's unit")
    better: Literal["lower", "higher"] = Field("lower", description="which value wins")
    margin: MarginSpec | None = Field(
        None,
        description="differences within it are ties: a number >= 0 (absolute, metric's unit) "
        "or {abs, rel}; default max(the metric's resolution, 1 % of the larger value)",
    )
    tolerance: Annotated[float, Field(ge=0)] | None = Field(
        None, description="older form of margin, >= 0: {abs: tolerance, rel: 0}"
    )
    rel_tolerance: Annotated[float, Field(ge=0)] | None = Field(
        None, description="older form of margin, >= 0: {abs: 0, rel: rel_tolerance}"
    )
    limits_kept: Literal["required", "ignore"] = Field(
        "required",
        description="comparison: count only runs whose delivered force and tensions kept "
        "their limits (box_excess_time, tension_excess_time 0), or count all ('ignore')",
    )
    cases: list[str] = Field(default_factory=list, description="case labels or globs; [] = all")
    nan: Literal["missing", "worst"] = Field(
        "missing", description="a NaN metric: no value, or the worst value (e.g. never settled)"
    )
    trend: Literal["increasing", "decreasing"] | None = Field(
        None, description="the metric rises or falls along the cases of 'over', in order"
    )
    over: list[str] = Field(
        default_factory=list, description="trend: case labels in the order of the parameter"
    )

    @field_validator("against", "cases", "over", mode="before")
    @classmethod
    def _single(cls, v):
        return _as_list(v)

    @field_validator("margin", mode="before")
    @classmethod
    def _number_is_absolute(cls, v):
        # A plain number is the absolute margin alone: {abs: x, rel: 0}. One schema type for
        # both forms keeps an error's key the one the user wrote (no union member in it).
        if isinstance(v, int | float) and not isinstance(v, bool):
            if not v >= 0:  # NaN too
                raise ValueError(f"a margin must be >= 0 (in the metric's unit), got {v!r}")
            return {"abs": v, "rel": 0.0}
        return v

    @field_validator("metric")
    @classmethod
    def _known_metric(cls, v):
        # A misspelt metric would only show as "no value" in every comparison of the verdict.
        from ..core.metric_registry import metric_names
        from ..core.resolution import is_metric

        if is_metric(v):
            return v
        if v in _TEXT_COLUMNS:
            raise ValueError(
                f"{v!r} is a text column of summary.csv (each run's {v}), not a metric: a "
                "claim compares numbers (the metrics: study/core/metric_registry.py)"
            )
        hint = did_you_mean(v, metric_names(v.rsplit("_", 1)[-1]))
        raise ValueError(
            f"not a summary.csv metric: {v!r}"
            + (f"; {hint}" if hint else "")
            + " (the metrics: study/core/metric_registry.py, docs/metrics.md)"
        )

    @model_validator(mode="after")
    def _one_kind(self):
        kinds = sum((bool(self.against), self.value is not None, self.trend is not None))
        if kinds != 1:
            raise ValueError(
                "give exactly one of 'against' (a comparison), 'value' (a printed number) "
                "or 'trend' (with 'over')"
            )
        if self.trend is not None and len(self.over) < 2:
            raise ValueError("a trend needs 'over': at least two case labels, in order")
        if self.margin is not None and (
            self.tolerance is not None or self.rel_tolerance is not None
        ):
            raise ValueError(
                "give 'margin' or the older 'tolerance'/'rel_tolerance', not both "
                "(margin: {abs: <tolerance>, rel: <rel_tolerance>})"
            )
        return self

    @property
    def kind(self) -> str:
        """``"compare"`` (subject against other controllers), ``"value"`` (a printed number)
        or ``"trend"`` (the subject's metric across the cases of ``over``, in order)."""
        if self.trend is not None:
            return "trend"
        return "value" if self.value is not None else "compare"

    def margin_parts(self) -> tuple[float, float]:
        """``(abs, rel)`` of the margin, defaults filled in (see the class docstring)."""
        from ..core.resolution import resolution_of

        m = self.margin
        if m is None and (self.tolerance is not None or self.rel_tolerance is not None):
            return self.tolerance or 0.0, self.rel_tolerance or 0.0  # the older keys
        floor = resolution_of(self.metric).resolution
        if m is None:
            return floor, DEFAULT_REL_MARGIN
        return (
            floor if m.abs is None else m.abs,
            DEFAULT_REL_MARGIN if m.rel is None else m.rel,
        )

    def tie_margin(self, a: float, b: float) -> float:
        """The margin of a comparison of the values ``a`` and ``b``: ``max(abs, rel *
        max(|a|, |b|))``, of their finite magnitudes (an infinite value, "never back", is
        decided by any finite one)."""
        ab, rel = self.margin_parts()
        mags = [abs(x) for x in (a, b) if math.isfinite(x)]
        return max(ab, rel * max(mags, default=0.0))


class Study(Strict):
    """The schema of a study file (after ``extends`` and ``--set`` are applied)."""

    name: str = Field(
        min_length=1,
        pattern=r"^[A-Za-z0-9_.-]+$",
        description="letters, digits, '_', '.', '-' (names the output folder)",
    )
    description: str = ""
    scenario: dict[str, Any] = Field(description="the keys of a scenario file")
    controllers: list[StudyControllerSpec] | None = Field(None, min_length=1)
    sweep: SweepSpec = SweepSpec()
    metrics: MetricsSpec = MetricsSpec()
    records: Literal["all", "failed", "none"] = Field(
        "all",
        description="which runs keep their record file runs/<id>.npz: all, only those that did "
        "not end ok, or none (a Monte Carlo sweep); summary.csv always has every run's row",
    )
    claims: list[ClaimSpec] = Field(
        default_factory=list, description="questions the report answers first (reports.claims)"
    )
    leaderboard: LeaderboardSpec | None = Field(
        None, description="rank the controllers per case and metric (reports.leaderboard)"
    )

    @field_validator("name")
    @classmethod
    def _stays_inside(cls, v):
        # '.' and '..' match the pattern but would make results/<name> the folder itself or
        # its parent; a leading dot would hide the results folder.
        if v.startswith("."):
            raise ValueError(f"must not start with '.' (it names the output folder), got {v!r}")
        return v

    @model_validator(mode="after")
    def _trends_name_cases(self):
        # A misspelt case in a trend's 'over' would only show as "missing" in the verdict.
        labels = [c.label for c in self.sweep.cases]
        for i, c in enumerate(self.claims):
            bad = [o for o in c.over if o not in labels]
            if c.trend is not None and bad:
                hint = did_you_mean(bad[0], labels)
                raise ValueError(
                    f"claims[{i}].over ({c.name}): no case {bad[0]!r} in sweep.cases"
                    + (f"; {hint}" if hint else "")
                    + f" (the cases are {', '.join(labels)})"
                )
        return self

    @model_validator(mode="after")
    def _controllers_name_cases(self):
        # A misspelt case would silently leave the controller out of it.
        labels = [c.label for c in self.sweep.cases]
        for i, spec in enumerate(self.controllers or []):
            for pat in spec.cases:
                if not any(fnmatch.fnmatchcase(c, pat) for c in labels):
                    hint = did_you_mean(pat, labels)
                    raise ValueError(
                        f"controllers[{i}].cases ({spec.label or spec.name}): no case {pat!r} "
                        "in sweep.cases"
                        + (f"; {hint}" if hint else "")
                        + (f" (the cases are {', '.join(labels)})" if labels else "")
                    )
        return self


@dataclass(frozen=True)
class StudyRun:
    """One resolved run of a study.

    Attributes
    ----------
    id : str
        12 hex digits of the SHA-256 of ``scenario`` (canonical JSON).
    scenario : dict
        The fully resolved scenario (``Scenario.model_dump(mode="json")``, controller
        parameters with defaults): what the worker runs.
    label : str
        The controller's label.
    case : str
        The sweep case's label ("" if the sweep has no cases).
    params : dict
        The sweep values applied to this run, by sweep key (``seed`` included when swept).
    spec : Scenario or None
        ``scenario`` validated (once, at load): what the runner hands its workers.
    """

    id: str
    scenario: dict
    label: str
    case: str = ""
    params: dict = field(default_factory=dict)
    spec: Scenario | None = field(default=None, repr=False, compare=False)

    @property
    def title(self) -> str:
        """A short human description: label, case and swept values."""
        parts = [self.label] + ([self.case] if self.case else [])
        parts += [f"{k.rpartition(':')[2]}={_short(v)}" for k, v in self.params.items()]
        return " / ".join(parts)


@dataclass(frozen=True)
class ResolvedStudy:
    """A validated study: its document, its unique runs and the sweep keys that vary."""

    study: Study
    document: dict
    runs: list[StudyRun]
    sweep_keys: list[str]
    file: str = "<dict>"
    #: ``(label, case, other case)``: the controller's runs in ``case`` are its runs in
    #: ``other case`` (the same resolved scenarios, so one id, run once), and it has no run
    #: of its own in ``case``: the case changes nothing it sees (``hold`` for a controller
    #: that commands tensions). Its comparisons in ``case`` do not exist (:mod:`reports.claims`
    #: reads them as not applicable, not as missing).
    merged: tuple[tuple[str, str, str], ...] = ()

    @property
    def name(self) -> str:
        return self.study.name


# ---------------------------------------------------------------------------- key paths
def parse_key_path(key: str) -> KeyPath:
    """``"limits.box.upper[1]"`` (or ``"limits.box.upper.1"``) -> ``("limits", "box", "upper", 1)``.

    Raises
    ------
    ValueError
        For an empty or malformed path.
    """
    if not isinstance(key, str) or not key.strip():
        raise ValueError("empty key path")
    text = re.sub(r"\[(-?\d+)\]", r".\1", key.strip())
    parts = text.split(".")
    if any(not p or "[" in p or "]" in p for p in parts):
        raise ValueError(f"malformed key path {key!r}")
    return tuple(int(p) if re.fullmatch(r"-?\d+", p) else p for p in parts)


class _Where:
    """A key path named in an error message: formatted only when there is an error."""

    def __init__(self, path: KeyPath):
        self.path = path

    def __str__(self) -> str:
        return format_path(self.path) or "<top level>"


#: Immutable values: set as they are, not copied.
_ATOMS = (int, float, str, bool, type(None))


def _set_path(doc: Any, path: KeyPath, value: Any) -> None:
    """Set ``doc[path] = value`` creating missing mappings; raises ``KeyError`` with a reason."""
    node = doc
    for i, part in enumerate(path):
        last = i == len(path) - 1
        where = _Where(path[:i])
        if isinstance(node, list):
            if not isinstance(part, int):
                raise KeyError(f"{where} is a list: expected an index, got {part!r}")
            if not -len(node) <= part < len(node):
                raise KeyError(f"index {part} out of range: {where} has {len(node)} entries")
        elif isinstance(node, dict):
            if isinstance(part, int):
                raise KeyError(f"{where} is a mapping: expected a key, got index {part}")
        else:
            raise KeyError(f"{where} is {type(node).__name__} {node!r}, not a mapping or list")
        if last:
            # A number or a string is shared as it is (a sweep sets one per run).
            node[part] = value if isinstance(value, _ATOMS) else copy.deepcopy(value)
            return
        nxt = node[part] if (isinstance(node, list) or part in node) else None
        if nxt is None:
            if isinstance(path[i + 1], int):
                raise KeyError(
                    f"{format_path(path[: i + 1])} is not set, so it has no entry "
                    f"[{path[i + 1]}]; set the whole list instead"
                )
            nxt = {}
            node[part] = nxt
        elif isinstance(nxt, str) and path[: i + 1] in (("rig",), ("scenario", "rig")):
            # ``rig: two_cable`` is shorthand for ``rig: {preset: two_cable}``.
            nxt = {"preset": nxt}
            node[part] = nxt
        node = nxt


# ---------------------------------------------------------------------------- documents
def _deep_merge(base: Any, top: Any) -> Any:
    if isinstance(base, dict) and isinstance(top, dict):
        out = dict(base)
        for k, v in top.items():
            out[k] = _deep_merge(base[k], v) if k in base else v
        return out
    return top


def _origins(file: str, lines: Mapping[KeyPath, int]) -> Origins:
    return {p: (file, ln) for p, ln in lines.items()}


#: Longest chain of ``extends`` (a study, its base, the base's base ...).
MAX_EXTENDS = 16
#: Most runs a study may expand to (controllers x cases x grid x zip x seeds), checked before
#: anything is expanded: each run is validated and built at load.
MAX_RUNS = 20_000


class _ChainTooLong(Exception):
    def __init__(self, path: Path):
        self.path = path


def _load_document(path: Path, seen: tuple[Path, ...] = ()) -> tuple[dict, Origins]:
    """Load a study file and the files it ``extends`` (deep merge, the extending file wins)."""
    data, lines = load_yaml(path)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(str(path), (), f"expected a mapping of keys, got {type(data).__name__}")
    origins = _origins(str(path), lines)
    base_ref = data.pop("extends", None)
    if base_ref is None:
        return data, origins
    if not isinstance(base_ref, str):
        raise ConfigError(
            str(path),
            ("extends",),
            "expected a file name (relative to this file)",
            lines.get(("extends",)),
        )
    base_path = (path.parent / base_ref).resolve()
    if len(seen) + 1 >= MAX_EXTENDS:
        raise _ChainTooLong(path)
    if base_path in seen or base_path == path.resolve():
        chain = " -> ".join(str(p) for p in (*seen, path.resolve(), base_path))
        raise ConfigError(
            str(path), ("extends",), f"circular extends: {chain}", lines.get(("extends",))
        )
    if not base_path.is_file():
        raise ConfigError(
            str(path), ("extends",), f"no such file: {base_path}", lines.get(("extends",))
        )
    try:
        base, base_origins = _load_document(base_path, (*seen, path.resolve()))
    except _ChainTooLong as long:
        if seen:
            raise
        raise ConfigError(
            str(path),
            ("extends",),
            f"more than {MAX_EXTENDS} files in the extends chain (stopped at {long.path})",
            lines.get(("extends",)),
        ) from None
    merged = _deep_merge(base, data)
    # A key's origin is the file that set it last; keys only in the base keep the base's.
    base_origins.update({p: o for p, o in origins.items() if p != ("extends",)})
    return merged, base_origins


def _override_path(key: str) -> KeyPath:
    """Key path of a ``--set`` key; under sweep.grid/zip/cases[i].set the rest is one key."""
    path = parse_key_path(key)
    if len(path) > 2 and path[0] == "sweep" and path[1] in ("grid", "zip"):
        rest = key.split(f"{path[1]}.", 1)[1]
        return ("sweep", path[1], rest)
    if len(path) > 4 and path[:2] == ("sweep", "cases") and path[3] == "set":
        rest = re.split(r"\bset\.", key, maxsplit=1)[1]
        return (*path[:4], rest)
    return path


def apply_overrides(doc: dict, overrides: Iterable[str], origins: Origins | None = None) -> dict:
    """Apply ``key.path=value`` overrides (values parsed by ``yaml.safe_load``) to a document.

    Returns a new document; ``origins`` (if given) records ``("--set", None)`` for each key.
    """
    doc = copy.deepcopy(doc)
    for item in overrides:
        key, sep, text = str(item).partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError("--set", (), f"expected key.path=value, got {item!r}")
        try:
            path = _override_path(key)
        except ValueError as exc:
            raise ConfigError("--set", (), str(exc)) from None
        try:
            value, _ = parse_yaml(text, "--set")
        except ConfigError as exc:
            shown = text if len(text) <= 40 else text[:37] + "..."
            raise ConfigError(
                "--set", path, f"cannot read the value {shown!r}: {exc.message}"
            ) from None
        try:
            _set_path(doc, path, value)
        except KeyError as exc:
            raise ConfigError("--set", path, exc.args[0]) from None
        if origins is not None:
            for p in [p for p in origins if p[: len(path)] == path]:
                del origins[p]
            origins[path] = ("--set", None)
    return doc


def _where(origins: Origins, path: KeyPath, default_file: str) -> tuple[str, int | None]:
    for i in range(len(path), -1, -1):
        if path[:i] in origins:
            return origins[path[:i]]
    return default_file, None


def _relocate(
    err: ConfigError, origins: Origins, default_file: str, prefix: KeyPath = ()
) -> ConfigError:
    def move(one: ConfigError) -> ConfigError:
        path = (*prefix, *one.path)
        file, line = _where(origins, path, default_file)
        return ConfigError(file, path, one.message, line)

    # each listed problem to the file that set its key; the heading names the study file
    return err.relocated(move, source=default_file)


# ---------------------------------------------------------------------------- sweeps
def _sweep_points(sweep: SweepSpec) -> list[tuple[str, dict[str, Any], dict[str, KeyPath]]]:
    """``(case label, {sweep key: value}, {sweep key: its path in the study document})``."""
    grid_keys = list(sweep.grid)
    grid = [
        dict(zip(grid_keys, vals, strict=True))
        for vals in itertools.product(*(sweep.grid[k] for k in grid_keys))
    ]
    zip_keys = list(sweep.zip)
    lengths = {k: len(v) for k, v in sweep.zip.items()}
    if len(set(lengths.values())) > 1:
        raise _SweepError(
            ("sweep", "zip", zip_keys[-1]), f"zip lists must have equal lengths, got {lengths}"
        )
    n_zip = next(iter(lengths.values()), 1)
    zipped = [{k: sweep.zip[k][i] for k in zip_keys} for i in range(n_zip)]
    cases = [(c.label, c.set, i) for i, c in enumerate(sweep.cases)] or [("", {}, None)]
    out = []
    for label, sets, ci in cases:
        for g in grid:
            for z in zipped:
                point = {**sets, **g, **z}
                where = {k: ("sweep", "cases", ci, "set", k) for k in sets}
                where.update({k: ("sweep", "grid", k) for k in g})
                where.update({k: ("sweep", "zip", k) for k in z})
                out.append((label, point, where))
    return out


def _names(what: str, pattern: str, names: Sequence[str]) -> str:
    """``no controller 'X'; did you mean 'Y'? (the controllers are ...)``."""
    hint = did_you_mean(pattern, names)
    kind = "matches" if any(ch in pattern for ch in "*?[") else "names"
    listed = f" (the {what}s are {', '.join(names)})" if names else f" (the study has no {what}s)"
    return f"{pattern!r} {kind} no {what}" + (f"; {hint}" if hint else "") + listed


def _matching(pattern: str, names: Sequence[str]) -> list[str]:
    return [n for n in names if fnmatch.fnmatchcase(n, pattern)]


def _claim_name_problems(claim, at: KeyPath, labels, cases) -> tuple[list, list[str]]:
    """(path, message) of each name of the claim that is not the study's; and the labels
    its subject matches."""
    out = []
    subjects = _matching(claim.subject, labels)
    if not subjects:
        out.append(((*at, "subject"), _names("controller", claim.subject, labels)))
    for j, pattern in enumerate(claim.against):
        hits = _matching(pattern, labels)
        if not hits:
            out.append(((*at, "against", j), _names("controller", pattern, labels)))
        elif subjects and set(hits) <= set(subjects):
            out.append((
                (*at, "against", j),
                f"{pattern!r} is the claim's subject {claim.subject!r}: a controller "
                "compared with itself; name another controller",
            ))  # fmt: skip
    for j, pattern in enumerate(claim.cases):
        if not _matching(pattern, cases):
            out.append(((*at, "cases", j), _names("case", pattern, cases)))
    for j, case in enumerate(claim.over):
        if case in claim.over[:j]:
            out.append((
                (*at, "over", j),
                f"case {case!r} is listed twice; a trend's 'over' gives each case once, "
                "in the order of the parameter",
            ))  # fmt: skip
    return out, subjects


def _claim_case_problems(claim, at: KeyPath, labels, cases, runs_in, subjects) -> list:
    """(path, message) of each of the claim's controllers that does not run where the claim
    looks (``runs_in``: label -> the cases it runs in)."""
    out = []
    # where the claim looks (its cases, or a trend's) and the subject runs there
    where = claim.over if claim.trend is not None else cases or [""]
    if claim.cases and claim.trend is None:
        where = [c for c in where if any(fnmatch.fnmatchcase(c, p) for p in claim.cases)]
    ran = {c for s in subjects for c in runs_in[s]}
    if subjects and where and not ran & set(where):
        runs = [c for c in cases if c in ran]
        message = (
            f"{claim.subject!r} runs in none of the claim's cases ({', '.join(where)}); "
            f"it runs in {', '.join(runs) or 'no case'} "
            "(its controllers[].cases)"
        )
        return [((*at, "subject"), message)]
    for j, pattern in enumerate(claim.against):
        others = [h for h in _matching(pattern, labels) if h not in subjects]
        shared = {c for h in others for c in runs_in[h]} & ran & set(where)
        if others and not shared:
            out.append((
                (*at, "against", j),
                f"{pattern!r} never runs in a case of the claim where {claim.subject!r} "
                "does (its controllers[].cases): nothing to compare",
            ))  # fmt: skip
    if claim.trend is not None and subjects:
        for j, case in enumerate(claim.over):
            if case in cases and case not in ran:
                out.append((
                    (*at, "over", j),
                    f"{claim.subject!r} does not run in case {case!r} (its "
                    "controllers[].cases): the trend would have no value there",
                ))  # fmt: skip
    return out


def _check_claims(
    study: Study,
    labels: Sequence[str],
    specs: Sequence[ControllerSpec],
    origins: Origins,
    file: str,
) -> None:
    """Every name a claim gives is one of the study's, at load: its ``subject`` and each
    ``against`` a controller label (or a glob matching one; ``against`` another than the
    subject), each of its ``cases`` a case of ``sweep.cases``, a trend's ``over`` each case
    once; and, where the controllers run in some cases only (``controllers[].cases``), the
    subject in one of the claim's cases at least, each ``against`` in one beside it, a
    trend's subject in each case of ``over``. (Its ``metric`` is checked by
    :class:`ClaimSpec`, a trend's ``over`` naming cases by :class:`Study`.) Otherwise the
    claim would only say "no data" after the study ran."""
    cases = [c.label for c in study.sweep.cases]
    # the cases each controller runs in (controllers[i].cases; "" when the sweep has none)
    runs_in = {
        lab: [
            c for c in cases or [""] if not isinstance(spec, StudyControllerSpec) or spec.runs_in(c)
        ]
        for lab, spec in zip(labels, specs, strict=True)
    }
    found: list[tuple[KeyPath, str]] = []
    for i, claim in enumerate(study.claims):
        at = ("claims", i)
        named, subjects = _claim_name_problems(claim, at, labels, cases)
        found += named
        found += _claim_case_problems(claim, at, labels, cases, runs_in, subjects)
    if found:
        errors = [ConfigError(file, path, message) for path, message in found]
        raise _relocate(combine(errors, source=file), origins, file)


def _check_sweep(study: Study, n_controllers: int, origins: Origins, file: str) -> None:
    """Before anything is expanded: a key is swept once, and the sweep is not too large."""
    sw = study.sweep
    sections: list[tuple[KeyPath, str]] = [(("sweep", "grid", k), k) for k in sw.grid]
    sections += [(("sweep", "zip", k), k) for k in sw.zip]
    if sw.seeds is not None:
        sections.append((("sweep", "seeds"), "seed"))
    seen: dict[tuple, KeyPath] = {}
    for where, key in sections:
        label, _, rest = key.rpartition(":")
        try:
            kp = parse_key_path(rest)
        except ValueError:
            continue  # reported with its place later
        for (olabel, okp), owhere in seen.items():
            if olabel and label and olabel != label:
                continue  # different controllers' keys
            n = min(len(kp), len(okp))
            if kp[:n] == okp[:n]:
                raise _relocate(
                    ConfigError(
                        file,
                        where,
                        f"{format_path(kp)} is swept twice (also by {format_path(owhere)}); "
                        "sweep a key in one place",
                    ),
                    origins,
                    file,
                )
        seen[(label, kp)] = where
    for i, case in enumerate(sw.cases):
        for key in case.set:
            label, _, rest = key.rpartition(":")
            try:
                kp = parse_key_path(rest)
            except ValueError:
                continue
            for (olabel, okp), owhere in seen.items():
                n = min(len(kp), len(okp))
                if kp[:n] == okp[:n] and not (olabel and label and olabel != label):
                    raise _relocate(
                        ConfigError(
                            file,
                            ("sweep", "cases", i, "set", key),
                            f"{format_path(kp)} is set by a case and swept by "
                            f"{format_path(owhere)}; the case's value would be lost",
                        ),
                        origins,
                        file,
                    )
    n_grid = math.prod(len(v) for v in sw.grid.values())
    n_zip = min((len(v) for v in sw.zip.values()), default=1)
    n = n_controllers * max(1, len(sw.cases)) * n_grid * n_zip * len(sw.seeds or [None])
    if n > MAX_RUNS:
        raise _relocate(
            ConfigError(
                file,
                ("sweep",),
                f"the sweep expands to {n:,} runs ({n_controllers} controller(s) x "
                f"{max(1, len(sw.cases))} case(s) x {n_grid:,} grid x {n_zip} zip x "
                f"{len(sw.seeds or [None])} seed(s)); at most {MAX_RUNS:,}: split the study",
            ),
            origins,
            file,
        )


class _SweepError(Exception):
    def __init__(self, path: KeyPath, message: str):
        self.path, self.message = path, message


def run_id(scenario: Mapping) -> str:
    """12 hex digits of the SHA-256 of a resolved scenario's canonical JSON."""
    text = json.dumps(
        scenario, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False
    )
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def _short(v: Any) -> str:
    return json.dumps(v, separators=(",", ":")) if not isinstance(v, str) else v


def _target(key: str, labels: Sequence[str]) -> tuple[str | None, str]:
    label, sep, path = key.rpartition(":")
    if not sep:
        return None, key
    if label not in labels:
        hint = did_you_mean(label, labels)
        raise ValueError(
            f"sweep key {key!r} names controller label {label!r}"
            + (f"; {hint}" if hint else "")
            + f" (the labels are {', '.join(labels)})"
        )
    return label, path


# ---------------------------------------------------------------------------- resolution
def load_study(
    source: str | Path | Mapping, overrides: Sequence[str] = (), base_dir: str | Path | None = None
) -> ResolvedStudy:
    """Load, compose, validate and expand a study; build every run once to fail fast.

    Parameters
    ----------
    source : path or mapping
        A study file, or an in-memory study document (its ``extends`` is relative to
        ``base_dir``, default the working directory).
    overrides : sequence of str
        ``key.path=value`` edits (``--set``) applied after ``extends``.

    Raises
    ------
    ConfigError
        Naming the file, the key path (and line) of each problem found: the study's own keys,
        then each run's; after a problem, the first run of each controller and case is
        still checked (:data:`PROBE_RUNS`), so that one error names all it can.
    """
    if isinstance(source, Mapping):
        file = "<dict>"
        doc = copy.deepcopy(dict(source))
        base_ref = doc.pop("extends", None)
        origins: Origins = {}
        if base_ref is not None:
            base_path = Path(base_dir or ".") / str(base_ref)
            if not base_path.is_file():
                raise ConfigError(file, ("extends",), f"no such file: {base_path}")
            base, origins = _load_document(base_path)
            doc = _deep_merge(base, doc)
    else:
        file = str(source)
        doc, origins = _load_document(Path(source))
    doc = apply_overrides(doc, overrides, origins)
    _check_text(doc, origins, file)
    try:
        study = Study.model_validate(doc)
    except ValidationError as exc:
        err = _relocate(pydantic_to_config_error(exc, file, {}, model=Study), origins, file)
        raise _keep_going(err, doc, origins, file) from None
    found = bool_as_number(doc, study.model_dump(mode="python"))  # e.g. seeds: [yes]
    if found:
        raise _relocate(ConfigError(file, *found), origins, file)
    runs, keys, merged = _resolve_runs(study, origins, file)
    return ResolvedStudy(study, doc, runs, keys, file, merged)


def _check_text(doc: dict, origins: Origins, file: str) -> None:
    """Every key and string of the study document is printable text (no control character:
    :func:`study.core.text.char_problem`), checked once, before anything else reads it."""
    from ..core.text import text_problems

    found = [ConfigError(file, path, msg) for path, msg in text_problems(doc)]
    if found:
        raise _relocate(combine(found, source=file), origins, file)


#: Top-level keys of a study that the runs do not depend on: a problem in one of them is set
#: aside (the key left out, a placeholder name) to look for the runs' problems as well.
_ASIDE = ("name", "description", "metrics", "claims")


def _keep_going(err: ConfigError, doc: dict, origins: Origins, file: str) -> ConfigError:
    """``err`` (the study schema's problems) with the problems of the first run of each
    controller and case, where ``err``'s are all in keys the runs do not depend on."""
    tops = {p.path[0] if p.path else None for p in err.problems()}
    fields = Study.model_fields
    if None in tops or any(t in fields and t not in _ASIDE for t in tops):
        return err
    patched = {k: v for k, v in doc.items() if k in fields and k not in tops}
    if "name" in tops:
        patched["name"] = "study"
    try:
        _resolve_runs(Study.model_validate(patched), origins, file, probe=True)
    except ConfigError as more:
        return combine([err, more], source=file)
    except Exception:  # noqa: BLE001 - only a search for more problems: err is the answer
        return err
    return err


def _controller_specs(
    study: Study, base: dict, origins: Origins, file: str
) -> tuple[list[ControllerSpec], list[KeyPath]]:
    """The study's controllers (its list, or the scenario's one, popped from ``base``) and
    where each is written."""
    if study.controllers is None:
        if "controller" not in base:
            raise _relocate(
                ConfigError(
                    file, ("controllers",), "required key is missing (or give scenario.controller)"
                ),
                origins,
                file,
            )
        try:
            specs = [ControllerSpec.model_validate(base.pop("controller"))]
        except ValidationError as exc:
            raise _relocate(
                pydantic_to_config_error(exc, file, {}, ("scenario", "controller"), ControllerSpec),
                origins,
                file,
            ) from None
        return specs, [("scenario", "controller")]
    if "controller" in base:
        raise _relocate(
            ConfigError(
                file,
                ("scenario", "controller"),
                "give either scenario.controller or the controllers list, not both",
            ),
            origins,
            file,
        )
    specs = list(study.controllers)
    return specs, [("controllers", i) for i in range(len(specs))]


def _check_labels(labels: list[str], ctrl_paths: list[KeyPath], origins: Origins, file: str):
    for i, lab in enumerate(labels):
        if labels.index(lab) != i:
            raise _relocate(
                ConfigError(
                    file,
                    (*ctrl_paths[i], "label"),
                    f"controller label {lab!r} is used twice; give each "
                    "controller a distinct 'label'",
                ),
                origins,
                file,
            )


def _parse_sweep_keys(
    points: list, labels: list[str], origins: Origins, file: str
) -> dict[str, tuple[str | None, KeyPath]]:
    """Every sweep key parsed once: (the label it is aimed at, its path); errors name the
    key where it is written."""
    parsed: dict[str, tuple[str | None, KeyPath]] = {}
    for _, point, where in points:
        for key in point:
            if key in parsed:
                continue
            try:
                label, path = _target(key, labels)
                parsed[key] = (label, parse_key_path(path))
            except ValueError as exc:
                raise _relocate(ConfigError(file, where[key], str(exc)), origins, file) from None
    return parsed


def _resolve_runs(
    study: Study, origins: Origins, file: str, probe: bool = False
) -> tuple[list[StudyRun], list[str], tuple[tuple[str, str, str], ...]]:
    """The runs of a study, its sweep keys, and the runs merged into another case's
    (:attr:`ResolvedStudy.merged`)."""
    base = copy.deepcopy(study.scenario)
    if isinstance(base.get("rig"), str):
        base["rig"] = {"preset": base["rig"]}
    specs, ctrl_paths = _controller_specs(study, base, origins, file)
    labels = [s.label or s.name for s in specs]
    _check_labels(labels, ctrl_paths, origins, file)
    _check_claims(study, labels, specs, origins, file)
    _check_sweep(study, len(specs), origins, file)
    try:
        points = _sweep_points(study.sweep)
    except _SweepError as exc:
        raise _relocate(ConfigError(file, exc.path, exc.message), origins, file) from None
    parsed = _parse_sweep_keys(points, labels, origins, file)
    # Column order: grid keys, zip keys, then the keys the cases set, then seed.
    case_keys = [k for c in study.sweep.cases for k in c.set]
    sweep_keys = list(dict.fromkeys([*study.sweep.grid, *study.sweep.zip, *case_keys]))
    seeds = study.sweep.seeds
    if seeds is not None:
        sweep_keys.append("seed")

    with _gc_paused():
        runs, merged = _expand(
            study, base, specs, labels, ctrl_paths, points, parsed, origins, file, probe
        )
    if not probe:
        _note_overridden_problems(specs, ctrl_paths, origins, file)
    return runs, sweep_keys, merged


def _note_overridden_problems(specs, ctrl_paths: list[KeyPath], origins: Origins, file: str):
    """Warn of a controller's parameters that are not valid as the file writes them though
    every run is (the sweep sets each of them in every run, so none runs with them): a
    mistake left in the file, which a later edit of the sweep would bring back."""
    for spec, path in zip(specs, ctrl_paths, strict=True):
        if not spec.params:
            continue
        try:
            build_controller(spec, file, {}, path)
        except ConfigError as err:
            for problem in _relocate(err, origins, file).problems():
                key = problem.path[len(path) + 1 : len(path) + 2]  # after "params"
                if problem.path[: len(path) + 1] != (*path, "params") or not key:
                    continue
                if key[0] not in spec.params:
                    continue  # not written (a required one the sweep alone gives): no mistake
                _warn_once(
                    f"warning: {problem.one()} (as written; every run sets it from the sweep)"
                )
        except Exception:  # noqa: BLE001 - only a note: the runs themselves built
            continue


@contextlib.contextmanager
def _gc_paused():
    """The cyclic garbage collector off while a sweep expands (restored after).

    Expanding 10,000 runs makes millions of small objects that stay alive (the runs' dicts
    and scenarios); each full collection walks all of them again, about half the load time
    of a 10k sweep. Garbage made meanwhile is collected once it is back on.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _expand(
    study: Study,
    base: dict,
    specs: Sequence[ControllerSpec],
    labels: list[str],
    ctrl_paths: list[KeyPath],
    points: list,
    parsed: dict[str, tuple[str | None, KeyPath]],
    origins: Origins,
    file: str,
    probe: bool = False,
) -> tuple[list[StudyRun], tuple[tuple[str, str, str], ...]]:
    """Every run: controllers x points x seeds, validated and built, one per distinct id;
    and the (label, case) pairs whose runs are all another case's (see
    :attr:`ResolvedStudy.merged`).

    After a run's problem (or from the start with ``probe``), only a run of a controller or a
    case not built yet is still built, at most :data:`PROBE_RUNS` more, so that one error
    names the problems of every controller and case at once (one per key).
    """
    seeds = study.sweep.seeds
    runs: dict[str, StudyRun] = {}
    checks = _LoadChecks(file)
    errors: list[ConfigError] = []
    labels_tried: set[str] = set()
    cases_tried: set[str] = set()
    probes = 0
    elsewhere: dict[tuple[str, str], str] = {}  # (label, case) -> the case whose run it is
    for spec, label, cpath in zip(specs, labels, ctrl_paths, strict=True):
        base_bools = _has_bool(base) or _has_bool(spec.params)
        for case, point, where in points:
            if isinstance(spec, StudyControllerSpec) and not spec.runs_in(case):
                continue  # not one of the cases it runs in (controllers[i].cases)
            for seed in seeds or [None]:
                if errors or probe:
                    # the first run of each controller, and of each case
                    new = label not in labels_tried or case not in cases_tried
                    if not new or probes >= PROBE_RUNS:
                        continue
                    probes += 1
                labels_tried.add(label)
                cases_tried.add(case)
                try:
                    with hushed_warnings() if errors or probe else contextlib.nullcontext():
                        run = _one_run(
                            study, base, spec, label, cpath, point, where, seed, parsed,
                            origins, file, base_bools, checks, case,
                        )  # fmt: skip
                except ConfigError as exc:
                    errors.append(exc)
                    continue
                if run.id not in runs:
                    runs[run.id] = run
                elif runs[run.id].case != case:  # this case's run is an earlier case's
                    elsewhere.setdefault((label, case), runs[run.id].case)
    if errors:
        raise combine(errors, source=file)
    if probe:
        return list(runs.values()), ()  # a search for problems: no notes on what it built
    checks.note_unchecked()
    checks.parts.note_cut_moves(file, list(dict.fromkeys(c for c, _, _ in points)))
    _warn_same_seeds(seeds, runs, file)
    own = {(r.label, r.case) for r in runs.values()}
    merged = tuple((lab, c, o) for (lab, c), o in elsewhere.items() if (lab, c) not in own)
    return list(runs.values()), merged


def _warn_same_seeds(seeds, runs: dict[str, StudyRun], file: str) -> None:
    if seeds is not None and len(seeds) > 1 and runs and not any(map(_random, runs.values())):
        # Each seed is then the same run again (with another id): most likely a mistake.
        _warn_once(
            f"warning: {file}: sweep.seeds has {len(seeds)} values but no run has a random "
            "source (measurement noise or effects): the seeds' runs are identical"
        )


#: Runs built after a study's first problem, to name the other controllers' and cases' too.
PROBE_RUNS = 32


def _one_run(
    study: Study,
    base: dict,
    spec: ControllerSpec,
    label: str,
    cpath: KeyPath,
    point: dict[str, Any],
    where: dict[str, KeyPath],
    seed: int | None,
    parsed: dict[str, tuple[str | None, KeyPath]],
    origins: Origins,
    file: str,
    base_bools: bool,
    checks: _LoadChecks,
    case: str,
) -> StudyRun:
    """One run of a study: the base scenario with this controller and sweep point, validated
    and built (:func:`_validate_and_build`)."""
    scen = dict(base)
    scen.setdefault("name", study.name)
    scen["controller"] = {"name": spec.name, "label": label, "params": spec.params}
    copied = {id(scen), id(scen["controller"])}
    applied: dict[str, Any] = {}
    for key, value in point.items():
        target, path = parsed[key]
        if target is not None and target != label:
            continue
        try:
            _copy_along(scen, path, copied)
            _set_path(scen, path, value)
        except KeyError as exc:
            raise _relocate(
                ConfigError(file, where[key], f"sweep key {key!r}: {exc.args[0]}"),
                origins,
                file,
            ) from None
        applied[key] = value
    if seed is not None:
        scen["seed"] = seed
        applied["seed"] = seed
    ctx = _RunContext(file, origins, cpath, parsed, where, applied, label, case=case)
    ctx.has_bool = base_bools or any(_has_bool(v) for v in applied.values())
    resolved, validated = _validate_and_build(scen, ctx, checks)
    return StudyRun(run_id(resolved), resolved, label, case, applied, validated)


def _random(run: StudyRun) -> bool:
    """Whether a run draws random numbers (its seed matters): noise or effects."""
    noise = run.scenario.get("noise") or {}
    noisy = noise.get("position_std") or noise.get("velocity_std")
    return bool(noisy or run.scenario.get("effects"))


def _copy_along(doc: dict, path: KeyPath, copied: set[int]) -> None:
    """Copy the mappings and lists of ``doc`` on the way to ``path`` (each once, shallow).

    A run's document is the base with its sweep values set: copying only what setting them
    edits (instead of the whole base, per run) leaves the rest shared with the base, which
    is only read (validation does not edit its input). ``copied`` holds the ``id`` of what
    this run's document already owns.
    """
    node = doc
    for part in path[:-1]:
        if isinstance(node, dict):
            child = node.get(part)
        elif isinstance(node, list) and isinstance(part, int) and -len(node) <= part < len(node):
            child = node[part]
        else:
            return  # _set_path says what is wrong
        if not isinstance(child, dict | list):
            return  # missing (_set_path makes it) or not a container (an error)
        if id(child) not in copied:
            child = dict(child) if isinstance(child, dict) else list(child)
            node[part] = child
            copied.add(id(child))
        node = child


def _has_bool(v: Any) -> bool:
    """Whether a document holds a boolean anywhere (if not, no boolean became a number)."""
    if isinstance(v, bool):
        return True
    if isinstance(v, dict):
        return any(_has_bool(x) for x in v.values())
    if isinstance(v, list | tuple):
        return any(_has_bool(x) for x in v)
    return False


@dataclass
class _RunContext:
    file: str
    origins: Origins
    ctrl_path: KeyPath
    parsed: dict[str, tuple[str | None, KeyPath]]
    where: dict[str, KeyPath]
    applied: dict[str, Any]
    label: str
    #: Whether the run's document holds a boolean (else the boolean check is skipped).
    has_bool: bool = True
    #: The run's sweep case ("" without cases), named in the notes of the load's checks.
    case: str = ""

    def sweep_shape(self) -> tuple:
        """The controller and the shapes of this run's sweep values (see :func:`_shape`)."""
        return (self.label, *((k, _shape_key(v)) for k, v in self.applied.items()))

    def locate(self, err: ConfigError) -> ConfigError:
        """Map an error in a run's scenario (each problem it lists) to where the user wrote
        the offending value."""
        return err.relocated(self._locate_one, source=self.file)

    def _locate_one(self, err: ConfigError) -> ConfigError:
        p = err.path
        for key, value in self.applied.items():
            if key == "seed":
                if p[:1] == ("seed",):
                    return _relocate(
                        ConfigError(
                            self.file, ("sweep", "seeds"), f"seed {value!r}: {err.message}"
                        ),
                        self.origins,
                        self.file,
                    )
                continue
            kp = self.parsed[key][1]
            n = min(len(kp), len(p))
            if n and kp[:n] == p[:n]:
                where = ", ".join(f"{k}={_short(v)}" for k, v in self.applied.items())
                shown = f"{format_path(p)}: " if len(p) > len(kp) else ""
                msg = f"{shown}{err.message} (run {self.label}: {where})"
                return _relocate(
                    ConfigError(self.file, self.where[key], msg), self.origins, self.file
                )
        if p[:1] == ("controller",):
            rest = p[1:]
            if rest[:1] == ("label",):
                rest = ("label",)
            return _relocate(
                ConfigError(self.file, rest, err.message), self.origins, self.file, self.ctrl_path
            )
        return _relocate(
            ConfigError(self.file, p, err.message), self.origins, self.file, ("scenario",)
        )


def _validate_and_build(
    scen: dict, ctx: _RunContext, checks: _LoadChecks | None = None
) -> tuple[dict, Scenario]:
    """Validate one run's scenario, build its objects; -> (fully resolved dict, the Scenario).

    The Scenario returned is the validated one with the controller's defaults filled in, so
    that it dumps to the resolved dict: the runner runs it without validating it again.

    The controller is also set up once (``reset``) against the run's rig, limits, reference
    and timing, without running: a solver name or option it does not know, or a gain vector
    of the wrong length, is a :class:`ConfigError` at load (exit 2), not a failed run.
    ``checks`` shares the built parts between runs and keeps that set-up check per distinct
    scenario as the controller sees it (see :data:`RESET_CHECK_BUDGET` for large sweeps).
    """
    try:
        scenario = Scenario.model_validate(scen)
    except ValidationError as exc:
        err = ctx.locate(pydantic_to_config_error(exc, ctx.file, {}, model=Scenario))
        raise _with_controller_problems(err, scen, ctx) from None
    # One dump serves the boolean check and the resolved dict (the JSON and Python dumps of
    # a scenario differ only in tuples against lists, alike to bool_as_number).
    resolved = scenario.model_dump(mode="json")
    found = bool_as_number(scen, resolved) if ctx.has_bool else None
    if found:
        raise ctx.locate(ConfigError(ctx.file, *found))
    parts = checks.parts if checks is not None else None
    try:
        rig, limits, controller, reference = scenario.build(ctx.file, {}, parts, case=ctx.case)
    except ConfigError as exc:
        raise ctx.locate(exc) from None
    except BaseException as exc:  # a user's controller may raise anything while being built
        if is_user_interrupt(exc):
            raise
        raise ctx.locate(
            ConfigError(
                ctx.file,
                ("controller",),
                f"building the controller raised {type(exc).__name__}: {exc}",
            )
        ) from None
    # Fill in the controller's defaults, so 'kp: 400' and an omitted default kp are one run.
    resolved["controller"]["params"] = controller.params.model_dump(mode="json")
    params = controller.params.model_dump(mode="json")  # the Scenario's own copy
    filled = scenario.controller.model_copy(update={"params": params})
    scenario = scenario.model_copy(update={"controller": filled})
    setup = checks.setup_to_check(resolved, ctx) if checks is not None else ""
    if setup is not None:
        t0 = time.perf_counter()
        _dry_reset(scenario, rig, limits, controller, reference, ctx)
        if checks is not None:
            checks.setup_checked(setup, ctx, time.perf_counter() - t0)
    return resolved, scenario


def _with_controller_problems(err: ConfigError, scen: dict, ctx: _RunContext) -> ConfigError:
    """``err`` (a run's scenario problems) with its controller's own (name, parameters): the
    controller is built alone, without the scenario, as the scenario's problems stop the
    build."""
    more = controller_problems(scen, ctx.file, {})
    return err if more is None else combine([err, ctx.locate(more)], source=ctx.file)


#: Scenario keys a controller's ``reset`` never sees (the set-up check is shared across them).
_NOT_SEEN_BY_RESET = ("name", "description", "seed", "noise", "x0", "signals")
#: Seconds of set-up checks at load after which only new parameter shapes are checked.
RESET_CHECK_BUDGET = 0.5
#: Seconds of workspace checks at load (after the first :data:`WORKSPACE_CHECK_MIN` distinct
#: set-ups) after which new set-ups are not checked (see :class:`BuiltParts`).
WORKSPACE_CHECK_BUDGET = 1.0
#: Distinct set-ups whose workspace is checked at load whatever it costs.
WORKSPACE_CHECK_MIN = 8


class _LoadChecks:
    """What :func:`load_study` has built and checked so far, across the runs of one study.

    The parts (rig, limits, reference ...) are built once per distinct value
    (:class:`BuiltParts`). The controller's set-up (``reset``) is checked for every distinct
    scenario as the controller sees it while :data:`RESET_CHECK_BUDGET` seconds last; past
    that, only for each new *shape* of the sweep values (numbers replaced by their kind:
    solver names, options and vector lengths, what a sweep of numbers keeps). A run whose
    set-up fails past the budget is that run's failure when it runs (status and message in
    the summary), not an error at load.
    """

    def __init__(self, file: str):
        self.file = file
        self.parts = BuiltParts(WORKSPACE_CHECK_BUDGET, WORKSPACE_CHECK_MIN)
        self.reset_spent = 0.0
        self._setups: set[str] = set()
        self._shapes: set[tuple] = set()

    def setup_to_check(self, resolved: dict, ctx: _RunContext) -> str | None:
        """The key of this run's set-up if it is still to be checked (see the class), or None."""
        if self.reset_spent >= RESET_CHECK_BUDGET and ctx.sweep_shape() in self._shapes:
            return None
        key = _setup_key(resolved)
        return None if key in self._setups else key

    def setup_checked(self, key: str, ctx: _RunContext, seconds: float) -> None:
        """Record a set-up checked in ``seconds``."""
        self._setups.add(key)
        self._shapes.add(ctx.sweep_shape())
        self.reset_spent += seconds

    def note_unchecked(self) -> None:
        """Say (once, on stderr) how many set-ups the workspace check left out, if any."""
        n = len(self.parts.unchecked)
        if n and self.file != "<dict>":
            done = self.parts.workspace_checked
            _warn_once(
                f"note: {self.file}: the wrench-feasible workspace was checked for {done} of "
                f"{done + n} distinct set-ups (rig, tension limit, reference, duration); "
                f"the other {n} were left out to keep loading a large sweep quick"
            )


def _setup_key(resolved: dict) -> str:
    """The id of a run's scenario as the controller's ``reset`` sees it."""
    seen = {k: v for k, v in resolved.items() if k not in _NOT_SEEN_BY_RESET}
    seen["controller"] = {k: v for k, v in seen["controller"].items() if k != "label"}
    return run_id(seen)


def _shape_key(v: Any) -> str:
    """:func:`_shape` of a value as a string; a plain number without the walk."""
    if type(v) in (int, float):
        return "<number>"
    return repr(_shape(v))


def _shape(v: Any) -> Any:
    """A document with every number replaced by its kind: what a sweep of values keeps."""
    if isinstance(v, dict):
        return {k: _shape(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_shape(x) for x in v]
    if isinstance(v, int | float) and not isinstance(v, bool):
        return "<number>"
    return v


def _dry_reset(scenario, rig, limits, controller, reference, ctx: _RunContext) -> None:
    from controllers.base import ControlContext

    from ..loop.timing import control_period

    period = control_period(scenario.period, controller.period, scenario.dt)
    cctx = ControlContext(rig, limits, reference, period, scenario.duration)
    try:
        controller.reset(cctx)
    except BaseException as exc:
        if is_user_interrupt(exc):
            raise
        text = " ".join(str(exc).split())
        if len(text) > 200:
            text = text[:197] + "..."
        raise ctx.locate(
            ConfigError(
                ctx.file,
                ("controller", "params"),
                f"controller {scenario.controller.name!r} cannot be set up for this scenario: "
                f"{type(exc).__name__}: {text}",
            )
        ) from None
