# Overexposed frames, every pixel at full scale, 1 % of captures: the fault benchmark's
# frame_saturated row.
faults:
  frame_saturated: 0.01
