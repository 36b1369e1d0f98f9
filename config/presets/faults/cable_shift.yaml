# The cable moves (up to faults.cable_shift_max_m) between the look and a move's first grasp, 5 % of
# such grasps: the fault benchmark's cable_shift row.
faults:
  cable_shift: 0.05
