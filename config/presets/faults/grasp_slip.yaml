# A pinch that lets go partway through a move, 3 % of moves while pinching: the fault benchmark's
# grasp_slip row.
faults:
  grasp_slip: 0.03
