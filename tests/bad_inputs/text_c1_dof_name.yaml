name: bad
scenario:
  rig: {anchors: [[5.0]], mass: 0.3, dof_names: ["z\x85"], frame_upper: [6.0]}
  limits: {box: {upper: [5.2]}}
  reference: {kind: constant, position: 1.0}
  duration: 0.05
controllers:
  - {name: pd}
