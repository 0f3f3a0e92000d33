name: bad
scenario:
  rig: {anchors: [[0.0, 5.0], [2.0, 5.0]], mass: 0.3, dof_names: [z, z], frame_lower: [-1, 0], frame_upper: [3, 6]}
  limits: {box: {upper: [null, 5.2]}}
  reference: {kind: constant, position: [1.0, 1.0]}
  duration: 0.05
controllers:
  - {name: pd}
