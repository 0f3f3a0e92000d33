"""The scenario schema: rig, limits, reference, controller, timing - validated before anything runs.

Every model forbids unknown keys and non-finite numbers, so a typo or a ``.nan`` in a study file
is an error naming its key, never a silently ignored value. :func:`load_scenario` turns a file
(or a dict) into a :class:`Scenario`; :meth:`Scenario.build` into the objects
:func:`study.simulate` takes.
"""

from __future__ import annotations

import contextlib
import functools
import math
import operator
import re
import sys
import time
import types
import typing
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

import numpy as np
from pydantic import (
    BaseModel,
    Field,
    ValidationError,
    field_validator,
    model_serializer,
    model_validator,
)

from controllers.registry import ControllerLookupError, resolve
from plants import (
    BoxLimit,
    Constant,
    LimitError,
    Limits,
    Quintic,
    Reference,
    Rig,
    RigError,
    Schedule,
    Sinusoid,
    Stack,
    Sum,
    TensionLimit,
    Waypoints,
    make_rig,
)
from plants.presets import PRESETS
from plants.rig import check_wrench_rank
from plants.rigid import RigidRig
from plants.rigid_presets import RIGID_PRESETS, make_rigid_rig

from ..core.interrupts import is_user_interrupt
from ..loop.timing import DEFAULT_HOLD, HOLDS
from .base import BatterySpec, MaybeVector, PosFloat, Strict, Vector
from .effects import EFFECT_KINDS, EffectsSpec, build_effects
from .yamlio import ConfigError, KeyPath, combine, did_you_mean, load_yaml

__all__ = [
    "Scenario",
    "load_scenario",
    "validate_scenario",
    "ConfigError",
    "BuiltParts",
    "pydantic_to_config_error",
]

# ---------------------------------------------------------------------------- rig
#: Every rig preset name: the point-mass rigs and the rigid platforms (6 DOF).
ALL_PRESETS = (*PRESETS, *RIGID_PRESETS)


def _unknown_preset(name: object) -> str:
    hint = did_you_mean(name, ALL_PRESETS) or f"known: {', '.join(ALL_PRESETS)}"
    return f"unknown rig preset {name!r}; {hint}"


class RigSpec(Strict):
    """A preset by name with optional overrides, or a custom rig (no preset)."""

    preset: str | None = Field(
        None,
        description="one_cable, two_cable, four_cable (point mass) or cogiro, ipanema3, "
        "two_cable_rigid, four_cable_rigid (rigid platform, 6 DOF)",
    )
    name: str | None = None
    anchors: list[list[float]] | None = Field(None, description="(n_cables, n_dof) m")
    mass: PosFloat | None = Field(None, description="kg")
    gravity: Annotated[float, Field(ge=0)] | None = Field(None, description="m/s^2")
    dof_names: list[str] | None = None
    frame_lower: list[float] | None = Field(None, description="m")
    frame_upper: list[float] | None = Field(None, description="m")
    tension_min: Annotated[float, Field(ge=0)] | None = Field(None, description="N")
    preload: Annotated[float, Field(ge=0)] | None = Field(None, description="N")
    attachments: list[list[float]] | None = Field(
        None, description="rigid platform: (n_cables, 3) m, platform frame from the CoM"
    )
    inertia: list[list[float]] | None = Field(
        None, description="rigid platform: (3, 3) kg m^2 about the CoM, platform frame"
    )
    underconstrained: bool | None = Field(
        None,
        description="rigid platform: allow fewer than 6 cables (a planar configuration; its "
        "wrench matrix is rank deficient, so wrenches cannot be distributed on it)",
    )

    @field_validator("preset")
    @classmethod
    def _known(cls, v):
        if v is not None and v not in ALL_PRESETS:
            raise ValueError(_unknown_preset(v))
        return v

    @field_validator("dof_names")
    @classmethod
    def _distinct_names(cls, v):
        # A DOF name ends metric columns (max_err_<name>): a repeated name would make two
        # DOFs' metrics one column (one of them lost), and other characters than letters
        # and digits would make a name the metric columns cannot be read back by.
        if v is None:
            return v
        for name in v:
            if not re.fullmatch(r"[A-Za-z][A-Za-z0-9]*", name):
                raise ValueError(
                    f"a DOF name is a letter then letters or digits (it ends metric columns, "
                    f"max_err_<name>), got {name!r}"
                )
        dup = sorted({n for n in v if v.count(n) > 1})
        if dup:
            raise ValueError(
                f"DOF names must be distinct (each names its metrics), repeated: "
                f"{', '.join(map(repr, dup))}; give each DOF its own name"
            )
        return v

    @model_validator(mode="after")
    def _complete(self):
        if self.preset is None and (self.anchors is None or self.mass is None):
            raise ValueError("a custom rig (no 'preset') needs at least 'anchors' and 'mass'")
        return self

    def build(self) -> Rig:
        kw = {k: v for k, v in self.model_dump(exclude={"preset"}).items() if v is not None}
        if "dof_names" in kw:
            kw["dof_names"] = tuple(kw["dof_names"])
        if self.preset in RIGID_PRESETS:
            return make_rigid_rig(self.preset, **kw)
        if self.preset is not None:
            if {"attachments", "inertia", "underconstrained"} & kw.keys():
                raise ValueError(
                    f"preset {self.preset!r} is a point mass: no attachments/inertia/"
                    "underconstrained"
                )
            return make_rig(self.preset, **kw)
        kw.setdefault("name", "custom")
        if {"attachments", "inertia", "underconstrained"} & kw.keys():  # a custom rigid platform
            if "attachments" not in kw or "inertia" not in kw:
                raise ValueError("a custom rigid platform needs both 'attachments' and 'inertia'")
            return RigidRig(**kw)
        if "dof_names" not in kw:
            n = np.asarray(kw["anchors"]).shape[-1]
            kw["dof_names"] = ("x", "y", "z")[-n:] if n <= 3 else tuple(f"q{i}" for i in range(n))
        return Rig(**kw)


# ---------------------------------------------------------------------------- limits
def _bound_vec(values, fill: float) -> np.ndarray:
    return np.array([fill if v is None else v for v in values], dtype=float)


