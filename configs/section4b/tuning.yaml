# Tuning of the MPCs of configs/section4b.yaml, on cases that are NOT study cases.
#   cdr-study run configs/section4b/tuning.yaml --jobs 2     # -> results/section4b_tuning/
#
# The paper prints no MPC weights (errata 8), so each MPC family gets the weight that suits the
# case's rig and limit kind best, chosen here and frozen in the main study:
#   rule     for each family (MPC (preview), MPC (no preview), tension MPC) and each tuning case,
#            the q_pos of the sweep below with the lowest max_err_z (ties within 0.1 mm: the
#            earlier settle_z, then the lower q_pos); q_vel = q_pos / 100 s^2 and r = 0.01
#            1/N^2 throughout (the shape of the main study's former sweep). The weight chosen on a
#            tuning case is used, unchanged, in every study case of the same rig and limit kind
#            (both holds: the hold is a factor of its own).
#   sweep    q_pos = 1e2, 1e3, 1e4 (the former default), 1e5, 1e6: the four decades the main
#            study swept before; it is counted here, once, not as five comparisons there.
# Tuning cases (a different box or lift height than any study case; the rest as there):
#   two_box_tune     two-cable, 28.9 <= w_z <= 29.5 N (0.1 N headroom; study: 0.02 N), 9 s.
#   four_box_tune    four-cable, 28.34 <= w_z <= 29.8 N (0.4 N; study: 0.2 N), 16 s.
#   two_torque_tune  two-cable, motor torque 36 % / 36 %, a 0.08 m lift (study: 0.1 m), 5 s.
#   four_torque_tune four-cable, motor torque 36 % / 48 %, a 0.08 m lift (study: 0.1 m), 5 s.
# The torque cases carry the main study's bench effects (winch with PI force tracker, laser
# tracker; configs/section4b.yaml says why each value).
# Frozen result (this file's run; summary.csv, column max_err_z): see configs/section4b.yaml,
# "Tuning", which also states the numbers.
# Size: 4 cases x 3 families x 5 weights = 60 runs.
name: section4b_tuning
description: >-
  Section IV-B tuning: the MPCs' tracking weight q_pos over four decades, on tuning cases
  (two- and four-cable, box and motor-torque limits) that are not study cases
scenario:
  rig: two_cable
  limits:
    box:
      lower: [null, 28.9]
      upper: [null, 29.5]    # N; the study's printed box is 29.42
  reference:                 # configs/section4a/two_cable_zbox.yaml
    kind: stack
    parts:
      - {kind: sinusoid, offset: 0.0, amplitude: 0.1, frequency: 0.2, phase: -1.5707963267948966}
      - {kind: quintic, start: 0.78, end: 0.88, t0: 1.0, t1: 3.0}
  duration: 9.0
  dt: 0.001
controllers:
  - name: mpc_linear
    label: MPC (preview)
    params: &mpc {period: 0.01, horizon: 30, r: 0.01, formulation: condensed, solver: active_set}
  - {name: mpc_linear, label: MPC (no preview), params: {<<: *mpc, preview: false}}
  - {name: mpc_tension, label: tension MPC, params: {period: 0.01, horizon: 30, r: 0.01}}
sweep:
  cases:
    - label: two_box_tune
      set: {rig: two_cable}
    - label: four_box_tune
      set:
        rig: four_cable
        limits.box: {lower: [null, 28.34], upper: [null, 29.8]}   # N; the study's feasible box: 29.6
        reference:
          kind: stack
          parts:
            - {kind: sinusoid, offset: 0.0, amplitude: 0.1, frequency: 0.2, phase: -1.5707963267948966}
            - kind: sum
              parts:
                - {kind: quintic, start: 0.6, end: 0.7, t0: 1.0, t1: 3.0}
                - {kind: quintic, start: 0.0, end: -0.1, t0: 8.0, t1: 9.0}
        duration: 16.0
    - label: two_torque_tune
      set:
        rig: two_cable
        limits: {tension: {torque_index: [36, 36], drum_radius: 0.013}}
        reference:
          kind: stack
          parts:
            - {kind: constant, position: 0.0}
            - {kind: quintic, start: 0.78, end: 0.86, t0: 1.0, t1: 1.5}   # study: to 0.88
        duration: 5.0
        effects: &bench
          sensor: {position_std: 1.0e-5, quantum: 1.0e-6, delay: 1, velocity: {kind: difference, cutoff: 50.0}}
          drive:
            winch: {rated_torque: 1.01, torque_index: 300, drum_radius: 0.013, inertia: 5.0e-5, viscous: 1.0e-4, coulomb: 0.005, velocity_gain: 0.05, kp: 1.0, ki: 100.0}
            cable: {EA: 2.0e+4, damping: 20.0}
    - label: four_torque_tune
      set:
        rig: four_cable
        limits: {tension: {torque_index: [36, 48, 300, 300], drum_radius: 0.016}}
        reference:
          kind: stack
          parts:
            - {kind: constant, position: 0.0}
            - {kind: quintic, start: 0.6, end: 0.68, t0: 1.0, t1: 1.5}    # study: to 0.7
        duration: 5.0
        effects:
          <<: *bench
          drive:
            winch: {rated_torque: 1.01, torque_index: 300, drum_radius: 0.016, inertia: 5.0e-5, viscous: 1.0e-4, coulomb: 0.005, velocity_gain: 0.05, kp: 1.0, ki: 100.0}
            cable: {EA: 2.0e+4, damping: 20.0}
  zip:
    "MPC (preview):controller.params.q_pos": &qp [1.0e+2, 1.0e+3, 1.0e+4, 1.0e+5, 1.0e+6]
    "MPC (preview):controller.params.q_vel": &qv [1.0, 10.0, 1.0e+2, 1.0e+3, 1.0e+4]
    "MPC (no preview):controller.params.q_pos": *qp
    "MPC (no preview):controller.params.q_vel": *qv
    "tension MPC:controller.params.q_pos": *qp
    "tension MPC:controller.params.q_vel": *qv
metrics:
  band: 0.01                 # m
