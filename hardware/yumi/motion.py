"""Table-frame gripper targets as YuMi robtargets, and the motion programs that carry them.

The controller's robtargets are in the YuMi's world frame (`wobj0`: at the robot's foot, x
forward, z up), in millimetres, with the tool orientation as a quaternion [w, x, y, z], the arm
configuration as confdata and the arm angle (the 7th axis) in extax[0]. The table frame is the
workspace's (`hardware.workspace`). The gripper always points straight down; its fingers close
along the tool x axis, so a target's yaw (the closing direction) is the tool x axis's heading.

Programs are built with `abb_motion_program_exec` (passed in as `abb`, imported lazily by the
backend): one MoveL (or MoveAbsJ for home) per arm, wrapped in SyncMoveOn/Off when both arms
move, so the controller's MultiMove starts and ends them together, as the sim does.
"""
from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType
from typing import Mapping

import numpy as np

from config.schema import YumiConfig
from hardware.interfaces import ARMS, Arm, GripperTarget

UNUSED_AXIS = 9e9  # RAPID's value for an external axis that does not exist
TCP_Z_MM = 136.0  # SmartGripper fingertip centre along the flange z axis; calibrate per gripper
GRIPPER_MASS_KG = 0.23  # SmartGripper with fingers, no cable: the load the controller compensates
GRIPPER_COG_MM = (8.2, 11.7, 52.0)
ORIENTATION_SPEED_DEG_PER_S = 180.0  # wrist turn rate, as the sim's (pi rad/s)
ARM_ANGLE_SPEEDS = (5000.0, 1000.0)  # v_leax (mm/s) and v_reax (deg/s): RAPID's standard values


@dataclass(frozen=True)
class RobTarget:
    """A TCP pose as RAPID takes it: world frame, mm, quaternion [w, x, y, z], confdata, arm angle."""

    trans_mm: tuple[float, float, float]
    rot_wxyz: tuple[float, float, float, float]
    robconf: tuple[int, int, int, int]
    arm_angle_deg: float


@dataclass(frozen=True)
class JointTarget:
    """Six joint angles (RAPID's robax order) and the arm angle, in degrees."""

    robax_deg: tuple[float, float, float, float, float, float]
    arm_angle_deg: float


# ABB's YuMi home posture: the arms folded beside the body, out of the overhead camera's view.
HOME_JOINTS: dict[Arm, JointTarget] = {
    "left": JointTarget((0.0, -130.0, 30.0, 0.0, 40.0, 0.0), 135.0),
    "right": JointTarget((0.0, -130.0, 30.0, 0.0, 40.0, 0.0), -135.0),
}


@dataclass(frozen=True)
class RobotFrame:
    """Where the YuMi stands: its world frame's origin and heading in the table frame."""

    origin_m: tuple[float, float, float]
    yaw_rad: float

    @classmethod
    def from_config(cls, yumi: YumiConfig) -> "RobotFrame":
        return cls(tuple(float(v) for v in yumi.table_from_robot_xyz_m), float(np.deg2rad(yumi.table_from_robot_yaw_deg)))

    @property
    def table_from_robot(self) -> np.ndarray:
        c, s = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        pose = np.eye(4)
        pose[:2, :2] = [[c, -s], [s, c]]
        pose[:3, 3] = self.origin_m
        return pose

    def to_robot_m(self, points_table_m: np.ndarray) -> np.ndarray:
        """(N, 3) or (3,) table points -> the same points in the robot's world frame."""
        p = _points(points_table_m)
        pose = self.table_from_robot
        out = (p - pose[:3, 3]) @ pose[:3, :3]
        return out.reshape(np.shape(points_table_m))

    def to_table_m(self, points_robot_m: np.ndarray) -> np.ndarray:
        p = _points(points_robot_m)
        pose = self.table_from_robot
        out = p @ pose[:3, :3].T + pose[:3, 3]
        return out.reshape(np.shape(points_robot_m))


