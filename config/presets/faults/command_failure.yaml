# Moves the controller refuses before they start, 1 % of moves: the fault benchmark's command_failure
# row.
faults:
  command_failure: 0.01
