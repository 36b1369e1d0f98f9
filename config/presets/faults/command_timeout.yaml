# Moves the controller never confirms (MotionTimeout after robot.motion_timeout_s), 1 % of moves: the
# fault benchmark's command_timeout row.
faults:
  command_timeout: 0.01
