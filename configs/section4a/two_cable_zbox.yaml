# Section IV-A, two-cable rig, the paper's z box 28.9 N <= w_z <= 29.42 N; x unlimited.
name: s4a_two_cable_zbox
description: two-cable rig, z box 28.9..29.42 N, envelope controller (paper's parameters)
rig: two_cable
limits:
  box:
    lower: [null, 28.9]    # N; null = x unlimited, as in the paper's simulation
    upper: [null, 29.42]
# Reference (the paper prints none): x a 0.1 m, 0.2 Hz sinusoid about 0 (never limited),
# phased to start at rest at x = -0.1 m (a start in motion would kick the platform at t = 0);
# z a rest-to-rest quintic lift of 0.1 m from the hover height 0.78 m (where each cable carries
# the paper's 23.4 N) over t = 1 .. 3 s (peak 0.14 m/s^2), then hold to 12 s. The printed box
# leaves 0.02 N above the 29.4 N weight, i.e. 0.0067 m/s^2 upward, so the upper bound binds
# through the lift, and the lower one (-0.17 m/s^2) while the platform brakes as it catches up;
# the z error grows to ~0.09 m (the paper's experiment: 0.097 m). The reference only lifts:
# braking a descent needs upward acceleration, and at 0.0067 m/s^2 a descent that binds the
# lower limit overshoots further than the frame allows (tried: the platform reached the floor).
reference:
  kind: stack
  parts:
    - {kind: sinusoid, offset: 0.0, amplitude: 0.1, frequency: 0.2, phase: -1.5707963267948966}  # x: m, m, Hz, rad
    - {kind: quintic, start: 0.78, end: 0.88, t0: 1.0, t1: 3.0}      # z: m, s
controller:
  name: envelope
  params: {preset: two_cable}
duration: 12.0
dt: 0.001
