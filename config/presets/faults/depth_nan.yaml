# Frames whose depth is all NaN, 2 % of captures: the fault benchmark's depth_nan row.
faults:
  depth_nan: 0.02
