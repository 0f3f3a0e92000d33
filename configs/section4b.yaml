# Section IV-B of the paper (Figs. 13-15): the envelope controller against MPC on the two- and
# four-cable rigs, (a) under the z box limits of Section IV-A (the paper's simulations; x is
# never limited) and (b) limited by MOTOR TORQUE on a simulated bench (the paper's experiments).
#
#   cdr-study run configs/section4b.yaml --jobs 2        # -> results/section4b/ (+ report/)
#
# The paper claims (prose only, no numbers): under the same limits (1) the MPC "deviates further"
# from the target and (2) the envelope controller "converges back to the target faster"; in the
# experiments "when the motor torque reaches its upper limit, the actual trajectories under both
# control schemes deviate ... with greater deviation observed under MPC". It prints no MPC design
# (model, horizon, weights, preview, rate) and no trajectory, so this study does not assert one
# MPC: it compares ENV with each MPC family at its best weight, and separates the causes the
# claims could hang on, one factor at a time (docs/study.md reads the outcome;
# docs/paper-errata.md, errata 6 and 8).
#
# Fairness. Every controller gets the same rig model (the plant's own m p'' = W F + m g, g = 9.8),
# the same limits, the same sensor and the same reference. The box: each MPC has it as a
# constraint; ENV, PID and LQR are clipped by the actuator. The motor torque: the tension MPC
# has the tension caps as constraints; the linear MPC's decision variable is the generalised
# force, it knows no tension bound (its constraint is the box, and these cases have none), so
# it is clipped by the actuator like ENV (the nearest reachable wrench). Rows (plain labels):
#   ENV 1 ms          the envelope controller, the paper's planar parameters, at the plant step.
#   ENV 10 ms         the same at the MPCs' 10 ms, with the same printed gains (the paper gives
#                     no others; its author found 5-10 ms divergent with d1 = 500). It diverges:
#                     a failure is a result; it separates the RATE from the controller.
#   MPC (preview)     linear MPC on w (exact ZOH of m p'' = w + m g), 10 ms, N = 30 (0.3 s), DARE
#                     terminal weight, u_ref = feed-forward m (a_d - g), condensed QP solved
#                     exactly (active set), sees the reference over its horizon.
#   MPC (no preview)  the same seeing only the present reference sample (p, v, a), extrapolated
#                     at constant acceleration: what ENV sees. PREVIEW is this pair's difference.
#   tension MPC       tension-space LTV MPC (tensions the decision variables; the box a
#                     linearised constraint on W(p) F, the tension caps direct bounds), 10 ms,
#                     N = 30, Clarabel. Its model holds the tensions, as hold: tension does.
#   PID, LQR          baselines at 1 ms: PID with back-calculation anti-windup, per-DOF LQR
#                     clipped: what a practitioner writes in ten lines.
# Each MPC family runs once per case, at its frozen weight (below); the former four-decade
# sweep, the hover input reference and the 5 ms variants are not repeated here (the sweep is
# configs/section4b/tuning.yaml; the rate at 2 ms is configs/section4b/rate_2ms.yaml; the 5 ms
# MPCs and the box's headroom are configs/section4b/headroom.yaml).
#
# Tuning (frozen). Q = diag(q_pos, q_vel), q_vel = q_pos / 100 s^2, r = 0.01 1/N^2. Rule: on a
# tuning case that is not a study case (configs/section4b/tuning.yaml: a wider box, 29.5 N on
# the two-cable and 29.8 N on the four-cable rig; a 0.08 m instead of 0.1 m lift on the torque
# rigs), the q_pos in {1e2, 1e3, 1e4, 1e5, 1e6} with the lowest max_err_z, where weights within
# 0.1 mm of it count as equal and the lowest of those is taken. Result (max_err_z, mm, of the
# chosen weight on its tuning case), used for every study case of that rig and limit kind:
#                      two-cable box     four-cable box    two-cable torque   four-cable torque
#   MPC (preview)      1e2 (48.57)       1e2 (49.68)       1e4 (1.30)         1e5 (10.12)
#   MPC (no preview)   1e4 (54.39)       1e2 (79.91)       1e5 (1.24)         1e6 (10.16)
#   tension MPC        1e2 (48.25)       1e2 (55.75)       1e4 (1.36)         1e4 (6.91)
# (two-cable box, no preview: 1e4..1e6 lie within 0.06 mm, 54.31-54.39; the box cases favour a
# low weight because an aggressive MPC builds up speed it cannot brake.)
#
# Tuning as a factor (the factor table, reports/factors.py). Per MPC family, the same
# controller detuned one step of the tuning grid either way, "<family> x10" and "<family> /10"
# (q_pos and q_vel x10 or /10, r unchanged: everything but the weights equal), on one case per
# rig and limit kind (two_printed, four_feasible, two_torque, four_torque; the controllers'
# "cases:"). No claim names them, so the verdict still counts one comparison per case and
# family (at the frozen weight); the report draws them in no per-case figure: they are in the
# factor table ("tuning": frozen -> x10, frozen -> /10) and the results tables. A x10 or /10
# outside the tuning grid (1e7, 1e1) is detuned all the same: the question is how much the
# claims' metrics move a decade away from the frozen weight, on the study's own cases.
#
# The hold: what the actuator holds between control steps (cases "*_wh"). The default,
# hold: tension, holds the tensions computed at the control step while W(p) turns with the
# platform, so a 10 ms command on the z bound delivers up to 0.017 N LESS than the bound before
# the next step (two-cable headroom: 0.02 N); the linear MPC's model is exact only under
# hold: wrench, which re-distributes the held w every plant step and is what the paper's
# simulations box. Controllers at 1 ms are the same under both; the tension MPC commands
# tensions, so the hold does not apply to it (it runs once). The torque cases use the
# default hold: the bench's computer sends tensions to the winches (the paper's Fig. 3).
#
# Box cases (the simulation analogue; references of configs/section4a/, reasons there):
#   two_printed    two-cable, 28.9 <= w_z <= 29.42 N as printed (0.02 N above the 29.4 N
#                  weight); z lifts 0.1 m over 1..3 s, x a 0.1 m sinusoid. 9 s: every
#                  controller that returns does so by ~6.6 s (the upward headroom, 0.0067 m/s^2,
#                  makes the return take > 3 s).
#   two_printed_wh the same with hold: wrench.
#   four_printed   four-cable, 28.34 <= w_z <= 29.34 N AS PRINTED: the upper bound is BELOW the
#                  weight, no input holds the platform up (Assumption 1 fails), it sinks at
#                  >= 0.02 m/s^2 whatever the controller; stopped at 6 s (floor at ~7.8 s).
#                  Every controller "fails" here in the same way. (No hold variant.)
#   four_feasible  four-cable, 28.34 <= w_z <= 29.60 N: a labelled FEASIBLE VARIANT (not
#                  printed; 0.2 N above the weight); z lifts 0.1 m over 1..3 s and descends
#                  0.1 m over 8..9 s; the descent's braking needs the scarce upward force.
#                  16 s: the returning controllers are back by ~14.6 s.
#   four_feasible_wh  the same with hold: wrench.
#
# Motor-torque cases (the experiment, simulated): no box; per-cable tension caps from the
# paper's torque indices, cap_j = index_j / 100 x 1.01 N m (rated) / drum radius, on the
# tensions the computer commands (limits.tension: what every controller is limited by, and the
# tension MPC plans with), and the bench effects of configs/realism/one_cable_bench.yaml (values
# and reasons there): a winch per cable with its PI force tracker around a velocity-mode driver
# (driver peak 300 % of rated), elastic 2e4 N cables, and the laser tracker (1e-5 m noise, 1 um
# quantum, one control step of delay, velocity by a 50 Hz filtered difference; the noise draws
# are the same for every controller: one seed). Reference: the box cases' start and lift height,
# x held at 0 and the 0.1 m lift made in 0.5 s (1.0..1.5 s). Why not the box cases' reference:
# on these rigs the tension a pose needs grows as the platform rises towards the upper anchors
# (two-cable: 23.37 N per cable at z = 0.78 m, 27.72 N at 0.88 m), faster than a 2 s lift's
# acceleration adds to it, so with a cap above the target's hover need a 2 s lift never reaches
# the cap, and the x sinusoid alone needs up to 28.37 N at the top (more than hover): a cap that
# binds in that lift leaves the reference infeasible for the rest of the run. A 0.5 s lift's
# acceleration (peak 2.3 m/s^2) needs more than hover at the target for ~1/4 of the lift.
# Drum radius (not printed) = the largest round value under which hover at the target stays
# feasible with a margin of 1-2 %, so the limit binds whenever the lift asks for more:
#   two_torque   two-cable, 36 % / 36 % (0.3636 N m): hover at (0, 0.88) needs 27.72 N per
#                cable; a 13 mm drum caps at 0.3636 / 0.013 = 27.97 N (+0.9 %; hover feasible
#                up to 13.1 mm). Feed-forward over the cap for 25 % of the lift (the loader's
#                "leaves the wrench-feasible workspace over t = 1.075 .. 1.175 s" warning says
#                so: intended). Measured (limit_active, 1.0..1.5 s): 58 % MPC (preview), 66 %
#                MPC (no preview), 56 % tension MPC, 68 % ENV 1 ms, 44 % PID, 58 % LQR.
#   four_torque  four-cable, 36 % on A1, 48 % on A2 (the upper cables; the paper names no index
#                for A3, A4: the driver's peak, 300 %, i.e. no effective cap): hover at
#                (0, 0.7) needs, with A3, A4 at their 1 N minimum, A1 = A2 = 22.40 N; a 16 mm
#                drum caps A1 at 0.3636 / 0.016 = 22.73 N (+1.5 %; feasible up to 16.2 mm) and
#                A2 at 30.30 N. Feed-forward over the caps for 37 % of the lift (warning over
#                1.05 .. 1.20 s). Measured (a command changed by the caps, 1.0..1.5 s): 88 % MPC
#                (preview), 94 % MPC (no preview), 82 % ENV 1 ms, 65 % PID, 87 % LQR; the
#                tension MPC plans within the caps (0 % changed) with A1 on its cap for 100 %
#                of the lift. The unequal caps
#                push the platform sideways when A1 saturates (the x coupling of the paper's
#                experiments). 5 s: every controller that returns is back by ~2.3 s.
# The same indices limit each motor's driver (effects.drive.winch.torque_index, one per motor):
# the computer's caps bind the commanded tensions, the drivers the torque the motors give, as
# on the paper's bench. What the cables carried can still leave the caps in transients (the
# drum's inertia and the cable's stretch; tension_excess_* columns).
#
# Metrics: summary.csv (study/metrics.py). settle_z is the return time used by docs/study.md:
# when |e_z| is back within the 1 cm band for good (controller-independent). limit_time_z and
# recovery_z count the plant steps where the actuator clipped the command OR the delivered w_z
# sits on a box bound (or, on the square two-cable rig, a cable on its cap), so an MPC that
# plans to the bound itself counts as at the limit. Caveats: under hold: tension a controller
# slower than 1 ms is on the box bound only at its control steps, so these two columns compare
# across controllers only in the *_wh cases (or between 1 ms controllers); on the redundant
# four-cable rig a cable on its cap does not limit the wrench (the others take it up), so
# there only a changed command counts (the tension MPC, planning within the caps, shows 0).
#
# Size: 11 cases (7 + the 4 headroom cases) x 7 rows (ENV 1 ms, ENV 10 ms, MPC (preview),
# MPC (no preview), tension MPC, PID, LQR) = 77, less the tension MPC's two wrench-hold
# duplicates (two_printed_wh, four_feasible_wh) = 75 runs, and the tuning factor's 6 detuned
# MPCs in 4 cases = 24: 99 runs (docs/study.md has the wall time).
name: section4b
description: >-
  Section IV-B: envelope controller (paper's parameters, 1 ms and 10 ms) vs linear MPC with /
  without preview and tension-space MPC (each at its frozen weight), PID / LQR baselines;
  two-cable (printed box) and four-cable (printed infeasible box, feasible variant) under
  tension and wrench hold, and both rigs limited by motor torque on a simulated bench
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
  - {name: envelope, label: ENV 1 ms, params: {preset: two_cable}}
  - {name: envelope, label: ENV 10 ms, params: {preset: two_cable, period: 0.01}}
  # The MPCs' weights are set per case (sweep.cases, "Tuning" above); q_pos 1e4 is only the
  # parameter's default, overridden in every case.
  - name: mpc_linear
    label: MPC (preview)
    params: &mpc {period: 0.01, horizon: 30, r: 0.01, formulation: condensed, solver: active_set}
  - {name: mpc_linear, label: MPC (no preview), params: {<<: *mpc, preview: false}}
  - {name: mpc_tension, label: tension MPC, params: {period: 0.01, horizon: 30, r: 0.01}}
  # Baselines at 1 ms (computed torque with gravity and feed-forward; PID with back-calculation
  # anti-windup; LQR on each DOF clipped to the box).
  - {name: pid, label: PID, params: {kp: 400.0, kd: 40.0, ki: 1000.0}}
  - {name: lqr, label: LQR, params: {q_pos: 1.0e+4, q_vel: 100.0, r: 0.01}}
  # The tuning factor: each MPC family detuned a decade either way ("Tuning as a factor"
  # above), in one case per rig and limit kind; their weights are set in those cases.
  - {name: mpc_linear, label: MPC (preview) x10, params: *mpc, cases: &detuned [two_printed, four_feasible, two_torque, four_torque]}
  - {name: mpc_linear, label: MPC (preview) /10, params: *mpc, cases: *detuned}
  - {name: mpc_linear, label: MPC (no preview) x10, params: {<<: *mpc, preview: false}, cases: *detuned}
  - {name: mpc_linear, label: MPC (no preview) /10, params: {<<: *mpc, preview: false}, cases: *detuned}
  - {name: mpc_tension, label: tension MPC x10, params: &tmpc {period: 0.01, horizon: 30, r: 0.01}, cases: *detuned}
  - {name: mpc_tension, label: tension MPC /10, params: *tmpc, cases: *detuned}
sweep:
  cases:
    - label: two_printed
      set:
        <<: &two_box
          rig: two_cable       # the scenario's own rig, named so summary.csv's rig column has it
          # frozen weights, two-cable box (tuning.yaml, two_box_tune)
          "MPC (preview):controller.params.q_pos": 1.0e+2
          "MPC (preview):controller.params.q_vel": 1.0
          "MPC (no preview):controller.params.q_pos": 1.0e+4
          "MPC (no preview):controller.params.q_vel": 1.0e+2
          "tension MPC:controller.params.q_pos": 1.0e+2
          "tension MPC:controller.params.q_vel": 1.0
        # the tuning factor: the frozen weights x10 and /10 (this case only)
        "MPC (preview) x10:controller.params.q_pos": 1.0e+3
        "MPC (preview) x10:controller.params.q_vel": 10.0
        "MPC (preview) /10:controller.params.q_pos": 10.0
        "MPC (preview) /10:controller.params.q_vel": 0.1
        "MPC (no preview) x10:controller.params.q_pos": 1.0e+5
        "MPC (no preview) x10:controller.params.q_vel": 1.0e+3
        "MPC (no preview) /10:controller.params.q_pos": 1.0e+3
        "MPC (no preview) /10:controller.params.q_vel": 10.0
        "tension MPC x10:controller.params.q_pos": 1.0e+3
        "tension MPC x10:controller.params.q_vel": 10.0
        "tension MPC /10:controller.params.q_pos": 10.0
        "tension MPC /10:controller.params.q_vel": 0.1
    - label: two_printed_wh
      set:
        <<: *two_box
        hold: wrench
        # The tension MPC commands tensions: the hold does not apply, so keep its run the
        # tension-hold one (identical runs get one id and run once). Must come after "hold".
        "tension MPC:hold": tension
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
        # frozen weights, four-cable box (tuning.yaml, four_box_tune): 1e2 for all three
        "MPC (preview):controller.params.q_pos": &q4box 1.0e+2
        "MPC (preview):controller.params.q_vel": &v4box 1.0
        "MPC (no preview):controller.params.q_pos": *q4box
        "MPC (no preview):controller.params.q_vel": *v4box
        "tension MPC:controller.params.q_pos": *q4box
        "tension MPC:controller.params.q_vel": *v4box
    - label: four_feasible
      set:
        <<: &four_feasible
          rig: four_cable
          limits.box: {lower: [null, 28.34], upper: [null, 29.60]}   # N, NOT printed: feasible
          reference: *four_ref
          duration: 16.0
          "MPC (preview):controller.params.q_pos": *q4box
          "MPC (preview):controller.params.q_vel": *v4box
          "MPC (no preview):controller.params.q_pos": *q4box
          "MPC (no preview):controller.params.q_vel": *v4box
          "tension MPC:controller.params.q_pos": *q4box
          "tension MPC:controller.params.q_vel": *v4box
        # the tuning factor: the frozen weights (1e2 for all three) x10 and /10
        "MPC (preview) x10:controller.params.q_pos": 1.0e+3
        "MPC (preview) x10:controller.params.q_vel": 10.0
        "MPC (preview) /10:controller.params.q_pos": 10.0
        "MPC (preview) /10:controller.params.q_vel": 0.1
        "MPC (no preview) x10:controller.params.q_pos": 1.0e+3
        "MPC (no preview) x10:controller.params.q_vel": 10.0
        "MPC (no preview) /10:controller.params.q_pos": 10.0
        "MPC (no preview) /10:controller.params.q_vel": 0.1
        "tension MPC x10:controller.params.q_pos": 1.0e+3
        "tension MPC x10:controller.params.q_vel": 10.0
        "tension MPC /10:controller.params.q_pos": 10.0
        "tension MPC /10:controller.params.q_vel": 0.1
    - label: four_feasible_wh
      set:
        <<: *four_feasible
        hold: wrench
        "tension MPC:hold": tension
    - label: two_torque
      set:
        rig: two_cable
        limits: {tension: {torque_index: [36, 36], drum_radius: 0.013}}   # caps 27.97 N; no box
        reference:
          kind: stack
          parts:
            - {kind: constant, position: 0.0}                              # x held at 0
            - {kind: quintic, start: 0.78, end: 0.88, t0: 1.0, t1: 1.5}   # 0.1 m in 0.5 s
        duration: 5.0
        effects: &bench          # configs/realism/one_cable_bench.yaml, with this rig's drum
          sensor:                # the laser tracker
            position_std: 1.0e-5
            quantum: 1.0e-6
            delay: 1
            velocity: {kind: difference, cutoff: 50.0}
          drive:                 # a winch per cable, PI force tracker (paper Fig. 3)
            winch: &winch
              rated_torque: 1.01 # paper: N m
              torque_index: [36, 36]  # the paper's indices, % of rated: the motors' own limit
              drum_radius: 0.013 # as limits.tension (chosen above)
              inertia: 5.0e-5
              viscous: 1.0e-4
              coulomb: 0.005
              velocity_gain: 0.05
              kp: 1.0
              ki: 100.0
            cable: {EA: 2.0e+4, damping: 20.0}
        # frozen weights, two-cable torque (tuning.yaml, two_torque_tune)
        "MPC (preview):controller.params.q_pos": 1.0e+4
        "MPC (preview):controller.params.q_vel": 1.0e+2
        "MPC (no preview):controller.params.q_pos": 1.0e+5
        "MPC (no preview):controller.params.q_vel": 1.0e+3
        "tension MPC:controller.params.q_pos": 1.0e+4
        "tension MPC:controller.params.q_vel": 1.0e+2
        # the tuning factor: the frozen weights x10 and /10
        "MPC (preview) x10:controller.params.q_pos": 1.0e+5
        "MPC (preview) x10:controller.params.q_vel": 1.0e+3
        "MPC (preview) /10:controller.params.q_pos": 1.0e+3
        "MPC (preview) /10:controller.params.q_vel": 10.0
        "MPC (no preview) x10:controller.params.q_pos": 1.0e+6
        "MPC (no preview) x10:controller.params.q_vel": 1.0e+4
        "MPC (no preview) /10:controller.params.q_pos": 1.0e+4
        "MPC (no preview) /10:controller.params.q_vel": 1.0e+2
        "tension MPC x10:controller.params.q_pos": 1.0e+5
        "tension MPC x10:controller.params.q_vel": 1.0e+3
        "tension MPC /10:controller.params.q_pos": 1.0e+3
        "tension MPC /10:controller.params.q_vel": 10.0
    - label: four_torque
      set:
        rig: four_cable
        # caps A1 22.73 N, A2 30.30 N, A3/A4 189 N (the driver's peak); no box
        limits: {tension: {torque_index: [36, 48, 300, 300], drum_radius: 0.016}}
        reference:
          kind: stack
          parts:
            - {kind: constant, position: 0.0}
            - {kind: quintic, start: 0.6, end: 0.7, t0: 1.0, t1: 1.5}
        duration: 5.0
        effects:
          <<: *bench
          drive:
            winch: {<<: *winch, drum_radius: 0.016, torque_index: [36, 48, 300, 300]}
            cable: {EA: 2.0e+4, damping: 20.0}
        # frozen weights, four-cable torque (tuning.yaml, four_torque_tune)
        "MPC (preview):controller.params.q_pos": 1.0e+5
        "MPC (preview):controller.params.q_vel": 1.0e+3
        "MPC (no preview):controller.params.q_pos": 1.0e+6
        "MPC (no preview):controller.params.q_vel": 1.0e+4
        "tension MPC:controller.params.q_pos": 1.0e+4
        "tension MPC:controller.params.q_vel": 1.0e+2
        # the tuning factor: the frozen weights x10 and /10
        "MPC (preview) x10:controller.params.q_pos": 1.0e+6
        "MPC (preview) x10:controller.params.q_vel": 1.0e+4
        "MPC (preview) /10:controller.params.q_pos": 1.0e+4
        "MPC (preview) /10:controller.params.q_vel": 1.0e+2
        "MPC (no preview) x10:controller.params.q_pos": 1.0e+7
        "MPC (no preview) x10:controller.params.q_vel": 1.0e+5
        "MPC (no preview) /10:controller.params.q_pos": 1.0e+5
        "MPC (no preview) /10:controller.params.q_vel": 1.0e+3
        "tension MPC x10:controller.params.q_pos": 1.0e+5
        "tension MPC x10:controller.params.q_vel": 1.0e+3
        "tension MPC /10:controller.params.q_pos": 1.0e+3
        "tension MPC /10:controller.params.q_vel": 10.0
    # The headroom map (configs/section4b/headroom.yaml) in the main study: the two-cable rig
    # under wrench hold with the box's upper bound raised above the weight (29.42 N) by 0.1,
    # 0.45 (just above the lift's peak need, 0.42 N), 1 and 4 N; with two_printed_wh (0.02 N)
    # five headrooms for page 1's figure. Same weights as the printed box (frozen there).
    - label: two_head_0.1
      set: &two_head
        <<: *two_box
        hold: wrench
        "tension MPC:hold": tension
        limits.box: {lower: [null, 28.9], upper: [null, 29.5]}
    - label: two_head_0.45
      set: {<<: *two_head, limits.box: {lower: [null, 28.9], upper: [null, 29.85]}}
    - label: two_head_1
      set: {<<: *two_head, limits.box: {lower: [null, 28.9], upper: [null, 30.4]}}
    - label: two_head_4
      set: {<<: *two_head, limits.box: {lower: [null, 28.9], upper: [null, 33.4]}}
metrics:
  band: 0.01                 # m: "back on target" = |error| within 1 cm
# The paper's two claims of Section IV-B, evaluated per case and MPC family (each at its frozen
# weight: one comparison per case and family) from summary.csv; the report opens with their
# verdict. Differences within the default margin, max(the metric's resolution, 1 % of the larger
# value) (0.1 mm; 0.01 s), are ties; a run that diverged or hit the floor loses; a run whose
# delivered force left its limit is left out of the count and named (limits_kept: required).
# ENV 10 ms is not a subject: it is the rate factor (docs/study.md).
claims:
  - name: MPC deviates further
    text: under the same limits the MPC deviates further from the target than ENV (max |e_z|)
    metric: max_err_z
    subject: ENV 1 ms
    against: [MPC (preview), MPC (no preview), tension MPC]
    better: lower
  - name: ENV returns sooner
    text: ENV converges back to the target faster than the MPC (back within 1 cm for good)
    metric: settle_z
    subject: ENV 1 ms
    against: [MPC (preview), MPC (no preview), tension MPC]
    better: lower
    nan: worst                 # never back within the band = the latest
