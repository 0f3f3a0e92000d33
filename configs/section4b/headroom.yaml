# Beyond the paper: the headroom map. The paper's boxes leave 0.02-0.2 N above the weight, so
# every controller sits on the bound and the Section IV-B comparison is decided in millimetres.
# Here the upward headroom of the box on the two-cable rig grows from the printed 0.02 N to
# 4 N (upper bound 29.42 .. 33.4 N over the 29.4 N weight; the lower bound stays at 28.9 N),
# against the MPC design: preview or not, 10 ms or 5 ms; ENV beside each. The report draws
# who wins on max error and on return time as a map over the headroom (docs/study.md reads it).
#   cdr-study run configs/section4b/headroom.yaml --jobs 2    # -> results/section4b_headroom/
# hold: wrench, the boxed-force model of the paper's simulations, under which the linear MPC's
# model is exact (configs/section4b.yaml shows what the tension hold adds).
# Size: 8 headrooms x 5 controllers = 40 runs of 9 s (docs/study.md has the wall time).
name: section4b_headroom
description: >-
  Headroom map: ENV against the linear MPC (preview or not, 10 / 5 ms) on the two-cable rig,
  upward box headroom 0.02 (printed) to 4 N, wrench hold
scenario:
  rig: two_cable
  hold: wrench
  limits:
    box:
      lower: [null, 28.9]    # N; x unlimited
      upper: [null, 29.42]   # N; swept below
  reference:                 # configs/section4a/two_cable_zbox.yaml
    kind: stack
    parts:
      - {kind: sinusoid, offset: 0.0, amplitude: 0.1, frequency: 0.2, phase: -1.5707963267948966}
      - {kind: quintic, start: 0.78, end: 0.88, t0: 1.0, t1: 3.0}
  duration: 9.0              # s
  dt: 0.001                  # s
controllers:
  - {name: envelope, label: ENV, params: {preset: two_cable}}
  - name: mpc_linear
    label: MPC
    params: &mpc {period: 0.01, horizon: 30, r: 0.01, formulation: condensed, solver: active_set}
  - {name: mpc_linear, label: MPC-np, params: {<<: *mpc, preview: false}}
  - name: mpc_linear
    label: MPC-5ms
    params: &mpc5 {<<: *mpc, period: 0.005, horizon: 60}
  - {name: mpc_linear, label: MPC-np-5ms, params: {<<: *mpc5, preview: false}}
sweep:
  grid:
    # N; headroom over the 29.4 N weight: 0.02 (printed), 0.05, 0.1, 0.2 (the four-cable
    # feasible variant's), 0.3, 0.45 (just above the lift's peak need, 3 kg x 0.14 m/s^2 =
    # 0.42 N), 1, 4
    limits.box.upper:
      - [null, 29.42]
      - [null, 29.45]
      - [null, 29.5]
      - [null, 29.6]
      - [null, 29.7]
      - [null, 29.85]
      - [null, 30.4]
      - [null, 33.4]
metrics:
  band: 0.01                 # m
claims:
  - name: MPC deviates further
    text: the MPC deviates further from the target than ENV (max |e_z|)
    metric: max_err_z
    subject: ENV
    against: ["MPC*"]
  - name: ENV returns sooner
    text: ENV is back within 1 cm for good before the MPC
    metric: settle_z
    subject: ENV
    against: ["MPC*"]
    nan: worst