def gripper_robtarget(
    target: GripperTarget, frame: RobotFrame, *, height_offset_m: float, robconf: tuple[int, int, int, int], arm_angle_deg: float
) -> RobTarget:
    """The robtarget that puts the fingertips at `target` (table frame), pointing down.

    `height_offset_m` is the cell's calibrated z correction; `robconf` and `arm_angle_deg` are
    usually the arm's current ones, so a short linear move never changes configuration.
    """
    x, y, z = frame.to_robot_m(np.asarray(target.position_m, dtype=float))
    heading = half_turn(target.yaw_rad - frame.yaw_rad)
    # Rz(heading) * Rx(pi): tool z points down, tool x at `heading` in the robot frame
    rot = (0.0, float(np.cos(heading / 2)), float(np.sin(heading / 2)), 0.0)
    trans = (float(x * 1000.0), float(y * 1000.0), float((z + height_offset_m) * 1000.0))
    return RobTarget(trans, rot, tuple(int(c) for c in robconf), float(arm_angle_deg))


def gripper_table_pose(robtarget: RobTarget, frame: RobotFrame, *, height_offset_m: float) -> tuple[np.ndarray, float]:
    """Inverse of `gripper_robtarget`: (fingertip position in the table frame in m, closing yaw)."""
    position_robot_m = np.asarray(robtarget.trans_mm, dtype=float) / 1000.0 - [0.0, 0.0, height_offset_m]
    tool_x = quaternion_matrix(robtarget.rot_wxyz)[:, 0]
    heading = float(np.arctan2(tool_x[1], tool_x[0]))
    return frame.to_table_m(position_robot_m), half_turn(heading + frame.yaw_rad)


def tcp_robtarget(flange: RobTarget) -> RobTarget:
    """The fingertip pose of an arm whose flange (tool0) is at `flange`."""
    offset_mm = quaternion_matrix(flange.rot_wxyz) @ np.array([0.0, 0.0, TCP_Z_MM])
    trans = tuple(float(v) for v in np.asarray(flange.trans_mm, dtype=float) + offset_mm)
    return RobTarget(trans, flange.rot_wxyz, flange.robconf, flange.arm_angle_deg)


def motion_programs(targets: Mapping[Arm, RobTarget | JointTarget], speed_mm_per_s: float, abb: ModuleType) -> dict[Arm, bytes]:
    """One serialized motion program per moving arm; synchronized (MultiMove) when both move."""
    if not targets or any(arm not in ARMS for arm in targets):
        raise ValueError(f"targets must map some of {ARMS} to targets, got {sorted(targets)}")
    if speed_mm_per_s <= 0:
        raise ValueError(f"speed_mm_per_s must be positive, got {speed_mm_per_s}")
    speed = abb.speeddata(float(speed_mm_per_s), ORIENTATION_SPEED_DEG_PER_S, *ARM_ANGLE_SPEEDS)
    tool = abb.tooldata(
        True,
        abb.pose([0.0, 0.0, TCP_Z_MM], [1.0, 0.0, 0.0, 0.0]),
        abb.loaddata(GRIPPER_MASS_KG, list(GRIPPER_COG_MM), [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0),
    )
    synchronized = len(targets) == 2
    programs = {}
    for arm, target in targets.items():
        program = abb.MotionProgram(tool=tool)
        if synchronized:
            program.SyncMoveOn()
        extax = [target.arm_angle_deg] + [UNUSED_AXIS] * 5
        if isinstance(target, RobTarget):
            robtarget = abb.robtarget(list(target.trans_mm), list(target.rot_wxyz), abb.confdata(*target.robconf), extax)
            program.MoveL(robtarget, speed, abb.fine)
        elif isinstance(target, JointTarget):
            program.MoveAbsJ(abb.jointtarget(list(target.robax_deg), extax), speed, abb.fine)
        else:
            raise ValueError(f"{arm} target must be a RobTarget or JointTarget, got {target!r}")
        if synchronized:
            program.SyncMoveOff()
        programs[arm] = program.get_program_bytes()
    return programs


def quaternion_matrix(rot_wxyz) -> np.ndarray:
    w, x, y, z = np.asarray(rot_wxyz, dtype=float) / np.linalg.norm(rot_wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def half_turn(radians: float) -> float:
    """Wrapped to [-pi/2, pi/2): a parallel gripper closing at yaw and yaw + pi is the same grasp,
    so the wrist never turns more than a quarter turn from its neutral heading."""
    return float((radians + np.pi / 2) % np.pi - np.pi / 2)


def _points(points_m: np.ndarray) -> np.ndarray:
    p = np.asarray(points_m, dtype=float)
    if p.shape[-1:] != (3,):
        raise ValueError(f"points must have shape (3,) or (N, 3), got {p.shape}")
    return p.reshape(-1, 3)
