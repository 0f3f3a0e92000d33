name: bad
scenario:
  rig: one_cable
  limits: {tension: {lower: 6.0, upper: 5.0}}
  reference: {kind: constant, position: 1.0}
  duration: 0.05
controllers:
  - {name: pd, label: A}
