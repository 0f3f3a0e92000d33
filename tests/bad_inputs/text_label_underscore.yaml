name: bad
scenario:
  rig: one_cable
  limits: {box: {upper: [5.2]}}
  reference: {kind: constant, position: 1.0}
  duration: 0.05
controllers:
  - {name: pd, label: "_baseline"}
