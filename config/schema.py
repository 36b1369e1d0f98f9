"""The configuration's shape: one frozen dataclass per section, bounds in field metadata.

Values live only in `defaults.yaml`; this file says what each value may be. `bounded(hi)` and
`choice(*options)` attach the checks the loader applies, beside the value's name.
"""

from __future__ import annotations

from dataclasses import dataclass, field


def bounded(lo=None, hi=None):
    return field(metadata={"min": lo, "max": hi})


def choice(*options):
    return field(metadata={"choices": options})


@dataclass(frozen=True)
class CableConfig:
    length_m: float = bounded(0.2, 6.0)
    radius_m: float = bounded(0.001, 0.02)
    segments: int = bounded(10, 400)
    mass_kg: float = bounded(0.001, 2.0)
    young_pa: float = bounded(1.0e2, 1.0e9)
    damping: float = bounded(0.0, 10.0)
    friction: float = bounded(0.0, 2.0)


@dataclass(frozen=True)
class SimConfig:
    timestep_s: float = bounded(0.0005, 0.004)
    settle_s: float = bounded(0.0, 30.0)
    table_size_m: tuple[float, float]
    edge_impedance: tuple[float, float]  # MuJoCo solimp (dmin, dmax) of the cable's inextensible edges, each in (0, 1)


@dataclass(frozen=True)
class AppearanceConfig:
    cable_brightness: float = bounded(30.0, 255.0)
    background_brightness: float = bounded(0.0, 120.0)
    texture: str = choice("smooth", "braided")
    braid_period_px: float = bounded(2.0, 40.0)
    noise_sd: float = bounded(0.0, 30.0)
    blur_sigma_px: float = bounded(0.0, 5.0)


@dataclass(frozen=True)
class CameraConfig:
    width_px: int = bounded(64, 4096)
    height_px: int = bounded(64, 4096)
    height_above_table_m: float = bounded(0.3, 3.0)
    focal_px: float = bounded(50.0, 10000.0)
    depth_noise_sd_m: float = bounded(0.0, 0.05)


@dataclass(frozen=True)
class WorkspaceConfig:
    visible_size_m: tuple[float, float]
    reach_margin_m: float = bounded(0.0, 0.5)
    min_height_m: float = bounded(-0.01, 0.1)
    max_height_m: float = bounded(0.05, 1.0)


@dataclass(frozen=True)
class RobotConfig:
    speed_m_per_s: float = bounded(0.01, 0.5)
    lift_height_m: float = bounded(0.01, 0.4)
    left_base_m: tuple[float, float]
    right_base_m: tuple[float, float]
    reach_m: float = bounded(0.1, 2.0)
    min_arm_separation_m: float = bounded(0.0, 0.5)
    grasp_seconds: float = bounded(0.0, 5.0)
    motion_timeout_s: float = bounded(1.0, 600.0)


@dataclass(frozen=True)
class PerceptionConfig:
    tracer: str = choice("learned", "analytic")
    step_px: float = bounded(4.0, 40.0)
    max_steps: int = bounded(10, 5000)
    topology_time_limit_s: float = bounded(0.05, 60.0)


@dataclass(frozen=True)
class SessionConfig:
    tree: str
    backend: str = choice("sim", "yumi")
    scene: str
    seed: int = bounded(0, 2**31 - 1)
    max_minutes: float = bounded(0.01, 600.0)
    max_cycles: int = bounded(1, 1000)
    stalled_moves_before_perturbing: int = bounded(1, 100)
    compute_clock: str = choice("modelled", "measured")
    snapshots: str = choice("every", "changes", "none")
    out_dir: str
    demonstration: str  # the tie-knot tree's demonstration file (config/demonstrations/); unused by other trees


@dataclass(frozen=True)
class ComputeCostsConfig:
    detect_endpoints_s: float = bounded(0.0, 60.0)
    find_hidden_ends_s: float = bounded(0.0, 60.0)
    estimate_s: float = bounded(0.0, 60.0)
    estimate_per_trace_step_s: float = bounded(0.0, 1.0)
    plan_s: float = bounded(0.0, 60.0)


@dataclass(frozen=True)
class FaultsConfig:
    """Faults the simulated workcell injects behind the hardware interface (`hardware/sim/faults.py`).

    Each rate is a probability per call (a capture, a move, a grasp); 0.0 is off. Unused on the real cell.
    """

    grasp_miss: float = bounded(0.0, 1.0)
    grasp_slip: float = bounded(0.0, 1.0)
    cable_shift: float = bounded(0.0, 1.0)
    cable_shift_max_m: float = bounded(0.0, 0.1)
    frame_drop: float = bounded(0.0, 1.0)
    frame_late: float = bounded(0.0, 1.0)
    frame_black: float = bounded(0.0, 1.0)
    frame_saturated: float = bounded(0.0, 1.0)
    depth_nan: float = bounded(0.0, 1.0)
    command_timeout: float = bounded(0.0, 1.0)
    command_failure: float = bounded(0.0, 1.0)
    protective_stop: float = bounded(0.0, 1.0)


@dataclass(frozen=True)
class YumiConfig:
    rws_url: str
    username: str
    password_env: str
    password_file: str
    request_timeout_s: float = bounded(0.05, 60.0)
    reconnect_s: float = bounded(0.0, 120.0)
    min_speed_ratio_percent: float = bounded(1.0, 100.0)
    table_from_robot_xyz_m: tuple[float, float, float]
    table_from_robot_yaw_deg: float = bounded(-180.0, 180.0)
    grasp_height_offset_m: float = bounded(-0.05, 0.05)
    gripper_open_mm: float = bounded(5.0, 25.0)
    cage_gap_mm: float = bounded(1.0, 25.0)
    grip_force_n: float = bounded(1.0, 20.0)
    gripper_tolerance_mm: float = bounded(0.1, 10.0)
    gripper_timeout_s: float = bounded(0.1, 60.0)
    reach_m: float = bounded(0.2, 0.6)
    table_margin_m: float = bounded(0.0, 0.05)
    min_gripper_gap_m: float = bounded(0.0, 0.5)
    pose_tolerance_mm: float = bounded(0.1, 50.0)
    motion_timeout_factor: float = bounded(1.0, 10.0)
    motion_timeout_margin_s: float = bounded(0.0, 60.0)
    home_height_m: float = bounded(0.05, 0.4)
    home_timeout_s: float = bounded(0.1, 120.0)
    camera_interface: str = choice("gigev", "photoneo_gentl")
    camera_producer_cti: str
    camera_serial: str
    camera_timeout_s: float = bounded(0.5, 60.0)
    camera_calibration_file: str
    table_from_camera_xyz_m: tuple[float, float, float]
    adapters_m: tuple[tuple[float, float], ...]  # the adapters the cables plug into, table frame (x, y), for inspect and tie-knot


@dataclass(frozen=True)
class AppConfig:
    cable: CableConfig
    sim: SimConfig
    appearance: AppearanceConfig
    camera: CameraConfig
    workspace: WorkspaceConfig
    robot: RobotConfig
    perception: PerceptionConfig
    session: SessionConfig
    compute_costs: ComputeCostsConfig
    faults: FaultsConfig
    yumi: YumiConfig
