format: handloom-demonstration/2
knot: '4_1'
description: figure-eight, recorded by `python -m app.demonstrate figure-eight` on
  the straight B1 cable
replay_by: fraction
final_crossings: 4
actions:
- arm: right
  crossings_before: 0
  pick:
    arc_m: 0.22226325525713694
    interval: 0
    fraction: 0.25220704521363857
  displacement:
    along_m: 0.2658956594715452
    across_m: 0.2499031007751938
  lift_m: 0.1
- arm: right
  crossings_before: 0
  pick:
    arc_m: 0.22293757310848114
    interval: 0
    fraction: 0.25436564673844214
  displacement:
    along_m: 0.2572212527036998
    across_m: 0.08008671363809257
  lift_m: 0.1
- arm: left
  crossings_before: 0
  pick:
    arc_m: 0.22405347923380844
    interval: 0
    fraction: 0.25323878573541975
  displacement:
    along_m: 0.2897137102683852
    across_m: 0.10004771768351126
  lift_m: 0.1
- arm: right
  crossings_before: 1
  pick:
    arc_m: 0.010661940889142577
    interval: 0
    fraction: 0.03363943661044952
  displacement:
    along_m: 0.12626863645435293
    across_m: -0.04740413195879586
  lift_m: 0.1
- arm: left
  crossings_before: 1
  pick:
    arc_m: 0.011695456324889312
    interval: 0
    fraction: 0.03921971288143346
  displacement:
    along_m: 0.06282004755107971
    across_m: -0.41215116279069763
  lift_m: 0.011
  hold:
    arc_m: 0.7214025542325598
    interval: 2
    fraction: 0.2687902576980395
    lift_m: 0.04
- arm: left
  crossings_before: 2
  pick:
    arc_m: 0.011090040668220651
    interval: 0
    fraction: 0.049424022946825845
  displacement:
    along_m: 0.34575965995588076
    across_m: -0.23604840196605276
  lift_m: 0.011
  hold:
    arc_m: 0.569164654974717
    interval: 2
    fraction: 0.761975965833476
    lift_m: 0.06
