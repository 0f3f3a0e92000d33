name: bad
# Starts off the line x = 0 of the three anchors, then moves onto it: rank 1 on the way.
scenario:
  rig:
    anchors: [[0.0, 0.0], [0.0, 1.0], [0.0, 3.0]]
    mass: 1.0
    frame_lower: [-1.0, 0.0]
    frame_upper: [1.0, 3.0]
  reference: {kind: quintic, start: [0.5, 2.0], end: [0.0, 2.0], t0: 0.0, t1: 1.0}
  duration: 2.0
controllers:
  - {name: pd, label: A}
