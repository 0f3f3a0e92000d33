# Shared base of the appendix parameter studies (Figs. A1-A3): the one-cable rig of Section IV-A
# under Limit 1 (w_z <= 5.2 N, 0.20 N = 0.40 m/s^2 above the 4.998 N weight), the reference of
# configs/section4a/one_cable_limit1.yaml (a 1 m quintic lift over t = 1 .. 3.05 s that needs
# 5.7 N unlimited, then a hold), the envelope controller with the paper's one-cable parameters.
# The limit binds through the lift, so each parameter's effect shows both on the inherent
# envelope (t < 1 s and after the catch-up) and on the variable one (while the limit binds).
# The A1-A3 files extend it; run alone it is the single paper-parameter run.
name: appendix_base
scenario:
  rig: one_cable
  limits:
    box:
      lower: [null]
      upper: [5.2]          # N, Limit 1
  reference: {kind: quintic, start: 0.5, end: 1.5, t0: 1.0, t1: 3.05}   # m, s
  duration: 8.0             # s: the envelope is back to the inherent one by ~6 s
  dt: 0.001                 # s; the envelope controller runs at every plant step
controllers:
  - {name: envelope, label: ENV, params: {preset: one_cable}}
metrics:
  band: 0.01                # m
