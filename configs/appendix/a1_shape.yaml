# Fig. A1 of the paper: "influence of beta_Amp, beta_bias and xi on the envelopes".
# The inherent envelope is phi(t) = bA exp(-xi t) + bB (m, half-width, both sides): bA is its
# initial extra width, bB its final half-width, xi how fast it shrinks to bB. Remark 3: larger
# bA and bB and smaller xi make the controller more TOLERANT of tracking error (wider envelope,
# softer action: z1 = tan(pi e / (2 phi)) is smaller for the same error), the reverse less
# tolerant. What to look for (summary.csv / report): max_err_z and rms_err_z should rise with
# bA, bB and fall with xi where the inherent envelope matters (t < ~3 s); env_outside_time and
# env_violations should stay 0 for every value (the envelope must always contain the error);
# with bB small the controller is stiffer near the target (tension_rate_max up).
#   cdr-study run configs/appendix/a1_shape.yaml --jobs 2
# One parameter at a time about the paper's values (bA 0.32, bB 0.04, xi 1), each under Limit 1
# and with the box far above the need (upper 100 N: no limit binds): 14 runs.
# The claims state Remark 3 as trends of max |e_z| along each parameter, per box (the verdict
# pairs each step with the same box); docs/study.md reads them.
extends: _base_one_cable.yaml
name: appendix_a1_shape
description: "Fig. A1: inherent envelope shape (bA, bB, xi), one-cable rig, Limit 1"
sweep:
  cases:
    - {label: paper, set: {}}
    - {label: bA=0.16, set: {controller.params.bA: 0.16}}
    - {label: bA=0.64, set: {controller.params.bA: 0.64}}
    - {label: bB=0.02, set: {controller.params.bB: 0.02}}
    - {label: bB=0.08, set: {controller.params.bB: 0.08}}
    - {label: xi=0.5, set: {controller.params.xi: 0.5}}
    - {label: xi=2, set: {controller.params.xi: 2.0}}
  grid:
    limits.box.upper: [[5.2], [100.0]]   # N: Limit 1, and no binding limit
claims:
  - name: larger bA tolerates more error
    text: "Remark 3 / Fig. A1: increasing bA widens the envelope and the error it tolerates"
    metric: max_err_z
    subject: ENV
    trend: increasing
    over: [bA=0.16, paper, bA=0.64]
    margin: 1.0e-5        # m: steps within 0.01 mm are ties
  - name: larger bB tolerates more error
    text: "Remark 3 / Fig. A1: increasing bB widens the envelope and the error it tolerates"
    metric: max_err_z
    subject: ENV
    trend: increasing
    over: [bB=0.02, paper, bB=0.08]
    margin: 1.0e-5        # m
  - name: larger xi tolerates less error
    text: "Remark 3 / Fig. A1: increasing xi shrinks the envelope faster: less error tolerated"
    metric: max_err_z
    subject: ENV
    trend: decreasing
    over: [xi=0.5, paper, xi=2]
    margin: 1.0e-5        # m
  - name: envelope contains the error
    text: "the envelope contains the error for every shape (no time outside it)"
    metric: env_outside_time
    subject: ENV
    value: 0.0               # s
    margin: 0                # exactly none
