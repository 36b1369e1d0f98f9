"""The real workcell: an ABB YuMi (IRB 14000, IRC5, RobotWare 6) over Robot Web Services and a
Photoneo PhoXi over GenTL.

It sits behind the same interfaces as `hardware.sim`, refusing the same motions and more (the
YuMi's envelope, `envelope.py`). Its drivers (`abb-robot-client`, `abb-motion-program-exec`,
`harvesters`) are optional and imported only here, when a session asks for this backend. The
controller needs this project's RAPID module in both arm tasks (`rapid/`, docs/yumi-cell.md).
Every reason the cell cannot be used is a `YumiUnavailable` saying what to fix, raised within
the configured timeouts, never a hang.
"""

from __future__ import annotations

import dataclasses
import importlib
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from config import AppConfig
from hardware.interfaces import HardwareError
from hardware.workspace import Workspace
from hardware.yumi.camera import PhoxiCamera, open_phoxi
from hardware.yumi.controller import connect
from hardware.yumi.credentials import controller_password, controller_url
from hardware.yumi.envelope import YumiEnvelope
from hardware.yumi.errors import INSTALL_HINT, CellNotReady, YumiUnavailable
from hardware.yumi.motion import RobotFrame
from hardware.yumi.robot import YumiRobot, make_yumi_robot

DRIVERS = {  # module -> the package that provides it
    "requests": "requests (with abb-robot-client)",
    "abb_robot_client.rws": "abb-robot-client",
    "abb_motion_program_exec": "abb-motion-program-exec",
    "harvesters.core": "harvesters",
}

__all__ = ["YumiBackend", "YumiUnavailable", "make_yumi_backend"]


@dataclass
class YumiBackend:
    camera: PhoxiCamera
    robot: YumiRobot
    workspace: Workspace

    def close(self) -> None:
        """Release the controller link (logging out) and the camera; safe to call twice."""
        try:
            self.robot.close()
        finally:
            self.camera.close()


def make_yumi_backend(config: AppConfig) -> YumiBackend:
    """Connect to the controller and the camera named in `config.yumi`, or raise `YumiUnavailable`.

    The controller's address and password are checked first (no network), then the drivers,
    then the controller (`controller.connect`: probe, RobotWare version, options, tasks, RAPID
    module, mode, motors, speed ratio), the camera, and the grippers (a status program in both
    arm tasks: calibrated). Any refusal logs out of the controller and closes the camera. The
    workspace is the configured one with the camera's own intrinsics and height, and the YuMi's
    reach and height margin, so the planner plans what this robot can do.
    """
    yumi = config.yumi
    if any(abs(v) > 1e-9 for v in yumi.table_from_camera_xyz_m[:2]):
        raise ValueError(
            f"yumi.table_from_camera_xyz_m is {yumi.table_from_camera_xyz_m}: the table frame's origin is under the camera "
            "by definition, so x and y must be 0 (move the robot with yumi.table_from_robot_xyz_m instead)"
        )
    url = controller_url(yumi)
    password = controller_password(yumi)
    # imported here, so `python -m hardware.yumi.calibration` does not find its module loaded by the package first
    from hardware.yumi.calibration import load_calibration

    calibration = (
        load_calibration(yumi.camera_calibration_file) if yumi.camera_calibration_file else None
    )  # a bad file fails before any connection
    drivers = _import_drivers()
    controller = connect(
        url,
        yumi.username,
        password,
        yumi,
        rws_class=drivers["abb_robot_client.rws"].RWS,
        timeout_error=drivers["requests"].Timeout,
    )
    camera = None
    try:
        camera = open_phoxi(yumi, config.camera, drivers["harvesters.core"].Harvester, calibration=calibration)
        frame = robot_frame(yumi, calibration)
        workspace = YumiEnvelope.from_config(yumi, frame).planning_workspace(
            dataclasses.replace(Workspace.from_config(config), intrinsics=camera.intrinsics, camera_height_m=float(camera.height_m))
        )
        robot = make_yumi_robot(controller, config, workspace, drivers["abb_motion_program_exec"], frame=frame)
        try:
            problems = robot.gripper_problems()
        except HardwareError as error:
            problems = [f"a test program in both arm tasks failed: {error}"]
        if problems:
            raise CellNotReady(url, problems)
    except BaseException:
        try:
            controller.close()
        finally:
            if camera is not None:
                camera.close()
        raise
    return YumiBackend(camera=camera, robot=robot, workspace=workspace)


def robot_frame(yumi, calibration=None) -> RobotFrame:
    """Where the robot stands: from the cell's calibration file where the robot touched the board
    (`hardware.yumi.calibration`), else `yumi.table_from_robot_*`. Only the pose's heading is
    used: the robot's base is taken to stand level on the table."""
    pose = getattr(calibration, "table_from_robot", None)
    if pose is None:
        return RobotFrame.from_config(yumi)
    pose = np.asarray(pose, dtype=float)
    return RobotFrame(tuple(float(v) for v in pose[:3, 3]), float(np.arctan2(pose[1, 0], pose[0, 0])))


def _import_drivers() -> dict[str, ModuleType]:
    modules, missing = {}, []
    for name, package in DRIVERS.items():
        try:
            modules[name] = importlib.import_module(name)
        except ImportError:
            missing.append(package)
    if missing:
        raise YumiUnavailable(f"the YuMi backend needs {', '.join(missing)}; {INSTALL_HINT}")
    return modules
