# Section IV-A, one-cable rig, Limit 2: u_max = 5.03 N (0.032 N above the 4.998 N weight:
# 0.063 m/s^2 of upward acceleration). Paper: the error reaches 0.89 m and the envelope still
# contains the trajectory.
name: s4a_one_cable_limit2
description: one-cable rig, Limit 2 (w_z <= 5.03 N), envelope controller
rig: one_cable
limits:
  box:
    lower: [null]
    upper: [5.03]    # N
# Reference (the paper prints none): a rest-to-rest quintic lift of 1.0 m, 0.5 -> 1.5 m over
# t = 1.0 .. 3.05 s, then hold. Chosen so that, unlimited, the peak cable force is the paper's
# 5.7 N (peak acceleration 5.77 * 1.0 / 2.05^2 = 1.37 m/s^2, 0.51 kg * (9.8 + 1.37) = 5.70 N),
# and so that under Limit 2 (0.032 N above the weight: 0.063 m/s^2 upward) the platform lags
# by ~0.89 m at the end of the lift, the paper's Limit 2 error. The hold (to 12 s) lets the
# limit stop binding and shows the envelope contracting back to the inherent one.
reference:
  kind: quintic
  start: 0.5
  end: 1.5
  t0: 1.0
  t1: 3.05
controller:
  name: envelope
  params: {preset: one_cable}
duration: 12.0
dt: 0.001
