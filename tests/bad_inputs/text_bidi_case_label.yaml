name: bad
scenario:
  rig: one_cable
  limits: {box: {upper: [5.2]}}
  reference: {kind: constant, position: 1.0}
  duration: 0.05
controllers:
  - {name: pd, label: ENV}
  - {name: pd, label: MPC, params: {kp: 900}}
sweep:
  cases: [{label: "light\u202Eyvaeh", set: {rig.mass: 0.3}}]
