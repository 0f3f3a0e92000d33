# Section IV-B at one control rate for both sides: the envelope controller at 2 ms ("ENV 2 ms";
# its author found 2 ms fine and 5-10 ms divergent with d1 = 500) against the linear MPC at
# 2 ms with the main study's 0.3 s horizon (N = 150), with and without preview; ENV at 1 ms as
# in the main study ("ENV 1 ms"). Same scenario and box cases as configs/section4b.yaml,
# hold: tension and hold: wrench (a test checks that they stay identical, but for the main
# study's keys scoped to its own MPC rows: their frozen weights and the tension MPC's hold);
# the default weights q_pos 1e4, q_vel 100, r 0.01.
#   cdr-study run configs/section4b/rate_2ms.yaml --jobs 2     # -> results/section4b_rate_2ms/
# 5 cases x 4 controllers = 20 runs; the 2 ms MPC solves its condensed 300-variable QP exactly
# (active set, the default; 4-7x faster than the 900-variable sparse form on OSQP) every 2 ms,
# ~1 ms of CPU each (docs/study.md has the wall time).
name: section4b_rate_2ms
description: "Section IV-B rate check: envelope controller and linear MPC both at 2 ms, both holds"
scenario:
  rig: two_cable
  limits:
    box:
      lower: [null, 28.9]    # N; null = x unlimited, as in the paper's simulation
      upper: [null, 29.42]
  reference:                 # configs/section4a/two_cable_zbox.yaml
    kind: stack
    parts:
      - {kind: sinusoid, offset: 0.0, amplitude: 0.1, frequency: 0.2, phase: -1.5707963267948966}
      - {kind: quintic, start: 0.78, end: 0.88, t0: 1.0, t1: 3.0}
  duration: 9.0              # s
  dt: 0.001                  # s, plant step (RK4); tensions held between control steps
controllers:
  - {name: envelope, label: ENV 1 ms, params: {preset: two_cable}}
  - {name: envelope, label: ENV 2 ms, params: {preset: two_cable, period: 0.002}}
  - name: mpc_linear
    label: MPC-2ms
    params: &mpc2 {period: 0.002, horizon: 150, r: 0.01, formulation: condensed, solver: active_set}
  - {name: mpc_linear, label: MPC-np-2ms, params: {<<: *mpc2, preview: false}}
sweep:
  cases:
    - label: two_printed
      set: {rig: two_cable}    # the scenario's own rig, named so summary.csv's rig column has it
    - label: two_printed_wh
      set:
        rig: two_cable
        hold: wrench
    - label: four_printed
      set:
        rig: four_cable
        limits.box: {lower: [null, 28.34], upper: [null, 29.34]}   # N, as printed: infeasible
        reference: &four_ref     # configs/section4a/four_cable_zbox_printed.yaml
          kind: stack
          parts:
            - {kind: sinusoid, offset: 0.0, amplitude: 0.1, frequency: 0.2, phase: -1.5707963267948966}
            - kind: sum
              parts:
                - {kind: quintic, start: 0.6, end: 0.7, t0: 1.0, t1: 3.0}
                - {kind: quintic, start: 0.0, end: -0.1, t0: 8.0, t1: 9.0}
        duration: 6.0
    - label: four_feasible
      set: &four_feasible
        rig: four_cable
        limits.box: {lower: [null, 28.34], upper: [null, 29.60]}   # N, NOT printed: feasible
        reference: *four_ref
        duration: 16.0
    - label: four_feasible_wh
      set:
        <<: *four_feasible
        hold: wrench
metrics:
  band: 0.01                 # m
