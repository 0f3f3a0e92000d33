# A small study: two PD tunings on the two-cable rig under the paper's z box (Section IV-A),
# swept over the upper bound of the box, with two noise seeds.
#   cdr-study run configs/examples/sweep_demo.yaml --jobs 2
#   cdr-study run configs/examples/sweep_demo.yaml --set scenario.duration=3.5 --out /tmp/demo
# 2 controllers x 2 box cases x 2 seeds = 8 runs; results in results/sweep_demo/.
name: sweep_demo
description: computed-torque PD, soft vs stiff, under the two-cable z box (printed vs relaxed)
scenario:
  rig: two_cable
  limits:
    box:
      lower: [null, 28.9]     # N; null = x unlimited, as in the paper's simulations
      upper: [null, 29.42]    # N; the weight is 3 kg * 9.8 = 29.4 N: 0.02 N of headroom
  reference:
    kind: stack
    parts:
      - {kind: sinusoid, offset: 0.0, amplitude: 0.1, frequency: 0.2}   # x: m, Hz
      - {kind: quintic, start: 0.78, end: 0.90, t0: 1.0, t1: 3.0}       # z: a 12 cm lift
  duration: 5.0               # s
  dt: 0.001                   # s, plant step (the PD runs at every plant step)
  noise: {position_std: 1.0e-4, velocity_std: 1.0e-3}   # m, m/s; 'seeds' below picks draws
controllers:
  - {name: pd, label: PD-soft, params: {kp: 100.0, kd: 20.0}}
  - {name: pd, label: PD-stiff, params: {kp: 900.0, kd: 60.0}}
sweep:
  cases:
    - {label: printed, set: {limits.box.upper: [null, 29.42]}}   # the paper's box
    - {label: relaxed, set: {limits.box.upper: [null, 31.0]}}    # room for the lift
  seeds: [0, 1]
metrics:
  band: 0.01                  # m: recovered when |error| is back within 1 cm
