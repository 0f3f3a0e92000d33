# The controllers on the spatial 8-cable rigs (6 DOF, rigid platform) under a tension limit.
#
#   cdr-study run configs/spatial.yaml --jobs 2        # -> results/spatial/ (+ report/)
#
# Rigs (plants/rigid_presets.py states their geometry and sources; docs/spatial-model.md):
#   cogiro    suspended, after LIRMM/Tecnalia's CoGiRo: 8 cables from ~5.4 m high anchors to a
#             91 kg platform; rated cable limits 100 .. 5000 N.
#   ipanema3  fully constrained, after Fraunhofer IPA's IPAnema 3: 4 cables from above, 4 from
#             below, a 30 kg platform, 500 N preload; 50 .. 3000 N (chosen, see the preset).
# Reference: from the rig's home pose, a rest-to-rest quintic move of all six DOF at once
# (1.0, 0.5, 0.5 m in x, y, z; 0.1, -0.1, 0.3 rad in roll, pitch, yaw) over 0.5 .. 1.7 s,
# then hold until 3 s. The controller starts on the reference at rest.
# Cases (sweep.cases): each rig at its rated upper tension limit (the limit never binds) and
# under a tight one:
#   cogiro_500N    the move's accelerations need more than 500 N over t = 0.66 .. 0.90 s while
#                  every pose stays statically feasible: the load-time workspace check
#                  (plants.workspace) prints a warning and the records carry it in
#                  meta["workspace_warnings"].
#   ipanema3_700N  a 0.9 s move, feasible throughout under 700 N (no warning) but with little
#                  margin: static feasibility ends between 650 and 700 N (the 500 N preload's
#                  internal force takes most of it). PID/LQR's wrench is distributed inside
#                  the bounds by the actuator. The tension MPCs' input reference (the reference
#                  wrench distributed nearest the preload, bounds ignored) is ~680 N on the
#                  upper cables at rest and above 700 N during the move, so their input cost
#                  pulls against the limit: they deviate ~25x more here than at the rated
#                  limit (measured: max |e_z| 60 mm vs 1 mm), a design choice of their input
#                  reference, not a model error.
#
# Controllers (all see the exact state and the plant's own model):
#   ENV    the envelope controller per DOF with u = M(x)^-1 J^T F (the paper's Eq. (9)); its
#          default parameters (the paper's, one value for every DOF, m and rad alike).
#   TMPC   tension-space LTV MPC on the rigid model (plants.rigid_symbolic), 10 ms, N = 20.
#   NMPC   nonlinear multiple-shooting MPC (IPOPT) on the same model, 20 ms, N = 10.
#   PID    computed-torque PID through the inverse dynamics, back-calculation anti-windup.
#   LQR    per-DOF DARE gain on the feedback-linearised double integrator (computed torque).
#   The linear MPC (mpc_linear) refuses a rigid rig (its model is the point mass's m p'' = w + mg),
#   so it is not in this study.
# All run on the readable loop (meta["loop"] says why: the compiled kernels are the point
# mass's). Size: 4 cases x 5 controllers = 20 runs, a few minutes on 2 cores.
name: spatial
description: >-
  Envelope controller, tension-space and nonlinear MPC, PID and LQR on the spatial 8-cable rigs
  CoGiRo (suspended) and IPAnema 3 (fully constrained), 6 DOF, rated and tight tension limits
scenario:
  rig: cogiro
  limits:
    tension: {lower: 100.0, upper: 5000.0}   # N
  reference:
    kind: quintic
    start: [0.0, 0.0, 2.264, 0.0, 0.0, 0.0]          # m, m, m, rad, rad, rad (cogiro home)
    end: [1.0, 0.5, 2.764, 0.1, -0.1, 0.3]
    t0: 0.5                                          # s
    t1: 1.7
  duration: 3.0               # s
  dt: 0.001                   # s, plant step (RK4 on the quaternion form)
controllers:
  - {name: envelope, label: ENV}
  - {name: mpc_tension, label: TMPC, params: {period: 0.01, horizon: 20}}
  - {name: mpc_nonlinear, label: NMPC, params: {period: 0.02, horizon: 10}}
  - {name: pid, label: PID, params: {kp: 400.0, kd: 40.0, ki: 1000.0}}
  - {name: lqr, label: LQR, params: {q_pos: 1.0e+4, q_vel: 100.0, r: 0.01}}
sweep:
  cases:
    - {label: cogiro_rated, set: {limits.tension.upper: 5000.0}}
    - {label: cogiro_500N, set: {limits.tension.upper: 500.0}}
    - label: ipanema3_rated
      set:
        rig: ipanema3
        limits.tension: {lower: 50.0, upper: 3000.0}
        reference.start: [0.0, 0.0, 1.3, 0.0, 0.0, 0.0]      # ipanema3 home
        reference.end: [1.0, 0.5, 1.7, 0.1, -0.1, 0.3]
        reference.t1: 1.4
    - label: ipanema3_700N
      set:
        rig: ipanema3
        limits.tension: {lower: 50.0, upper: 700.0}
        reference.start: [0.0, 0.0, 1.3, 0.0, 0.0, 0.0]
        reference.end: [1.0, 0.5, 1.7, 0.1, -0.1, 0.3]
        reference.t1: 1.4
metrics:
  band: 0.01                  # m or rad: settled when |error| is back within it for good
claims:
  # The paper's two claims (Section IV-B), restated for six DOF under a tension limit; x is the
  # DOF with the largest move. Evaluated per case; the rated cases are the unlimited control.
  - name: deviates less
    text: under the same limits the MPCs deviate further from the target than ENV
    metric: max_err_x
    subject: ENV
    against: [TMPC, NMPC]
    better: lower
  - name: returns sooner
    text: ENV converges back to the target faster than the MPCs
    metric: settle_x
    subject: ENV
    against: [TMPC, NMPC]
    better: lower
    nan: worst
  - name: beats PID on yaw
    text: ENV tracks the yaw better than the computed-torque PID
    metric: max_err_psi
    subject: ENV
    against: [PID]
    better: lower
