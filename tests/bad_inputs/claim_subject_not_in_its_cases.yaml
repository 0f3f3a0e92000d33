name: bad
scenario:
  rig: one_cable
  limits: {box: {upper: [5.2]}}
  reference: {kind: constant, position: 1.0}
  duration: 0.05
controllers:
  - {name: pd, label: ENV, cases: [heavy]}
  - {name: pd, label: MPC, params: {kp: 900}}
sweep:
  cases: [{label: light, set: {rig.mass: 0.3}}, {label: heavy, set: {rig.mass: 0.4}}]
claims:
  - {name: c, metric: max_err_z, subject: ENV, against: MPC, cases: [light]}
