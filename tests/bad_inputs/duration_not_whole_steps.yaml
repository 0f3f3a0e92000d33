name: bad
scenario:
  rig: one_cable
  limits: {box: {upper: [5.2]}}
  reference: {kind: constant, position: 1.0}
  duration: 1.0005
controllers:
  - {name: pd, label: A}
