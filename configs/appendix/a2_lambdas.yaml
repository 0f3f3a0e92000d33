# Fig. A2 of the paper: "influence of lambda_1+-, lambda_2+- on the envelopes".
# The lambdas (1/s) set how fast the variable envelope follows the limit: lam1 in the stage that
# widens it while the control input is clipped, lam2 in the stage that brings it back to the
# inherent envelope (controllers/envelope.py documents the law). Remark 3: larger values speed
# up the envelope's convergence, too large ones make the velocity unsmooth, and they "should be
# assigned in ascending order" (lam1 <= lam2) - yet the paper's own two/four-cable values are
# DESCENDING (lam1 = 20 > lam2 = 2; shared/spec/rigs-and-study.md problem 5), and its one-cable
# values are equal (2, 2). What to look for: how quickly the envelope widens when the limit
# binds and contracts afterwards (report figures), max_err_z and recovery, env_outside_time /
# env_violations (a slow lam1 may let the error outrun the envelope), tension_rate_max
# (unsmooth input) for large lambdas; the "ascending" and "descending" pairs side by side.
#   cdr-study run configs/appendix/a2_lambdas.yaml --jobs 2
# Upper and lower sides are set together (lam1_plus = lam1_minus, lam2_plus = lam2_minus).
extends: _base_one_cable.yaml
name: appendix_a2_lambdas
description: "Fig. A2: variable-envelope rates lam1, lam2 (ascending vs descending), one-cable, Limit 1"
sweep:
  zip:
    controller.params.lam1_plus:  [2.0, 0.5, 8.0, 20.0, 2.0, 2.0, 2.0, 20.0]
    controller.params.lam1_minus: [2.0, 0.5, 8.0, 20.0, 2.0, 2.0, 2.0, 20.0]
    controller.params.lam2_plus:  [2.0, 2.0, 2.0, 2.0, 0.5, 8.0, 20.0, 20.0]
    controller.params.lam2_minus: [2.0, 2.0, 2.0, 2.0, 0.5, 8.0, 20.0, 20.0]
    # pairs (lam1, lam2): (2,2) paper one-cable; (0.5,2) (8,2) (20,2) = paper planar, descending;
    # (2,0.5) descending; (2,8) (2,20) ascending; (20,20) both fast
