# The physics settings before sim_speed's change (issue 23): 2 ms steps, MuJoCo's default edge impedance.
sim:
  timestep_s: 0.002
  edge_impedance: [0.9, 0.95]