class BoxSpec(Strict):
    """Per-DOF box on the generalised force, N; ``null`` means unlimited.

    Constant: ``lower: [null, 28.9]``. Time varying: ``times: [0, 10]`` and one row per time,
    ``upper: [[null, 29.42], [null, 29.2]]`` (linear in between).
    """

    lower: MaybeVector | list[MaybeVector] | None = None
    upper: MaybeVector | list[MaybeVector] | None = None
    times: list[float] | None = Field(None, description="s, strictly increasing")

    def build(self, n_dof: int) -> BoxLimit:
        def sched(vals, fill):
            if vals is None:
                return Schedule.constant(np.full(n_dof, fill))
            if self.times is None:
                if any(isinstance(v, list) for v in vals):
                    raise ValueError("a table of bounds needs 'times'")
                return Schedule.constant(_bound_vec(vals, fill))
            rows = [_bound_vec(r if isinstance(r, list) else [r], fill) for r in vals]
            return Schedule(np.asarray(self.times), np.vstack(rows))

        lo, hi = sched(self.lower, -np.inf), sched(self.upper, np.inf)
        for s, key in ((lo, "lower"), (hi, "upper")):
            if s.values.shape[-1] != n_dof:
                raise _Where(
                    (key,), f"expected {n_dof} entries (one per DOF), got {s.values.shape[-1]}"
                )
        return BoxLimit(lo, hi)


