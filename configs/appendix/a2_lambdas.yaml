# Fig. A2 of the paper: "influence of lambda_1+-, lambda_2+- on the envelopes".
# The lambdas (1/s) set how fast the variable envelope follows the limit: lam1 in the stage that
# widens it while the control input is clipped, lam2 in the stage that brings it back to the
# inherent envelope (controllers/envelope.py documents the law). Remark 3: larger values speed
# up the envelope's convergence, too large ones make the velocity unsmooth, and they "should be
# assigned in ascending order" (lam1 <= lam2) - yet the paper's own two/four-cable values are
# DESCENDING (lam1 = 20 > lam2 = 2; docs/paper-errata.md, errata 5), and its one-cable
# values are equal (2, 2). What to look for: how quickly the envelope widens when the limit
# binds and contracts afterwards (report figures), max_err_z and recovery, env_outside_time /
# env_violations (a slow lam1 may let the error outrun the envelope), tension_rate_max
# (unsmooth input) for large lambdas; the "ascending" and "descending" pairs side by side.
#   cdr-study run configs/appendix/a2_lambdas.yaml --jobs 2
# One case per pair (lam1, lam2), upper and lower sides set together (lam1_plus = lam1_minus,
# lam2_plus = lam2_minus): (2, 2) the paper's one-cable values; lam1 = 0.5, 8, 20 at lam2 = 2
# (20, 2 is the paper's planar pair: descending); lam2 = 0.5, 8, 20 at lam1 = 2 (8 and 20:
# ascending); both 20. 8 runs.
# The claims state Remark 3 as trends along each lambda: a larger one speeds up the envelope's
# convergence (read as the error back within the 1 cm band for good sooner, settle_z; "never
# back" is the latest), too large ones make the motion unsmooth (read as the input's max rate
# rising, tension_rate_max); docs/study.md reads them.
extends: _base_one_cable.yaml
name: appendix_a2_lambdas
description: "Fig. A2: variable-envelope rates lam1, lam2 (ascending vs descending), one-cable, Limit 1"
sweep:
  cases:
    - {label: paper, set: {}}
    - {label: lam1=0.5, set: {controller.params.lam1_plus: 0.5, controller.params.lam1_minus: 0.5}}
    - {label: lam1=8, set: {controller.params.lam1_plus: 8.0, controller.params.lam1_minus: 8.0}}
    - {label: lam1=20, set: {controller.params.lam1_plus: 20.0, controller.params.lam1_minus: 20.0}}
    - {label: lam2=0.5, set: {controller.params.lam2_plus: 0.5, controller.params.lam2_minus: 0.5}}
    - {label: lam2=8, set: {controller.params.lam2_plus: 8.0, controller.params.lam2_minus: 8.0}}
    - {label: lam2=20, set: {controller.params.lam2_plus: 20.0, controller.params.lam2_minus: 20.0}}
    - label: both=20
      set:
        controller.params.lam1_plus: 20.0
        controller.params.lam1_minus: 20.0
        controller.params.lam2_plus: 20.0
        controller.params.lam2_minus: 20.0
claims:
  - name: larger lam1 returns sooner
    text: "Remark 3 / Fig. A2: increasing lam1 speeds up the envelope's convergence (back sooner)"
    metric: settle_z
    subject: ENV
    trend: decreasing
    over: [lam1=0.5, paper, lam1=8, lam1=20]
    margin: 1.0e-3        # s: the plant step
    nan: worst
  - name: larger lam2 returns sooner
    text: "Remark 3 / Fig. A2: increasing lam2 speeds up the envelope's convergence (back sooner)"
    metric: settle_z
    subject: ENV
    trend: decreasing
    over: [lam2=0.5, paper, lam2=8, lam2=20]
    margin: 1.0e-3        # s
    nan: worst
  - name: larger lam1 is less smooth
    text: "Remark 3: too large lambdas make the motion unsmooth (max input rate rises with lam1)"
    metric: tension_rate_max
    subject: ENV
    trend: increasing
    over: [lam1=0.5, paper, lam1=8, lam1=20]
    margin: 0.1           # N/s
  - name: larger lam2 is less smooth
    text: "Remark 3: too large lambdas make the motion unsmooth (max input rate rises with lam2)"
    metric: tension_rate_max
    subject: ENV
    trend: increasing
    over: [lam2=0.5, paper, lam2=8, lam2=20]
    margin: 0.1           # N/s
  - name: envelope contains the error
    text: "the envelope contains the error for every pair of rates (no time outside it)"
    metric: env_outside_time
    subject: ENV
    value: 0.0               # s
    margin: 0                # exactly none
