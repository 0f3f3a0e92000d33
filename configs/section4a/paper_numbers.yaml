# Section IV-A of the paper as one study: every scenario of this folder (one case each), and
# the numbers and statements the paper prints about them as claims, so that the report opens
# with where they hold and where they do not.
#
#   cdr-study run configs/section4a/paper_numbers.yaml --jobs 2   # -> results/s4a_paper_numbers/
#
# The cases restate the scenario files beside this one (same rig, box, reference, duration and
# controller parameters; the reasons for each choice are in those files' comments); the files
# stay the way to simulate one of them alone (cdr-study simulate configs/section4a/<file>).
#
# Where each printed number comes from (the paper's Section IV-A):
#   one-cable, Fig. 5 and the text beside it: "Without any limits, the maximum tracking error
#     in simulation is 3x10^-4 m, and the maximum cable force is 5.7 N. Experimental results
#     show a maximum tracking error of 4.3x10^-3 m and a maximum cable force of 6.7 N."
#   one-cable, Fig. 6 and its text: Limit 1 u_max = 5.2 N, Limit 2 u_max = 5.03 N; "as the
#     constraint on motor output torque increases, the trajectory tracking error also grows";
#     "in the scenario labeled Limit 2 ... the actual trajectory tracking error has reached
#     0.89 m" (the text does not say simulation or experiment).
#   two-cable, Fig. 7 and its text: u_1 (x) is not limited in the simulation, "so the motion
#     along the x-direction in Fig. 7 and Fig. 10 remains unaffected"; the experiment's maximum
#     errors 0.097 m (z) and 0.031 m (x); "the trajectory envelopes depicted in Figs. 7 and 10
#     both envelop the actual trajectories".
#   two-cable, Fig. 8 text: "when motor output torque is limited, Cable 1's tension ...
#     decreases from 23.4 N to 22.5 N, and Cable 2's tension is reduced from 23.4 to 22.9 N".
#   four-cable, Fig. 10 text: the experiment's maximum errors 0.073 m (x) and 0.145 m (z).
#   four-cable, Fig. 11 text: cable 1 from 35.2 N to 31.8 N, cable 2 from 42.7 N to 38.7 N
#     (unlimited to limited, experiment).
#
# Tolerances: half a unit of the printed number's last digit (3e-4 m: +-0.5e-4 m; 5.7 N:
# +-0.05 N; 0.89 m: +-0.005 m; 0.097 m: +-0.0005 m ...), i.e. "the same number as printed".
# Experimental numbers are claims too, labelled (exp): a noise-free simulation of an idealised
# rig is not expected to reproduce them (the paper itself reports 3e-4 m simulated against
# 4.3e-3 m measured); the verdict says how far ours are. The paper prints no reference
# trajectory: ours were chosen so that the unlimited one-cable peak force is 5.7 N and the
# Limit 2 error about 0.89 m (one_cable_nolimit.yaml explains), so those two claims test that
# choice, not the controller alone. The four-cable box as printed (upper 29.34 N below the
# 29.4 N weight) cannot hold the platform up; four_zbox_feasible is a labelled variant (29.60 N).
# docs/study.md reads the verdict.
name: s4a_paper_numbers
description: >-
  Section IV-A: the envelope controller (paper's parameters) on the one-, two- and four-cable
  rigs, with and without the printed limits, against the numbers the paper prints
scenario:
  rig: one_cable
  reference: &one_ref {kind: quintic, start: 0.5, end: 1.5, t0: 1.0, t1: 3.05}   # m, s
  duration: 12.0             # s
  dt: 0.001                  # s
controllers:
  - {name: envelope, label: ENV, params: {preset: one_cable}}
sweep:
  cases:
    - label: one_nolimit                 # one_cable_nolimit.yaml
      set: {rig: one_cable}
    - label: one_nolimit_printed19       # one_cable_nolimit_printed19.yaml: (19) as printed
      set: {rig: one_cable, controller.params.compensate_gravity: false}
    - label: one_limit1                  # one_cable_limit1.yaml
      set: {rig: one_cable, limits.box: {lower: [null], upper: [5.2]}}       # N
    - label: one_limit2                  # one_cable_limit2.yaml
      set: {rig: one_cable, limits.box: {lower: [null], upper: [5.03]}}      # N
    - label: two_nolimit                 # two_cable_nolimit.yaml
      set: &two
        rig: two_cable
        controller.params.preset: two_cable
        reference: &two_ref
          kind: stack
          parts:
            - {kind: sinusoid, offset: 0.0, amplitude: 0.1, frequency: 0.2, phase: -1.5707963267948966}
            - {kind: quintic, start: 0.78, end: 0.88, t0: 1.0, t1: 3.0}
    - label: two_zbox                    # two_cable_zbox.yaml: the printed box
      set:
        <<: *two
        limits.box: {lower: [null, 28.9], upper: [null, 29.42]}             # N
    - label: four_nolimit                # four_cable_nolimit.yaml
      set: &four
        rig: four_cable
        controller.params.preset: four_cable
        duration: 18.0
        reference:
          kind: stack
          parts:
            - {kind: sinusoid, offset: 0.0, amplitude: 0.1, frequency: 0.2, phase: -1.5707963267948966}
            - kind: sum
              parts:
                - {kind: quintic, start: 0.6, end: 0.7, t0: 1.0, t1: 3.0}
                - {kind: quintic, start: 0.0, end: -0.1, t0: 8.0, t1: 9.0}
    - label: four_zbox_printed           # four_cable_zbox_printed.yaml: infeasible, 6 s
      set:
        <<: *four
        duration: 6.0
        limits.box: {lower: [null, 28.34], upper: [null, 29.34]}            # N, as printed
    - label: four_zbox_feasible          # four_cable_zbox_feasible.yaml: NOT printed
      set:
        <<: *four
        limits.box: {lower: [null, 28.34], upper: [null, 29.60]}            # N, variant
metrics:
  band: 0.01                 # m
claims:
  # --- one-cable, Fig. 5
  - name: 1c max error, no limit (sim)
    text: "one-cable, no limit: max tracking error 3e-4 m (Fig. 5, simulation)"
    metric: max_err_z
    subject: ENV
    value: 3.0e-4            # m
    margin: 0.5e-4        # m
    cases: [one_nolimit, one_nolimit_printed19]
  - name: 1c max force, no limit (sim)
    text: "one-cable, no limit: max cable force 5.7 N (Fig. 5, simulation)"
    metric: tension_max_1
    subject: ENV
    value: 5.7               # N
    margin: 0.05          # N
    cases: [one_nolimit]
  - name: 1c max error, no limit (exp)
    text: "one-cable, no limit: max tracking error 4.3e-3 m (Fig. 5, experiment)"
    metric: max_err_z
    subject: ENV
    value: 4.3e-3            # m
    margin: 0.05e-3       # m
    cases: [one_nolimit]
  - name: 1c max force, no limit (exp)
    text: "one-cable, no limit: max cable force 6.7 N (Fig. 5, experiment)"
    metric: tension_max_1
    subject: ENV
    value: 6.7               # N
    margin: 0.05          # N
    cases: [one_nolimit]
  # --- one-cable, Fig. 6
  - name: 1c error grows with the limit
    text: "one-cable: the tighter the limit (none, Limit 1, Limit 2), the larger the error (Fig. 6)"
    metric: max_err_z
    subject: ENV
    trend: increasing
    over: [one_nolimit, one_limit1, one_limit2]
    margin: 1.0e-5        # m
  - name: 1c max error, Limit 2
    text: "one-cable, Limit 2: the tracking error reaches 0.89 m (Fig. 6 text)"
    metric: max_err_z
    subject: ENV
    value: 0.89              # m
    margin: 0.005         # m
    cases: [one_limit2]
  # --- every rig: the envelope contains the error (Figs. 5, 7, 10)
  - name: envelope contains the error
    text: "the trajectory envelope always contains the actual trajectory (Figs. 5, 7, 10)"
    metric: env_outside_time
    subject: ENV
    value: 0.0               # s outside the envelope
    margin: 0.0
  # --- two-cable, Figs. 7-8
  # The tensions the paper prints are levels read off its figures ("decreases from 23.4 N to
  # 22.5 N"), so ours are the mean over the run. (First stated with the max over the run: that
  # is set by the x sinusoid's peak before the z limit binds, 28.37 N with and without the box,
  # a tie that says nothing about the level; docs/study.md has both.)
  - name: x unaffected by the z box (sim)
    text: "x is not limited, so its motion is unaffected: max |e_x| within 1 mm (Figs. 7, 10, sim)"
    metric: max_err_x
    subject: ENV
    value: 0.0               # m
    margin: 1.0e-3        # m: "unaffected" read as below 1 mm
    cases: [two_*, four_*]
  - name: 2c max z error, limited (exp)
    text: "two-cable, limited: max z error 0.097 m (Fig. 7, experiment)"
    metric: max_err_z
    subject: ENV
    value: 0.097             # m
    margin: 0.0005        # m
    cases: [two_zbox]
  - name: 2c max x error, limited (exp)
    text: "two-cable, limited: max x error 0.031 m (Fig. 7, experiment)"
    metric: max_err_x
    subject: ENV
    value: 0.031             # m
    margin: 0.0005        # m
    cases: [two_zbox]
  - name: 2c cable 1 tension falls with the limit
    text: "two-cable: limiting the output lowers cable 1's tension (mean over the run; Fig. 8)"
    metric: tension_mean_1
    subject: ENV
    trend: decreasing
    over: [two_nolimit, two_zbox]
    margin: 0.01          # N
  - name: 2c cable 2 tension falls with the limit
    text: "two-cable: limiting the output lowers cable 2's tension (mean over the run; Fig. 8)"
    metric: tension_mean_2
    subject: ENV
    trend: decreasing
    over: [two_nolimit, two_zbox]
    margin: 0.01          # N
  - {name: 2c cable 1 no limit (exp), text: "two-cable, no limit: cable 1 at 23.4 N (Fig. 8, experiment; ours: mean)",
     metric: tension_mean_1, subject: ENV, value: 23.4, margin: 0.05, cases: [two_nolimit]}
  - {name: 2c cable 1 limited (exp), text: "two-cable, limited: cable 1 at 22.5 N (Fig. 8, experiment; ours: mean)",
     metric: tension_mean_1, subject: ENV, value: 22.5, margin: 0.05, cases: [two_zbox]}
  - {name: 2c cable 2 no limit (exp), text: "two-cable, no limit: cable 2 at 23.4 N (Fig. 8, experiment; ours: mean)",
     metric: tension_mean_2, subject: ENV, value: 23.4, margin: 0.05, cases: [two_nolimit]}
  - {name: 2c cable 2 limited (exp), text: "two-cable, limited: cable 2 at 22.9 N (Fig. 8, experiment; ours: mean)",
     metric: tension_mean_2, subject: ENV, value: 22.9, margin: 0.05, cases: [two_zbox]}
  # --- four-cable, Figs. 10-11
  - name: 4c max z error, limited (exp)
    text: "four-cable, limited: max z error 0.145 m (Fig. 10, experiment)"
    metric: max_err_z
    subject: ENV
    value: 0.145             # m
    margin: 0.0005        # m
    cases: [four_zbox_*]
  - name: 4c max x error, limited (exp)
    text: "four-cable, limited: max x error 0.073 m (Fig. 10, experiment)"
    metric: max_err_x
    subject: ENV
    value: 0.073             # m
    margin: 0.0005        # m
    cases: [four_zbox_*]
  - name: 4c cable 1 tension falls with the limit
    text: "four-cable: limiting the output lowers cable 1's tension (mean over the run; Fig. 11)"
    metric: tension_mean_1
    subject: ENV
    trend: decreasing
    over: [four_nolimit, four_zbox_feasible]
    margin: 0.01          # N
  - name: 4c cable 2 tension falls with the limit
    text: "four-cable: limiting the output lowers cable 2's tension (mean over the run; Fig. 11)"
    metric: tension_mean_2
    subject: ENV
    trend: decreasing
    over: [four_nolimit, four_zbox_feasible]
    margin: 0.01          # N
  - {name: 4c cable 1 no limit (exp), text: "four-cable, no limit: cable 1 at 35.2 N (Fig. 11, experiment; ours: mean)",
     metric: tension_mean_1, subject: ENV, value: 35.2, margin: 0.05, cases: [four_nolimit]}
  - {name: 4c cable 1 limited (exp), text: "four-cable, limited: cable 1 at 31.8 N (Fig. 11, experiment; ours: mean)",
     metric: tension_mean_1, subject: ENV, value: 31.8, margin: 0.05, cases: [four_zbox_*]}
  - {name: 4c cable 2 no limit (exp), text: "four-cable, no limit: cable 2 at 42.7 N (Fig. 11, experiment; ours: mean)",
     metric: tension_mean_2, subject: ENV, value: 42.7, margin: 0.05, cases: [four_nolimit]}
  - {name: 4c cable 2 limited (exp), text: "four-cable, limited: cable 2 at 38.7 N (Fig. 11, experiment; ours: mean)",
     metric: tension_mean_2, subject: ENV, value: 38.7, margin: 0.05, cases: [four_zbox_*]}
