"""The scalar reference governor (controllers/reference_governor.py): its prediction is the
plant's closed loop, its kappa is the largest admissible one, the governed reference keeps the
nominal command in the box on the nominal plant, it is the PD when the limits are wide, and it
degrades without exceptions when no reference is admissible."""

from __future__ import annotations

import numpy as np
import pytest

from controllers import Command, Controller, resolve
from controllers.pd import ComputedTorquePD
from controllers.reference_governor import ReferenceGovernor, max_kappa, prediction_matrices
from plants import BoxLimit, Constant, Limits, Quintic
from plants.presets import four_cable, one_cable, two_cable
from plants.rigid_presets import HOME, make_rigid_rig
from study import check_controller, simulate
from study.loop import SimulationError

LIFT = Quintic([0.0, 0.7], [0.1, 0.8], 0.2, 1.2)  # m: 0.1 m in x and z in 1 s
BOX = BoxLimit([-1.0, 28.9], [1.0, 29.9])  # N: the paper's lower z bound, 0.5 N of headroom


class _HeldReference(Controller):
    """The PD on a constant governed reference ``g = [p_g, v_g, a_g]``: what the prediction
    assumes, run through the plant."""

    name = "held"

    def __init__(self, gov, kp, kd):
        super().__init__()
        self.gov, self.kp, self.kd = gov, kp, kd

    def reset(self, ctx):
        self.m, self.g, self.n = ctx.rig.mass, ctx.rig.g_vec, ctx.rig.n_dof

    def step(self, obs):
        pg, vg, ag = np.split(self.gov, 3)
        return Command(self.m * (ag + self.kp * (pg - obs.p) + self.kd * (vg - obs.v) - self.g))


def test_prediction_is_the_plants_closed_loop_with_the_reference_held():
    rig, h, N = two_cable(), 0.01, 60
    kp, kd = np.array([400.0, 150.0]), np.array([40.0, 20.0])
    # Commands the cables can deliver (only pulling): the plant then gets what is asked.
    gov = np.array([0.01, 0.71, 0.02, -0.02, 0.1, 0.2])
    x0 = np.array([0.0, 0.7, 0.01, -0.02])
    rec = simulate(rig, None, _HeldReference(gov, kp, kd), Constant([0.0, 0.7]), N * h,
                   period=h, hold="wrench", x0=x0, signals="all")  # fmt: skip
    assert rec.status == "ok" and not rec.unreachable.any()
    Mx, Mg, m0 = prediction_matrices(2, rig.mass, rig.g_vec, h, kp, kd, N)
    pred = Mx @ x0 + Mg @ gov + m0
    # The double integrator with w held over h, stepped by hand: the prediction exactly.
    p, v, ws = x0[:2].copy(), x0[2:].copy(), []
    pg, vg, ag = np.split(gov, 3)
    for _ in range(N):
        w = rig.mass * (ag + kp * (pg - p) + kd * (vg - v) - rig.g_vec)
        acc = w / rig.mass + rig.g_vec
        p, v = p + h * v + 0.5 * h * h * acc, v + h * acc
        ws.append(w)
    np.testing.assert_allclose(pred, ws, rtol=0, atol=1e-10)
    # The plant holds the tensions over each 1 ms RK4 step while W(p) turns: within 2 mN.
    ratio = round(h / 1e-3)
    np.testing.assert_allclose(pred, rec.w_cmd[::ratio][:N], rtol=0, atol=2e-3)


