# Section IV-B of the paper (Figs. 13-15): the envelope controller against MPC on the two- and
# four-cable rigs under the z box limits of Section IV-A; x is never limited.
#
#   cdr-study run configs/section4b.yaml --jobs 2        # -> results/section4b/ (+ report/)
#
# The paper claims (prose only, no numbers): under the same limits (1) the MPC "deviates further"
# from the target and (2) the envelope controller "converges back to the target faster". It
# prints no MPC design (model, horizon, weights, preview, rate) and no trajectory, so this study
# does not assert one MPC: it varies the choices the claims could hang on (docs/study.md reads
# the outcome; shared/spec/rigs-and-study.md, problems 6 and 8).
#
# Fairness. Every controller gets the same rig model (the plant's own m p'' = W F + m g, g = 9.8),
# the same box (each MPC has it as a constraint; the envelope controller, PID and LQR are clipped
# by the actuator), the same state (p, v exact, no noise) and the same reference. What differs,
# and is made explicit by the labels:
#   information  MPC "-np" (preview: false) sees only the present reference sample (p, v, a) and
#                extrapolates it at constant acceleration over its horizon, which is what the
#                envelope controller sees; the other MPCs see the reference over their horizon.
#   input ref    the MPC's input cost penalises w - u_ref: u_ref = feed-forward m (a_d - g)
#                (default) or "hover" (-m g, the "compromise" the paper blames for the MPC's
#                slow return: the input cost pulls the lift force back towards the weight).
#   rate         the envelope controller runs at 1 ms (its author found the boxed runs diverge
#                at 5-10 ms with d1 = 500; 2 ms is fine: ENV-2ms). The MPCs run at 10 ms with a
#                0.3 s horizon (N = 30) and, as MPC-5ms, at 5 ms with the same 0.3 s (N = 60);
#                configs/section4b/rate_2ms.yaml runs the MPC at 2 ms (N = 150) beside ENV-2ms,
#                so that rate is not the hidden variable.
#   tuning       the linear MPC's tracking weight Q = diag(q_pos, q_vel) is swept over four
#                decades at a fixed shape (q_vel = q_pos / 100 s^2) against the input weight
#                r = 0.01 1/N^2 (sweep.zip below), for both MPC and MPC-np.
# Baselines (extra rows): PID with back-calculation anti-windup and an LQR clipped to the box:
# what a practitioner writes in ten lines.
#
# Rig cases (sweep.cases): the references are those of configs/section4a/ (reasons there):
#   two_printed    two-cable, 28.9 <= w_z <= 29.42 N as printed (0.02 N above the 29.4 N
#                  weight); z lifts 0.1 m over 1..3 s. 9 s: every controller that returns does
#                  so by ~6.6 s (the upward headroom, 0.0067 m/s^2, makes the return take > 3 s).
#   four_printed   four-cable, 28.34 <= w_z <= 29.34 N AS PRINTED: the upper bound is BELOW the
#                  weight, no input holds the platform up (Assumption 1 fails), it sinks at
#                  >= 0.02 m/s^2 whatever the controller; stopped at 6 s (floor at ~7.8 s).
#                  Every controller "fails" here in the same way; the runs still end "ok"
#                  because nothing in the simulation breaks - the error just grows.
#   four_feasible  four-cable, 28.34 <= w_z <= 29.60 N: a labelled FEASIBLE VARIANT (not
#                  printed; 0.2 N above the weight); z lifts 0.1 m over 1..3 s and descends
#                  0.1 m over 8..9 s; the descent's braking needs the scarce upward force.
#                  16 s: the returning controllers are back by ~14.6 s.
#
# Metrics: summary.csv (study/metrics.py). Note: recovery_z and limit_time_z count the time the
# ACTUATOR CLIPPED the command; an MPC or the saturated LQR command on the bound and are not
# clipped, so these two columns are not comparable across controllers here. docs/study.md uses
# the return time measured from the records (time the error is last outside 1 cm), with the
# command that computes it.
#
# Size: 3 cases x (ENV, ENV-2ms, MPC x5 weights, MPC-np x5, MPC-hover, MPC-np-hover, MPC-5ms,
# MPC-np-5ms, TMPC, PID, LQR) = 57 runs (docs/study.md has the wall time).
name: section4b
description: >-
  Section IV-B: envelope controller (paper's parameters) vs linear and tension-space MPC (with /
  without preview, feed-forward / hover input reference, 10 / 5 ms, weight sweep) and PID / LQR
  baselines, two-cable (printed box) and four-cable (printed infeasible box, feasible variant)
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
  # The paper's parameters (the two- and four-cable rigs share one printed set).
  - {name: envelope, label: ENV, params: {preset: two_cable}}
  - {name: envelope, label: ENV-2ms, params: {preset: two_cable, period: 0.002}}
  # Linear MPC on the generalised force (exact ZOH model of m p'' = w + m g), DARE terminal
  # weight; 10 ms, N = 30 (0.3 s); q_pos/q_vel swept below. Condensed QP solved exactly by the
  # primal active-set method (3x faster here than sparse OSQP; both solve the same QP).
  - name: mpc_linear
    label: MPC
    params: &mpc {period: 0.01, horizon: 30, r: 0.01, formulation: condensed, solver: active_set}
  - {name: mpc_linear, label: MPC-np, params: {<<: *mpc, preview: false}}
  - {name: mpc_linear, label: MPC-hover, params: {<<: *mpc, input_reference: hover}}
  - {name: mpc_linear, label: MPC-np-hover, params: {<<: *mpc, input_reference: hover, preview: false}}
  # Same MPC at 5 ms with the same 0.3 s horizon (N = 60), sparse OSQP (warm-started). The
  # rate-matched pair at 2 ms (ENV-2ms vs MPC at 2 ms, N = 150) is section4b/rate_2ms.yaml: at
  # ~2 ms per solve it alone would take several minutes, so it is a separate study.
  - name: mpc_linear
    label: MPC-5ms
    params: &mpc5 {<<: *mpc, period: 0.005, horizon: 60, formulation: sparse, solver: osqp}
  - {name: mpc_linear, label: MPC-np-5ms, params: {<<: *mpc5, preview: false}}
  # Tension-space LTV MPC (tensions are the decision variables, the box as a linearised
  # constraint on W(p) F), 10 ms, N = 30, one RK4 step per model step, OSQP. Only with preview:
  # it costs ~1 s of CPU per simulated second, and the box is on w, where the linear MPC's
  # model is exact, so it is the check that the tension formulation changes nothing.
  - {name: mpc_tension, label: TMPC, params: {period: 0.01, horizon: 30, r: 0.01}}
  # Baselines at 1 ms (computed torque with gravity and feed-forward; PID with back-calculation
  # anti-windup; LQR on each DOF clipped to the box).
  - {name: pid, label: PID, params: {kp: 400.0, kd: 40.0, ki: 1000.0}}
  - {name: lqr, label: LQR, params: {q_pos: 1.0e+4, q_vel: 100.0, r: 0.01}}
sweep:
  cases:
    - label: two_printed
      set: {rig: two_cable}    # the scenario's own rig, named so summary.csv's rig column has it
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
      set:
        rig: four_cable
        limits.box: {lower: [null, 28.34], upper: [null, 29.60]}   # N, NOT printed: feasible
        reference: *four_ref
        duration: 16.0
  zip:
    # The MPC's tracking weight against r = 0.01: the default 1e4 first (the report draws the
    # first run of each label), then two decades below and above. Only the labelled
    # controllers' runs take these keys; the others run once per case.
    "MPC:controller.params.q_pos": [1.0e+4, 1.0e+2, 1.0e+3, 1.0e+5, 1.0e+6]
    "MPC:controller.params.q_vel": [1.0e+2, 1.0, 10.0, 1.0e+3, 1.0e+4]
    "MPC-np:controller.params.q_pos": [1.0e+4, 1.0e+2, 1.0e+3, 1.0e+5, 1.0e+6]
    "MPC-np:controller.params.q_vel": [1.0e+2, 1.0, 10.0, 1.0e+3, 1.0e+4]
metrics:
  band: 0.01                 # m: "back on target" = |error| within 1 cm
