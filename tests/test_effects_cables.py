"""Elastic cables and the winch drive (issue 16), standalone and through the loop.

Checked against independent computations: the rigid-cable winch in closed form, free flight
while slack, the force tracker's equilibria on a fixed platform, and the plant's momentum
balance with the tensions the drive reports.
"""

import numpy as np
import pytest

from plants import Schedule, one_cable, two_cable
from plants.cables import ElasticCable, SlackLog
from plants.winch import Winch, WinchDrive
from study.runs.tasks import run_scenario
from study.schemas.scenario import validate_scenario
from study.schemas.yamlio import load_yaml

R, J, B = 0.02, 5e-5, 1e-4


class TorqueDrive(WinchDrive):
    """The drive with the motor at a constant torque (the force tracker bypassed)."""

    tau = 0.12

    def motor_torque(self, t, tau_max, T_cmd, T, w, integ):
        return np.full_like(T, self.tau), np.zeros_like(T)


def _run(drive, rig, x0, f_cmd, K, dt=1e-3):
    x = np.asarray(x0, float)
    drive.reset(rig, x, K)
    xs = [x]
    for k in range(K):
        x, _ = drive.step(k, k * dt, dt, np.atleast_1d(f_cmd(k * dt)), x)
        xs.append(x)
    return np.array(xs)


def test_tension_only_when_taut():
    c = ElasticCable(1e4, 10.0)
    L0 = np.array([1.0, 1.0, 1.0, 1.0])
    length = np.array([1.001, 0.999, 1.001, 1.0])
    rate = np.array([0.0, 0.0, -2.0, 0.0])  # the third is stretched but shortening fast
    T, slack = c.tension(length, rate, L0, np.zeros(4))
    np.testing.assert_allclose(T[0], 1e4 * 0.001)
    assert T[1] == 0 and T[2] == 0 and T[3] == 0  # slack, pushing by damping, just unstretched
    np.testing.assert_array_equal(slack, [False, True, True, True])
    np.testing.assert_allclose(c.stretch_for(np.array([10.0]), np.array([1.0])), 1 / 1.001)


def test_slack_log_counts_episodes_and_time():
    log = SlackLog(2)
    for flags in ([0, 1], [1, 1], [0, 0], [1, 0], [1, 0]):
        log.add(np.array(flags, bool), 0.1)
    np.testing.assert_allclose(log.time, [0.3, 0.2])
    np.testing.assert_array_equal(log.count, [2, 1])


def test_stiff_elastic_cable_converges_to_the_rigid_cable():
    # Rigid cable on the one-cable rig: the drum turns with the platform (r w = z'), so
    # (m + J / r^2) z'' = tau / r - b z' / r^2 - m g, solved in closed form from rest.
    rig, tau = one_cable(), TorqueDrive.tau
    M = rig.mass + J / R**2
    A, Bc = (tau / R - rig.weight) / M, B / (R**2 * M)
    T0 = (tau - J * A / R) / R  # the rigid cable's tension at t = 0+
    t = np.arange(301) * 1e-3
    z_rigid = 1.0 + A / Bc * t - A / Bc**2 * (1 - np.exp(-Bc * t))
    errors = []
    for EA in (1e3, 1e4, 1e5, 1e6):
        d = TorqueDrive(Winch(R, J, torque_max=1.0, viscous=B), ElasticCable(EA, 5.0))
        z = _run(d, rig, [1.0, 0.0], lambda t: T0, 300)[:, 0]
        errors.append(np.abs(z - z_rigid).max())
    errors = np.array(errors)
    assert np.all(errors[1:] < errors[:-1] / 5)  # first order in 1 / EA
    assert errors[-1] < 1e-6
    assert np.ptp(z_rigid) > 0.05  # the platform moved


def test_slack_is_detected_when_the_cable_would_push_and_the_platform_flies_free():
    # Thrown up at 2 m/s: the winch (torque-limited) cannot reel in 100 rad/s at once, so a
    # rigid cable would have to push; the elastic one goes slack and the platform is ballistic.
    rig = one_cable()
    d = WinchDrive(Winch(R, J, torque_max=0.15), ElasticCable(2e4, 20.0))
    xs = _run(d, rig, [1.0, 2.0], lambda t: rig.weight, 400)
    rec = d.recorded()
    slack = rec["slack"][:, 0]
    assert slack.any()
    s = d.summary()
    assert s["slack_count"][0] >= 1 and s["slack_time"][0] > 0.01
    assert np.all(rec["cable_tension"] >= 0)
    whole = np.flatnonzero(rec["cable_tension"][:, 0] == 0.0)  # slack over the whole step
    assert whole.size > 10
    np.testing.assert_allclose(xs[whole + 1, 1] - xs[whole, 1], -9.8e-3, rtol=1e-9)


def _fixed_platform():
    # A platform too heavy to move and no gravity: the tracker against a still cable.
    return one_cable(mass=1e12, gravity=0.0)


