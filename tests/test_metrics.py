"""Run metrics against closed forms, and the demand check against analytic intervals and an LP."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from plants import BoxLimit, Limits, Sinusoid, Stack, TensionLimit, four_cable, one_cable
from study.core.record import Record
from study.runs.metrics import demand_check, intervals, run_metrics
from study.runs.tasks import run_scenario

DT = 1e-3


def record(
    e,
    *,
    active=None,
    tension=None,
    w=None,
    signals=None,
    env=None,
    solve=None,
    mass=0.51,
    gravity=9.8,
    dof=("z",),
) -> Record:
    """A synthetic record with tracking error ``e`` (K, n) around a constant reference."""
    e = np.asarray(e, float)
    e = e.reshape(len(e), -1) if e.size else np.zeros((0, 1))
    K, n = e.shape
    xd = np.ones((K, n))
    arrays = {
        "t": np.arange(K) * DT,
        "x": xd + e,
        "xd": xd,
        "limit_active": np.zeros((K, n), bool) if active is None else active.reshape(K, n),
        "unreachable": np.zeros(K, bool),
        "env_lower": np.full((K, n), np.nan) if env is None else np.full((K, n), -env),
        "env_upper": np.full((K, n), np.nan) if env is None else np.full((K, n), env),
        "tension": np.full((K, 1), 5.0) if tension is None else tension.reshape(K, -1),
        "w_applied": np.full((K, n), mass * gravity) if w is None else w.reshape(K, n),
        "solve_time": np.full(K, 1e-5) if solve is None else solve,
    }
    for k, v in (signals or {}).items():
        arrays[f"sig_{k}"] = v
    meta = {"dt": DT, "rig": {"dof_names": list(dof), "mass": mass, "gravity": gravity}}
    return Record(arrays, "ok", "", meta)


def test_error_metrics_of_a_sine():
    A, f, periods = 0.02, 2.0, 3
    t = np.arange(int(periods / f / DT)) * DT
    m = run_metrics(record(A * np.sin(2 * np.pi * f * t)))
    assert m["max_err_z"] == pytest.approx(A, rel=1e-4)
    assert m["rms_err_z"] == pytest.approx(A / np.sqrt(2), rel=1e-9)  # exact on whole periods
    assert m["iae_z"] == pytest.approx(periods * 2 * A / (np.pi * f), rel=1e-4)
    assert m["t_end"] == pytest.approx(periods / f)


def test_limit_time_and_recovery_against_an_exponential():
    t = np.arange(4000) * DT
    tau, band = 0.2, 0.01
    e = np.where(t < 2.0, 0.05, 0.05 * np.exp(-(t - 2.0) / tau))
    active = (t >= 1.0) & (t < 2.0)
    m = run_metrics(record(e, active=active), band=band)
    assert m["limit_time_z"] == pytest.approx(1.0, abs=DT)
    assert m["limit_time"] == m["limit_time_z"]
    assert m["recovery_z"] == pytest.approx(tau * np.log(0.05 / band), abs=DT)
    # a release followed by a new binding before the return is superseded by the next one
    active2 = active | ((t >= 0.2) & (t < 0.3))
    assert run_metrics(record(e, active=active2), band=band)["recovery_z"] == m["recovery_z"]


@pytest.mark.parametrize(
    "case, expected",
    [
        ("never binds", np.nan),
        ("binds to the end", 0.0),  # back by the end of the run, which releases it
        ("never recovers", np.nan),
        ("already inside", 0.0),
    ],
)
def test_recovery_edge_cases(case, expected):
    t = np.arange(1000) * DT
    e = np.full_like(t, 0.05)
    active = (t > 0.2) & (t < 0.4)
    if case == "never binds":
        active[:] = False
    elif case == "binds to the end":
        active = t > 0.2
        e[t > 0.5] = 0.0
    elif case == "already inside":
        e[:] = 0.001
    got = run_metrics(record(e, active=active))["recovery_z"]
    assert (np.isnan(got) and np.isnan(expected)) or got == expected


def test_recovery_is_the_return_for_good_after_the_last_release():
    """By hand, on a 1 ms grid of 1 s: the limit binds on [0.1, 0.2) and [0.5, 0.6) s."""
    t = np.arange(1000) * DT
    active = ((t >= 0.1) & (t < 0.2)) | ((t >= 0.5) & (t < 0.6))
    # Out of the 10 mm band until 0.7 s (back 0.1 s after the last release at 0.6 s), and
    # briefly back in between: the return for good counts, not the first return.
    e = np.where(t < 0.7, 0.05, 0.0)
    e[(t >= 0.3) & (t < 0.4)] = 0.0
    m = run_metrics(record(e, active=active), band=0.01)
    assert m["settle_z"] == pytest.approx(0.7, abs=1e-9)
    assert m["recovery_z"] == pytest.approx(0.1, abs=1e-9)
    # Back for good at 0.45 s, before the last release (0.6 s): recovered, 0 (not "never").
    e2 = np.where(t < 0.45, 0.05, 0.0)
    m2 = run_metrics(record(e2, active=active), band=0.01)
    assert m2["settle_z"] == pytest.approx(0.45, abs=1e-9) and m2["recovery_z"] == 0.0
    # Out again after the release and back at 0.9 s: 0.3 s.
    e3 = e2.copy()
    e3[(t >= 0.65) & (t < 0.9)] = 0.02
    assert run_metrics(record(e3, active=active), band=0.01)["recovery_z"] == pytest.approx(0.3)


@pytest.mark.parametrize("seed", range(30))
def test_recovery_is_finite_whenever_the_limit_bound_and_the_error_is_back(seed):
    """Hand-made records of random bindings and errors: ``recovery`` is NaN exactly when the
    error is not back (``settle`` NaN) or the limit never binds, never else; and it is the
    part of ``settle`` after the last release."""
    rng = np.random.default_rng(seed)
    K = int(rng.integers(20, 600))
    t = np.arange(K) * DT
    active = np.repeat(rng.random(K // 10 + 1) < rng.uniform(0.0, 0.5), 10)[:K]
    e = np.repeat(rng.normal(0, 0.02, K // 7 + 1), 7)[:K]
    if rng.random() < 0.5:
        e[int(rng.integers(0, K)) :] = 0.0  # back for good somewhere
    m = run_metrics(record(e, active=active), band=0.01)
    settle, rec = m["settle_z"], m["recovery_z"]
    if not active.any():
        assert np.isnan(rec), seed
    elif np.isnan(settle):
        assert np.isnan(rec), seed
    else:
        assert np.isfinite(rec), (seed, settle)
        last = int(np.flatnonzero(active)[-1]) + 1
        release = t[last] if last < K else K * DT
        assert rec == pytest.approx(max(0.0, settle - release), abs=1e-12), seed


def test_tension_effort_envelope_and_solve_time():
    K = 2000
    t = np.arange(K) * DT
    om = 2 * np.pi * 1.5
    F = np.stack((10 + 2 * np.sin(om * t), np.full(K, 3.0)), axis=1)
    mass, g = 3.0, 9.8
    w = np.tile([0.5, mass * g + 1.0], (K, 1))
    e = np.zeros((K, 2))
    e[100:150, 1] = 0.03  # 50 steps outside a 2 cm envelope
    J = K
    viol = np.zeros((J, 2))
    viol[[3, 7, 9], 1] = 1.0
    viol[9, 0] = 1.0
    solve = np.linspace(1e-6, 1e-4, K)
    rec = record(
        e,
        tension=F,
        w=w,
        signals={"violation": viol},
        env=0.02,
        solve=solve,
        mass=mass,
        gravity=g,
        dof=("x", "z"),
    )
    m = run_metrics(rec)
    assert m["tension_max_1"] == pytest.approx(12.0, abs=1e-4)
    assert m["tension_mean_1"] == pytest.approx(10.0, abs=1e-9)  # 3 whole periods
    assert m["tension_max_2"] == m["tension_mean_2"] == 3.0
    assert m["tension_rate_max"] == pytest.approx(2 * om, rel=1e-3)
    T = K * DT
    assert m["effort"] == pytest.approx((0.25 + (mass * g + 1) ** 2) * T)
    assert m["effort_dyn"] == pytest.approx((0.25 + 1.0) * T)  # beyond holding the weight
    assert m["env_violations"] == 3 and m["env_violations_z"] == 3 and m["env_violations_x"] == 1
    assert m["env_outside_time"] == pytest.approx(50 * DT)
    assert m["solve_max"] == pytest.approx(1e-4)
    assert m["solve_median"] == pytest.approx(np.median(solve))


def _hover_record(rig, extra, old: bool = False) -> Record:
    """A rig's record at rest whose wrench is hover's (by hand: ``m g`` up the vertical
    translation z) plus ``extra`` (n_dof,) N (N m on an angle); ``old``: without ``g_vec``."""
    n, K = rig.n_dof, 500
    hover = np.zeros(n)
    hover[rig.dof_names.index("z")] = rig.mass * rig.gravity  # N, z up
    w = np.tile(hover + np.asarray(extra, float), (K, 1))
    rec = record(np.zeros((K, n)), w=w, mass=rig.mass, gravity=rig.gravity, dof=rig.dof_names)
    rec.meta["rig"] = rig.describe()
    if old:  # a record saved before the rig described its gravity vector
        del rec.meta["rig"]["g_vec"]
    return rec


def _rigs():
    from plants import two_cable
    from plants.rigid_presets import cogiro

    return {"cogiro": cogiro(), "two_cable": two_cable()}


@pytest.mark.parametrize("old", [False, True], ids=["g_vec", "old-record"])
@pytest.mark.parametrize("name", ["cogiro", "two_cable"])
def test_effort_dyn_of_a_hovering_platform_is_zero(name, old):
    # A 6-DOF rigid platform's last DOF is its yaw: gravity there would count hover's
    # (m g)^2 twice (on z, not cancelled, and on yaw), 2 (m g)^2 T instead of 0.
    rec = _hover_record(_rigs()[name], np.zeros(_rigs()[name].n_dof), old)
    m = run_metrics(rec)
    assert m["effort_dyn"] == pytest.approx(0.0, abs=1e-12)
    assert m["effort"] > 0


@pytest.mark.parametrize("old", [False, True], ids=["g_vec", "old-record"])
@pytest.mark.parametrize(
    ("name", "extra", "by_hand"),
    [
        # N on x, z and N m on psi beyond hover: 1^2 + 0.5^2 + 2^2
        ("cogiro", [1.0, 0.0, 0.5, 0.0, 0.0, 2.0], 5.25),
        # N on x and z beyond hover: 0.3^2 + 0.4^2
        ("two_cable", [0.3, -0.4], 0.25),
    ],
)
def test_effort_dyn_is_the_effort_beyond_hover(name, extra, by_hand, old):
    rec = _hover_record(_rigs()[name], extra, old)
    T = len(rec.t) * DT  # s
    assert run_metrics(rec)["effort_dyn"] == pytest.approx(by_hand * T, rel=1e-12)


def test_envelope_metrics_do_not_apply_without_an_envelope_and_empty_record_is_nan():
    rec = record(np.zeros(10))
    rec = Record(
        {k: v for k, v in rec.arrays.items() if not k.startswith("env_")}, "ok", "", rec.meta
    )
    m = run_metrics(rec)  # a controller that keeps no envelope (no env_lower/env_upper)
    assert np.isnan(m["env_violations"]) and np.isnan(m["env_outside_time"])
    m = run_metrics(record(np.zeros((0, 1))))
    assert np.isnan(m["max_err_z"]) and m["t_end"] == 0.0


def test_intervals():
    t = np.arange(6) * 0.5
    assert intervals(np.array([0, 1, 1, 0, 1, 1], bool), t, 0.5) == [(0.5, 1.5), (2.0, 3.0)]
    assert intervals(np.zeros(6, bool), t, 0.5) == []


# ---------------------------------------------------------------------------- demand check
def _sine_intervals(level, A, om, T):
    """Analytic intervals where ``sin(om t) < level`` (level in (-1, 0)) over [0, T)."""
    a = np.arcsin(-level)
    out, k = [], 0
    while (k * 2 * np.pi + np.pi + a) / om < T:
        out.append(((k * 2 * np.pi + np.pi + a) / om, (k * 2 * np.pi + 2 * np.pi - a) / om))
        k += 1
    return out


@pytest.mark.parametrize("kind", ["box", "tension"])
def test_demand_of_a_sine_against_an_upper_limit(kind):
    rig = one_cable()
    A, f, U, T = 0.1, 1.0, 6.0, 2.0
    om = 2 * np.pi * f
    ref = Sinusoid(1.0, A, f)
    limits = (
        Limits(box=BoxLimit([-np.inf], [U]))
        if kind == "box"
        else Limits(tension=TensionLimit(0.0, U, n_cables=1))
    )
    res = demand_check(rig, limits, ref, T, DT)
    # m (g - A om^2 sin) > U  <=>  sin < (g - U/m) / (A om^2)
    expect = _sine_intervals((rig.gravity - U / rig.mass) / (A * om**2), A, om, T)
    reason = "box_upper:z" if kind == "box" else "tension"
    got = [(i["start"], i["end"]) for i in res.intervals if i["reason"] == reason]
    assert len(got) == len(expect) == 2
    for (a, b), (c, d) in zip(got, expect, strict=True):
        assert a == pytest.approx(c, abs=1.5 * DT) and b == pytest.approx(d, abs=1.5 * DT)
    assert res.infeasible_time == pytest.approx(sum(d - c for c, d in expect), abs=4 * DT)
    assert res.to_json()["n_intervals"] == 2


def test_demand_cables_cannot_push():
    rig = one_cable()
    A, f = 0.3, 1.5  # A om^2 = 26.6 m/s^2 > g: the cable would have to push near the top
    om = 2 * np.pi * f
    res = demand_check(rig, None, Sinusoid(1.0, A, f), 1.0, DT)
    w_ff = rig.mass * (rig.gravity - A * om**2 * np.sin(om * res.t))
    np.testing.assert_allclose(res.w_ff[:, 0], w_ff, atol=1e-9)
    np.testing.assert_array_equal(res.tension_unreachable, w_ff < 0)
    assert not res.box_high.any() and not res.box_low.any()


def _lp_margin(W, w, lo, hi):
    """Largest s with W F = w, lo + s <= F <= hi - s (an independent LP, HiGHS)."""
    n, m = W.shape
    c = np.zeros(m + 1)
    c[-1] = -1.0
    A_eq = np.hstack((W, np.zeros((n, 1))))
    A_ub = np.vstack(
        (np.hstack((-np.eye(m), np.ones((m, 1)))), np.hstack((np.eye(m), np.ones((m, 1)))))
    )
    b_ub = np.concatenate((-lo, hi))
    res = linprog(
        c,
        A_ub=A_ub,
        b_ub=b_ub,
        A_eq=A_eq,
        b_eq=w,
        bounds=[(None, None)] * m + [(-100, 100)],
        method="highs",
    )
    assert res.status == 0
    return -res.fun


def test_demand_tension_reachability_matches_an_lp_on_the_four_cable_rig():
    rig = four_cable()
    ref = Stack((Sinusoid(0.0, 0.15, 0.8), Sinusoid(0.6, 0.1, 1.2)))
    cap = 28.0
    limits = Limits(tension=TensionLimit(0.0, cap, n_cables=4))
    dt, T = 0.005, 2.0
    res = demand_check(rig, limits, ref, T, dt)
    assert 0 < res.tension_unreachable.sum() < len(res.t)  # the cap binds some of the time
    sample = ref.sample(res.t)
    decided = 0
    for k in range(len(res.t)):
        W = rig.wrench_matrix(sample.p[k])
        lo, hi = np.full(4, rig.tension_min), np.full(4, cap)
        s = _lp_margin(W, res.w_ff[k], lo, hi)
        if abs(s) > 1e-4:  # leave out the few steps on the boundary
            decided += 1
            assert res.tension_unreachable[k] == (s < 0), (k, s)
    assert decided > 0.9 * len(res.t)


def test_fallbacks_and_not_ok_steps_are_counted():
    from controllers.mpc_linear import LinearMPC
    from plants import BoxLimit, Limits, Quintic, two_cable
    from study import simulate
    from study.runs.metrics import run_metrics

    box = Limits(box=BoxLimit([-5.0, 28.9], [5.0, 29.42]))
    ref = Quintic([0.0, 0.7], [0.05, 0.75], 0.0, 0.5)
    ok = run_metrics(simulate(two_cable(), box, LinearMPC(), ref, 0.3))
    assert ok["fallbacks"] == 0 and ok["ctrl_not_ok"] == 0
    bad = LinearMPC(formulation="sparse", solver="osqp", solver_options={"max_iter": 1})
    m = run_metrics(simulate(two_cable(), box, bad, ref, 0.3))
    assert m["fallbacks"] == 30 and m["ctrl_not_ok"] == 30


def test_settle_time_is_the_end_of_the_last_step_outside_the_band():
    from study.runs.metrics import _settle

    t = np.arange(10) * 0.1
    e = np.array([0, 0.02, 0.03, 0.0, 0.02, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert _settle(e, 0.01, t, 0.1) == pytest.approx(0.5)  # last outside at t = 0.4
    assert _settle(np.zeros(10), 0.01, t, 0.1) == 0.0
    assert np.isnan(_settle(np.r_[np.zeros(9), 0.5], 0.01, t, 0.1))


# ---------------------------------------------------------------------------- drive metrics
def test_slack_and_torque_index_metrics_of_a_hand_made_drive_record():
    K = 10
    rec = record(np.zeros(K), tension=np.full((K, 2), 5.0))
    slack = np.zeros((K, 2), bool)
    slack[0:2, 0] = True  # slack from the start: one episode, 2 steps
    slack[5:8, 0] = True  # a second one, 3 steps
    slack[6, 1] = True  # cable 2: one step, overlapping cable 1's second episode
    ti = np.zeros((K, 2))
    ti[:, 0] = [10, 50, 99.9, 100, 120, 80, 30, 0, -101, np.nan]  # NaN: a step not recorded
    ti[:, 1] = 40.0
    rec.arrays["slack"], rec.arrays["torque_index"] = slack, ti
    m = run_metrics(rec)
    assert m["slack_time_1"] == pytest.approx(5 * DT) and m["slack_count_1"] == 2
    assert m["slack_time_2"] == pytest.approx(DT) and m["slack_count_2"] == 1
    assert m["slack_time"] == pytest.approx(5 * DT)  # cable 2's step is inside cable 1's
    assert m["slack_count"] == 3
    assert m["torque_index_max_1"] == 120 and m["torque_index_max_2"] == 40
    assert m["torque_index_max"] == 120
    # 100, 120 and -101 (a motor braking at its rated torque) are at the rated line; 99.9 not
    assert m["torque_rated_time"] == pytest.approx(3 * DT)


def test_a_run_without_a_drive_has_no_drive_metrics():
    m = run_metrics(record(np.zeros(5)))
    assert not [k for k in m if k.startswith(("slack", "torque_index", "torque_rated"))]


def test_drive_metrics_of_a_bench_run_agree_with_the_drive_record():
    from study.schemas.scenario import load_yaml, validate_scenario

    data, _ = load_yaml("configs/realism/one_cable_bench.yaml")
    data["duration"] = 0.2
    rec = run_scenario(validate_scenario(data))
    m = run_metrics(rec)
    ti = rec.arrays["torque_index"][:, 0]
    assert m["torque_index_max_1"] == pytest.approx(np.nanmax(np.abs(ti)))
    assert m["torque_index_max_1"] == pytest.approx(
        100 * np.nanmax(np.abs(rec.arrays["motor_torque"][:, 0])) / 1.01
    )
    assert m["slack_time"] == rec.meta["effects"]["slack"]["slack_time"][0] == 0.0


@pytest.mark.parametrize("preset", ["one_cable", "two_cable", "four_cable", "four_floor"])
def test_demand_reachability_is_the_distributors_at_every_step(preset):
    # demand_check settles most steps by a batched solve: at every step its verdict must be
    # the actuator's own distributor's (the per-step reference), near the bounds too.
    from plants import Actuator, Schedule, two_cable

    if preset == "one_cable":
        rig, ref = one_cable(), Sinusoid(1.0, 0.3, 1.5)
    elif preset == "two_cable":
        rig, ref = two_cable(), Stack((Sinusoid(0.0, 0.4, 0.9), Sinusoid(0.7, 0.2, 1.3)))
    else:
        rig = four_cable()  # redundant: tensions nearest its 20 N preload
        ref = Stack((Sinusoid(0.0, 0.15, 0.8), Sinusoid(0.6, 0.1, 1.2)))
    m = rig.n_cables
    # A cap that moves in time, so that the bounds cross the tensions many times.
    weight = rig.mass * rig.gravity
    low = 0.7 if m < 4 else 0.3  # four cables share the weight
    cap = Schedule([0.0, 0.6, 1.2], [[low * weight] * m, [3.0 * weight] * m, [1.2 * weight] * m])
    floor = 0.3 * weight if preset == "four_floor" else 0.0  # a lower bound that binds too
    limits = Limits(tension=TensionLimit(floor, cap, n_cables=m))
    dt, T = 0.002, 1.8
    res = demand_check(rig, limits, ref, T, dt)
    act = Actuator(rig, limits)
    sample = ref.sample(res.t)
    expect = np.array(
        [
            not act.distributor.distribute(
                rig.wrench_matrix(sample.p[k], check=False), res.w_ff[k], *act.tension_bounds(t)
            ).reachable
            for k, t in enumerate(res.t)
        ]
    )
    assert 0 < expect.sum() < len(expect)  # both verdicts occur
    np.testing.assert_array_equal(res.tension_unreachable, expect)


# ---------------------------------------------------------------------------- angle bands
def _rigid_record(band_angle_errors: bool = True) -> Record:
    """A 6-DOF record (CoGiRo's rig description: which DOF are angles comes from it): the
    limit binds over [0.1, 0.3) s; after the release e_z falls linearly from 0.03 m and e_phi
    from 0.05 rad to zero over 0.5 s; e_x = 8 mm and e_theta = 0.015 rad throughout (inside
    their bands, 1 cm and 0.02 rad; e_theta is outside a band of 0.01 taken as metres)."""
    from plants.rigid_presets import cogiro

    t = np.arange(1000) * DT
    ramp = np.clip(1.0 - (t - 0.3) / 0.5, 0.0, 1.0)
    ramp[t < 0.3] = 1.0
    e = np.zeros((t.size, 6))
    e[:, 0] = 0.008
    e[:, 2] = 0.03 * ramp
    e[:, 3] = 0.05 * ramp
    e[:, 4] = 0.015
    active = np.zeros((t.size, 6), bool)
    active[(t >= 0.1) & (t < 0.3), 2] = True
    rec = record(e, active=active, dof=("x", "y", "z", "phi", "theta", "psi"))
    rig = cogiro().describe()
    rec.meta["rig"] = {**rig, "mass": rec.meta["rig"]["mass"], "gravity": 9.8}
    return rec


def test_angle_dofs_recover_within_the_radian_band():
    from reports.figures import recovery_instants

    rec = _rigid_record()
    m = run_metrics(rec, band=0.01, band_angle=0.02)
    # by hand: back inside when 0.05 (1 - s / 0.5) <= 0.02 (s = 0.3 s) and 0.03 (1 - s / 0.5)
    # <= 0.01 (s = 1/3 s), s after the release at 0.3 s
    assert m["recovery_phi"] == pytest.approx(0.3, abs=1.5 * DT)
    assert m["settle_phi"] == pytest.approx(0.6, abs=1.5 * DT)
    assert m["recovery_z"] == pytest.approx(1 / 3, abs=1.5 * DT)
    assert m["settle_z"] == pytest.approx(0.3 + 1 / 3, abs=1.5 * DT)
    # inside their own bands from the start: nothing to recover, settled at 0
    for d in ("x", "y", "theta", "psi"):
        assert m[f"recovery_{d}"] == 0.0 and m[f"settle_{d}"] == 0.0, d
    # the marks in the plots are the return for good (settle), where recovery ends; 0 where
    # the error never left the band (no line: "in band throughout")
    marks = recovery_instants(rec, 0.01, 0.02)
    assert marks[3] == pytest.approx(0.6, abs=1.5 * DT) == m["settle_phi"]
    assert marks[2] == pytest.approx(0.3 + 1 / 3, abs=1.5 * DT) == m["settle_z"]
    assert (marks[[0, 1, 4, 5]] == 0.0).all()
    # the angle band is the angles' only: a wider one moves phi's return, not z's
    wide = run_metrics(rec, band=0.01, band_angle=0.03)
    assert wide["recovery_phi"] == pytest.approx(0.2, abs=1.5 * DT)
    assert wide["recovery_z"] == m["recovery_z"]


def test_which_dofs_are_angles_comes_from_the_rigs_units():
    from study.core.bands import dof_bands, rotational

    rec = _rigid_record()
    assert rotational(rec.meta, 6).tolist() == [False] * 3 + [True] * 3
    # a rig listing its angle elsewhere (a planar x, z, theta platform) gets it there
    planar = {"rig": {"dof_names": ["x", "z", "theta"], "dof_units": ["m", "m", "rad"]}}
    assert dof_bands(planar, 3, 0.01, 0.02).tolist() == [0.01, 0.01, 0.02]
    # a point-mass rig's record carries no units: every DOF a position, columns as before
    pm = record(np.zeros((10, 2)), dof=("x", "z"))
    assert not rotational(pm.meta, 2).any()
    names = {k for k in run_metrics(pm) if k.startswith(("recovery", "settle"))}
    assert names == {"recovery_x", "recovery_z", "settle_x", "settle_z"}
