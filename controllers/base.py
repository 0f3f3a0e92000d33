"""The controller interface shared by every controller, built-in or a user's own.

A run gives a controller a :class:`ControlContext` once (:meth:`Controller.reset`) and an
:class:`Observation` every control period (:meth:`Controller.step`). The controller answers with
a :class:`Command`: the generalised force (``kind="wrench"``, (n_dof,) N) or the cable tensions
(``kind="tension"``, (n_cables,) N) it wants, plus optional diagnostics. A plain array is
accepted as a command of the controller's default :attr:`Controller.output` kind.

Whatever the controller commands, the actuator (:class:`plants.Actuator`) applies the limits;
the controller learns what was really delivered from the next observation's ``w_applied`` and
``tension``. The loop (:func:`study.simulate`) knows nothing about any particular controller.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict

from plants import Limits, Reference, RefSample, Rig

__all__ = ["ControlContext", "Observation", "Command", "Controller", "ControllerParams"]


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
    rig : plants.Rig
        Geometry, mass and gravity (the model; the same one the plant integrates).
    limits : plants.Limits
        The limits the actuator will apply (box on the generalised force, tension bounds).
    reference : plants.Reference
        The whole target trajectory; a controller without preview should only use the sample
        in each :class:`Observation`.
    period : float, s
        The control period at which :meth:`Controller.step` is called.
    dt : float, s
        The plant's integration step.
    duration : float, s
        Length of the run.
    hold : str
        ``"tension"`` or ``"wrench"``: what the actuator holds between control steps.
    """

    rig: Rig
    limits: Limits
    reference: Reference
    period: float
    dt: float
    duration: float
    hold: str = "tension"

    def box_bounds(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The per-DOF box on the generalised force at ``t`` s, (n_dof,) N each (+-inf if none)."""
        if self.limits.box is None:
            inf = np.full(self.rig.n_dof, np.inf)
            return -inf, inf
        return self.limits.box.bounds(t)

    def tension_bounds(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Tension bounds at ``t`` s, (n_cables,) N each, including the rig's ``tension_min``."""
        lo = np.full(self.rig.n_cables, self.rig.tension_min)
        if self.limits.tension is None:
            return lo, np.full(self.rig.n_cables, np.inf)
        tlo, thi = self.limits.tension.bounds(t)
        return np.maximum(lo, tlo), thi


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
        ``"ok"``, or the solver's word for a failure (``"max_iter"``, ``"fallback"``...).
    solve_time : float, s
        The solver's own timing, if it has one (the loop times every step by wall clock too).
    signals : mapping of str to float or array
        Internal signals to record at the control rate (same keys and shapes every step).
        ``env_lower`` / ``env_upper`` ((n_dof,) m, bounds on the tracking error) are recorded
        as the run's envelope.
    """

    value: np.ndarray
    kind: Literal["wrench", "tension"] = "wrench"
    status: str = "ok"
    solve_time: float = float("nan")
    signals: Mapping[str, Any] = field(default_factory=dict)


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
