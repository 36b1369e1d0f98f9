"""One robot-and-camera interface, two backends: `hardware.sim` (MuJoCo, the default) and `hardware.yumi`."""
