# Knot tying in simulation: the tie-knot tree replays the overhand demonstration on a B1 cable.
# Swap session.demonstration for another file, session.scene for B2 / B3 (one or two distractor cables).
session:
  tree: tie-knot
  scene: B1
  demonstration: config/demonstrations/overhand.yaml
  max_minutes: 6.0       # a demonstration of four moves takes about a minute of robot time
cable:
  length_m: 0.9          # the B tiers' cable (hardware/sim/scenes/tiers.py); the same 0.03 kg/m as the default
  mass_kg: 0.027
