"""The envelope controller (paper Section III): closed forms, invariants along real runs, limits.

Checks are against independent computations: finite differences of the transformation (17),
the Lyapunov derivative's closed form (A.11)-(A.14), Remark 2 / Lemma 1 bounds, and the
equilibrium of the printed (19) solved with a root finder.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.optimize import brentq

from controllers.base import ControlContext, Observation
from controllers.envelope import (
    EnvelopeController,
    EnvelopeParams,
    error_of_z1,
    partials,
    violation_summary,
    z1_of_error,
)
from controllers.envelope_presets import paper_params
from controllers.registry import resolve
from plants import BoxLimit, Constant, Limits, RefSample, Rig, make_rig
from study import check_controller
from study.loop import simulate
from study.runs.tasks import run_scenario
from study.schemas.scenario import ConfigError, load_scenario, validate_scenario

CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "section4a"
H = 1e-3  # control period of every run here (s)


@cache
def run_config(name: str, duration: float):
    """Run a Section IV-A scenario file, shortened to ``duration`` s (cached per session)."""
    scenario, _ = load_scenario(CONFIGS / f"{name}.yaml")
    return run_scenario(scenario.model_copy(update={"duration": duration, "signals": "all"}))


# Limited runs: (config, duration s, DOF index of the limited axis). Long enough for the limit to
# stop binding and the envelope to contract back.
LIMITED = [
    ("one_cable_limit1", 8.0, 0),
    ("one_cable_limit2", 10.0, 0),
    ("two_cable_zbox", 10.0, 1),
    ("four_cable_zbox_feasible", 18.0, 1),
]


# ---------------------------------------------------------------------------- closed forms
def _inside_samples(n=400, seed=1):
    rng = np.random.default_rng(seed)
    Lm = rng.uniform(0.01, 2.0, n)
    Lp = rng.uniform(0.01, 2.0, n)
    theta = rng.uniform(-1.35, 1.35, n)  # away from +-pi/2, where finite differences lose digits
    phi = 0.5 * (Lp - Lm) + (Lp + Lm) * theta / np.pi
    return phi, Lm, Lp


def test_partials_match_finite_differences():
    phi, Lm, Lp = _inside_samples()
    z1 = z1_of_error(phi, Lm, Lp)
    Zphi, Zm, Zp = partials(z1, phi, Lm, Lp)
    d = 1e-6 * (Lp + Lm)

    def fd(f):
        return (f(d) - f(-d)) / (2 * d)

    np.testing.assert_allclose(Zphi, fd(lambda e: z1_of_error(phi + e, Lm, Lp)), rtol=1e-6)
    np.testing.assert_allclose(Zm, fd(lambda e: z1_of_error(phi, Lm + e, Lp)), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(Zp, fd(lambda e: z1_of_error(phi, Lm, Lp + e)), rtol=1e-6, atol=1e-9)
    assert np.all(Zphi > 0) and np.all(Zm > 0) and np.all(Zp < 0)


def test_printed_partials_a1_a3_agree():
    # The paper's unsimplified (A.1)-(A.3), typed from the text, against the simplified forms.
    phi, Lm, Lp = _inside_samples(seed=2)
    S = Lm + Lp
    arg = (2 * np.pi * phi + np.pi * (Lm - Lp)) / (2 * S)
    t2 = np.tan(arg) ** 2 + 1
    a1 = 2 * np.pi * t2 / (2 * S)
    a2 = t2 * (np.pi / (2 * S) - 2 * (2 * np.pi * phi + np.pi * (Lm - Lp)) / (2 * S) ** 2)
    a3 = -t2 * (np.pi / (2 * S) + 2 * (2 * np.pi * phi + np.pi * (Lm - Lp)) / (2 * S) ** 2)
    Zphi, Zm, Zp = partials(z1_of_error(phi, Lm, Lp), phi, Lm, Lp)
    np.testing.assert_allclose(Zphi, a1, rtol=1e-12)
    np.testing.assert_allclose(Zm, a2, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(Zp, a3, rtol=1e-9, atol=1e-12)


def test_transformation_17_round_trip_and_bounds():
    phi, Lm, Lp = _inside_samples(seed=3)
    z1 = z1_of_error(phi, Lm, Lp)
    np.testing.assert_allclose(error_of_z1(z1, Lm, Lp), phi, rtol=0, atol=1e-12)
    z = np.linspace(-1e3, 1e3, 101)
    np.testing.assert_allclose(z1_of_error(error_of_z1(z, 0.3, 0.1), 0.3, 0.1), z, rtol=1e-7)
    # (17) maps the whole real line into the envelope (18), z1 = 0 onto its centre.
    big = error_of_z1(np.array([-1e12, 0.0, 1e12]), 0.3, 0.1)
    np.testing.assert_allclose(big, [-0.3, -0.1, 0.1], atol=1e-12)


def test_simplified_coefficients_of_the_law():
    # The spec's bounded forms of the terms of (14), (15) and ubar, from the partials.
    phi, Lm, Lp = _inside_samples(seed=4)
    D = Lm + Lp
    Zphi, Zm, Zp = partials(z1_of_error(phi, Lm, Lp), phi, Lm, Lp)
    np.testing.assert_allclose(Zphi / Zm, D / (Lp - phi), rtol=1e-10)  # (14)
    np.testing.assert_allclose(-Zphi / Zp, D / (phi + Lm), rtol=1e-10)  # (15)
    np.testing.assert_allclose(
        (Zp + Zm) / Zphi, ((Lp - phi) - (phi + Lm)) / D, rtol=1e-9, atol=1e-12
    )


# ---------------------------------------------------------------------------- parameters
def test_presets_fill_unset_parameters_and_overrides_win():
    p = EnvelopeParams(preset="two_cable")
    assert p.bB == [0.04, 0.06] and p.lam1_plus == 20.0 and p.d1 == 500.0
    assert p.per_dof(2)["bB"].tolist() == [0.04, 0.06]
    q = EnvelopeParams(preset="two_cable", d1=50.0, bB=0.1)
    assert q.d1 == 50.0 and q.bB == 0.1 and q.eps == 0.01
    assert EnvelopeParams().model_dump(include=set(paper_params("one_cable"))) == paper_params(
        "one_cable"
    )


@pytest.mark.parametrize(
    "bad",
    [
        {"gam": 1.5},
        {"gam": 0.0},
        {"eps": 0.0},
        {"eps": -0.01},
        {"bB": 0.0},
        {"lam1_plus": [2.0, -1.0]},
        {"d1": float("nan")},
        {"xi": float("inf")},
        {"bA": [0.3, 0.3], "bB": [0.1, 0.1, 0.1]},
        {"preset": "six_cable"},
        {"lam1": 2.0},
    ],
)
def test_bad_parameters_are_clear_errors(bad):
    with pytest.raises(ValidationError):
        EnvelopeParams(**bad)


def test_bad_parameter_in_a_scenario_names_its_key():
    data = {
        "rig": "one_cable",
        "reference": {"kind": "constant", "position": 1.0},
        "controller": {"name": "envelope", "params": {"preset": "one_cable", "gam": 2.0}},
        "duration": 0.1,
    }
    scenario = validate_scenario(data)
    with pytest.raises(ConfigError, match="gam"):
        scenario.build()


def test_per_dof_length_must_match_the_rig():
    c = EnvelopeController(preset="two_cable")  # lists of 2
    with pytest.raises(ValueError, match="bA"):
        simulate(make_rig("one_cable"), None, c, Constant([1.0]), 0.01)


def test_passes_the_conformance_check_and_is_registered():
    assert resolve("envelope") is EnvelopeController
    check_controller(EnvelopeController)


# ---------------------------------------------------------------------------- vectorised law
def _step_sequence(ctrl, rig, obs_seq):
    ctrl.reset(ControlContext(rig, Limits(), Constant(np.zeros(rig.n_dof)), H, 1.0))
    return [ctrl.step(o) for o in obs_seq]


def test_all_dof_in_one_step_equals_one_controller_per_dof():
    # A 2-DOF controller with per-DOF parameters against two 1-DOF controllers, on the same
    # observations, with saturation (delivered != commanded) so the envelopes move.
    rng = np.random.default_rng(5)
    two = make_rig("two_cable")
    rig_x = Rig("x", anchors=[[2.0]], mass=3.0, gravity=0.0, dof_names=("x",))
    rig_z = Rig("z", anchors=[[2.0]], mass=3.0, gravity=9.8, dof_names=("z",))
    params = dict(preset="two_cable", d1=[500.0, 40.0], lam2_minus=[2.0, 3.0], gam=[0.75, 0.9])
    K = 300
    t = np.arange(K) * H
    p = 0.02 * np.sin(np.outer(t, [3.0, 5.0])) + [0.0, 0.8]
    v = 0.02 * np.cos(np.outer(t, [3.0, 5.0])) * [3.0, 5.0]
    ref_p = np.tile([0.0, 0.8], (K, 1))
    w_app = rng.uniform([-2.0, 28.0], [2.0, 30.0], (K, 2))

    def obs(k, cols):
        wa = np.full(len(cols), np.nan) if k == 0 else w_app[k, cols]
        ref = RefSample(ref_p[k, cols], 0.1 * ref_p[k, cols], 0.0 * ref_p[k, cols])
        return Observation(k, t[k], p[k, cols], v[k, cols], ref, wa, np.full(2, np.nan))

    both = _step_sequence(EnvelopeController(params), two, [obs(k, [0, 1]) for k in range(K)])
    for i, rig in ((0, rig_x), (1, rig_z)):
        one = {
            key: (val[i] if isinstance(val, list) else val)
            for key, val in params.items()
            if key != "preset"
        }
        one.update(
            {
                k: (v_[i] if isinstance(v_, list) else v_)
                for k, v_ in paper_params("two_cable").items()
                if k not in one
            }
        )
        single = _step_sequence(EnvelopeController(one), rig, [obs(k, [i]) for k in range(K)])
        np.testing.assert_allclose(
            [c.value[i] for c in both], [c.value[0] for c in single], rtol=1e-12, atol=1e-9
        )
        for name in ("g1m", "g1p", "z1", "z2", "env_lower"):
            np.testing.assert_allclose(
                [c.signals[name][i] for c in both],
                [c.signals[name][0] for c in single],
                rtol=1e-12,
                atol=1e-15,
            )
    assert max(c.signals["g1m"].max() + c.signals["g1p"].max() for c in both) > 1e-3


# ---------------------------------------------------------------------------- real runs
def test_unlimited_one_cable_tracks_within_a_millimetre():
    rec = run_config("one_cable_nolimit", 5.0)
    assert rec.status == "ok"
    assert np.abs(rec.error).max() < 1e-3  # paper: 3e-4 m
    assert abs(np.nanmax(rec.tension) - 5.7) < 0.05  # paper: 5.7 N, the reference's check
    s = rec.signals
    assert np.all(s["violation"] == 0)
    # No limit: the variable envelopes stay (numerically) zero and the bounds are rho.
    np.testing.assert_allclose(s["env_upper"][:, 0], s["rho"][:, 0], atol=1e-12)
    np.testing.assert_allclose(rec.env_upper[:, 0], s["rho"][:, 0], atol=1e-12)


@pytest.mark.parametrize("name,duration,dof", LIMITED)
def test_limited_runs_keep_the_error_inside_a_widening_envelope(name, duration, dof):
    rec = run_config(name, duration)
    assert rec.status == "ok", rec.message
    s = rec.signals
    err = rec.error  # period == dt: control rows align with plant rows
    assert violation_summary(rec).count == 0
    assert np.all(rec.ctrl_status == "ok")
    assert np.all((s["env_lower"] < err) & (err < s["env_upper"]))
    active = rec.limit_active[:, dof]
    assert active.sum() > 500  # the limit binds for a good part of the run (>= 0.5 s)
    # While the limit binds, the envelope widens well beyond the inherent one ...
    widen = np.maximum(s["g1m"], s["g1p"])[:, dof]
    assert widen[active].max() > 1.5 * np.abs(err[:, dof]).max()
    assert np.abs(err[:, dof]).max() > 0.05
    # ... and after it stops binding, it contracts back to the inherent envelope.
    t_last = rec.t[active].max()
    assert rec.t[-1] - t_last > 3.0
    assert widen[-1] < 2e-3 * widen.max()
    np.testing.assert_allclose(-s["env_lower"][-1, dof], s["rho"][-1, dof], atol=2e-3)
    np.testing.assert_allclose(s["env_upper"][-1, dof], s["rho"][-1, dof], atol=2e-3)
    assert abs(err[-1, dof]) < 1e-3


def test_limit2_error_reaches_the_paper_order():
    rec = run_config("one_cable_limit2", 10.0)
    assert 0.6 < np.abs(rec.error).max() < 1.2  # paper: 0.89 m


def test_both_sides_of_the_envelope_move_on_the_four_cable_rig():
    s = run_config("four_cable_zbox_feasible", 18.0).signals
    assert s["g1m"][:, 1].max() > 0.1 and s["g1p"][:, 1].max() > 0.01


@pytest.mark.parametrize("name,duration,dof", LIMITED + [("four_cable_zbox_printed", 5.0, 1)])
def test_variable_envelope_invariants(name, duration, dof):
    rec = run_config(name, duration)
    s = rec.signals
    P = EnvelopeParams.model_validate(rec.meta["controller"]["params"]).per_dof(rec.x.shape[1])
    for key in ("g1m", "g2m", "g1p", "g2p"):
        assert np.all(s[key] >= 0.0), key  # Remark 2
    # Lemma 1 with |u - v| <= u_c up to each step: g1 <= u_c / (lam1 lam2), g2 <= u_c / lam2.
    v = rec.w_applied / rec.meta["rig"]["mass"]
    uc_m = np.maximum.accumulate(np.maximum(s["u"] - v, 0.0), axis=0)
    uc_p = np.maximum.accumulate(np.maximum(v - s["u"], 0.0), axis=0)
    tol = 1e-12
    assert np.all(s["g2m"] <= uc_m / P["lam2_minus"] * (1 + 1e-12) + tol)
    assert np.all(s["g2p"] <= uc_p / P["lam2_plus"] * (1 + 1e-12) + tol)
    assert np.all(s["g1m"] <= uc_m / (P["lam1_minus"] * P["lam2_minus"]) * (1 + 1e-12) + tol)
    assert np.all(s["g1p"] <= uc_p / (P["lam1_plus"] * P["lam2_plus"]) * (1 + 1e-12) + tol)
    assert uc_m[-1, dof] > 0  # the bound is not vacuous: the limit did bind


def test_printed_four_cable_box_sinks_inside_the_envelope():
    rec = run_config("four_cable_zbox_printed", 5.0)
    s = rec.signals
    assert rec.status == "ok" and violation_summary(rec).count == 0
    assert rec.limit_active[:, 1].all()  # u_max < weight: binding from the first step
    assert rec.error[-1, 1] < -0.2  # sinking ...
    assert np.all(s["env_lower"][:, 1] < rec.error[:, 1])  # ... inside the widening envelope


def test_lyapunov_derivative_matches_its_closed_form_when_unsaturated():
    rec = run_config("one_cable_nolimit", 5.0)
    s = rec.signals
    P = EnvelopeParams.model_validate(rec.meta["controller"]["params"]).per_dof(1)
    z1, z2 = s["z1"][:, 0], s["z2"][:, 0]
    D = (s["env_upper"] - s["env_lower"])[:, 0]
    phi2 = (s["w_f"] - s["ubar"])[:, 0]  # filter error
    gam = P["gam"][0]
    dissip = (
        P["d1"][0] * z1**2
        + P["s1"][0] * np.abs(z1) ** (gam + 1)
        + P["d2"][0] * z2**2
        + P["s2"][0] * np.abs(z2) ** (gam + 1)
    )
    cross = np.pi * (1 + z1**2) / D * z1 * phi2
    closed = cross - dissip  # (A.11)-(A.14) with v = u
    V = 0.5 * (z1**2 + z2**2)
    dV = (V[2:] - V[:-2]) / (2 * H)
    settled = rec.t_ctrl[1:-1] > 0.1  # the filter starts at ubar; give it 10 eps
    scale = np.abs(closed[1:-1][settled]).max()
    assert scale > 1e-5  # the reference moves: V' is not trivially zero
    np.testing.assert_allclose(dV[settled], closed[1:-1][settled], rtol=0, atol=0.02 * scale)
    # Where the filter-error term is negligible, V does not increase.
    quiet = settled & (np.abs(cross[1:-1]) < 0.1 * dissip[1:-1])
    assert quiet.sum() > 50
    assert np.all(dV[quiet] <= 1e-3 * scale)


def _printed19_equilibrium(D: float, p: dict) -> float:
    """Steady error of the printed (19) holding a point: u = 0 must balance g (rho' = 0)."""
    g, gam = 9.8, p["gam"]

    def sp(x):
        return np.sign(x) * abs(x) ** gam

    def residual(z1):  # with x2 = 0, g = 0, w_f = ubar: z2 = -ubar
        s = 1 + z1 * z1
        z2 = D / (np.pi * s) * (p["d1"] * z1 + p["s1"] * sp(z1))
        return g + np.pi * s / D * z1 + p["d2"] * z2 + p["s2"] * sp(z2)

    return float(D / np.pi * np.arctan(brentq(residual, -1e3, 0.0)))


def test_printed_19_without_gravity_compensation_sags():
    rig, ref = make_rig("one_cable"), Constant([1.0])
    comp = simulate(rig, None, EnvelopeController(preset="one_cable"), ref, 8.0, signals="all")
    sag = simulate(
        rig,
        None,
        EnvelopeController(preset="one_cable", compensate_gravity=False),
        ref,
        8.0,
        signals="all",
    )
    assert np.abs(comp.error).max() < 1e-9
    # At rest on the target the printed law asks for nothing: the cable is slack at t = 0.
    assert abs(sag.w_cmd[0, 0]) < 1e-12 and sag.tension[0, 0] == 0.0
    assert sag.error.min() < -0.05  # it drops before the feedback catches it
    D = 2 * sag.signals["rho"][-1, 0]
    expect = _printed19_equilibrium(D, paper_params("one_cable"))
    assert -0.01 < expect < -0.002  # millimetres
    np.testing.assert_allclose(sag.error[-1, 0], expect, rtol=1e-3)


# ---------------------------------------------------------------------------- violations
def test_violation_is_detected_clamped_and_recorded():
    rig = make_rig("one_cable")
    c = EnvelopeController(preset="one_cable")
    c.reset(ControlContext(rig, Limits(), Constant([1.0]), H, 1.0))
    nan = np.full(1, np.nan)
    ref = RefSample(np.array([1.0]), np.zeros(1), np.zeros(1))
    cmd = c.step(Observation(0, 0.0, np.array([1.5]), np.zeros(1), ref, nan, nan))
    # phi = 0.5 m, Lp = bA + bB = 0.36 m: 0.14 m outside the upper bound.
    assert cmd.status == "violation"
    assert cmd.signals["violation"][0] == 1.0 and cmd.signals["clamped"][0] == 1.0
    np.testing.assert_allclose(cmd.signals["excess"], [0.14], rtol=1e-12)
    np.testing.assert_allclose(cmd.signals["z1"], np.tan(np.pi / 2 * (1 - 1e-3)), rtol=1e-9)
    assert np.all(np.isfinite(cmd.value)) and cmd.value[0] < 0  # pulls back down (hard)
    s = c.violations
    assert (s.count, s.first_time, s.first_dof) == (1, 0.0, "z")
    assert s.worst_excess == pytest.approx(0.14)
    ok = c.step(Observation(1, H, np.array([1.0]), np.zeros(1), ref, np.array([0.0]), nan))
    assert ok.status == "ok" and c.violations.count == 1


def test_violation_in_a_run_is_counted_and_the_run_goes_on():
    # Start 0.5 m below the target: outside the initial envelope (0.36 m) on the lower side.
    # The law has no answer there (that is what a violation means): the clamp only keeps its
    # output finite so the loop can go on; what follows is recorded, not rescued.
    rig = make_rig("one_cable")
    limits = Limits(box=BoxLimit([-np.inf], [5.2]))
    c = EnvelopeController(preset="one_cable")
    rec = simulate(rig, limits, c, Constant([1.5]), 1.0, x0=np.array([1.0, 0.0]), signals="all")
    # The loop turns the controller's "violation" steps into the run status; a run that goes
    # on to diverge is reported as diverged. Never a controller error.
    assert rec.status in ("envelope_violation", "diverged")
    if rec.status == "envelope_violation":
        assert "violation" in rec.message
    assert len(rec.t) > 500 and np.all(np.isfinite(rec.w_cmd))
    summary = violation_summary(rec)
    assert summary.count == c.violations.count >= 1
    np.testing.assert_array_equal(summary.per_dof, c.violations.per_dof)
    assert summary.first_time == 0.0 and summary.first_dof == "z"
    assert summary.worst_excess == pytest.approx(c.violations.worst_excess)
    assert summary.worst_excess >= 0.14 - 1e-12
    flagged = rec.signals["violation"][:, 0] > 0
    assert np.all(rec.ctrl_status[flagged] == "violation")
    assert np.all(rec.ctrl_status[~flagged] == "ok")


def test_control_period_too_long_for_the_filter_is_a_clear_error():
    c = EnvelopeController(preset="one_cable")  # eps = 0.01 s
    with pytest.raises(ValueError, match="too long"):
        simulate(make_rig("one_cable"), None, c, Constant([1.0]), 0.1, period=0.02)
