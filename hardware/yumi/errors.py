"""Failures particular to the real workcell, beside the shared `HardwareError` family."""
from __future__ import annotations

from hardware.interfaces import HardwareError

INSTALL_HINT = "install with: pip install -e '.[yumi]'"


class YumiUnavailable(RuntimeError):
    """The real workcell cannot be used at all (driver missing, controller or camera not answering)."""


class ControllerError(HardwareError):
    """The IRC5 refused or failed a request (RAPID not stopped, motors off, an error in its event log)."""

    reason = "controller"


class CameraError(HardwareError):
    """The camera failed or delivered a frame this backend cannot use."""

    reason = "camera"


class CameraTimeout(CameraError):
    """The camera delivered no frame in time after a software trigger."""

    reason = "camera_timeout"
