name: bad
scenario:
  rig:
    anchors: [[0.0, 2.0]]
    mass: 3.0
  limits: {box: {upper: [5.2]}}
  reference: {kind: constant, position: 1.0}
  duration: 0.05
controllers:
  - {name: pd, label: A}
