# The camera hands over the frame before, with its old timestamp, 2 % of captures: the fault
# benchmark's frame_late row.
faults:
  frame_late: 0.02
