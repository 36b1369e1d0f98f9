# Grasps that close on nothing, 5 % of grasps: the fault benchmark's grasp_miss row.
faults:
  grasp_miss: 0.05