def test_force_tracker_reaches_a_tension_within_its_torque_limit():
    rig = _fixed_platform()
    w = Winch(R, J, torque_max=0.3, viscous=B, coulomb=0.005)
    d = WinchDrive(w, ElasticCable(2e4, 20.0))
    _run(d, rig, [1.0, 0.0], lambda t: 4.0 if t < 0.05 else 7.0, 500)
    T = d.recorded()["cable_tension"][:, 0]
    assert abs(T[-1] - 7.0) < 1e-6
    assert abs(T[40] - 4.0) < 1e-9  # held at the pre-tension before the step
    ti = d.recorded()["torque_index"][-1, 0]
    np.testing.assert_allclose(ti, 100 * 7.0 * R / 1.01, rtol=1e-6)  # r T at rest


def test_force_tracker_saturates_at_its_torque_limit():
    rig = _fixed_platform()
    tau_max = 0.2  # caps the tension at tau_max / r = 10 N
    d = WinchDrive(Winch(R, J, torque_max=tau_max, viscous=B), ElasticCable(2e4, 20.0))
    _run(d, rig, [1.0, 0.0], lambda t: 5.0 if t < 0.05 else 20.0, 800)
    rec = d.recorded()
    assert abs(rec["cable_tension"][-1, 0] - tau_max / R) < 1e-3
    assert rec["motor_torque"][:, 0].max() <= tau_max + 1e-12
    np.testing.assert_allclose(rec["torque_index"][-1, 0], 100 * tau_max / 1.01, rtol=1e-6)


def test_battery_schedule_takes_the_torque_limit_down():
    rig = _fixed_platform()
    sched = Schedule([0.0, 0.2, 0.4], [0.2, 0.2, 0.15])
    d = WinchDrive(Winch(R, J, torque_max=sched, viscous=B), ElasticCable(2e4, 20.0))
    _run(d, rig, [1.0, 0.0], lambda t: 20.0, 700)
    T = d.recorded()["cable_tension"][:, 0]
    assert abs(T[190] - 10.0) < 1e-2 and abs(T[-1] - 7.5) < 1e-3


def _bench(duration, **effects):
    data, _ = load_yaml("configs/realism/one_cable_bench.yaml")
    data["duration"] = duration
    data["effects"].update(effects)
    return validate_scenario(data)


def test_drive_in_the_loop_delivers_what_the_plant_obeys():
    rec = run_scenario(_bench(0.3, disturbances=[{"kind": "constant", "force": 0.2}]))
    assert rec.status == "ok"
    assert rec.meta["loop"]["path"] == "compiled"  # the drive's kernel inside the loop
    for key in ("tension_cmd", "torque_index", "slack", "drum_rate", "obs_x"):
        assert key in rec.arrays
    # Momentum: over each plant step v gains ((mean tension) + f) dt / m - g dt, exactly
    # (RK4's weights are the ones the drive averages the tension with).
    dv = np.diff(rec.xdot[:, 0])
    expect = 1e-3 * ((rec.tension[:-1, 0] + 0.2) / 0.51 - 9.8)
    np.testing.assert_allclose(dv, expect, atol=1e-12)
    np.testing.assert_allclose(rec.w_applied, rec.tension)  # the vertical cable
    assert rec.meta["effects"]["slack"] == {"slack_time": [0.0], "slack_count": [0]}
    # The controller's model is a plain rig, not the driven plant.
    assert rec.meta["rig"]["drive"]["kind"] == "winch"


def test_compiled_drive_step_matches_the_numpy_reference():
    # Two cables, a torque limit that binds, a battery sag, a push that slackens a cable.
    rig = two_cable()
    sched = Schedule([0.0, 0.3], [0.5, 0.3])
    out = {}
    for compiled in (False, True):
        w = Winch(R, 2e-3, torque_max=sched, viscous=B, coulomb=0.005)  # a heavy drum
        d = WinchDrive(w, ElasticCable(2e4, 20.0), compiled=compiled)
        x = np.array([0.0, 0.78, 0.0, 0.0])
        d.reset(rig, x, 400)
        xs = []
        for k in range(400):
            f_ext = np.array([0.0, 300.0]) if 150 <= k < 170 else np.zeros(2)
            x, _ = d.step(k, k * 1e-3, 1e-3, np.array([23.4, 23.4 + 3 * (k > 50)]), x, f_ext)
            xs.append(x)
        out[compiled] = (np.array(xs), d.recorded(), d.summary())
    (xa, ra, sa), (xb, rb, sb) = out[False], out[True]
    np.testing.assert_allclose(xb, xa, rtol=1e-12, atol=1e-13)
    for key in ra:
        np.testing.assert_allclose(rb[key], ra[key], rtol=1e-10, atol=1e-11, err_msg=key)
    assert ra["slack"].any() and sa["slack_count"] == sb["slack_count"]
    np.testing.assert_allclose(sb["slack_time"], sa["slack_time"], rtol=1e-12)
    assert (ra["motor_torque"] >= 0.3 - 1e-9).any()  # the limit bound


@pytest.mark.parametrize("key", ["EA", "damping"])
def test_bad_cable_numbers_are_refused(key):
    with pytest.raises(ValueError, match=key):
        ElasticCable(**{"EA": 1e4, "damping": 1.0, key: -1.0})
