name: bad
scenario:
  rig: one_cable
  limits: {tension: {upper: 6.0}}
  reference: {kind: constant, position: 1.0}
  duration: 20.0
  effects:
    drive:
      winch: {drum_radius: 0.02, inertia: 1.0e-4, torque_index: 12}
      cable: {EA: 1.0e+15}
controllers:
  - {name: pd, label: A}
