name: bad
scenario:
  rig: {preset: one_cable, mass: 1.0e+300}
  limits: {box: {upper: [5.2]}}
  reference: {kind: constant, position: 1.0}
  duration: 0.05
controllers:
  - {name: pd, label: A}
