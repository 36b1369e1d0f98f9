# All-black frames, 1 % of captures: the fault benchmark's frame_black row.
faults:
  frame_black: 0.01
