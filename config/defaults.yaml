# The one home of every default. A user file (--config FILE) overrides only the keys it names.
cable:
  length_m: 3.0          # the paper's cable: 3x the workspace width, so it often leaves the image
  radius_m: 0.004
  segments: 100          # 3 cm per segment; see BENCHMARKS.md for speed at other counts
  mass_kg: 0.09
  young_pa: 3.0e+5
  damping: 0.02
  friction: 0.6
sim:
  timestep_s: 0.004      # with edge_impedance below, edges stretch as they did at 2 ms with MuJoCo's default [0.9, 0.95], ~1.8x faster (BENCHMARKS.md)
  settle_s: 1.5
  table_size_m: [1.8, 1.4]   # larger than the visible area, so the cable can leave the image
  edge_impedance: [0.97, 0.995]  # solimp (dmin, dmax) of the cable's inextensible edges: harder, to hold a 4 ms step's softer solref (2 dt)
appearance:
  cable_brightness: 225.0
  background_brightness: 18.0  # black foam
  texture: smooth
  braid_period_px: 7.0
  noise_sd: 3.0
  blur_sigma_px: 0.6
camera:
  width_px: 1032         # PhoXi "small" mode
  height_px: 772
  height_above_table_m: 1.0
  focal_px: 1032.0       # 1.0 m of table across the image width
  depth_noise_sd_m: 0.0005
workspace:
  visible_size_m: [1.0, 0.75]
  reach_margin_m: 0.0
  min_height_m: 0.0
  max_height_m: 0.45
robot:
  speed_m_per_s: 0.3     # YuMi-like TCP speed; over/under stays safe up to 0.5 m/s
  lift_height_m: 0.1
  left_base_m: [-0.2, -0.6]
  right_base_m: [0.2, -0.6]
  reach_m: 1.0
  min_arm_separation_m: 0.06
  grasp_seconds: 0.6
  motion_timeout_s: 30.0
perception:
  tracer: learned
  step_px: 12.0
  max_steps: 500
  topology_time_limit_s: 2.0   # CPU seconds for a large diagram's knot invariants; past it the look reads "unknown" (CPU time, so load does not reach it)
session:
  tree: untangle         # behaviours/trees: untangle (ours) or handloom (the paper's flowchart alone)
  backend: sim
  scene: D1
  seed: 0
  max_minutes: 15.0      # the paper's limit per rollout, on the session clock (robot + compute time)
  max_cycles: 200        # a guard against cycling without acting; at 60, 15-minute sessions ran out of cycles first
  stalled_moves_before_perturbing: 2   # moves in a row that left the cable as it was (refused, grasp missed) before the untangling tree perturbs instead
  compute_clock: modelled   # modelled: perception and planning cost compute_costs' fixed figures, so a seeded session takes the same course on a busy machine; measured: their wall time
  snapshots: changes
  out_dir: runs
  demonstration: ""     # the tie-knot tree's demonstration file (format: handloom-demonstration/2; /1 still read), relative to the working directory; other trees ignore it
compute_costs:           # the modelled clock's charges (seconds), fitted by benchmarks/compute_costs.py (BENCHMARKS.md: its command, machine and load)
  detect_endpoints_s: 0.092
  find_hidden_ends_s: 0.199  # one call seen: rerun the fit with sessions that look for hidden ends more often
  estimate_s: 0.612
  estimate_per_trace_step_s: 0.0067   # a 255-step trace of a D tier: 2.3 s an estimate
  plan_s: 0.0055