def test_max_kappa_is_the_largest_admissible_one():
    rng = np.random.default_rng(11)
    grid = np.linspace(0.0, 1.0, 20001)
    feasible = infeasible = 0
    for _ in range(150):
        k = int(rng.integers(1, 30))
        y0 = rng.normal(0, 1, k)
        d = rng.normal(0, 2, k) * (rng.random(k) > 0.2)  # some rows kappa does not move
        lo, hi = y0 - rng.uniform(-0.1, 2, k), y0 + rng.uniform(-0.1, 2, k)
        kappa, ok = max_kappa(y0, d, lo, hi)
        y = y0[None, :] + grid[:, None] * d[None, :]
        good = np.all((y >= lo) & (y <= hi), axis=1)
        assert ok == good.any()
        if ok:
            feasible += 1
            assert abs(kappa - grid[good].max()) < 1e-4
            yk = y0 + kappa * d
            assert np.all(yk >= lo - 1e-12) and np.all(yk <= hi + 1e-12)
        else:
            infeasible += 1
            worst = np.maximum(np.maximum(y - hi, lo - y), 0).max(axis=1)
            got = np.maximum(np.maximum(y0 + kappa * d - hi, lo - y0 - kappa * d), 0).max()
            # The 101-point grid's answer is within one grid step's slope of the best.
            assert got <= worst.min() + 0.01 * np.abs(d).max() + 1e-12
    assert feasible > 20 and infeasible > 20, (feasible, infeasible)


@pytest.mark.parametrize("hold", ["wrench", "tension"])
def test_governed_command_stays_in_the_box_on_the_nominal_plant(hold):
    rig = two_cable()
    pd = simulate(rig, Limits(box=BOX), ComputedTorquePD(), LIFT, 1.5)
    assert (pd.w_cmd - BOX.upper(0)).max() > 10.0  # the PD asks for far more than the box
    rec = simulate(
        rig, Limits(box=BOX), ReferenceGovernor(period=0.005), LIFT, 1.5, hold=hold, signals="all"
    )
    assert rec.status == "ok"
    lo, hi = BOX.lower(0), BOX.upper(0)
    assert np.all(rec.w_cmd >= lo - 1e-9) and np.all(rec.w_cmd <= hi + 1e-9)
    kappa = rec.signals["kappa"]
    assert kappa.min() < 0.01 and np.all((kappa >= 0) & (kappa <= 1))  # it governed
    assert not rec.signals["infeasible"].any() and set(rec.ctrl_status) == {"ok"}
    # The governed reference heads for the desired one: z rises monotonically toward 0.8 m.
    vz = rec.signals["v_pos"][:, 1]
    assert np.all(np.diff(vz) >= -1e-12) and 0.7 < vz[-1] <= 0.8


@pytest.mark.parametrize("limits", [None, Limits(box=BoxLimit([-1e3, -1e3], [1e3, 1e3]))])
def test_kappa_is_one_and_the_law_is_the_pd_when_the_limits_are_wide(limits):
    rig = two_cable()
    a = simulate(rig, limits, ReferenceGovernor(), LIFT, 1.0, signals="all")
    b = simulate(rig, limits, ComputedTorquePD(), LIFT, 1.0)
    assert np.all(a.signals["kappa"] == 1.0)
    assert np.array_equal(a.w_cmd, b.w_cmd)
    np.testing.assert_array_equal(a.signals["v_pos"], a.xd[: len(a.signals["v_pos"])])


@pytest.mark.parametrize("rig", [one_cable(), four_cable()], ids=lambda r: r.name)
def test_degrades_gracefully_with_a_box_below_the_weight(rig):
    n = rig.n_dof
    lo = [0.0] if n == 1 else [-5.0, 0.0]
    hi = [rig.weight - 0.3] if n == 1 else [5.0, rig.weight - 0.3]
    ref = Quintic([1.0], [1.3], 0.2, 1.0) if n == 1 else Quintic([0.0, 0.7], [0.1, 0.85], 0.2, 1.0)
    rec = simulate(
        rig, Limits(box=BoxLimit(lo, hi)), ReferenceGovernor(period=0.005), ref, 1.0, signals="all"
    )
    assert rec.status == "ok", rec.message
    assert set(rec.ctrl_status) == {"infeasible"}  # no reference holds the platform up
    assert np.all(rec.signals["infeasible"] == 1) and np.all(np.isfinite(rec.w_cmd))


def test_refuses_the_rigid_platform_by_name():
    with pytest.raises(SimulationError, match="reference_governor"):
        simulate(
            make_rigid_rig("cogiro"), None, ReferenceGovernor(), Constant(HOME["cogiro"]), 0.01
        )


def test_registered_and_conforms():
    assert resolve("reference_governor") is ReferenceGovernor
    check_controller(ReferenceGovernor)
