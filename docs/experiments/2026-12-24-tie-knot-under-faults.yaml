# The tie-knot preset (config/presets/tasks/tie-knot.yaml) under every fault at once: docs/experiments/2026-12-24-tie-knot-under-faults.md.
session:
  tree: tie-knot
  scene: B1
  demonstration: config/demonstrations/overhand.yaml
  max_minutes: 6.0       # a demonstration of four moves takes about a minute of robot time
cable:
  length_m: 0.9          # the B tiers' cable (hardware/sim/scenes/tiers.py); the same 0.03 kg/m as the default
  mass_kg: 0.027
faults:                 # every fault at once, each at the rate its preset in config/presets/faults/ calls realistic
  grasp_miss: 0.05
  grasp_slip: 0.03
  cable_shift: 0.05
  frame_drop: 0.02
  frame_late: 0.02
  frame_black: 0.01
  frame_saturated: 0.01
  depth_nan: 0.02
  command_timeout: 0.01
  command_failure: 0.01
  protective_stop: 0.01
