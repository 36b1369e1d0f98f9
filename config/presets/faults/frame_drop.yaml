# Camera frames that never arrive, 2 % of captures: the fault benchmark's frame_drop row.
faults:
  frame_drop: 0.02
