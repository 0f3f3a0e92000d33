"""The controller interface shared by every controller, built-in or a user's own.

A run gives a controller a :class:`ControlContext` once (:meth:`Controller.reset`) and an
:class:`Observation` every control period (:meth:`Controller.step`). The controller answers with
a :class:`Command`: the generalised force (``kind="wrench"``, (n_dof,) N) or the cable tensions
(``kind="tension"``, (n_cables,) N) it wants, plus optional diagnostics. A plain array is
accepted as a command of the controller's default :attr:`Controller.output` kind.

Whatever the controller commands, the actuator (:class:`plants.Actuator`) applies the limits;
the controller learns what was really delivered from the next observation's ``w_applied`` and
``tension``. The loop (:func:`study.simulate`) knows nothing about any particular controller:
a controller declares what it records (:attr:`Controller.signals`, a tuple of :class:`Signal`)
and what its steps' statuses mean for the run (:meth:`Controller.run_status`). A controller
whose law exists as a compiled kernel offers it through :meth:`Controller.compiled`, and the
loop then runs the whole run inside the kernel.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict

from plants import Limits, Reference, RefSample, Rig
from plants.actuator import box_bounds, tension_bounds

__all__ = [
    "ControlContext",
    "Observation",
    "Command",
    "Controller",
    "ControllerParams",
    "Signal",
    "CompiledLaw",
    "signals_left_out",
]


class ControllerParams(BaseModel):
    """Base of every controller's parameter schema: strict, no unknown keys.

    ``period`` is the controller's own control period (s); ``None`` means the plant step ``dt``.
    """

    model_config = ConfigDict(
        extra="forbid", frozen=True, arbitrary_types_allowed=True, allow_inf_nan=False
    )
    period: float | None = None


@dataclass(frozen=True)
class ControlContext:
    """What a controller is told when a run starts.

    Attributes
    ----------
    model : plants.Rig
        The controller's model of the rig: geometry, mass and gravity. By default the rig the
        plant integrates; a scenario may give the controller another (a wrong mass, shifted
        anchors) to study model error. :attr:`rig` is the same object.
    limits : plants.Limits
        The limits the actuator will apply (box on the generalised force, tension bounds).
    reference : plants.Reference
        The whole target trajectory; a controller without preview should only use the sample
        in each :class:`Observation`.
    period : float, s
        The control period at which :meth:`Controller.step` is called.
    duration : float, s
        Length of the run.
    """

    model: Rig
    limits: Limits
    reference: Reference
    period: float
    duration: float

    @property
    def rig(self) -> Rig:
        """The controller's model of the rig (:attr:`model`)."""
        return self.model

    def box_bounds(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The per-DOF box on the generalised force at ``t`` s, (n_dof,) N each (+-inf if none)."""
        return box_bounds(self.limits, self.model.n_dof, t)

    def tension_bounds(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Tension bounds at ``t`` s, (n_cables,) N each, including the rig's ``tension_min``."""
        return tension_bounds(self.limits, self.model, t)


@dataclass(frozen=True)
class Observation:
    """What a controller is given each control step.

    Attributes
    ----------
    k : int
        Index of the control step (0 at the first call).
    t : float, s
    p : (n_dof,) array, m
        Measured platform position.
    v : (n_dof,) array, m/s
        Measured platform velocity.
    ref : plants.RefSample
        The reference at ``t``: ``ref.p`` m, ``ref.v`` m/s, ``ref.a`` m/s^2, each (n_dof,).
    w_applied : (n_dof,) array, N
        The generalised force the cables actually delivered over the last plant step
        (NaN at ``k == 0``). ``w_applied / m`` is the paper's delivered control ``v``.
    tension : (n_cables,) array, N
        The tensions applied over the last plant step (NaN at ``k == 0``).
    """

    k: int
    t: float
    p: np.ndarray
    v: np.ndarray
    ref: RefSample
    w_applied: np.ndarray
    tension: np.ndarray


@dataclass
class Command:
    """A controller's answer for one control step.

    Attributes
    ----------
    value : array, N
        (n_dof,) generalised force if ``kind == "wrench"``, (n_cables,) tensions if
        ``kind == "tension"``.
    kind : {"wrench", "tension"}
    status : str
        ``"ok"``, or the solver's word for a failure (``"max_iter"``, ``"fallback"``...);
        recorded per step as ``ctrl_status``. What a status means for the run is the
        controller's :meth:`Controller.run_status`.
    solver_time : float, s
        The time the controller's solver took, if it has one; recorded as ``solver_time``.
        Best the wall clock around the solver's calls, which never exceeds the step's (the
        tension MPC's): a solver's own report may run on another clock (Clarabel's exceeded the
        step's wall time), and goes in a signal of its own. (The loop also times every step by
        wall clock: the record's ``step_time``.)
    signals : mapping of str to float or array
        Internal signals to record at the control rate (same keys and shapes every step), as
        ``sig_<name>``; :attr:`Controller.signals` declares their units and meaning.
    """

    value: np.ndarray
    kind: Literal["wrench", "tension"] = "wrench"
    status: str = "ok"
    solver_time: float = float("nan")
    signals: Mapping[str, Any] = field(default_factory=dict)

    @property
    def solve_time(self) -> float:
        """Old name of :attr:`solver_time` (kept for readers)."""
        return self.solver_time


@dataclass(frozen=True)
class Signal:
    """A signal a controller records, declared with its meaning.

    Attributes
    ----------
    name : str
        Key in :attr:`Command.signals`; recorded as ``sig_<name>`` (one row per control step).
    size : {"dof", "cables", "scalar"} or int
        Entries per step: one per DOF, one per cable, a number, or that many.
    unit : str
    meaning : str
    plant_rate : bool
        Also record the signal held over every plant step, as the array ``<name>`` (K, size)
        (e.g. the envelope controller's ``env_lower``/``env_upper``, which the reports draw
        against the plant-rate error). NaN before the first control step never occurs: the
        first control step is at ``t = 0``.
    record : {"always", "on_request"}
        ``"always"``: in every record (what a figure, a metric or a benchmark of the package
        reads must be). ``"on_request"``: computed as always, kept in the record only when the
        run asks for it (``simulate(signals=...)``, the scenario key ``signals``); a record
        without it names it in ``meta["signals_left_out"]`` (``docs/controller-api.md``).
    """

    name: str
    size: str | int = "dof"
    unit: str = "-"
    meaning: str = ""
    plant_rate: bool = False
    record: Literal["always", "on_request"] = "always"

    def __post_init__(self) -> None:
        if self.record not in SIGNAL_RECORD:
            raise ValueError(
                f"signal {self.name!r}: record must be 'always' or 'on_request', "
                f"got {self.record!r}"
            )

    def describe(self) -> dict:
        return {"size": self.size, "unit": self.unit, "meaning": self.meaning}


#: How a :class:`Signal` is recorded (:attr:`Signal.record`).
SIGNAL_RECORD = ("always", "on_request")
#: The requests of a run's recorded signals besides a list of names (:func:`signals_left_out`).
SIGNAL_REQUESTS = ("default", "all")


def signals_left_out(declared: Sequence[Signal], request: str | Sequence[str]) -> tuple[str, ...]:
    """The declared signals a run asking for ``request`` leaves out of its record.

    Parameters
    ----------
    declared : sequence of Signal
        The controller's :attr:`Controller.signals`.
    request : "default", "all" or sequence of str
        ``"default"``: the signals declared ``record="always"``; ``"all"``: every signal; a
        list of names: the default ones and these (each must be a declared signal's name).

    Returns
    -------
    tuple of str
        The names left out, in declaration order (empty for ``"all"``). A signal the controller
        emits without declaring it is always recorded: it is in no such list.

    Raises
    ------
    ValueError
        ``request`` is none of these, or names a signal the controller does not declare (the
        message lists the controller's signals).
    """
    on_request = [s.name for s in declared if s.record == "on_request"]
    expected = f"expected 'default', 'all' or a list of signal names, got {request!r}"
    if isinstance(request, str):
        if request not in SIGNAL_REQUESTS:
            raise ValueError(f"{expected}; {_listed(declared)}")
        return () if request == "all" else tuple(on_request)
    if not isinstance(request, Sequence) or not all(isinstance(n, str) for n in request):
        raise ValueError(expected)
    names = {s.name for s in declared}
    unknown = [n for n in request if n not in names]
    if unknown:
        raise ValueError(f"unknown signal(s) {', '.join(map(repr, unknown))}; {_listed(declared)}")
    return tuple(n for n in on_request if n not in request)


def _listed(declared: Sequence[Signal]) -> str:
    """The controller's signals, for an error: the default ones, then the ones on request."""
    if not declared:
        return "the controller declares no signals"
    always = [s.name for s in declared if s.record == "always"] or ["none"]
    asked = [s.name for s in declared if s.record == "on_request"] or ["none"]
    return (
        f"the controller's signals: {', '.join(always)} (always); {', '.join(asked)} (on request)"
    )


@dataclass(frozen=True)
class CompiledLaw:
    """A controller's law as a compiled kernel the loop can run without calling Python.

    Built by :meth:`Controller.compiled` after :meth:`Controller.reset`; the loop calls the
    kernel registered under ``law`` in :mod:`study.loop.kernels` with these arrays.

    Attributes
    ----------
    law : int
        The kernel's id (:data:`study.loop.kernels.LAWS`).
    params : (r, n_dof) float array
        The law's constants, laid out as the kernel reads them.
    state : (s,) float array
        The law's state; updated in place by the kernel.
    signals : tuple of str
        Names of the recorded signals, each (n_dof,), in the kernel's column order.
    statuses : tuple of str
        The step statuses by the code the kernel returns (``statuses[0]`` is ``"ok"``).
    finish : callable or None
        Called with the recorded signals (a dict of (J, n_dof) arrays) after the run, so the
        controller object can update what it keeps about a run (e.g. a summary).
    """

    law: int
    params: np.ndarray
    state: np.ndarray
    signals: tuple[str, ...]
    statuses: tuple[str, ...] = ("ok",)
    finish: Any = None


class Controller(ABC):
    """Base class of all controllers.

    Subclasses set :attr:`name`, :attr:`output`, a :attr:`Params` schema (a subclass of
    :class:`ControllerParams`), and implement :meth:`reset` and :meth:`step`.

    Parameters
    ----------
    params : ControllerParams or mapping, optional
        Validated against :attr:`Params`; keyword arguments are merged in.
    """

    name: ClassVar[str] = ""
    output: ClassVar[Literal["wrench", "tension"]] = "wrench"
    Params: ClassVar[type[ControllerParams]] = ControllerParams
    #: The signals this controller records (undeclared ones are recorded too, without units).
    signals: ClassVar[tuple[Signal, ...]] = ()
    #: Run statuses :meth:`run_status` may give, besides the loop's own.
    statuses: ClassVar[tuple[str, ...]] = ()

    def __init__(self, params: ControllerParams | Mapping[str, Any] | None = None, **kwargs):
        if isinstance(params, ControllerParams):
            self.params = params.model_copy(update=kwargs) if kwargs else params
        else:
            self.params = self.Params.model_validate({**dict(params or {}), **kwargs})

    @property
    def period(self) -> float | None:
        """The control period (s) asked for, or ``None`` for the plant step."""
        return self.params.period

    @abstractmethod
    def reset(self, ctx: ControlContext) -> None:
        """Prepare for a run (build solvers, clear state)."""

    @abstractmethod
    def step(self, obs: Observation) -> Command | np.ndarray:
        """Return the command for this control step."""

    def run_status(
        self, ctrl_status: np.ndarray, signals: Mapping[str, np.ndarray]
    ) -> tuple[str, str] | None:
        """The run's status from this controller's point of view, after a run that finished.

        Parameters
        ----------
        ctrl_status : (J,) str array
            Each control step's :attr:`Command.status`.
        signals : mapping of str to (J, ...) array
            The recorded signals.

        Returns
        -------
        (status, message) or None
            None (the default) leaves the run ``"ok"``; a status should be one of
            :attr:`statuses`.
        """
        return None

    def compiled(self) -> CompiledLaw | None:
        """This controller's law as a compiled kernel, or None (the default: called in Python).

        Called after :meth:`reset`; a controller returns one only when the kernel computes
        exactly what its :meth:`step` does (a subclass that overrides ``step`` must not
        inherit it).
        """
        return None
