# A two-key grid: the position gain kp of two controllers (computed-torque PD and PID) against
# the upper bound of the one-cable rig's force box (the paper's Limit 1 is 5.2 N; the weight
# is 0.51 kg x 9.8 = 4.998 N). The lowest bound, 4.8 N, is below the weight: the platform
# cannot hold itself up, sinks and stops at the floor (status hit_floor) - the report's heat map
# draws those runs as failed cells.
#   cdr-study run configs/examples/grid_example.yaml --jobs 2
# 2 controllers x 4 gains x 4 bounds = 32 runs (~10 s on 2 cores once the loop is compiled);
# results in results/grid_example/, report in results/grid_example/report/report.pdf.
name: grid_example
description: PD and PID over their gain kp and the force box's upper bound, one-cable lift
scenario:
  rig: one_cable
  limits:
    box: {lower: [null], upper: [5.2]}          # N; swept below
  reference: {kind: quintic, start: 0.5, end: 1.5, t0: 1.0, t1: 3.05}   # m, s: a 1 m lift
  duration: 6.0               # s
  dt: 0.001                   # s; both controllers run at every plant step
controllers:
  - {name: pd, label: PD, params: {kp: 400.0, kd: 40.0}}
  - {name: pid, label: PID, params: {kp: 400.0, kd: 40.0, ki: 1000.0}}
sweep:
  grid:
    controller.params.kp: [25.0, 100.0, 400.0, 1600.0]   # 1/s^2, log-spaced
    limits.box.upper: [[4.8], [5.2], [5.6], [6.0]]        # N: below the weight, Limit 1, more
metrics:
  band: 0.01                  # m: back when |e| is within 1 cm
