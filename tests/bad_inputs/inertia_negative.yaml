name: bad
scenario:
  rig:
    preset: cogiro
    inertia: [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, -0.05]]
  reference: {kind: constant, position: [0.0, 0.0, 2.264, 0.0, 0.0, 0.0]}
  duration: 0.05
controllers:
  - {name: pd, label: A}
