# Fig. A3 of the paper: "influence of gamma, delta_k1, delta_k2, sigma_k1, sigma_k2 and eps_k2
# on envelopes and control input".
# gam (0 < gam <= 1) is the exponent of the finite-time terms; d1, s1 the linear and
# finite-time gains on the first error surface z1, d2, s2 those on z2; eps (s) the time constant
# of the first-order filter on the virtual control. Remark 3: pick gam large within (0, 1] to
# avoid discontinuous input; too large d/s cause input fluctuations; the d's and s's "should be
# assigned in ascending order" (d1 <= d2, s1 <= s2) - the paper's printed values are not
# (one-cable d1 = 10 > d2 = 3; planar d1 = 500 > d2 = 3); eps: 0.9 gives fluctuating input and a
# slightly fluctuating trajectory, 0.1 less, 0.01 none (the paper's three values, reproduced
# here), too small passes noise. What to look for: tension_rate_max (input fluctuation) and
# max_err_z / rms_err_z per case; env_outside_time / env_violations; the input panels of the
# report for the eps cases. Note the paper's parameters already break the proof's condition
# (A.19) 1/eps - 1/2 - Zphi^2/2 > 0 (spec problem 4): larger eps breaks it sooner.
#   cdr-study run configs/appendix/a3_gains.yaml --jobs 2
# One parameter at a time about the paper's one-cable values
# (gam 0.75, d1 10, s1 1, d2 3, s2 1, eps 0.01), each under Limit 1 and with the box far above
# the need (upper 100 N: no limit binds): 28 runs.
# The claims state Remark 3 as trends along each parameter, per box: input fluctuation read as
# the input's max rate (tension_rate_max, N/s) - falling with gam, rising with d1, d2, s1, s2,
# falling as eps goes 0.9 -> 0.1 -> 0.01 (with the trajectory's fluctuation, max |e_z|, too);
# docs/study.md reads them.
extends: _base_one_cable.yaml
name: appendix_a3_gains
description: "Fig. A3: gam, d1, d2, s1, s2, eps of the envelope controller, one-cable, Limit 1"
sweep:
  cases:
    - {label: paper, set: {}}
    - {label: gam=0.5, set: {controller.params.gam: 0.5}}
    - {label: gam=1, set: {controller.params.gam: 1.0}}
    - {label: d1=3, set: {controller.params.d1: 3.0}}
    - {label: d1=100, set: {controller.params.d1: 100.0}}
    - {label: d2=1, set: {controller.params.d2: 1.0}}
    - {label: d2=10, set: {controller.params.d2: 10.0}}
    - {label: d2=30, set: {controller.params.d2: 30.0}}
    - {label: s1=0.3, set: {controller.params.s1: 0.3}}
    - {label: s1=3, set: {controller.params.s1: 3.0}}
    - {label: s2=0.3, set: {controller.params.s2: 0.3}}
    - {label: s2=3, set: {controller.params.s2: 3.0}}
    - {label: eps=0.1, set: {controller.params.eps: 0.1}}
    - {label: eps=0.9, set: {controller.params.eps: 0.9}}
  grid:
    limits.box.upper: [[5.2], [100.0]]   # N: Limit 1, and no binding limit
claims:
  - name: larger gam fluctuates less
    text: "Remark 3: a larger gam (within (0, 1]) avoids fluctuations of the input"
    metric: tension_rate_max
    subject: ENV
    trend: decreasing
    over: [gam=0.5, paper, gam=1]
    margin: 0.1           # N/s
  - name: larger d1 fluctuates more
    text: "Remark 3: too large d1 causes fluctuations of the input"
    metric: tension_rate_max
    subject: ENV
    trend: increasing
    over: [d1=3, paper, d1=100]
    margin: 0.1           # N/s
  - name: larger d2 fluctuates more
    text: "Remark 3: too large d2 causes fluctuations of the input"
    metric: tension_rate_max
    subject: ENV
    trend: increasing
    over: [d2=1, paper, d2=10, d2=30]
    margin: 0.1           # N/s
  - name: larger s1 fluctuates more
    text: "Remark 3: too large s1 causes fluctuations of the input"
    metric: tension_rate_max
    subject: ENV
    trend: increasing
    over: [s1=0.3, paper, s1=3]
    margin: 0.1           # N/s
  - name: larger s2 fluctuates more
    text: "Remark 3: too large s2 causes fluctuations of the input"
    metric: tension_rate_max
    subject: ENV
    trend: increasing
    over: [s2=0.3, paper, s2=3]
    margin: 0.1           # N/s
  - name: smaller eps fluctuates less (input)
    text: "Fig. A3: eps 0.9 -> 0.1 -> 0.01, the input's fluctuation shrinks, then disappears"
    metric: tension_rate_max
    subject: ENV
    trend: decreasing
    over: [eps=0.9, eps=0.1, paper]
    margin: 0.1           # N/s
  - name: smaller eps fluctuates less (trajectory)
    text: "Fig. A3: eps 0.9 -> 0.1 -> 0.01, the trajectory's (slight) fluctuation goes too"
    metric: max_err_z
    subject: ENV
    trend: decreasing
    over: [eps=0.9, eps=0.1, paper]
    margin: 1.0e-5        # m
  - name: envelope contains the error
    text: "the envelope contains the error for every gain (no time outside it)"
    metric: env_outside_time
    subject: ENV
    value: 0.0               # s
    margin: 0                # exactly none
