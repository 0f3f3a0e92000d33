"""The plant's and the sensor's pieces of the compiled loop: what :func:`study.loop.kernels.advance`
takes for each plant kind and sensor, and what goes back into the plant and sensor objects
after the run (so that the record is the readable loop's).

=================  ======================================  ==================================
plant              kernel pieces                           after the run
=================  ======================================  ==================================
``plants.Rig``     none (the point mass is the loop's own)  nothing
``DrivenRig``      :func:`plants.winch_kernel.loop_step`:   the drive's record (cable tension,
                   the winch and cable numbers, the torque  torque, drum rate, slack), slack
                   limit per step, the drive's state        log and state
``RigidRig``       :func:`plants.rigid_kernels.rk4_euler`   nothing
                   and its wrench matrix
=================  ======================================  ==================================

A compiled law observes through the noise sensor's table or a laser tracker
(:mod:`plants.sensing_kernel`); a controller called in Python observes through any sensor,
called in Python too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plants import Rig
from plants import sensing_kernel as sk
from plants import winch_kernel as wk
from plants.cables import ElasticCable
from plants.driven import DrivenRig
from plants.limits import Schedule
from plants.rigid import RigidRig
from plants.winch import Winch, WinchDrive, _State

from . import kernels as kn
from .seams import NoisySensor

__all__ = ["PlantPack", "plant_unsupported", "pack_plant", "unpack_plant", "SensorPack"]


def plant_unsupported(run) -> str:
    """Why the compiled loop cannot take this run's plant (``""`` when it can)."""
    rig = run.rig
    if type(rig) is Rig:
        return ""
    if type(rig) is DrivenRig:
        d = rig.drive
        if type(d) is not WinchDrive or type(d.winch) is not Winch:
            return f"drive {type(d).__name__} is not plants.winch.WinchDrive (its kernel's)"
        if type(d.cable) is not ElasticCable:
            return f"cable {type(d.cable).__name__} is not plants.cables.ElasticCable"
        if not d.compiled:
            return "the drive's numpy reference was asked for (drive.compiled is False)"
        if rig._k != 0 or getattr(d, "_s", None) is not None or not hasattr(d, "rec"):
            return "the driven rig was not begun for this run (DrivenRig.begin)"
        return ""
    if type(rig) is RigidRig:
        if run.model is not rig and _gap(run):
            return "a rigid rig's model with other anchors or attachments (a model gap)"
        return ""
    return f"plant class {type(rig).__name__} is not one the compiled loop's kernels know"


def _gap(run) -> bool:
    from .run import distribution_model

    return distribution_model(run.rig, run.model) is not None


@dataclass(eq=False)
class PlantPack:
    """The plant's arguments of :func:`~study.loop.kernels.advance` (see its docstring)."""

    kind: int
    pp: np.ndarray
    pa: np.ndarray
    ptab: np.ndarray
    pst: np.ndarray

    def dist_table(self, rig, forces: np.ndarray) -> np.ndarray:
        """The disturbance as the kernel takes it: a rigid platform's wrench as given, a point
        mass's force as an acceleration ``f / m`` (the arithmetic of ``Rig.rk4_step``)."""
        if self.kind == kn.PLANT_RIGID:
            return np.ascontiguousarray(forces, float)
        return np.ascontiguousarray(np.asarray(forces, float) / rig.mass)


