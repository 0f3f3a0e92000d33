"""What the runner hands a worker and what comes back, and how one scenario is run.

A :class:`Task` carries the scenario already validated (at load, by
:func:`study.schemas.study.load_study`): a worker builds and runs it without validating it
again. :func:`run_scenario` is the one way a scenario becomes a record (the runner's workers,
``cdr-study simulate``, the bench): the schema describes a run, this module runs it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from plants.rigid import RigidRig

from ..core.bands import BAND, BAND_ANGLE
from ..core.record import Record
from ..schemas.effects import build_effects
from ..schemas.scenario import BuiltParts, Scenario, located

__all__ = ["Task", "Result", "keeps_record", "run_scenario"]


@dataclass(frozen=True)
class Task:
    """One run for a worker.

    Attributes
    ----------
    id : str
        The run id (12 hex digits of the resolved scenario's hash).
    scenario : Scenario
        The validated, resolved scenario.
    study : str
        The study's name (kept in the record's metadata).
    label : str
        The controller's label.
    save_to : Path or None
        Where the worker writes the record (``runs/<id>.npz``) and, with ``band``, computes its
        metrics, so that only a summary row's worth comes back to the runner (records stream
        to disk from the workers). None: the record itself comes back (a remote Dask worker
        may not see the results folder).
    band : float
        The metrics' error band of a position DOF, m.
    band_angle : float
        The metrics' error band of an angle DOF (a rigid platform's), rad.
    records : {"all", "failed", "none"}
        The study's ``records``: whether this run's record is kept (:func:`keeps_record`).
        A record not kept is neither written nor sent back: the worker computes its metrics
        and returns the summary row's worth.
    case : str
        The run's sweep case ("" without cases), kept in the record's metadata.
    """

    id: str
    scenario: Scenario
    study: str
    label: str
    save_to: Path | None = None
    band: float = BAND
    band_angle: float = BAND_ANGLE
    records: str = "all"
    case: str = ""

    @property
    def steps(self) -> int:
        """Plant steps of the run: the one cost known before running."""
        return int(round(self.scenario.duration / self.scenario.dt))


@dataclass
class Result:
    """What a worker returns for one :class:`Task`.

    Attributes
    ----------
    id : str
        The task's run id.
    record : Record or None
        None when the run failed before it made a record (``error``, ``crashed``,
        ``timeout``).
    status : str
        The run's status (``ok``, a controller's status, ``error``, ``crashed``, ``timeout``).
    message : str
        Why, for a run that is not ``ok``.
    wall : float
        Wall time of the run in the worker, s (NaN when unknown).
    metrics : dict or None
        The run's metrics when the worker saved the record itself (``Task.save_to``).
    demand_key, demand : str, dict or None
        The run's set-up and its demand check (:mod:`study.runs.demand`), computed in the
        worker; None when it could not be.
    row_saved : bool
        The worker wrote this result to its row file (:func:`study.runs.journal.write_worker_row`:
        a local run that keeps no record), where a later pass finds it: the runner's journal
        need not hold it too.
    """

    id: str
    record: Record | None
    status: str
    message: str
    wall: float
    metrics: dict | None = None
    demand_key: str = ""
    demand: dict | None = None
    row_saved: bool = False

    @classmethod
    def failed(cls, task: Task, status: str, message: str, wall: float = float("nan")) -> Result:
        """A result without a record."""
        return cls(task.id, None, status, message, wall)


def keeps_record(records: str, status: str) -> bool:
    """Whether a run that ended in ``status`` keeps its record under a study's ``records``
    (``all``; ``failed``: the runs that did not end ok; ``none``)."""
    return records == "all" or (records == "failed" and status != "ok")


#: The parts of checked scenarios (a study's runs) built in this process: a sweep's runs share
#: rigs, limits and references (frozen objects), so a worker builds each distinct one once.
_PARTS = BuiltParts()
#: Parts kept at most, then the store starts again (a long sweep of distinct set-ups).
PARTS_MAX = 1024


def worker_parts() -> BuiltParts:
    """The parts store of this process's runs (a new one past :data:`PARTS_MAX`)."""
    global _PARTS
    if len(_PARTS) > PARTS_MAX:
        _PARTS = BuiltParts()
    return _PARTS


