name: bad
# 9.9 million plant steps: under MAX_STEPS, but the record (about 300 bytes a step on a
# four-cable rig) is over the 2 GiB a run may allocate.
scenario:
  rig: four_cable
  reference: {kind: constant, position: [0.0, 0.7]}
  duration: 9900.0
controllers:
  - {name: pd, label: A}
