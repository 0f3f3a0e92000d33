name: bad
# Three anchors on the line x = 0 and a platform on it: every cable pulls along z, so the
# wrench matrix has rank 1 for 2 DOF (no force along x).
scenario:
  rig:
    anchors: [[0.0, 0.0], [0.0, 1.0], [0.0, 3.0]]
    mass: 1.0
    frame_lower: [-1.0, 0.0]
    frame_upper: [1.0, 3.0]
  reference: {kind: constant, position: [0.0, 2.0]}
  duration: 0.05
controllers:
  - {name: pd, label: A}