def run_scenario(
    scenario: Scenario,
    file: str = "<dict>",
    lines: Mapping | None = None,
    meta: Mapping[str, Any] | None = None,
    *,
    checked: bool = False,
) -> Record:
    """Build and simulate a validated scenario; returns its :class:`~study.core.record.Record`.

    Parameters
    ----------
    scenario : Scenario
        Validated (``study.schemas.scenario.validate_scenario`` or a study's runs).
    file, lines
        The source file and its key lines, for errors that name the key.
    meta : mapping, optional
        Added to the record's metadata (run id, study, label).
    checked : bool
        The scenario is a study's run, built once at load (a :class:`Task`'s): the checks
        that passed then are not made again (:meth:`Scenario.build
        <study.schemas.scenario.Scenario.build>`).
    """
    from .. import loop  # looked up at call time: the bench patches loop.simulate

    lines = dict(lines or {})
    parts = worker_parts() if checked else None
    rig, limits, controller, reference = scenario.build(file, lines, parts, checked=checked)
    x0 = None if scenario.x0 is None else np.asarray(scenario.x0, dtype=float)
    dump = scenario.model_dump(mode="json")
    info = {"scenario": dump}
    if isinstance(rig, RigidRig):
        info["workspace_warnings"] = scenario.workspace_warnings(rig, limits, reference)
    info.update(meta or {})
    noise = (scenario.noise.position_std, scenario.noise.velocity_std)
    fx = located(
        file,
        lines,
        ("effects",),
        lambda: build_effects(scenario.effects, rig, scenario.seed, noise),
    )
    rec = loop.simulate(
        fx.plant,
        limits,
        controller,
        reference,
        scenario.duration,
        scenario.dt,
        period=scenario.period,
        hold=scenario.hold,
        x0=x0,
        noise=noise,
        seed=scenario.seed,
        meta=info,
        signals=scenario.signals,
        **fx.kwargs,
    )
    return fx.finish(rec)


#: At most this many kernel signatures are warmed before a sweep (the rest compile in the
#: workers that first need them).
MAX_WARM = 16


def kernel_signature(scenario) -> tuple:
    """Scenarios of one signature run on one loop kernel (:mod:`study.loop.generate`): the
    rig's kind, the realism effects present (a drive, a sensor), the noise and the
    controller. Coarse on purpose (cheap for a sweep of many runs): two signatures may share
    a kernel; a kernel no signature warms compiles in the worker that first needs it."""
    rig = scenario.rig
    effects = scenario.effects
    kinds = () if effects is None else tuple(sorted(effects.model_dump(exclude_none=True)))
    noisy = any(v for v in scenario.noise.model_dump().values() if isinstance(v, float))
    rigid = rig.attachments is not None or rig.preset in _rigid_presets()
    return (rigid, kinds, noisy, scenario.controller.name)


def _rigid_presets() -> frozenset:
    from plants.rigid_presets import RIGID_PRESETS

    return frozenset(RIGID_PRESETS)


def warm_ups(tasks) -> list:
    """One callable per kernel signature of ``tasks``: a one-control-step run of its first
    task's scenario, which builds (compiles or loads) its kernel.

    Only scenarios whose controller is one of the package's: the warm-up runs in the runner's
    own process, where a user's controller code (which may hang, exit or raise anything) must
    not run; a user's controller's kernel compiles in the worker that first runs it.
    """
    seen: dict = {}
    for task in tasks:
        if not _builtin_controller(task.scenario.controller.name):
            continue
        seen.setdefault(kernel_signature(task.scenario), task.scenario)
        if len(seen) >= MAX_WARM:
            break
    warm = [lambda s=s: _warm_run(s) for s in seen.values()]
    if any(_may_need_qp(t.scenario) for t in tasks[:MAX_QP_LOOK]):
        # The kernels' QP completion compiles apart, on a run's first step that needs it
        # (study.loop.actuation): here, once, rather than in every forked worker at once.
        from ..loop.compiled import warm_qp

        warm.append(warm_qp)
    return warm


#: Tasks looked at for a rig or limit that may need the tension distribution's QPs.
MAX_QP_LOOK = 256


def _may_need_qp(scenario) -> bool:
    """Whether a run of ``scenario`` may reach the tension distribution's QPs: a rig with
    more cables than DOF (the wrench's tensions nearest the preload, within bounds) or
    tension limits (a command beyond them)."""
    if scenario.limits.tension is not None:
        return True
    try:
        rig = scenario.rig.build()
    except Exception:  # noqa: BLE001 - only a warm-up: the run says what is wrong
        return False
    return rig.n_cables > rig.n_dof


def _builtin_controller(name: str) -> bool:
    from controllers.registry import BUILTINS

    return name in BUILTINS


def _warm_run(scenario) -> None:
    step = max(scenario.dt, scenario.period or 0.0)
    try:
        # "<dict>": no file, so no load-time note or warning about this one-step run
        run_scenario(scenario.model_copy(update={"duration": step}), "<dict>", None)
    except Exception:  # only a warm-up: the run itself reports what is wrong
        pass
