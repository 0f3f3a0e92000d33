name: bad
scenario:
  rig: two_cable
  reference: {kind: constant, position: [0.0, 0.7]}
  duration: 1.0
  effects:
    disturbances:
      - {kind: band_limited, std: 0.1, cutoff: 5.0, sample_time: 1.0e-9}
controllers:
  - {name: pd, label: A}