faults:                  # faults the simulated cell injects (hardware/sim/faults.py), seeded by session.seed; each a probability per call, 0.0 = off
  grasp_miss: 0.0        # a grasp closes on nothing (per grasp); realistic: about 0.05
  grasp_slip: 0.0        # a pinch lets go partway through a move (per move while pinching); realistic: about 0.03
  cable_shift: 0.0       # the cable moves between the look and the first grasp of a move (per such grasp); realistic: about 0.05
  cable_shift_max_m: 0.02   # how far a shift moves the cable at most (uniform in direction and distance)
  frame_drop: 0.0        # the camera delivers no frame (per capture); realistic: about 0.02
  frame_late: 0.0        # the camera hands over the frame before, with its old timestamp (per capture); realistic: about 0.02
  frame_black: 0.0       # an all-black frame (per capture); realistic: about 0.01
  frame_saturated: 0.0   # an overexposed frame, every pixel at full scale (per capture); realistic: about 0.01
  depth_nan: 0.0         # a frame whose depth is all NaN (per capture); realistic: about 0.02
  command_timeout: 0.0   # a move is never confirmed: MotionTimeout after robot.motion_timeout_s (per move); realistic: about 0.01
  command_failure: 0.0   # the controller refuses a move before it starts (per move); realistic: about 0.01
  protective_stop: 0.0   # an arm stops partway through a move and stays stopped until reset (per move); realistic: about 0.01
yumi:                    # the real workcell; unused in simulation
  rws_url: ""            # required per cell: the IRC5's WAN address, e.g. http://192.168.1.20 (docs/yumi-cell.md)
  username: Default User
  password_env: HANDLOOM_YUMI_PASSWORD   # the password comes from this environment variable ...
  password_file: ""      # ... or else from this file, readable by its owner only; never from a config file
  request_timeout_s: 5.0 # every RWS request; a silent controller fails within this
  reconnect_s: 10.0      # after a lost link mid-program: how long to keep trying to send the stop
  min_speed_ratio_percent: 100.0   # refuse to move below this speed ratio (timeouts stretch with a lower one)
  table_from_robot_xyz_m: [0.0, -0.6, -0.02]   # robot base in the table frame (calibrate per cell)
  table_from_robot_yaw_deg: 90.0
  grasp_height_offset_m: 0.0
  gripper_open_mm: 20.0
  cage_gap_mm: 11.0     # cable diameter plus a few mm: the cable slides but cannot escape
  grip_force_n: 10.0    # SmartGripper holding force of a pinch (g_GripIn, at most 20 N)
  gripper_tolerance_mm: 1.0    # a gripper sent to a gap must report it within this
  gripper_timeout_s: 5.0       # one gripper command, program start to completion
  reach_m: 0.559        # each arm's flange from its shoulder (axis 1): the IRB 14000's reach
  table_margin_m: 0.002 # the fingertips never go lower above the table
  min_gripper_gap_m: 0.10      # closest the two grippers (fingertips to wrists) may come along their paths
  pose_tolerance_mm: 2.0       # an arm must end this close to its target, or the move failed
  motion_timeout_factor: 2.0   # a move's timeout: factor x (distance / speed, or turn / turn rate) ...
  motion_timeout_margin_s: 3.0 # ... + this margin (robot.motion_timeout_s still caps what is attempted)
  home_height_m: 0.2    # going home, the grippers first rise straight up to at least this height
  home_timeout_s: 20.0  # the joint move from the pre-home points to the home posture
  camera_interface: gigev       # gigev: the PhoXi's GigE Vision features; photoneo_gentl: PhoXi Control's own (obsolete) photoneo.cti
  camera_producer_cti: ""       # required per cell: the GenTL producer file for camera_interface
  camera_serial: ""             # required when the producer finds more than one camera
  camera_timeout_s: 10.0        # trigger to frame: a scan plus transfer takes 0.5-3 s
  camera_calibration_file: ""   # written by `python -m hardware.yumi.calibration solve`; "" = camera straight down at table_from_camera_xyz_m
  table_from_camera_xyz_m: [0.0, 0.0, 1.0]   # without a calibration file only
  adapters_m: []        # per cell: table-frame [x, y] of each adapter (port) the cables plug into, e.g. [[0.3, -0.2], [0.3, 0.0]]; the inspect and tie-knot trees trace to these
