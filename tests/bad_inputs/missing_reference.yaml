name: bad
scenario:
  rig: one_cable
  limits: {box: {upper: [5.2]}}
  duration: 0.05
controllers:
  - {name: pd, label: A}
