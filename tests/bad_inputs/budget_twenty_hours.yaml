name: bad
scenario:
  rig: one_cable
  limits: {box: {upper: [5.2]}}
  reference: {kind: constant, position: 1.0}
  duration: 72000.0
  dt: 1.0e-4
controllers:
  - {name: pd, label: A}