class TensionSpec(Strict):
    """Per-cable tension bounds, N, given directly or from a motor torque and a drum radius.

    Exactly one of ``upper`` (N), ``torque_max`` (N m) or ``torque_index`` (percent of
    ``rated_torque``) sets the cap; the torque forms need ``drum_radius`` (m).
    """

    lower: Annotated[float, Field(ge=0)] | list[Annotated[float, Field(ge=0)]] = Field(
        0.0, description="N, per cable or one for all"
    )
    upper: PosFloat | list[PosFloat] | None = Field(
        None, description="N, the cap per cable (or give torque_max / torque_index)"
    )
    torque_max: PosFloat | list[PosFloat] | None = Field(
        None, description="N m, the motor torque; cap = torque_max / drum_radius"
    )
    torque_index: PosFloat | list[PosFloat] | None = Field(
        None, description="percent of rated_torque; cap = index/100 * rated_torque / drum_radius"
    )
    rated_torque: PosFloat = Field(1.01, description="N m, the motor's rated torque (paper: 1.01)")
    drum_radius: PosFloat | None = Field(
        None, description="m, the winch drum; needed by torque_max and torque_index"
    )
    battery: BatterySpec | None = Field(
        None, description="a voltage schedule that scales the torque cap (a sagging battery)"
    )

    @model_validator(mode="after")
    def _one_cap(self):
        given = [k for k in ("upper", "torque_max", "torque_index") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(
                "give exactly one of 'upper' (N), 'torque_max' (N m) or "
                f"'torque_index' (%), got {given or 'none'}"
            )
        if given[0] != "upper" and self.drum_radius is None:
            raise ValueError(f"'{given[0]}' needs 'drum_radius' (m)")
        return self

    def build(self, n_cables: int) -> TensionLimit:
        def vec(v, key):
            arr = np.asarray(v, dtype=float).reshape(-1)
            if arr.size not in (1, n_cables):
                raise _Where(
                    (key,),
                    f"expected a number or {n_cables} numbers (one per cable), got {arr.size}",
                )
            return np.broadcast_to(arr, (n_cables,)).copy()

        lower = vec(self.lower, "lower")
        if self.upper is not None:
            cap, r = vec(self.upper, "upper"), self.drum_radius
            torque = cap * r if r else None
        elif self.torque_max is not None:
            torque = vec(self.torque_max, "torque_max")
        else:
            torque = vec(self.torque_index, "torque_index") / 100.0 * self.rated_torque
        if self.battery is not None:
            scale = np.asarray(self.battery.voltage) / self.battery.nominal
            base = torque if torque is not None else cap
            sched = Schedule(np.asarray(self.battery.times), scale[:, None] * base[None, :])
        else:
            sched = torque if torque is not None else cap
        if torque is not None:
            return TensionLimit.from_torque(
                sched,
                self.drum_radius,
                lower=lower,
                n_cables=n_cables,
                rated_torque=self.rated_torque,
            )
        return TensionLimit(lower, sched, n_cables=n_cables)


class LimitsSpec(Strict):
    box: BoxSpec | None = None
    tension: TensionSpec | None = None

    def build(self, rig: Rig) -> Limits:
        box = None if self.box is None else _under("box", lambda: self.box.build(rig.n_dof))
        tension = (
            None
            if self.tension is None
            else _under("tension", lambda: self.tension.build(rig.n_cables))
        )
        return Limits(box, tension)


def _under(key: str, build):
    """``build()``, its errors placed under ``key`` (a :class:`_Where` naming the key)."""
    try:
        return build()
    except _Where as w:
        raise _Where((key, *w.path), w.message) from None
    except (LimitError, ValueError) as exc:
        raise _Where((key,), str(exc)) from None


# ---------------------------------------------------------------------------- references
class ConstantRef(Strict):
    kind: Literal["constant"]
    position: Vector = Field(description="m, one per DOF")

    def build(self) -> Reference:
        return Constant(self.position)


class SinusoidRef(Strict):
    kind: Literal["sinusoid"]
    offset: Vector = Field(description="m")
    amplitude: Vector = Field(description="m")
    frequency: Vector = Field(description="Hz")
    phase: Vector = Field(0.0, description="rad")

    def build(self) -> Reference:
        return Sinusoid(self.offset, self.amplitude, self.frequency, self.phase)


class QuinticRef(Strict):
    kind: Literal["quintic"]
    start: Vector = Field(description="m")
    end: Vector = Field(description="m")
    t0: Annotated[float, Field(ge=0)] = Field(0.0, description="s")
    t1: PosFloat = Field(description="s")

    def build(self) -> Reference:
        return Quintic(self.start, self.end, self.t0, self.t1)


class WaypointsRef(Strict):
    kind: Literal["waypoints"]
    times: list[float] = Field(description="s, strictly increasing")
    points: list[list[float]] | list[float] = Field(description="m, one row per time")

    def build(self) -> Reference:
        return Waypoints(self.times, self.points)


class StackRef(Strict):
    kind: Literal["stack"]
    parts: list[RefSpec] = Field(min_length=1, description="one reference per DOF group")

    def build(self) -> Reference:
        return Stack(tuple(p.build() for p in self.parts))


class SumRef(Strict):
    kind: Literal["sum"]
    parts: list[RefSpec] = Field(min_length=1)

    def build(self) -> Reference:
        return Sum(tuple(p.build() for p in self.parts))


#: The reference schemas, one per ``kind``: the one table of reference kinds.
REF_SPECS = (ConstantRef, SinusoidRef, QuinticRef, WaypointsRef, StackRef, SumRef)
RefSpec = Annotated[functools.reduce(operator.or_, REF_SPECS), Field(discriminator="kind")]
#: The reference kinds (``kind:`` values), read from :data:`REF_SPECS`.
REF_KINDS = frozenset(get_args(m.model_fields["kind"].annotation)[0] for m in REF_SPECS)
StackRef.model_rebuild()
SumRef.model_rebuild()


# ---------------------------------------------------------------------------- controller
class ControllerSpec(Strict):
    name: str = Field(description="registry name, entry-point name or 'module:Class'")
    label: str | None = Field(None, description="name shown in tables and figures")
    params: dict[str, Any] = Field(default_factory=dict)

    @field_validator("label")
    @classmethod
    def _shown(cls, v):
        # matplotlib leaves an entry whose label starts with '_' out of every legend: the
        # controller would vanish from the figures' keys without a word
        if v is not None and v.startswith("_"):
            raise ValueError(
                f"label {v!r} starts with '_', which figures' legends hide; start it otherwise"
            )
        return v


# ---------------------------------------------------------------------------- scenario
class NoiseSpec(Strict):
    """Gaussian measurement noise on what the controller observes (the plant is exact)."""

    position_std: Annotated[float, Field(ge=0)] = Field(0.0, description="m")
    velocity_std: Annotated[float, Field(ge=0)] = Field(0.0, description="m/s")


class Scenario(Strict):
    """One closed-loop run: what ``cdr-study simulate`` takes."""

    name: str = "scenario"
    description: str = ""
    rig: RigSpec = Field(description="a preset name, or a mapping (preset + overrides, or custom)")
    limits: LimitsSpec = LimitsSpec()
    reference: RefSpec
    controller: ControllerSpec
    duration: PosFloat = Field(description="s")
    dt: PosFloat = Field(0.001, description="plant step, s")
    period: PosFloat | None = Field(None, description="control period, s (default: controller's)")
    hold: Literal[HOLDS] = DEFAULT_HOLD
    x0: list[float] | None = Field(None, description="initial [p, p'] (default: reference at rest)")
    noise: NoiseSpec = NoiseSpec()
    seed: Annotated[int, Field(ge=0)] = Field(0, description="seed of the measurement noise")
    effects: EffectsSpec | None = Field(None, description="realism effects (none by default)")
    signals: Literal["default", "all"] | list[str] = Field(
        "default",
        description="the controller signals the record keeps: `default` (those a figure or a "
        "metric reads), `all`, or a list of names (the default ones and these); "
        "`docs/controller-api.md`",
    )

    @model_serializer(mode="wrap")
    def _no_absent_effects(self, handler):
        # Without effects, and with the default signals, a scenario dumps (and hashes into its
        # run id) as it did before.
        data = handler(self)
        if isinstance(data, dict):
            if self.effects is None:
                data.pop("effects", None)
            if self.signals == "default":
                data.pop("signals", None)
        return data

    @field_validator("name")
    @classmethod
    def _safe_name(cls, v):
        # The name makes the default record path results/<name>.npz: it must stay a file name.
        if not v or v.startswith(".") or any(c in v for c in "/\\\0:"):
            raise ValueError(f"expected a file name (no '/', '\\', ':' or leading '.'), got {v!r}")
        return v

    @field_validator("signals", mode="before")
    @classmethod
    def _signals(cls, v):
        # One message for every wrong form (pydantic's would name only one branch of the union).
        ok = v in ("default", "all") or (
            isinstance(v, list) and all(isinstance(n, str) and n for n in v)
        )
        if not ok:
            hint = f" (one signal is written [{v}])" if isinstance(v, str) and v else ""
            raise ValueError(
                f"expected 'default', 'all' or a list of the controller's signal names, "
                f"got {v!r}{hint}"
            )
        return "default" if v == [] else v  # no names: the default record (and its run id)

    @field_validator("rig", mode="before")
    @classmethod
    def _rig(cls, v):
        # A bare preset name is short for {preset: name}.
        if isinstance(v, str):
            if v not in ALL_PRESETS:
                raise ValueError(_unknown_preset(v))
            return {"preset": v}
        return v

    @model_validator(mode="after")
    def _period(self):
        # The time grid is exact or refused (study.loop.timing): the period and the duration
        # are whole numbers of plant steps. The steps' budget is checked in build (budget.py).
        if self.period is not None and not _whole_multiple(self.period, self.dt):
            raise ValueError(f"period {self.period} s is not a whole multiple of dt {self.dt} s")
        if self.dt > self.duration:
            raise ValueError(f"dt {self.dt} s is longer than the duration {self.duration} s")
        steps = self.duration / self.dt
        if steps > MAX_STEPS:
            # Refused before the grid is looked at (a 1e9 s run is too long, whatever its dt).
            raise ValueError(
                f"duration / dt = {steps:.3g} plant steps, more than {MAX_STEPS:,}; "
                "shorten the duration or use a larger dt"
            )
        from ..loop.timing import grid_problem

        problem = grid_problem(self.duration, self.dt)
        if problem:
            raise ValueError(problem)
        return self

    def build(
        self,
        file: str = "<dict>",
        lines: dict | None = None,
        parts: BuiltParts | None = None,
        *,
        checked: bool = False,
        case: str = "",
    ):
        """Build ``(rig, limits, controller, reference)``; errors name their key.

        ``parts`` (a study's load, :func:`study.schemas.study.load_study`) shares what depends
        only on its own keys between the runs of a study: the rig, limits and reference, the
        check of the start and the effects are built once per distinct value, and the
        workspace check runs within the budget of ``parts``. The controller is built every
        time (it holds a run's state; its parameters' defaults make the run's id).

        ``checked``: this scenario was built once already (a study's run, built at load), so
        the checks of its values that building does not need (where the reference starts, the
        effects, the controller's parameters against their input) are skipped: they passed
        then, on the same values.

        ``case``: the study's case this scenario is a run of, named in the load's notes.
        """
        lines = lines or {}
        parts = BuiltParts() if parts is None else parts
        if not checked:
            found = beyond_sanity(self.model_dump(mode="python", exclude={"controller"}))
            if found:
                raise _error(file, lines, *found)
        keys = self._keys()
        rig, limits, reference = self._shared_parts(keys, file, lines, parts)
        if checked:
            # Built at load on the same values: only what the run needs (its effects are
            # built by the run itself, study.runs.tasks).
            args = (self.controller, file, lines, ("controller",), parts, True)
            return rig, limits, build_controller(*args), reference
        self._load_checks(keys, rig, limits, reference, file, lines, parts, case)
        controller = self._timed_controller(keys, rig, file, lines, parts)
        # Last: the workspace check may compile the tension QPs (tens of seconds on a first
        # run), and a run the budget refuses must be refused at once.
        self._workspace_check(keys, rig, limits, reference, file, parts)
        return rig, limits, controller, reference

    def _workspace_check(self, keys, rig, limits, reference, file: str, parts) -> None:
        """Warned at load, for a scenario read from a file; a study's workers rebuild its
        checked scenarios from dicts and only record the warning (see run())."""
        if file == "<dict>":
            return
        key = self._workspace_key(keys[0], keys[1])
        check = lambda: self.workspace_warnings(rig, limits, reference)  # noqa: E731
        for msg in parts.workspace(key, check):
            _warn_once(f"warning: {file}: {msg}")

    def _keys(self) -> tuple[str, str, str]:
        """The rig's, the reference's and the effects' keys in ``BuiltParts`` (JSON, made
        once a build: a study builds each of its runs)."""
        effects_key = "null" if self.effects is None else self.effects.model_dump_json()
        return self.rig.model_dump_json(), self.reference.model_dump_json(), effects_key

    def shared_parts(self, parts: BuiltParts) -> tuple:
        """``(rig, limits, reference)`` of this validated scenario from ``parts``: the objects
        its run built there (a worker's :func:`study.runs.tasks.run_scenario`), made there if
        absent. The demand check takes them so that it reuses the run's reference samples."""
        return self._shared_parts(self._keys(), "<dict>", {}, parts)

    def _shared_parts(self, keys, file: str, lines: dict, parts: BuiltParts) -> tuple:
        """The rig, limits and reference, built once per distinct value in ``parts``."""
        rig_key, ref_key, _ = keys
        rig = parts.get(("rig", rig_key), lambda: _at(file, lines, ("rig",), self.rig.build))
        limits_key = self.limits.model_dump_json()
        limits = parts.get(
            ("limits", rig_key, limits_key),
            lambda: _at(file, lines, ("limits",), lambda: self.limits.build(rig)),
        )
        reference = parts.get(
            ("reference", ref_key), lambda: _at(file, lines, ("reference",), self.reference.build)
        )
        return rig, limits, reference

    def _load_checks(
        self, keys, rig, limits, reference, file: str, lines: dict, parts, case: str = ""
    ) -> None:
        """The checks at load: the start, a move the run cuts, the effects (the workspace's
        comes after the controller's and the budget's, :meth:`_workspace_check`)."""
        rig_key, ref_key, effects_key = keys
        parts.once(
            ("start", rig_key, ref_key, repr(self.x0)),
            lambda: self._check_start(rig, reference, file, lines),
        )
        if file != "<dict>":
            parts.once(
                ("moves", ref_key, self.duration, case),
                lambda: self._note_cut_move(reference, file, case, parts),
            )
        noise = (self.noise.position_std, self.noise.velocity_std)
        parts.once(
            ("effects", rig_key, effects_key, self.seed, noise),
            lambda: _at(
                file,
                lines,
                ("effects",),
                lambda: build_effects(self.effects, rig, self.seed, noise),
            ),
        )

    def _timed_controller(self, keys, rig, file: str, lines: dict, parts: BuiltParts):
        """The controller, its period checked against ``dt``, and the run's cost budget."""
        rig_key, ref_key, effects_key = keys
        controller = build_controller(self.controller, file, lines, ("controller",), parts)
        self._check_signals(controller, file, lines)
        if self.period is None and controller.period is not None:
            if not _whole_multiple(controller.period, self.dt):
                raise _error(
                    file,
                    lines,
                    ("controller", "params", "period"),
                    f"control period {controller.period} s is not a whole multiple of "
                    f"dt {self.dt} s",
                )
        period = self.period or controller.period or self.dt
        signals = tuple(getattr(controller, "signals", ()))
        parts.once(
            ("budget", rig_key, ref_key, effects_key, repr(self.x0), self.duration, self.dt,
             period, len(signals)),
            lambda: self._check_budget(rig, period, signals, file, lines),
        )  # fmt: skip
        return controller

    def _check_signals(self, controller, file: str, lines: dict) -> None:
        """``signals`` names only signals the controller declares (the error lists them)."""
        from controllers.base import signals_left_out

        try:
            signals_left_out(tuple(getattr(controller, "signals", ())), self.signals)
        except ValueError as exc:
            raise _error(
                file, lines, ("signals",), f"controller {self.controller.name!r}: {exc}"
            ) from None

    def _check_budget(self, rig, period: float, signals, file: str, lines: dict) -> None:
        """Every sub-step and the bytes the run allocates, within their budgets
        (:mod:`study.schemas.budget`); then the disturbances' sample times on the time grid."""
        from . import budget

        width = sum(_signal_width(s, rig) for s in signals)
        cost = _at(file, lines, (), lambda: budget.run_cost(self, rig, period, width))
        try:
            limit = budget.max_run_bytes()
        except ValueError as exc:
            raise _error(file, lines, (), str(exc)) from None  # (names the variable)
        found = budget.budget_problem(cost, MAX_STEPS, limit)
        if found:
            raise _error(file, lines, *found)
        for i, d in enumerate(self.effects.disturbances if self.effects else ()):
            st = getattr(d, "sample_time", None)
            if st is not None and not _whole_multiple(st, self.dt):
                raise _error(
                    file,
                    lines,
                    ("effects", "disturbances", i, "sample_time"),
                    f"sample_time {st:g} s is not a whole multiple of dt {self.dt:g} s "
                    "(each sample must be held a whole number of plant steps)",
                )

    def _note_cut_move(self, reference, file: str, case: str = "", parts=None) -> None:
        """A note when the runs end before the reference's last move does: recovery and
        settling after it are then never reached. A study's case (``case``) is kept in
        ``parts`` instead, so that the study notes each cut once with the cases it is in
        (:meth:`BuiltParts.note_cut_moves`)."""
        end = reference.moves_until()
        if end is None or not end > self.duration:
            return
        if case and parts is not None:
            parts.cut_moves.setdefault((self.duration, end), []).append(case)
        else:
            _warn_once(cut_move_note(file, self.duration, end))

    def _check_start(self, rig, reference, file: str, lines: dict) -> None:
        """The reference fits the rig, and the run starts inside the rig's frame."""
        if reference.n_dof != rig.n_dof:
            raise _error(
                file,
                lines,
                ("reference",),
                f"reference has {reference.n_dof} DOF, rig {rig.name!r} has {rig.n_dof}",
            )
        p0 = reference.sample(0.0).p if self.x0 is None else np.asarray(self.x0[: rig.n_dof])
        if self.x0 is not None and len(self.x0) != 2 * rig.n_dof:
            raise _error(file, lines, ("x0",), f"expected {2 * rig.n_dof} numbers [p, p']")
        if not rig.inside_frame(p0):
            raise _error(
                file,
                lines,
                ("reference",) if self.x0 is None else ("x0",),
                f"starts at {np.round(p0, 6).tolist()}, outside the frame of rig "
                f"{rig.name!r} [{rig.frame_lower.tolist()}, {rig.frame_upper.tolist()}]",
            )
        # The wrench matrix has full rank at the start pose and along the reference (sampled:
        # at most WRENCH_SAMPLES poses).
        t = np.linspace(0.0, self.duration, WRENCH_SAMPLES)
        poses = np.vstack((p0[None, :], np.atleast_2d(reference.sample(t).p)))
        _at(file, lines, ("rig",), lambda: check_wrench_rank(rig, poses, t))

    def _workspace_key(self, rig_key: str | None = None, ref_key: str | None = None) -> str:
        """What :meth:`workspace_warnings` depends on: the rig, the tension limit (a box
        bounds the wrench, not the workspace), the reference and the duration (``rig_key``,
        ``ref_key``: the rig's and reference's JSON, when already made)."""
        rig = self.rig.model_dump_json() if rig_key is None else rig_key
        ref = self.reference.model_dump_json() if ref_key is None else ref_key
        tension = "null" if self.limits.tension is None else self.limits.tension.model_dump_json()
        return f"{rig}|{tension}|{ref}|{self.duration!r}"

    def workspace_warnings(self, rig, limits, reference) -> list[str]:
        """Where the reference leaves the rig's wrench-feasible workspace under the tension
        limit (:func:`plants.workspace.limits_warnings`; cached per rig, tension limit,
        reference and duration)."""
        key = self._workspace_key()
        if key not in _WORKSPACE_CACHE:
            from plants.workspace import limits_warnings

            from ..loop.warmup import announce_compile

            announce_compile()  # the check may call the compiled QPs: a first run says so first
            _WORKSPACE_CACHE[key] = limits_warnings(rig, limits, reference, self.duration)
        return list(_WORKSPACE_CACHE[key])


def cut_move_note(file: str, duration: float, end: float, where: str = "") -> str:
    """The note of runs of ``duration`` s that end before their reference's last move (at
    ``end`` s); ``where``: which of a study's cases, in words."""
    return (
        f"note: {file}: runs of {duration:g} s{where} end before the reference's last move does "
        f"(t={end:g} s): recovery and settling after it are not measured"
    )


class BuiltParts:
    """The parts of scenarios built so far, shared by the runs of one study at load.

    A sweep of thousands of runs varies a few numbers: its runs share a rig, limits and
    often a reference, so each distinct part is built (and checked) once. The parts are
    frozen objects (rigs, limits, references), safe to share.

    The workspace check costs tens of milliseconds per distinct set-up (hundreds on a rigid
    platform), too much for every point of a large sweep: it runs for the first
    ``workspace_min`` distinct set-ups, then while ``workspace_budget`` seconds of checks
    last. The set-ups past that are counted in :attr:`unchecked` (a note says so at load).

    Parameters
    ----------
    workspace_budget : float, s
        Seconds of workspace checks after which new set-ups are no longer checked
        (``inf``, the default: every one, as a single scenario is).
    workspace_min : int
        Distinct set-ups checked whatever they cost.
    """

    def __init__(self, workspace_budget: float = float("inf"), workspace_min: int = 0):
        self.workspace_budget, self.workspace_min = workspace_budget, workspace_min
        self.workspace_spent = 0.0
        self.unchecked: set[str] = set()
        self._parts: dict[tuple, Any] = {}
        self._checked: set[tuple] = set()
        self._warnings: dict[str, list[str]] = {}
        #: (duration s, end of the reference's last move s) -> the cases whose runs it cuts
        self.cut_moves: dict[tuple[float, float], list[str]] = {}

    def __len__(self) -> int:
        """Parts held (built and checks made)."""
        return len(self._parts) + len(self._checked)

    @property
    def workspace_checked(self) -> int:
        """Distinct set-ups whose workspace was checked."""
        return len(self._warnings)

    def get(self, key: tuple, make):
        """The part under ``key``, made by ``make()`` the first time (an error propagates)."""
        try:
            return self._parts[key]
        except KeyError:
            part = self._parts[key] = make()
            return part

    def once(self, key: tuple, check) -> None:
        """Call ``check()`` the first time ``key`` is seen (an error propagates: not seen)."""
        if key not in self._checked:
            check()
            self._checked.add(key)

    def note_cut_moves(self, file: str, cases: list[str]) -> None:
        """Say the runs cut before their reference's last move, once per cut, naming its
        cases unless it is in every one of the study's ``cases``."""
        for (duration, end), cut in self.cut_moves.items():
            cut = list(dict.fromkeys(cut))
            if set(cut) >= set(cases):
                where = ""
            elif len(cut) == 1:
                where = f" (case {cut[0]})"
            else:
                shown = ", ".join(cut[:5]) + (f" and {len(cut) - 5} more" if len(cut) > 5 else "")
                where = f" (cases {shown})"
            _warn_once(cut_move_note(file, duration, end, where))

    def workspace(self, key: str, check) -> list[str]:
        """The warnings of ``check()`` for a new set-up while the budget lasts, else ``[]``.

        A set-up seen before gives ``[]`` too: its warnings were given the first time.
        """
        if key in self._warnings or key in self.unchecked:
            return []
        within = len(self._warnings) < self.workspace_min
        if not within and self.workspace_spent >= self.workspace_budget:
            self.unchecked.add(key)
            return []
        t0 = time.perf_counter()
        msgs = self._warnings[key] = check()
        self.workspace_spent += time.perf_counter() - t0
        return msgs


_WORKSPACE_CACHE: dict[str, list[str]] = {}
_WARNED: set[str] = set()


def _warn_once(message: str) -> None:
    """A load-time warning on stderr, once per process (a sweep builds a scenario per run)."""
    if message not in _WARNED and not _HUSHED[0]:
        _WARNED.add(message)
        print(message, file=sys.stderr)


#: Depth of :func:`hushed_warnings` blocks.
_HUSHED = [0]


@contextlib.contextmanager
def hushed_warnings():
    """No load-time warnings in this block: runs built only to look for more problems of a
    study that has one (its error is the message; the warnings come when it loads)."""
    _HUSHED[0] += 1
    try:
        yield
    finally:
        _HUSHED[0] -= 1


#: Most steps a run may take, every sub-step counted (plant steps, a drive's RK4 sub-steps, a
#: band-limited disturbance's samples: study/schemas/budget.py); the record is allocated up front.
MAX_STEPS = 10_000_000
#: Poses of the reference at which the wrench matrix's rank is checked at load (and the start).
WRENCH_SAMPLES = 200
#: The physical-sanity bound (``study.loop.numerics.MAX_MAGNITUDE``, 1e15): no number of a
#: scenario or a controller's parameters may exceed it in magnitude. Products and squares of
#: such numbers stay far from overflow (1e30); a mass of 1e300 kg or a gain of 1e308 is a
#: typo, not a rig.
from ..loop.numerics import MAX_MAGNITUDE  # noqa: E402


def beyond_sanity(value: Any, path: KeyPath = ()) -> tuple[KeyPath, str] | None:
    """``(key path, message)`` of the first number beyond :data:`MAX_MAGNITUDE`, else None."""
    if not path and _all_sane(value):
        return None  # the common case, settled without building key paths
    return _first_insane(value, path)


def _all_sane(value: Any) -> bool:
    """No number in ``value`` (nested dicts, lists, tuples) is beyond the bound (a walk with
    a stack: every scenario of a large sweep is checked at load, about 50 values each). The
    plain types are told by ``type`` first (the walk's cost); any other by ``isinstance``,
    as :func:`_first_insane` tells them."""
    stack = [value]
    while stack:
        v = stack.pop()
        t = type(v)
        if t is float or t is int:
            if abs(v) > MAX_MAGNITUDE and math.isfinite(v):
                return False
        elif t is dict:
            stack.extend(v.values())
        elif t is list or t is tuple:
            stack.extend(v)
        elif t is str or t is bool or v is None:
            continue
        elif isinstance(v, dict):
            stack.extend(v.values())
        elif isinstance(v, list | tuple):
            stack.extend(v)
        elif isinstance(v, int | float) and not isinstance(v, bool):
            if abs(v) > MAX_MAGNITUDE and math.isfinite(v):
                return False
    return True


def _first_insane(value: Any, path: KeyPath = ()) -> tuple[KeyPath, str] | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        if abs(value) > MAX_MAGNITUDE and math.isfinite(value):
            return path, (
                f"{value:g} is beyond the physical-sanity bound |value| <= {MAX_MAGNITUDE:g} "
                "(study.loop.numerics.MAX_MAGNITUDE)"
            )
        return None
    items = _children(value)
    if items is None:
        return None
    for k, v in items:
        found = _first_insane(v, (*path, k))
        if found:
            return found
    return None


def _children(value: Any):
    """The (key, value) pairs of a dict or a list or tuple's (index, item); None for a leaf."""
    if isinstance(value, dict):
        return value.items()
    if isinstance(value, list | tuple):
        return enumerate(value)
    return None


def _signal_width(sig, rig) -> int:
    """Numbers per control step of a declared controller signal (and per plant step for a
    plant-rate one, counted again)."""
    size = getattr(sig, "size", 1)
    w = rig.n_dof if size == "dof" else rig.n_cables if size == "cables" else 1
    w = size if isinstance(size, int) else w
    return w * (2 if getattr(sig, "plant_rate", False) else 1)


def _whole_multiple(period: float, dt: float) -> bool:
    from ..loop.timing import whole_multiple  # the loop's rule, written once

    return whole_multiple(period, dt)


def _non_finite(value: Any, path: KeyPath = ()) -> tuple[KeyPath, float] | None:
    """The first non-finite number in a nested dict/list, with its key path."""
    if isinstance(value, float):  # np.float64 is a float too
        return None if math.isfinite(value) else (path, value)
    items = _children(value)
    if items is None:
        return None
    for k, v in items:
        # Leaves are tested here, not in a call each: a sweep checks every run's parameters.
        if isinstance(v, float):
            if not math.isfinite(v):
                return (*path, k), v
        elif isinstance(v, dict | list | tuple):
            found = _non_finite(v, (*path, k))
            if found:
                return found
    return None


class _Where(Exception):
    """Internal: a build error with a key path relative to the part being built."""

    def __init__(self, path: KeyPath, message: str):
        self.path, self.message = tuple(path), message


def _line(lines: dict, path: KeyPath) -> int | None:
    for i in range(len(path), -1, -1):
        if path[:i] in lines:
            return lines[path[:i]]
    return None


def _error(file, lines, path, message) -> ConfigError:
    return ConfigError(file, path, message, _line(lines, path))


def _at(file, lines, base: KeyPath, fn):
    try:
        return fn()
    except _Where as w:
        raise _error(file, lines, (*base, *w.path), w.message) from None
    except RigError as exc:  # a rig's own key when it names one (rig.anchors[2])
        raise _error(file, lines, (*base, *exc.key), str(exc)) from None
    except (LimitError, ValueError) as exc:
        raise _error(file, lines, base, str(exc)) from None


#: ``located(file, lines, key_path, fn)``: call ``fn``; its errors become a ConfigError at the key.
located = _at


def build_controller(
    spec: ControllerSpec,
    file: str,
    lines: dict,
    base: KeyPath,
    parts: BuiltParts | None = None,
    checked: bool = False,
):
    """Resolve and instantiate a controller, mapping its parameter errors to key paths.

    Anything the constructor raises (a user's controller may raise ``SystemExit`` or
    ``KeyboardInterrupt`` as well) is a :class:`ConfigError`; only the user's own interrupt
    goes through. ``parts`` (a study's load) resolves each controller name once.
    ``checked``: these parameters were built and checked once already (see
    :meth:`Scenario.build`), so the checks of the built parameters against them are skipped.
    """
    try:
        if parts is None:
            cls = resolve(spec.name)
        else:
            cls = parts.get(("controller class", spec.name), lambda: resolve(spec.name))
    except ControllerLookupError as exc:
        raise _error(file, lines, (*base, "name"), str(exc)) from None
    try:
        controller = cls(spec.params)
    except ValidationError as exc:
        raise pydantic_to_config_error(exc, file, lines, (*base, "params"), cls.Params) from None
    except BaseException as exc:
        if is_user_interrupt(exc):
            raise
        raise _error(
            file,
            lines,
            base,
            f"building the controller raised {type(exc).__name__}: {_one_line(exc)}",
        ) from None
    if checked:
        return controller
    params = getattr(controller, "params", None)
    dumped = params.model_dump(mode="python") if isinstance(params, BaseModel) else None
    if dumped is not None:
        found = bool_as_number(spec.params, dumped)
        if found:
            raise _error(file, lines, (*base, "params", *found[0]), found[1])
    # A controller's Params need not forbid NaN/inf; a study never takes them (they would
    # also make the run id, a hash of canonical JSON, impossible).
    params_dump = controller.params.model_dump(mode="python") if dumped is None else dumped
    found = _non_finite(params_dump)
    if found:
        path, value = found
        raise _error(
            file, lines, (*base, "params", *path), f"Input should be a finite number, got {value}"
        )
    found = beyond_sanity(params_dump)
    if found:
        raise _error(file, lines, (*base, "params", *found[0]), found[1])
    return controller


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def bool_as_number(raw: Any, validated: Any, path: KeyPath = ()) -> tuple[KeyPath, str] | None:
    """The first place a boolean of the input became a number in the validated data.

    YAML 1.1 reads ``yes``/``no``/``on``/``off`` as booleans, and pydantic's lax mode takes a
    boolean for a number (``duration: yes`` would run 1.0 s): a number must be written as a
    number. Returns ``(key path, message)`` or None.
    """
    if isinstance(raw, bool):
        if isinstance(validated, int | float | np.number) and not isinstance(validated, bool):
            return path, f"expected a number, got the boolean {raw} (yes/no/on/off are booleans)"
        return None
    if isinstance(raw, dict) and isinstance(validated, dict):
        for k, v in raw.items():
            if k in validated:
                found = bool_as_number(v, validated[k], (*path, k))
                if found:
                    return found
    elif isinstance(raw, list | tuple) and isinstance(validated, list | tuple | np.ndarray):
        if len(raw) == len(validated):
            for i, (a, b) in enumerate(zip(raw, validated, strict=True)):
                found = bool_as_number(a, b, (*path, i))
                if found:
                    return found
    return None


def _choices(text: str) -> list[str]:
    """The quoted names of a pydantic ``expected`` text: ``"'a', 'b' or 'c'"`` -> a, b, c."""
    return re.findall(r"'([^']*)'", text)


def _describe_error(err: dict) -> str:
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "extra_forbidden":
        return "unknown key (not in the schema: check its spelling)"
    if err["type"] == "missing":
        return "required key is missing"
    ctx = err.get("ctx") or {}
    if err["type"] == "union_tag_invalid":  # e.g. a reference kind: what was given, and a guess
        tags = _choices(str(ctx.get("expected_tags", "")))
        hint = did_you_mean(ctx.get("tag"), tags)
        listed = f"the kinds are {', '.join(tags)}" if tags else ""
        return "; ".join(t for t in (f"unknown kind {ctx.get('tag')!r}", hint or listed) if t)
    inp = err.get("input")
    if inp is not None and err["type"] != "value_error":
        if not isinstance(inp, dict | list):
            msg = f"{msg}, got {inp!r}"
        else:  # a list or mapping where a value was expected: shown when short
            kind, shown = ("a list" if isinstance(inp, list) else "a mapping"), repr(inp)
            msg += f", got {kind} {shown}" if len(shown) <= SHOWN_INPUT else f", got {kind}"
    if err["type"] == "literal_error":
        hint = did_you_mean(inp, _choices(str(ctx.get("expected", ""))))
        msg += f"; {hint}" if hint else ""
    return msg


def _members(annotation: Any) -> list[Any]:
    """The types a value of ``annotation`` may have: ``Annotated``, ``Optional`` and unions
    unpacked."""
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        return _members(get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        return [m for a in get_args(annotation) for m in _members(a)]
    return [annotation]


def _is_model(t: Any) -> bool:
    return isinstance(t, type) and issubclass(t, BaseModel)


def _names_member(model: type[BaseModel], tag: str) -> bool:
    """Whether a union tag of an error location (``"sinusoid"``, ``"RigSpec"``) is ``model``."""
    kind = model.model_fields.get("kind")
    kinds = get_args(kind.annotation) if kind is not None else ()
    return model.__name__ == tag or tag in kinds


def _step(types_: list[Any], part: str | int) -> list[Any]:
    """The types at ``part`` (a key, an index or a union tag) inside values of ``types_``."""
    out: list[Any] = []
    for t in (m for tp in types_ for m in _members(tp)):
        origin, args = typing.get_origin(t), get_args(t)
        if _is_model(t) and isinstance(part, str) and part in t.model_fields:
            out.append(t.model_fields[part].annotation)
        elif origin in (list, tuple, set, frozenset) and isinstance(part, int) and args:
            out.append(args[0])
        elif origin is dict and isinstance(part, str) and len(args) == 2 and not _is_tag(part):
            out.append(args[1])
    if isinstance(part, str) and _is_tag(part):
        named = [
            m for tp in types_ for m in _members(tp) if _is_model(m) and _names_member(m, part)
        ]
        return named or types_  # a tag naming no model (a validator, 'list[...]'): no step
    return out


def known_keys(model: type[BaseModel] | None, loc: tuple) -> list[str]:
    """The keys the schema allows in the mapping at ``loc`` (a pydantic error location, union
    tags included) of ``model``; [] where they are not known (a free-form mapping)."""
    if model is None:
        return []
    current: list[Any] = [model]
    for part in loc:
        current = _step(current, part)
        if not current:
            return []
    names = [n for t in current for m in _members(t) if _is_model(m) for n in m.model_fields]
    return list(dict.fromkeys(names))


#: Most keys an unknown key's message lists when none is close to it (the first of them
#: beyond, and how many more).
LISTED_KEYS = 20
#: Longest text of a list or mapping given where a value was expected, shown in its message.
SHOWN_INPUT = 40


def _unknown_key(key: object, known: list[str], missing: set[str]) -> tuple[str, str | None]:
    """The message for an unknown key, and the required key it is taken for (if missing)."""
    hint = did_you_mean(key, known)
    if hint:
        meant = hint.split("'")[1]  # the closest
        if meant in missing:
            return f"unknown key; {hint} (a required key, not given)", meant
        return f"unknown key; {hint}", None
    if known and len(known) <= LISTED_KEYS:
        return f"unknown key; the keys here are {', '.join(known)}", None
    if known:
        more = len(known) - LISTED_KEYS // 2
        listed = ", ".join(known[: LISTED_KEYS // 2])
        return f"unknown key; the keys here are {listed} and {more} more (cdr-study schema)", None
    return "unknown key (not in the schema: check its spelling)", None


def pydantic_to_config_error(
    exc: ValidationError,
    file: str,
    lines: dict,
    base: KeyPath = (),
    model: type[BaseModel] | None = None,
) -> ConfigError:
    """A pydantic ``ValidationError`` as a :class:`ConfigError` that lists its problems.

    Up to :data:`~study.schemas.yamlio.MAX_LISTED` problems are described (key path and what
    was expected each, one per key path), the rest counted ("and N more"). With ``model``
    (the schema that raised), an unknown key names the closest known key of its mapping
    ("did you mean 'kp'?"); a required key it is taken for is then not named again as
    missing.
    """
    errors = exc.errors()
    # An unknown key is usually the cause of the rest (a typo makes a required key "missing"),
    # so unknown keys come first.
    errors = sorted(errors, key=lambda e: e["type"] != "extra_forbidden")
    missing = {}
    for err in errors:
        if err["type"] == "missing":
            missing.setdefault(_key_path(err["loc"])[:-1], set()).add(err["loc"][-1])
    taken: set[KeyPath] = set()  # required keys an unknown key is taken for
    found: dict[KeyPath, ConfigError] = {}
    member: dict[tuple, str] = {}  # the union member (tag) whose errors are kept, by its key
    for err in errors:
        loc = err["loc"]
        tag = next((i for i, p in enumerate(loc) if isinstance(p, str) and _is_tag(p)), None)
        if tag is not None and member.setdefault(loc[:tag], loc[tag]) != loc[tag]:
            continue  # another member of a union that failed as a whole: the same problem
        # Drop pydantic's union/discriminator tags from the path so it matches the YAML keys.
        path = _key_path(loc)
        if err["type"] == "missing" and path in taken:
            continue
        if err["type"] == "union_tag_invalid":  # name the tag's key: its line is the mistake's
            key = _choices(str((err.get("ctx") or {}).get("discriminator", "")))
            path = (*path, *key[:1])
        message = _describe_error(err)
        if err["type"] == "extra_forbidden" and path:
            message, meant = _unknown_key(
                path[-1], known_keys(model, loc[:-1]), missing.get(path[:-1], set())
            )
            if meant is not None:
                taken.add((*path[:-1], meant))
                found.pop((*base, *path[:-1], meant), None)
        if err["loc"][-1:] == ("[key]",):
            message = f"keys must be strings, got {path[-1]!r}" if path else "keys must be strings"
        full = (*base, *path)
        found.setdefault(full, _error(file, lines, full, message))  # one problem per key
    problems = list(found.values())
    first = problems[0]  # (ConfigError lists MAX_LISTED of them and counts the rest)
    return ConfigError(first.file, first.path, first.message, first.line, problems[1:])


def _key_path(loc: tuple) -> KeyPath:
    """A pydantic error location as a key path of the document (union tags dropped)."""
    return tuple(p for p in loc if not (isinstance(p, str) and _is_tag(p)))


#: Parts of a pydantic error location that name a union member or a validator, not a key.
_TAG = re.compile(
    r"(float|int|str|bool|RigSpec|\[key\]"
    r"|(list|dict|tuple|set|nullable|union|tagged-union|literal|json-or-python|lax-or-strict)\[.*"
    r"|(function|constrained)-[a-z-]+(\[.*)?)"
)


def _is_tag(part: str) -> bool:
    return part in REF_KINDS or part in EFFECT_KINDS or _TAG.fullmatch(part) is not None


def validate_scenario(data: Any, file: str = "<dict>", lines: dict | None = None) -> Scenario:
    """Validate a scenario mapping; raise :class:`ConfigError` naming the key on failure."""
    lines = lines or {}
    if not isinstance(data, dict):
        raise ConfigError(file, (), f"expected a mapping of keys, got {type(data).__name__}")
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        err = pydantic_to_config_error(exc, file, lines, model=Scenario)
        more = controller_problems(data, file, lines)
        raise (combine([err, more]) if more is not None else err) from None
    found = bool_as_number(data, scenario.model_dump(mode="python"))
    if found:
        raise _error(file, lines, *found)
    return scenario


def controller_problems(scenario: Any, file: str, lines: dict) -> ConfigError | None:
    """The problems of a scenario's controller alone (its name, its parameters), or None.

    For a scenario that fails its schema, whose controller is then never built: the
    controller is built without the rest of the scenario, so that one error names its
    problems too (key paths under ``controller``).
    """
    try:
        spec = ControllerSpec.model_validate(scenario.get("controller"))
        build_controller(spec, file, lines, ("controller",))
    except ConfigError as more:
        return more
    except Exception:  # noqa: BLE001 - only a search for more problems
        return None
    return None


def load_scenario(path: str | Path) -> tuple[Scenario, dict]:
    """Load and validate a scenario file; returns the scenario and its key -> line map."""
    from ..core.text import text_problems

    data, lines = load_yaml(path)
    found = [ConfigError(str(path), k, m, lines.get(k)) for k, m in text_problems(data)]
    if found:  # every key and string printable, as a study's (study.core.text)
        raise combine(found)
    return validate_scenario(data, str(path), lines), lines