def pack_plant(run) -> PlantPack:
    """The kernel's plant pieces for ``run`` (a plant :func:`plant_unsupported` accepts)."""
    rig = run.rig
    none2 = np.zeros((1, 3))
    if type(rig) is RigidRig:
        pa = np.ascontiguousarray(np.vstack((rig.attachments, rig.inertia, rig._inertia_inv)))
        return PlantPack(kn.PLANT_RIGID, rig._geo.copy(), pa, np.zeros((1, 1)), np.empty(78))
    if type(rig) is DrivenRig:
        d = rig.drive
        n, m, K = rig.n_dof, rig.n_cables, run.K
        pp = np.concatenate(
            (
                wk.pack(d.winch, d.cable, rig.mass),
                [np.nan if d.substep is None else float(d.substep), d.winch.rated_torque],
            )
        )
        tm = d.winch.torque_max
        if isinstance(tm, Schedule) and not tm.is_constant:
            tau = tm.on_grid(run.A["t"])  # the arithmetic of Schedule.__call__
        else:
            tau = d.winch.torque_limit(0.0, m)[None]
        ptab = np.ascontiguousarray(np.broadcast_to(tau.reshape(len(tau), -1), (len(tau), m)))
        L = wk.loop_layout(n, m, K)
        pst = np.zeros(L["size"].stop)
        for name in wk.LOOP_RECORD[:-1]:
            pst[L[name]] = np.nan  # steps not reached stay NaN, as in the drive's record
        return PlantPack(kn.PLANT_DRIVEN, pp, none2, ptab, pst)
    return PlantPack(kn.PLANT_POINT, np.zeros(4), none2, np.zeros((1, 1)), np.zeros(1))


def unpack_plant(run, pack: PlantPack, k_done: int) -> None:
    """After the run: the driven rig's drive gets its state, slack log and record back."""
    if pack.kind != kn.PLANT_DRIVEN:
        return
    rig = run.rig
    d = rig.drive
    n, m, K = rig.n_dof, rig.n_cables, run.K
    L = wk.loop_layout(n, m, K)
    pst = pack.pst
    rows = min(K, len(d.rec["cable_tension"]))
    for name in wk.LOOP_RECORD:
        block = pst[L[name]].reshape(K, m)[:rows]
        d.rec[name][:rows] = block == 1.0 if name == "slack" else block
    d.log.time[:] = pst[L["slack_time"]]
    d.log.count[:] = pst[L["slack_count"]].astype(int)
    d.log._was = pst[L["was_slack"]] == 1.0
    if pst[L["started"]][0] == 1.0:
        y = pst[L["y"]]
        L0, w, integ = y[2 * n : 2 * n + m], y[2 * n + m : 2 * n + 2 * m], y[2 * n + 2 * m :]
        d._s = _State(L0.copy(), w.copy(), integ.copy())
        d._h = float(pst[L["h"]][0])
        if d.compiled:
            d._par = wk.pack(d.winch, d.cable, rig.mass)
            d._anchors = np.ascontiguousarray(rig.anchors, dtype=float).copy()
            d._g = np.array(rig.g_vec, dtype=float)
    object.__setattr__(rig, "_k", rig._k + k_done)


# ---------------------------------------------------------------------------- sensor
def sensor_unsupported(run, law_may_compile: bool) -> str:
    """Why a compiled law cannot observe through this run's sensor (``""`` when it can)."""
    s = run.sensor
    if not law_may_compile or type(s) is NoisySensor or sk.compilable(s):
        return ""
    return (
        f"sensor {type(s).__name__} is neither the noise sensor nor a laser tracker with a "
        "built-in velocity estimator, and the controller has a compiled law"
    )


@dataclass(eq=False)
class SensorPack:
    """The sensor's arguments of :func:`~study.loop.kernels.advance`."""

    kind: int
    noise: np.ndarray | None  # the noise sensor's draws (None: noise-free or no law)
    sp: np.ndarray
    sst: np.ndarray

    @classmethod
    def of(cls, run, law) -> SensorPack:
        """For a compiled ``law`` (None: the controller is called in Python, and so is the
        sensor)."""
        s, n, J = run.sensor, run.rig.n_dof, run.J
        if law is not None and sk.compilable(s):
            sp, noise, sst = sk.pack(s, n, J)
            return cls(kn.SENSOR_TRACKER, noise, sp, sst)
        noise = s.table(J) if law is not None and isinstance(s, NoisySensor) else None
        if noise is not None:
            noise = np.ascontiguousarray(noise.reshape(J, 2 * n))
        return cls(kn.SENSOR_NOISE, noise, np.zeros(1), np.zeros(1))

    def finish(self, run) -> None:
        """After the run: a tracker gets what the kernel's twin took and handed out."""
        if self.kind == kn.SENSOR_TRACKER:
            sk.unpack(run.sensor, self.sst, run.rig.n_dof, run.J)
