# Section IV-B of the paper (envelope controller vs MPC on the two- and four-cable rigs).
# Placeholder until the envelope controller, the MPCs and the study runner land: one two-cable
# scenario with the paper's z box (28.9 N <= w_z <= 29.42 N) under the computed-torque PD.
name: section4b_preview
description: two-cable rig, paper's z box, computed-torque PD (placeholder for the IV-B study)
rig: two_cable
limits:
  box:
    lower: [null, 28.9]    # N; null = x unlimited, as in the paper's simulation
    upper: [null, 29.42]
reference:
  kind: stack
  parts:
    - {kind: sinusoid, offset: 0.0, amplitude: 0.1, frequency: 0.2}   # x, m / Hz
    - {kind: quintic, start: 0.78, end: 0.90, t0: 1.0, t1: 3.0}       # z: a 12 cm lift in 2 s
controller:
  name: pd
  params: {kp: 400.0, kd: 40.0}
duration: 8.0
dt: 0.001
