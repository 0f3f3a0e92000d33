# Section IV-B of the paper (Figs. 13-15): the envelope controller against MPC on the two- and
# four-cable rigs under the z box limits of Section IV-A; x is never limited.
#
#   cdr-study run configs/section4b.yaml --jobs 2        # -> results/section4b/ (+ report/)
#
# The paper claims (prose only, no numbers): under the same limits (1) the MPC "deviates further"
# from the target and (2) the envelope controller "converges back to the target faster". It
# prints no MPC design (model, horizon, weights, preview, rate) and no trajectory, so this study
# does not assert one MPC: it varies the choices the claims could hang on (docs/study.md reads
# the outcome; docs/paper-errata.md, errata 6 and 8).
#
# Fairness. Every controller gets the same rig model (the plant's own m p'' = W F + m g, g = 9.8),
# the same box (each MPC has it as a constraint; the envelope controller, PID and LQR are clipped
# by the actuator), the same state (p, v exact, no noise) and the same reference. What differs,
# and is made explicit by the labels and the cases:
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
#   hold         what the actuator holds between control steps (cases "*_wh"). The default,
#                hold: tension, holds the tensions computed at the control step while W(p) turns
#                with the platform, so a 10 ms command on the z bound delivers up to 0.017 N
#                LESS than the bound before the next step (two-cable headroom: 0.02 N); the
#                linear MPC's model (exact ZOH of w) is exact only under hold: wrench, which
#                re-distributes the held w into tensions every plant step and is what the paper's
#                simulations box. Controllers at 1 ms (ENV, PID, LQR) are the same under both;
#                TMPC commands tensions, so the hold does not apply to it (it runs once).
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
#   two_printed_wh the same with hold: wrench.
#   four_printed   four-cable, 28.34 <= w_z <= 29.34 N AS PRINTED: the upper bound is BELOW the
#                  weight, no input holds the platform up (Assumption 1 fails), it sinks at
#                  >= 0.02 m/s^2 whatever the controller; stopped at 6 s (floor at ~7.8 s).
#                  Every controller "fails" here in the same way; the runs still end "ok"
#                  because nothing in the simulation breaks - the error just grows. (No hold
#                  variant: every controller sits on the upper bound throughout.)
#   four_feasible  four-cable, 28.34 <= w_z <= 29.60 N: a labelled FEASIBLE VARIANT (not
#                  printed; 0.2 N above the weight); z lifts 0.1 m over 1..3 s and descends
#                  0.1 m over 8..9 s; the descent's braking needs the scarce upward force.
#                  16 s: the returning controllers are back by ~14.6 s.
#   four_feasible_wh  the same with hold: wrench.
#
# Metrics: summary.csv (study/metrics.py). settle_z is the return time used by docs/study.md:
# when |e_z| is back within the 1 cm band for good (controller-independent). limit_time_z and
# recovery_z count the plant steps where the actuator clipped the command OR the delivered w_z
# sits on a box bound, so an MPC or the LQR that plans/clips to the bound itself counts as at
# the limit. Caveat: under hold: tension a controller slower than 1 ms is on the bound only at
# its control steps (the held tensions drift off it in between), so these two columns compare
# across controllers only in the *_wh cases (or between 1 ms controllers).
#
# Size: 5 cases x 19 rows (ENV, ENV-2ms, MPC x5 weights, MPC-np x5, MPC-hover, MPC-np-hover,
# MPC-5ms, MPC-np-5ms, TMPC, PID, LQR) = 95, less TMPC's two wrench-hold duplicates = 93 runs
# (docs/study.md has the wall time).
name: section4b
description: >-
  Section IV-B: envelope controller (paper's parameters) vs linear and tension-space MPC (with /
  without preview, feed-forward / hover input reference, 10 / 5 ms, weight sweep) and PID / LQR
  baselines, two-cable (printed box) and four-cable (printed infeasible box, feasible variant),
  tension hold and wrench hold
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
  # primal active-set method (the package default, written out; faster here than sparse OSQP,
  # which solves the same QP to ~1e-5 N).
  - name: mpc_linear
    label: MPC
    params: &mpc {period: 0.01, horizon: 30, r: 0.01, formulation: condensed, solver: active_set}
  - {name: mpc_linear, label: MPC-np, params: {<<: *mpc, preview: false}}
  - {name: mpc_linear, label: MPC-hover, params: {<<: *mpc, input_reference: hover}}
  - {name: mpc_linear, label: MPC-np-hover, params: {<<: *mpc, input_reference: hover, preview: false}}
  # Same MPC at 5 ms with the same 0.3 s horizon (N = 60), condensed active set as above (5-8x
  # faster here than sparse OSQP at eps 1e-9, the same results to 1e-8 m; docs/study.md). The
  # rate-matched pair at 2 ms (ENV-2ms vs MPC at 2 ms, N = 150) is section4b/rate_2ms.yaml.
  - name: mpc_linear
    label: MPC-5ms
    params: &mpc5 {<<: *mpc, period: 0.005, horizon: 60}
  - {name: mpc_linear, label: MPC-np-5ms, params: {<<: *mpc5, preview: false}}
  # Tension-space LTV MPC (tensions are the decision variables, the box as a linearised
  # constraint on W(p) F), 10 ms, N = 30, one RK4 step per model step, Clarabel on the scaled QP
  # (the default; ~0.15 s of CPU per simulated second). Only with preview. Its model holds the
  # tensions, as hold: tension does, so it is the MPC whose model is exact under the default hold.
  - {name: mpc_tension, label: TMPC, params: {period: 0.01, horizon: 30, r: 0.01}}
  # Baselines at 1 ms (computed torque with gravity and feed-forward; PID with back-calculation
  # anti-windup; LQR on each DOF clipped to the box).
  - {name: pid, label: PID, params: {kp: 400.0, kd: 40.0, ki: 1000.0}}
  - {name: lqr, label: LQR, params: {q_pos: 1.0e+4, q_vel: 100.0, r: 0.01}}
sweep:
  cases:
    - label: two_printed
      set: {rig: two_cable}    # the scenario's own rig, named so summary.csv's rig column has it
    - label: two_printed_wh
      set:
        rig: two_cable
        hold: wrench
        # TMPC commands tensions: the hold does not apply, so keep its run the tension-hold one
        # (identical runs get one id and run once). Must come after "hold".
        "TMPC:hold": tension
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
        "TMPC:hold": tension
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
# The paper's two claims of Section IV-B, evaluated per case and per MPC setting (the weight
# sweep) from summary.csv; the report opens with their verdict. Differences within the default
# margin, max(the metric's resolution, 1 % of the larger value) (0.1 mm; 0.01 s), are ties; a
# run that diverged or hit the floor loses; a run whose delivered force left the box is left
# out of the count and named (limits_kept: required).
claims:
  - name: MPC deviates further
    text: under the same limits the MPC deviates further from the target than ENV (max |e_z|)
    metric: max_err_z
    subject: ENV
    against: ["MPC*", TMPC]
    better: lower
  - name: ENV returns sooner
    text: ENV converges back to the target faster than the MPC (back within 1 cm for good)
    metric: settle_z
    subject: ENV
    against: ["MPC*", TMPC]
    better: lower
    nan: worst                 # never back within the band = the latest
