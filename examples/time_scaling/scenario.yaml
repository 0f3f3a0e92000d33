# One-cable rig with the paper's Limit 2 (u_max = 5.03 N, 0.032 N above the weight) and a
# 0.6 m lift in 3 s that the limit cannot follow; the out-of-tree controller from
# time_scaling.py, found as module:Class with PYTHONPATH pointing at this folder:
#   PYTHONPATH=examples/time_scaling cdr-study simulate examples/time_scaling/scenario.yaml
name: time_scaling_demo
rig: one_cable
limits:
  box: {upper: [5.03]}
reference: {kind: quintic, start: 1.0, end: 1.6, t0: 0.5, t1: 3.5}
controller:
  name: "time_scaling:TimeScalingPD"
  params: {kp: 400.0, kd: 40.0, slow_down: 5.0}
duration: 12.0
