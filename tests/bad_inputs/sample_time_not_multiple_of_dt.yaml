name: bad
scenario:
  rig: two_cable
  reference: {kind: constant, position: [0.0, 0.7]}
  duration: 0.05
  effects:
    disturbances:
      - {kind: constant, force: [0.0, 0.1]}
      - {kind: band_limited, std: 0.1, cutoff: 5.0, sample_time: 0.0015}
controllers:
  - {name: pd, label: A}
