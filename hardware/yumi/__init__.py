"""The real workcell: an ABB YuMi over Robot Web Services and a Photoneo PhoXi over GenTL.

It sits behind the same interfaces as `hardware.sim`, refusing the same motions. Its drivers
(`abb-robot-client`, `abb-motion-program-exec`, `harvesters`) are optional and imported only
here, when a session asks for this backend; each failure to reach the cell is a
`YumiUnavailable` saying what to fix, raised within `yumi.request_timeout_s`, never a hang.
"""
from __future__ import annotations

import dataclasses
import importlib
from dataclasses import dataclass
from types import ModuleType

from config import AppConfig
from hardware.workspace import Workspace
from hardware.yumi.camera import PhoxiCamera, open_phoxi
from hardware.yumi.controller import connect
from hardware.yumi.errors import INSTALL_HINT, YumiUnavailable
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
        """Release the controller link and the camera; safe to call twice."""
        try:
            self.robot.close()
        finally:
            self.camera.close()


def make_yumi_backend(config: AppConfig) -> YumiBackend:
    """Connect to the controller and the camera named in `config.yumi`, or raise `YumiUnavailable`.

    The workspace is the configured one with the camera's own intrinsics and height, so pixels
    and table positions agree with what the PhoXi actually sees.
    """
    yumi = config.yumi
    if any(abs(v) > 1e-9 for v in yumi.table_from_camera_xyz_m[:2]):
        raise ValueError(
            f"yumi.table_from_camera_xyz_m is {yumi.table_from_camera_xyz_m}: the table frame's origin is under the camera "
            "by definition, so x and y must be 0 (move the robot with yumi.table_from_robot_xyz_m instead)"
        )
    drivers = _import_drivers()
    controller = connect(
        yumi.rws_url,
        yumi.username,
        yumi.password,
        yumi.request_timeout_s,
        rws_class=drivers["abb_robot_client.rws"].RWS,
        timeout_error=drivers["requests"].Timeout,
    )
    try:
        camera = open_phoxi(yumi, config.camera, drivers["harvesters.core"].Harvester)
    except BaseException:
        controller.close()
        raise
    workspace = dataclasses.replace(
        Workspace.from_config(config), intrinsics=camera.intrinsics, camera_height_m=float(yumi.table_from_camera_xyz_m[2])
    )
    robot = make_yumi_robot(controller, config, workspace, drivers["abb_motion_program_exec"])
    return YumiBackend(camera=camera, robot=robot, workspace=workspace)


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
