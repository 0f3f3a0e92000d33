# The out-of-tree controller beside the built-ins, through the same runner, metrics and report:
#   cd examples/time_scaling && PYTHONPATH=. cdr-study run study.yaml --out results
# One-cable rig, the paper's Limit 2 (u_max = 5.03 N: 0.032 N above the weight), a 0.6 m lift
# in 3 s that the limit cannot follow.
name: time_scaling_study
description: time-scaled PD (out of tree) vs PID with anti-windup vs the envelope controller
scenario:
  rig: one_cable
  limits:
    box: {upper: [5.03]}
  reference: {kind: quintic, start: 1.0, end: 1.6, t0: 0.5, t1: 3.5}
  duration: 10.0
controllers:
  - {name: "time_scaling:TimeScalingPD", label: time-scaling, params: {kp: 400.0, kd: 40.0}}
  - {name: pid, label: PID, params: {kp: 400.0, kd: 40.0, ki: 1000.0}}
  - {name: envelope, label: envelope, params: {preset: one_cable}}
