"""The rigid platform (6 DOF) in the one loop: controllers, limits, refusals, the workspace
warning, and the planar rigid rig reproducing the point-mass run."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.base import Command, Controller, ControllerParams
from controllers.registry import make_controller
from plants import BoxLimit, Limits, Quintic, Stack, TensionLimit, Waypoints
from plants.presets import two_cable
from plants.rigid_presets import HOME, make_rigid_rig, two_cable_rigid
from study.loop import SimulationError, simulate
from study.runs.tasks import run_scenario
from study.schemas.scenario import validate_scenario

#: A rest-to-rest move of all six DOF (m, m, m, rad, rad, rad) over 0.1 .. 0.7 s.
MOVE = np.array([0.10, -0.06, 0.08, 0.05, -0.04, 0.10])


def _move(name: str, t1: float = 0.7) -> Quintic:
    h = HOME[name]
    return Quintic(h, h + MOVE, 0.1, t1)


def _errors(rec) -> tuple[np.ndarray, np.ndarray]:
    """Max |error| per DOF over the run and at its last step."""
    e = np.abs(rec.arrays["x"] - rec.arrays["xd"])
    return e.max(0), e[-1]


@pytest.fixture(scope="module")
def cogiro():
    return make_rigid_rig("cogiro")


# ---------------------------------------------------------------------------- tracking
CASES = [
    # (controller, params, period s, duration s, max |error| bound m or rad)
    ("pd", {}, None, 1.0, 2e-4),
    ("pid", {}, None, 1.0, 2e-4),
    ("lqr", {}, None, 1.0, 2e-4),
    ("envelope", {}, None, 1.0, 2e-3),
    ("mpc_tension", {"period": 0.01, "horizon": 15}, None, 1.0, 2e-3),
    ("mpc_nonlinear", {"period": 0.02, "horizon": 8}, None, 0.8, 3e-3),
]


@pytest.mark.parametrize("rig_name", ["cogiro", "ipanema3"])
@pytest.mark.parametrize("name,params,period,duration,bound", CASES, ids=[c[0] for c in CASES])
def test_controllers_track_an_unlimited_6dof_reference(
    rig_name, name, params, period, duration, bound
):
    if name == "mpc_nonlinear" and rig_name == "ipanema3":
        pytest.skip("one rig is enough for the slowest controller")
    rig = make_rigid_rig(rig_name)
    ref = _move(rig_name, t1=min(0.7, duration - 0.1))
    rec = simulate(rig, None, make_controller(name, params), ref, duration, period=period)
    assert rec.status == "ok", rec.message
    # the one compiled loop: the plant steps in the kernel, the controller called in Python
    assert rec.meta["loop"]["path"] == "compiled" and rec.meta["loop"]["controller"] == "python"
    worst, last = _errors(rec)
    # The reference moves by MOVE: an error bound well below it means the platform followed.
    assert np.all(worst < bound), (name, worst)
    assert np.all(last < bound / 2), (name, last)
    moved = np.abs(rec.arrays["x"][-1] - rec.arrays["x"][0])
    np.testing.assert_allclose(moved, np.abs(MOVE), atol=bound)


def test_feedforward_alone_is_the_inverse_dynamics(cogiro):
    """PD with zero gains is pure feed-forward: started on the reference it must follow the
    whole 6-DOF move (to the RK4 and zero-order-hold error) only if its wrench is the exact
    inverse dynamics T^-T (M a + C x' - G); m (a - g) leaves the rotation unforced."""
    ref = _move("cogiro")
    rec = simulate(cogiro, None, make_controller("pd", {"kp": 0.0, "kd": 0.0}), ref, 0.8, 2.5e-4)
    worst, _ = _errors(rec)
    # The hold delays the command by half a step: ~0.5 dt |v| = 4e-5 m at 0.3 m/s.
    assert np.all(worst < 1e-4), worst


def test_envelope_input_is_the_acceleration_through_M_inverse(cogiro):
    """The envelope controller's recorded u is the cables' share M^-1 J^T F of the pose
    acceleration: with the drift f = M^-1 (G - C x') added back it is what the plant did."""
    rec = simulate(
        cogiro, None, make_controller("envelope", {}), _move("cogiro"), 0.6, signals="all"
    )
    u = rec.arrays["sig_u"]
    x, xdot = rec.arrays["x"], rec.arrays["xdot"]
    k = 300  # a step inside the move (control period = plant step)
    state = np.concatenate((x[k], xdot[k]))
    acc_plant = cogiro.acceleration(state, rec.arrays["w_applied"][k])
    pose, rate = state[:6], state[6:]
    f = np.linalg.solve(
        cogiro.mass_matrix(pose),
        cogiro.gravity_force() - cogiro.coriolis_matrix(pose, rate) @ rate,
    )
    np.testing.assert_allclose(u[k] + f, acc_plant, rtol=1e-6, atol=1e-6)


def test_envelope_compensates_the_pose_dependent_drift(cogiro):
    """With compensate_gravity the law's u carries -f = -M^-1 (G - C x'): at a state that
    spins the platform (so C x' matters), the first step's u with and without compensation
    differ by exactly that."""
    h = HOME["cogiro"]
    x0 = np.concatenate((h + [0, 0, 0, 0.2, -0.3, 0.1], [0.1, 0, 0, 1.5, -2.0, 2.5]))
    ref = Quintic(h, h + MOVE, 0.1, 0.7)
    u = {}
    for comp in (True, False):
        ctrl = make_controller("envelope", {"compensate_gravity": comp})
        u[comp] = simulate(cogiro, None, ctrl, ref, 2e-3, x0=x0, signals=["u"]).arrays["sig_u"][0]
    pose, rate = x0[:6], x0[6:]
    M, C = cogiro.mass_matrix(pose), cogiro.coriolis_matrix(pose, rate)
    f = np.linalg.solve(M, cogiro.gravity_force() - C @ rate)
    assert np.abs(C @ rate).max() > 1.0  # the spin's share is not negligible here
    np.testing.assert_allclose(u[True] - u[False], -f, rtol=1e-9, atol=1e-9)


def test_pose_terms_are_the_separate_solves_bit_for_bit(cogiro):
    """The envelope's per-step model (one LU of M for the drift and the delivered share) gives
    exactly what solving by M for each alone gives, so sharing the factorisation changes no
    run; without w or the drift it skips them."""
    from controllers.spatial import pose_terms, wrench_for_acceleration

    rng = np.random.default_rng(7)
    for _ in range(20):
        pose = HOME["cogiro"] + rng.normal(0, [0.3, 0.3, 0.3, 0.4, 0.4, 0.4])
        rate = rng.normal(0, 1.0, 6)
        x, w = np.concatenate((pose, rate)), rng.normal(0, 200.0, 6)
        M, T = cogiro.mass_matrix(pose), cogiro.euler_map(pose)
        terms = pose_terms(cogiro, x, w)
        f = np.linalg.solve(M, cogiro.gravity_force() - cogiro.coriolis_matrix(pose, rate) @ rate)
        np.testing.assert_array_equal(terms.drift, f)
        np.testing.assert_array_equal(terms.cable_share, np.linalg.solve(M, T.T @ w))
        # the share plus the drift is the plant's own acceleration under w
        np.testing.assert_allclose(
            terms.cable_share + terms.drift, cogiro.acceleration(x, w), rtol=1e-12, atol=1e-12
        )
        # and the wrench for an acceleration share inverts it
        np.testing.assert_allclose(
            wrench_for_acceleration(terms, terms.cable_share), w, rtol=1e-10, atol=1e-9
        )
        bare = pose_terms(cogiro, x, None, drift=False)
        assert bare.drift is None and bare.cable_share is None
        np.testing.assert_array_equal(bare.M, M)


def test_envelope_builds_the_mass_matrix_once_per_step(cogiro, monkeypatch):
    """One M(x) per control step, not one per quantity that needs it (drift, delivered share,
    wrench): counted on the rig, over a short run."""
    calls = []
    real = type(cogiro).mass_matrix
    monkeypatch.setattr(
        type(cogiro), "mass_matrix", lambda self, pose: calls.append(1) or real(self, pose)
    )
    ctrl = make_controller("envelope", {})
    steps = []
    real_step = ctrl.step

    def counting_step(obs):
        before = len(calls)
        cmd = real_step(obs)
        steps.append(len(calls) - before)
        return cmd

    ctrl.step = counting_step
    simulate(cogiro, None, ctrl, _move("cogiro"), 0.02)
    assert len(steps) == 20 and set(steps) == {1}, steps


# ---------------------------------------------------------------------------- limits
def test_tension_limit_is_applied_through_the_actuator(cogiro):
    """Under a tight upper limit the tensions stay in bounds, W(x) F is the applied wrench,
    and the limit binds (the command changed) during the move."""
    lim = Limits(tension=TensionLimit(100.0, 500.0, n_cables=8))
    ref = Quintic(HOME["cogiro"], HOME["cogiro"] + [1.0, 0.5, 0.5, 0.1, -0.1, 0.3], 0.5, 1.7)
    rec = simulate(cogiro, lim, make_controller("pd", {}), ref, 1.2, dt=2e-3)
    assert rec.status == "ok", rec.message
    F = rec.arrays["tension"]
    assert F.max() <= 500.0 + 1e-6 and F.min() >= 100.0 - 1e-6
    for k in (0, 300, 599):
        W = cogiro.wrench_matrix(rec.arrays["x"][k])
        np.testing.assert_allclose(W @ F[k], rec.arrays["w_applied"][k], atol=1e-6)
    assert rec.arrays["limit_active"].any()


def test_box_limit_on_the_wrench(cogiro):
    """A box on the Cartesian wrench (6) clips the command and the delivered wrench."""
    hi = np.array([50.0, 50.0, 1200.0, 20.0, 20.0, 20.0])
    lim = Limits(box=BoxLimit(-hi, hi))
    rec = simulate(cogiro, lim, make_controller("pd", {}), _move("cogiro"), 0.8)
    w = rec.arrays["w_applied"]
    assert np.all(np.abs(w) <= hi + 1e-6)
    assert rec.arrays["limit_active"].any()


# ---------------------------------------------------------------------------- refusals
def test_linear_mpc_refuses_a_rigid_rig(cogiro):
    with pytest.raises(SimulationError, match="rigid platform"):
        simulate(cogiro, None, make_controller("mpc_linear", {}), _move("cogiro"), 0.1)


def test_pitch_near_90_degrees_is_refused(cogiro):
    h = HOME["cogiro"]
    ref = Quintic(h, h + [0, 0, 0, 0, np.pi / 2, 0], 0.0, 1.0)
    with pytest.raises(SimulationError, match="pitch"):
        simulate(cogiro, None, make_controller("pd", {}), ref, 1.0)


def test_frame_check_is_on_the_position_only(cogiro):
    """A yaw beyond pi (no frame on angles) runs; angles stay continuous."""
    h = HOME["cogiro"]
    ref = Waypoints([0.0, 0.3], [h + [0, 0, 0, 0, 0, 3.5], h + [0, 0, 0, 0, 0, 3.8]])
    rec = simulate(cogiro, None, make_controller("pd", {}), ref, 0.3)
    assert rec.status == "ok", rec.message
    yaw = rec.arrays["x"][:, 5]
    assert yaw.min() > 3.4 and abs(yaw[-1] - 3.8) < 0.05  # past pi, never wrapped


def test_leaving_the_frame_stops_with_the_position():
    rig = make_rigid_rig("cogiro", frame_lower=[-7, -5, 2.2], frame_upper=[7, 5, 4.5])

    class Drop(Controller):
        name, output = "drop", "tension"
        Params = ControllerParams

        def reset(self, ctx):
            pass

        def step(self, obs):
            return Command(np.full(8, 100.0), "tension")

    rec = simulate(rig, None, Drop(), _move("cogiro"), 1.0)
    assert rec.status == "hit_floor" and "z=2.2" in rec.message


# ---------------------------------------------------------------------------- workspace
def _scenario(x_offset: float, duration: float = 0.05) -> dict:
    h = HOME["cogiro"]
    return {
        "name": "ws",
        "rig": {"preset": "cogiro", "mass": 91.058},
        "limits": {"tension": {"lower": 100.0, "upper": 5000.0}},
        "reference": {"kind": "constant", "position": (h + [x_offset, 0, 0, 0, 0, 0]).tolist()},
        "duration": duration,
        "controller": {"name": "pd"},
    }


def test_reference_outside_the_workspace_is_flagged_at_load(capsys):
    scen = validate_scenario(_scenario(6.5))
    rig, limits, _, ref = scen.build("outside.yaml")
    err = capsys.readouterr().err
    assert "outside.yaml" in err and "wrench-feasible workspace" in err
    rec = run_scenario(scen, "outside.yaml")
    assert rec.meta["workspace_warnings"] and "t = 0.000" in rec.meta["workspace_warnings"][0]


def test_reference_inside_the_workspace_is_not_flagged(capsys):
    scen = validate_scenario(_scenario(0.0))
    scen.build("inside.yaml")
    assert "workspace" not in capsys.readouterr().err
    assert run_scenario(scen, "inside.yaml").meta["workspace_warnings"] == []


def test_rigid_presets_by_name_in_the_schema():
    scen = validate_scenario({**_scenario(0.0), "rig": "ipanema3"})
    scen2 = validate_scenario(
        {**_scenario(0.0), "reference": {"kind": "constant", "position": HOME["ipanema3"].tolist()}}
    )
    assert scen.rig.build().name == "ipanema3" and scen2.rig.build().mass == pytest.approx(91.058)
    heavy = validate_scenario({**_scenario(0.0), "rig": {"preset": "cogiro", "mass": 120.0}})
    assert heavy.rig.build().mass == 120.0


# ---------------------------------------------------------------------------- planar
class _PlanarTensionPD(Controller):
    """A tension-commanding PD on the x-z DOF of either model of the two-cable rig: the
    wrench m (a_d + kp e + kd e' - g) solved for the two tensions with W(x, z)."""

    name, output = "planar_pd", "tension"
    Params = ControllerParams

    def reset(self, ctx):
        self._rig = ctx.rig
        self._idx = [0, 2] if ctx.rig.n_dof == 6 else [0, 1]
        self._anchors = two_cable().anchors

    def step(self, obs):
        i = self._idx
        p, v = obs.p[i], obs.v[i]
        e, de = obs.ref.p[i] - p, obs.ref.v[i] - v
        w = 3.0 * (obs.ref.a[i] + 400.0 * e + 40.0 * de - np.array([0.0, -9.8]))
        d = self._anchors - p
        W = (d / np.linalg.norm(d, axis=1)[:, None]).T
        return Command(np.linalg.solve(W, w), "tension")


def test_planar_rigid_rig_reproduces_the_point_mass_run():
    """The same scenario (x-z move, tension limit binding) on the point-mass two-cable rig and
    on the rigid model in its planar configuration: the same trajectory and tensions."""
    pm, rr = two_cable(), two_cable_rigid()
    z0 = HOME["two_cable_rigid"][2]
    ref_pm = Quintic([0.0, z0], [0.12, z0 + 0.1], 0.1, 0.6)
    ref_rr = Stack(
        (
            Quintic([0.0, 0.0, z0], [0.12, 0.0, z0 + 0.1], 0.1, 0.6),
            Quintic([0.0] * 3, [0.0] * 3, 0.1, 0.6),
        )
    )
    lim = Limits(tension=TensionLimit(0.0, 22.0, n_cables=2))
    a = simulate(pm, lim, _PlanarTensionPD(), ref_pm, 1.0, compiled=False)
    b = simulate(rr, lim, _PlanarTensionPD(), ref_rr, 1.0)
    assert a.status == b.status == "ok"
    assert a.arrays["limit_active"].any()  # the limit binds: both kinds of step are compared
    np.testing.assert_allclose(b.arrays["x"][:, [0, 2]], a.arrays["x"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.arrays["xdot"][:, [0, 2]], a.arrays["xdot"], atol=1e-9)
    np.testing.assert_allclose(b.arrays["tension"], a.arrays["tension"], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b.arrays["x"][:, [1, 3, 4, 5]], 0.0, atol=1e-12)


def test_planar_rigid_rig_refuses_a_wrench_command():
    rr = two_cable_rigid()
    ref = Quintic(HOME["two_cable_rigid"], HOME["two_cable_rigid"], 0.0, 1.0)
    with pytest.raises(SimulationError, match="2 cables for 6 DOF"):
        simulate(rr, None, make_controller("pd", {}), ref, 0.1)


# ---------------------------------------------------------------------------- figures
def test_report_figures_label_six_dof_in_m_and_rad(cogiro):
    from reports import figures as F

    rec = simulate(cogiro, None, make_controller("pd", {}), _move("cogiro"), 0.2, dt=2e-3)
    labels = [ax.get_ylabel() for ax in F.plot_comparison(rec).axes if ax.get_ylabel()]
    assert sum("(m)" in s for s in labels) == 3 and sum("(rad)" in s for s in labels) == 3
    assert sum("(mrad)" in s for s in labels) == 3 and sum("(mm)" in s for s in labels) == 3
    wl = [ax.get_ylabel() for ax in F.plot_control_input(rec).axes if ax.get_ylabel()]
    assert sum("(N m)" in s for s in wl) == 3 and sum("(N)" in s for s in wl) == 3
    rig_axes = F.plot_rig(rec).axes
    assert rig_axes[0].name == "3d"


def test_loader_refuses_the_linear_mpc_on_a_rigid_rig(tmp_path):
    """The refusal from reset is a config error at load (exit 2), naming the controller."""
    from study.schemas.study import load_study
    from study.schemas.yamlio import ConfigError

    f = tmp_path / "lin.yaml"
    f.write_text(
        "name: lin\nscenario:\n  rig: cogiro\n"
        "  reference: {kind: constant, position: [0, 0, 2.264, 0, 0, 0]}\n  duration: 0.1\n"
        "controllers:\n  - {name: mpc_linear, label: MPC}\n"
    )
    with pytest.raises(ConfigError, match="rigid platform") as err:
        load_study(f)
    assert "controllers[0]" in str(err.value)
