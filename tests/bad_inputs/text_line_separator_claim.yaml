name: bad
scenario:
  rig: one_cable
  limits: {box: {upper: [5.2]}}
  reference: {kind: constant, position: 1.0}
  duration: 0.05
controllers:
  - {name: pd, label: ENV}
  - {name: pd, label: MPC, params: {kp: 900}}
claims:
  - {name: c, metric: max_err_z, subject: ENV, against: MPC, text: "ENV wins\u2028(really)"}
