"""What every backend provides: a camera that returns observations and a bimanual robot.

Perception and manipulation depend only on this module, so the simulated and the real workcell
are interchangeable behind it.
"""

from __future__ import annotations

import abc
import enum
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

Arm = Literal["left", "right"]
ARMS: tuple[Arm, Arm] = ("left", "right")


class GraspMode(enum.Enum):
    PINCH = "pinch"  # held firmly: the cable moves with the gripper
    CAGE = "cage"  # fingers closed around the cable: it slides through but cannot escape


@dataclass(frozen=True)
class CameraIntrinsics:
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    width_px: int
    height_px: int


@dataclass(frozen=True)
class Observation:
    """One overhead capture; `table_from_camera` is the 4x4 pose of the camera in the table frame."""

    image: np.ndarray  # (H, W) uint8 greyscale
    depth_m: np.ndarray  # (H, W) float32, distance along the optical axis
    intrinsics: CameraIntrinsics
    table_from_camera: np.ndarray  # (4, 4) float64
    timestamp_s: float


@dataclass(frozen=True)
class GripperTarget:
    """A gripper pose in the table frame: position and rotation about the vertical (fingers closing across yaw)."""

    arm: Arm
    position_m: tuple[float, float, float]
    yaw_rad: float = 0.0


class HardwareError(RuntimeError):
    """Base of every failure a backend reports; `reason` is a short machine-readable tag."""

    reason = "hardware"


class UnreachableTarget(HardwareError):
    reason = "unreachable"


class OutsideWorkspace(UnreachableTarget):
    reason = "outside_workspace"


class ArmCollision(HardwareError):
    reason = "arm_collision"


class GraspMissed(HardwareError):
    reason = "grasp_missed"


class MotionTimeout(HardwareError):
    reason = "timeout"


class CommandFailed(HardwareError):
    """The controller refused or aborted a command before the arm moved."""

    reason = "command_failed"


class ProtectiveStop(HardwareError):
    """The controller stopped the arms mid-motion (a force or collision limit); nothing moves again until `reset()`."""

    reason = "protective_stop"


class GraspSlipped(HardwareError):
    """The cable slipped out of a pinch while the arm moved: the fingers closed on nothing."""

    reason = "grasp_slipped"


class FrameUnavailable(HardwareError):
    """The camera delivered no frame (dropped in transfer, or none in time)."""

    reason = "frame_unavailable"


class Camera(abc.ABC):
    @abc.abstractmethod
    def capture(self) -> Observation:
        """Take one picture; blocks until the image and depth are available."""


class BimanualRobot(abc.ABC):
    """Two arms, `left` and `right`. Motions block until done and raise a `HardwareError` subclass.

    Every target is checked against the workspace and reach limits before anything moves.
    """

    @abc.abstractmethod
    def move(self, targets: Mapping[Arm, GripperTarget] | GripperTarget) -> None:
        """Move one arm, or both together (linear in the table frame, at the configured speed)."""

    @abc.abstractmethod
    def grasp(self, arm: Arm, mode: GraspMode) -> None:
        """Close the gripper at its current pose; raises `GraspMissed` if no cable is there."""

    @abc.abstractmethod
    def release(self, arm: Arm) -> None:
        """Open the gripper."""

    @abc.abstractmethod
    def home(self) -> None:
        """Open both grippers and move both arms out of the camera's view."""

    @property
    @abc.abstractmethod
    def robot_seconds(self) -> float:
        """Robot time spent so far (motion and grasping), the figure the paper reports."""

    def reset(self) -> None:  # noqa: B027 - a no-op by default: only a controller that latches stops overrides it
        """Clear a latched `ProtectiveStop`, so the arms may move again; a no-op where none is latched."""

    def close(self) -> None:  # noqa: B027 - a no-op by default: only backends with connections override it
        """Release connections; safe to call twice."""
