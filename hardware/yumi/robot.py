"""The real YuMi behind the `BimanualRobot` interface, refusing what the simulator refuses.

Each request is checked completely before anything is sent (workspace and reach, arm
separation along both straight paths, the time limit); then one motion program per moving arm
runs, synchronized when both move. `robot_seconds` is the measured wall time of motions and
gripper commands, the figure the paper reports.
"""
from __future__ import annotations

import time
from types import ModuleType
from typing import Callable, Mapping

import numpy as np

from config import AppConfig
from config.schema import RobotConfig, YumiConfig
from hardware.interfaces import ARMS, Arm, BimanualRobot, GraspMissed, GraspMode, GripperTarget, MotionTimeout
from hardware.motion_checks import check_arm, check_arm_separation, goals_of
from hardware.workspace import Workspace
from hardware.yumi.controller import RwsController
from hardware.yumi.gripper import SIGNALS, SmartGripper
from hardware.yumi.motion import HOME_JOINTS, RobotFrame, RobTarget, gripper_robtarget, gripper_table_pose, motion_programs, tcp_robtarget

HELD_FRACTION = 0.5  # a pinched cable keeps the fingers at least this fraction of its diameter apart


class YumiRobot(BimanualRobot):
    def __init__(
        self,
        controller: RwsController,
        grippers: Mapping[Arm, SmartGripper],
        workspace: Workspace,
        robot_config: RobotConfig,
        yumi_config: YumiConfig,
        *,
        cable_diameter_mm: float,
        abb: ModuleType,
        clock: Callable[[], float] = time.monotonic,
    ):
        """`abb` is the `abb_motion_program_exec` module (or a stand-in with its names)."""
        if yumi_config.cage_gap_mm <= cable_diameter_mm:
            raise ValueError(f"yumi.cage_gap_mm ({yumi_config.cage_gap_mm}) must exceed the cable diameter ({cable_diameter_mm} mm), or a cage pinches")
        if yumi_config.gripper_open_mm <= yumi_config.cage_gap_mm:
            raise ValueError(f"yumi.gripper_open_mm ({yumi_config.gripper_open_mm}) must exceed yumi.cage_gap_mm ({yumi_config.cage_gap_mm})")
        if set(grippers) != set(ARMS):
            raise ValueError(f"grippers must be given for both arms {ARMS}, got {sorted(grippers)}")
        self.controller = controller
        self.grippers = dict(grippers)
        self.workspace = workspace
        self.config = robot_config
        self.yumi = yumi_config
        self.frame = RobotFrame.from_config(yumi_config)
        self.cable_diameter_mm = cable_diameter_mm
        self._abb = abb
        self._clock = clock
        self._robot_seconds = 0.0
        self._closed = False

    # -- BimanualRobot ------------------------------------------------------------------------
    def move(self, targets: Mapping[Arm, GripperTarget] | GripperTarget) -> None:
        goals = goals_of(targets)
        for target in goals.values():
            self.workspace.check_target(target)
        flanges = {arm: self.controller.flange(arm) for arm in ARMS}
        start = {arm: self._fingertips_m(flanges[arm]) for arm in ARMS}
        end = {arm: np.asarray(goals[arm].position_m, dtype=float) if arm in goals else start[arm] for arm in ARMS}
        check_arm_separation(start, end, self.config.min_arm_separation_m)
        travel_m = max(float(np.linalg.norm(end[arm] - start[arm])) for arm in ARMS)
        needed_s = travel_m / self.config.speed_m_per_s
        if needed_s > self.config.motion_timeout_s:
            raise MotionTimeout(f"motion of {', '.join(goals)} needs {needed_s:.1f} s, more than the {self.config.motion_timeout_s} s limit")
        robtargets = {
            arm: gripper_robtarget(
                goal,
                self.frame,
                height_offset_m=self.yumi.grasp_height_offset_m,
                robconf=flanges[arm].robconf,
                arm_angle_deg=flanges[arm].arm_angle_deg,
            )
            for arm, goal in goals.items()
        }
        self._run(robtargets)

    def grasp(self, arm: Arm, mode: GraspMode) -> None:
        """Pinch: grip in with force; a gap under `HELD_FRACTION` of the cable means a miss.
        Cage: close to `yumi.cage_gap_mm`, wider than the cable, so a miss cannot be sensed."""
        check_arm(arm)
        if not isinstance(mode, GraspMode):
            raise ValueError(f"grasp mode must be a GraspMode, got {mode!r}")
        started = self._clock()
        try:
            if mode is GraspMode.PINCH:
                gap_mm = self.grippers[arm].grip_in()
            else:
                gap_mm = self.grippers[arm].move_to(self.yumi.cage_gap_mm)
        finally:
            self._robot_seconds += self._clock() - started
        if mode is GraspMode.PINCH and gap_mm < HELD_FRACTION * self.cable_diameter_mm:
            raise GraspMissed(
                f"{arm} gripper closed to {gap_mm:.1f} mm, under {HELD_FRACTION:.0%} of the {self.cable_diameter_mm:.1f} mm cable: nothing between the fingers"
            )

    def release(self, arm: Arm) -> None:
        check_arm(arm)
        started = self._clock()
        try:
            self.grippers[arm].move_to(self.yumi.gripper_open_mm)
        finally:
            self._robot_seconds += self._clock() - started

    def home(self) -> None:
        """Open both grippers, then fold both arms (synchronized) out of the camera's view.

        A joint move to a fixed, known-safe posture: no table-frame path to check."""
        for arm in ARMS:
            self.release(arm)
        self._run(dict(HOME_JOINTS))

    @property
    def robot_seconds(self) -> float:
        return self._robot_seconds

    def close(self) -> None:
        if not self._closed:
            self.controller.close()
            self._closed = True

    # -- inspection ---------------------------------------------------------------------------
    def gripper_position_m(self, arm: Arm) -> np.ndarray:
        """The arm's fingertip position in the table frame, as the controller reports it now."""
        check_arm(arm)
        return self._fingertips_m(self.controller.flange(arm))

    # -- internals ----------------------------------------------------------------------------
    def _fingertips_m(self, flange: RobTarget) -> np.ndarray:
        return gripper_table_pose(tcp_robtarget(flange), self.frame, height_offset_m=self.yumi.grasp_height_offset_m)[0]

    def _run(self, targets: dict) -> None:
        programs = motion_programs(targets, self.config.speed_m_per_s * 1000.0, self._abb)
        started = self._clock()
        try:
            self.controller.run(programs, self.config.motion_timeout_s)
        finally:
            self._robot_seconds += self._clock() - started



def make_yumi_robot(
    controller: RwsController,
    config: AppConfig,
    workspace: Workspace,
    abb: ModuleType,
    *,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> YumiRobot:
    """The robot and its two SmartGrippers on one controller link, with the configured limits."""
    grippers = {
        arm: SmartGripper(
            controller,
            arm,
            signals=SIGNALS[arm],
            stroke_s=config.robot.grasp_seconds,
            timeout_s=config.robot.motion_timeout_s,
            clock=clock,
            sleep=sleep,
        )
        for arm in ARMS
    }
    return YumiRobot(
        controller,
        grippers,
        workspace,
        config.robot,
        config.yumi,
        cable_diameter_mm=2000.0 * config.cable.radius_m,
        abb=abb,
        clock=clock,
    )
