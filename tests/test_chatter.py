"""Command chattering (study/runs/chatter.py) on closed-form commands: square waves, a sine."""

from __future__ import annotations

import numpy as np
import pytest

from study.core.record import Record
from study.runs.chatter import CHATTER_RATE, reversal_fraction, total_variation_rate
from study.runs.metrics import run_metrics

DT = 1e-3
MASS, G = 3.0, 9.8
WEIGHT = MASS * G


def record(w_cmd: np.ndarray, ratio: int = 1) -> Record:
    """A one-DOF (z) record commanding ``w_cmd`` (K,) N, a control step every ``ratio``
    plant steps (the command held between them, as the loop records it)."""
    w_cmd = np.asarray(w_cmd, float).reshape(-1, 1)
    K = w_cmd.shape[0]
    t = np.arange(K) * DT
    held = w_cmd[(np.arange(K) // ratio) * ratio]  # the value of the last control step
    J = len(range(0, K, ratio))
    arrays = {
        "t": t,
        "x": np.ones((K, 1)),
        "xd": np.ones((K, 1)),
        "w_cmd": held,
        "w_applied": held,
        "tension": held.copy(),
        "limit_active": np.zeros((K, 1), bool),
        "unreachable": np.zeros(K, bool),
        "t_ctrl": t[::ratio],
        "step_time": np.full(J, 1e-5),
    }
    meta = {"dt": DT, "rig": {"dof_names": ["z"], "mass": MASS, "gravity": G}}
    return Record(arrays, "ok", "", meta)


def test_a_square_wave_switching_every_control_step_chatters():
    K, A = 2000, 0.5 * WEIGHT
    k = np.arange(K)
    m = run_metrics(record(WEIGHT + A * (-1.0) ** k))
    # by hand: K - 1 increments of 2 A over K dt; every increment after the first reverses
    assert m["chatter_z"] == pytest.approx((K - 1) * 2 * A / (K * DT), rel=1e-12)
    assert m["chatter_reversals_z"] == pytest.approx((K - 2) / (K - 1), rel=1e-12)
    assert m["chatter"] == pytest.approx(m["chatter_z"] / WEIGHT, rel=1e-12)
    assert m["chatter"] > CHATTER_RATE and m["chattering"] == 1.0


def test_a_slow_square_wave_sampled_at_the_control_period():
    # 5 Hz, amplitude A, 2 s, control every 10 plant steps (10 ms): 20 half-periods of 0.1 s,
    # so 19 edges of 2 A each, each reversing the one before (18 reversals), over J = 200
    # control steps. Between edges the held command does not move: those steps are no reversal.
    K, ratio, A = 2000, 10, 2.0
    half = np.arange(K) // 100
    u = WEIGHT + A * np.where(half % 2 == 0, 1.0, -1.0)
    m = run_metrics(record(u, ratio=ratio))
    assert m["chatter_z"] == pytest.approx(19 * 2 * A / 2.0, rel=1e-12)  # 4 A f, less an edge
    J = 200
    assert m["chatter_reversals_z"] == pytest.approx(18 / (J - 1), rel=1e-12)
    assert m["chattering"] == 0.0


def test_a_smooth_sine_travels_4_a_f_and_reverses_at_its_extrema_only():
    K, A, f = 3000, 10 * WEIGHT, 1.0  # a large, fast, smooth command
    t = np.arange(K) * DT
    m = run_metrics(record(WEIGHT + A * np.sin(2 * np.pi * f * t)))
    # the samples hit every extremum (0.25 s apart): 3 periods of 4 A, less the last step's
    # missing rise from sin(2 pi f (K - 1) dt) back to 0, over K dt = 3 s
    tv = 12 * A - A * abs(np.sin(2 * np.pi * f * (K - 1) * DT))
    assert m["chatter_z"] == pytest.approx(tv / (K * DT), rel=1e-9)
    # extrema at 0.25, 0.75, ... s: 6 reversals in 3 s, of K - 1 increments
    assert m["chatter_reversals_z"] == pytest.approx(6 / (K - 1), rel=1e-12)
    # it travels 40 weights a second, but smoothly: not chattering
    assert m["chatter"] == pytest.approx(tv / (K * DT) / WEIGHT, rel=1e-9)
    assert m["chatter"] > CHATTER_RATE
    assert m["chattering"] == 0.0


def test_small_noise_reverses_often_but_does_not_travel_far():
    rng = np.random.default_rng(3)
    K = 5000
    u = WEIGHT + 1e-3 * rng.standard_normal(K)
    m = run_metrics(record(u))
    # increments of white noise n_k - n_(k-1) correlate at -1/2: P(flip) = 1/2 + asin(1/2)/pi
    assert m["chatter_reversals_z"] == pytest.approx(2 / 3, abs=0.02)
    assert m["chatter"] < 1.0 and m["chattering"] == 0.0


def test_a_held_command_with_rounding_does_not_reverse():
    u = np.full(1000, WEIGHT)
    u[1::2] += 4e-15  # the last bit of a recomputed hover force
    assert reversal_fraction(u[:, None])[0] == 0.0
    assert total_variation_rate(u[:, None], 1.0)[0] == pytest.approx(999 * 4e-15, rel=0.2)


def test_too_short_a_run_is_nan():
    m = run_metrics(record(np.full(2, WEIGHT)))
    assert np.isnan(m["chatter_reversals_z"]) and m["chattering"] == 0.0


def test_the_report_names_the_chattering_runs_only():
    from reports.summary import summarise

    def row(label, case, per, flag):
        return {
            "id": f"{label}-{case}",
            "label": label,
            "case": case,
            "rig": "two_cable",
            "status": "ok",
            "message": "",
            "wall_time": 1.0,
            "max_err_z": 0.01,
            "chatter": per,
            "chattering": flag,
        }

    rows = [row("ENV", "noisy", 23.3, 1.0), row("PD", "noisy", 2.6, 0.0)]
    rows += [row("LQR", "noisy", 17.4, 1.0), row("ENV", "clean", 0.09, 0.0)]
    text = [s for s in summarise(rows) if s.startswith("Command chattering")]
    assert len(text) == 1, summarise(rows)
    s = text[0]
    assert "in 2 runs: ENV (two_cable, noisy, 23.3 weights/s), LQR (two_cable, noisy" in s
    assert "PD" not in s and "clean" not in s
    assert f"more than {CHATTER_RATE:g} times the weight" in s
    assert not [x for x in summarise(rows[1:2]) if x.startswith("Command chattering")]
