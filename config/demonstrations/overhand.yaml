format: handloom-demonstration/2
knot: '3_1'
description: overhand, recorded by `python -m app.demonstrate overhand` on the straight
  B1 cable
replay_by: fraction
final_crossings: 3
actions:
- arm: right
  crossings_before: 0
  pick:
    arc_m: 0.011428985952285971
    interval: 0
    fraction: 0.012968723838222788
  displacement:
    along_m: 0.23672992877639623
    across_m: 0.2499031007751938
  lift_m: 0.1
- arm: right
  crossings_before: 0
  pick:
    arc_m: 0.013419217606548411
    interval: 0
    fraction: 0.01531144179968597
  displacement:
    along_m: 0.0641811400316367
    across_m: 0.26468626224103475
  lift_m: 0.1
- arm: left
  crossings_before: 0
  pick:
    arc_m: 0.012102962018530871
    interval: 0
    fraction: 0.013668320079943026
  displacement:
    along_m: -0.06137693447561018
    across_m: 0.3067843265084162
  lift_m: 0.1
- arm: left
  crossings_before: 1
  pick:
    arc_m: 0.010954213556256732
    interval: 0
    fraction: 0.07626509986034673
  displacement:
    along_m: 0.3794519079843173
    across_m: 0.09554327824912186
  lift_m: 0.011
  hold:
    arc_m: 0.37409310034626136
    interval: 1
    fraction: 0.7227362409572247
    lift_m: 0.09
