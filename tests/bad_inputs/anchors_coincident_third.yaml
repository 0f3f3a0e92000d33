name: bad
scenario:
  rig:
    anchors: [[-1.0, 2.0], [1.0, 2.0], [-1.0, 2.0]]
    mass: 3.0
  reference: {kind: constant, position: [0.0, 1.0]}
  duration: 0.05
controllers:
  - {name: pd, label: A}
