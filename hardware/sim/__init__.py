"""The simulated workcell: a MuJoCo cable, two grippers, an overhead camera and a scene library."""
