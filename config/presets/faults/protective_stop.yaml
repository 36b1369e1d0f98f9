# An arm stopped partway through a move and latched until reset, 1 % of moves: the fault benchmark's
# protective_stop row.
faults:
  protective_stop: 0.01
