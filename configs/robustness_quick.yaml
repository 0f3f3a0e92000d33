# Robustness, quick: configs/robustness.yaml on the two-cable rig only, one or two levels per
# effect (13 cases x 5 controllers = 65 runs, ~6 min on 2 cores): a check of the study and its
# report, not its result (that is configs/robustness.yaml's, in docs/study.md).
#   cdr-study run configs/robustness_quick.yaml --jobs 2
name: robustness_quick
description: >-
  Quick check: envelope controller, MPCs and baselines under sensor noise, delay, model mismatch,
  disturbances, elastic cables with winches and battery sag, two-cable rig
scenario:
  rig: two_cable
  limits:
    box:
      lower: [null, 28.9]    # N; the paper's two-cable z box (x unlimited)
      upper: [null, 29.42]
  reference:                 # configs/section4a/two_cable_zbox.yaml
    kind: stack
    parts:
      - {kind: sinusoid, offset: 0.0, amplitude: 0.1, frequency: 0.2, phase: -1.5707963267948966}
      - {kind: quintic, start: 0.78, end: 0.88, t0: 1.0, t1: 3.0}
  duration: 6.0              # s: the lift (1-3 s) and 3 s to settle after it
  dt: 0.001
controllers:
  - {name: envelope, label: ENV, params: {preset: two_cable}}
  - name: mpc_linear
    label: MPC
    params: {period: 0.01, horizon: 30, r: 0.01, formulation: condensed, solver: active_set}
  - {name: mpc_tension, label: TMPC, params: {period: 0.01, horizon: 30, r: 0.01}}
  - {name: pid, label: PID, params: {kp: 400.0, kd: 40.0, ki: 1000.0}}
  - {name: lqr, label: LQR, params: {q_pos: 1.0e+4, q_vel: 100.0, r: 0.01}}
sweep:
  cases:
    - {label: ideal, set: {}}
    - {label: noise_1e-4, set: {effects: {sensor: {position_std: 1.0e-4, velocity: {kind: difference, cutoff: 50.0}}}}}
    - {label: noise_1e-3, set: {effects: {sensor: {position_std: 1.0e-3, velocity: {kind: difference, cutoff: 50.0}}}}}
    - {label: delay_3, set: {effects: {sensor: {delay: 3}}}}
    - {label: delay_10, set: {effects: {sensor: {delay: 10}}}}
    - {label: mass_+10%, set: {effects: {model: {mass_fraction: 0.10}}}}
    - {label: mass_+20%, set: {effects: {model: {mass_fraction: 0.20}}}}
    - {label: anchors_x_3cm, set: {effects: {model: {anchor_offset: [0.03, 0.0]}}}}
    - {label: dist_0.3N, set: {effects: {disturbances: [{kind: band_limited, std: 0.3, cutoff: 2.0}]}}}
    - {label: dist_1N, set: {effects: {disturbances: [{kind: band_limited, std: 1.0, cutoff: 2.0}]}}}
    - {label: EA_1e5, set: {effects: {drive: {winch: &winch {drum_radius: 0.016, inertia: 5.0e-5, torque_index: 300, viscous: 1.0e-4, coulomb: 0.005}, cable: {EA: 1.0e+5, damping: 20.0}}}}}
    - {label: EA_5e3, set: {effects: {drive: {winch: *winch, cable: {EA: 5.0e+3, damping: 20.0}}}}}
    - {label: battery_18V, set: {effects: {drive: {winch: {drum_radius: 0.016, inertia: 5.0e-5, torque_max: 0.56, viscous: 1.0e-4, coulomb: 0.005, battery: {times: [0.0, 6.0], voltage: [24.0, 18.0]}}, cable: {EA: 1.0e+5, damping: 20.0}}}}}
metrics:
  band: 0.01                 # m
claims:
  # Who degrades least: at each effect's largest level, the paper's controller against the rest.
  - name: ENV lowest z error under each effect
    text: at each effect's largest level ENV's max |e_z| is the lowest (within 1 mm)
    metric: max_err_z
    subject: ENV
    against: ["*"]
    better: lower
    margin: 1.0e-3           # m: within 1 mm is a tie
    cases: [noise_1e-3, delay_10, mass_+20%, anchors_x_3cm, dist_1N, EA_5e3, battery_18V]
  - name: ENV lowest x error under each effect
    text: at each effect's largest level ENV's max |e_x| is the lowest (within 1 mm); the
      paper's experiments couple x and z errors its simulations keep apart
    metric: max_err_x
    subject: ENV
    against: ["*"]
    better: lower
    margin: 1.0e-3           # m: within 1 mm is a tie
    cases: [noise_1e-3, delay_10, mass_+20%, anchors_x_3cm, dist_1N, EA_5e3, battery_18V]
  # How ENV degrades: its z error along each effect's levels (the figures show all five).
  - name: ENV error grows with noise
    metric: max_err_z
    subject: ENV
    trend: increasing
    over: [ideal, noise_1e-4, noise_1e-3]
  - name: ENV error grows with delay
    metric: max_err_z
    subject: ENV
    trend: increasing
    over: [ideal, delay_3, delay_10]
  - name: ENV error grows with the mass error
    metric: max_err_z
    subject: ENV
    trend: increasing
    over: [ideal, mass_+10%, mass_+20%]
  - name: ENV error grows with the disturbance
    metric: max_err_z
    subject: ENV
    trend: increasing
    over: [ideal, dist_0.3N, dist_1N]
  - name: ENV error grows with cable compliance
    metric: max_err_z
    subject: ENV
    trend: increasing
    over: [EA_1e5, EA_5e3]
  # Where a controller breaks. A run that stopped (diverged, hit the tension floor) fails the
  # claim, its status named in the verdict (in the comparisons above it loses).
  - name: every run to the end
    text: no controller diverges or hits the tension floor, every run simulates 6 s
    metric: t_end
    subject: "*"
    value: 6.0
    margin: 1.0e-6           # s: every run simulates the whole 6 s
  - name: ENV keeps its envelope
    text: the envelope controller counts no envelope violation under any effect
    metric: env_violations
    subject: ENV
    value: 0.0
    margin: 0                # exactly none
  - name: no cable goes slack
    text: on elastic cables and winches no cable goes slack, for any controller
    metric: slack_time
    subject: "*"
    value: 0.0
    margin: 0                # exactly none
    cases: [EA_1e5, EA_5e3, battery_18V]
  - name: motors below their rated torque
    text: no motor reaches its rated torque (torque index 100 %), for any controller
    metric: torque_rated_time
    subject: "*"
    value: 0.0
    margin: 0                # exactly none
    cases: [EA_1e5, EA_5e3, battery_18V]
