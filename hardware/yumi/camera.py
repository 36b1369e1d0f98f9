"""The Photoneo PhoXi as the overhead `Camera`, through its GenTL producer and `harvesters`.

Standard GenICam features only: a software trigger on FrameStart, the `Intensity` and `Range`
components (Range as ProjectedC: depth along the optical axis, in mm, pixel-aligned with the
intensity), and the Scan3d features for the intrinsics. Parts of a multi-part payload arrive in
increasing component-ID order, which is read once at start-up to tell them apart.

The camera must deliver the configured image size (`camera.width_px` x `camera.height_px`,
1032 x 772 is the PhoXi's "small" mode, set in its user set): perception is built for it.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable

import cv2
import numpy as np

from config.schema import CameraConfig, YumiConfig
from hardware.interfaces import Camera, CameraIntrinsics, Observation
from hardware.yumi.errors import CameraError, CameraTimeout, YumiUnavailable

COMPONENTS = ("Intensity", "Range")
DEPTH_SCALE_M = 0.001  # the PhoXi reports Range in millimetres
CAPTURE_TIMEOUT_S = 10.0  # a scan plus transfer takes 0.5-3 s depending on the capture settings
MONO_BITS = {"Mono8": 8, "Mono10": 10, "Mono12": 12, "Mono16": 16}


def table_from_camera(xyz_m: tuple[float, float, float]) -> np.ndarray:
    """The camera's pose in the table frame: looking straight down, image x along table x."""
    pose = np.diag([1.0, -1.0, -1.0, 1.0])
    pose[:3, 3] = xyz_m
    return pose


def intensity_to_uint8(data: np.ndarray, data_format: str, height: int, width: int) -> np.ndarray:
    """A texture component as (H, W) uint8 grey, scaled by its bit depth (no per-frame stretch,
    so an empty table stays dark instead of its noise being stretched to white)."""
    flat = np.asarray(data)
    if data_format == "RGB8":
        return cv2.cvtColor(flat.reshape(height, width, 3).astype(np.uint8), cv2.COLOR_RGB2GRAY)
    if data_format not in MONO_BITS:
        raise CameraError(f"intensity pixel format {data_format!r} is not one of {sorted(MONO_BITS) + ['RGB8']}")
    scale = 255.0 / (2 ** MONO_BITS[data_format] - 1)
    grey = np.clip(np.rint(flat.reshape(height, width).astype(np.float32) * scale), 0, 255)
    return grey.astype(np.uint8)


def observation_from_components(
    intensity: Any, depth: Any, *, intrinsics: CameraIntrinsics, table_from_camera: np.ndarray, timestamp_s: float
) -> Observation:
    """Harvesters-style components (`data`, `width`, `height`, `data_format`) -> an `Observation`.

    Pixels without a depth reading (0 or not finite) get the table's distance: nothing there
    stands above the table, which is what the grasp planner assumes of a hole.
    """
    shape = (intrinsics.height_px, intrinsics.width_px)
    for name, part in (("intensity", intensity), ("depth", depth)):
        if (part.height, part.width) != shape:
            raise CameraError(f"{name} component is {part.width}x{part.height} px, expected {shape[1]}x{shape[0]} px")
    image = intensity_to_uint8(intensity.data, intensity.data_format, *shape)
    depth_m = np.asarray(depth.data, dtype=np.float32).reshape(shape) * np.float32(DEPTH_SCALE_M)
    table_distance_m = np.float32(table_from_camera[2, 3])
    depth_m = np.where(np.isfinite(depth_m) & (depth_m > 0), depth_m, table_distance_m).astype(np.float32)
    return Observation(image=image, depth_m=depth_m, intrinsics=intrinsics, table_from_camera=np.array(table_from_camera, dtype=float), timestamp_s=float(timestamp_s))


class PhoxiCamera(Camera):
    def __init__(
        self,
        acquirer: Any,
        harvester: Any,
        *,
        component_order: tuple[str, ...],
        intrinsics: CameraIntrinsics,
        table_from_camera: np.ndarray,
        timeout_s: float = CAPTURE_TIMEOUT_S,
        clock: Callable[[], float] = time.time,
    ):
        """`acquirer` is a started harvesters ImageAcquirer; `component_order` names its payload parts."""
        if sorted(component_order) != sorted(COMPONENTS):
            raise ValueError(f"component_order must order {COMPONENTS}, got {component_order}")
        self.acquirer = acquirer
        self.harvester = harvester
        self.component_order = component_order
        self.intrinsics = intrinsics
        self.table_from_camera = table_from_camera
        self.timeout_s = timeout_s
        self._clock = clock
        self._closed = False

    def capture(self) -> Observation:
        try:
            self.acquirer.remote_device.node_map.TriggerSoftware.execute()
            buffer = self.acquirer.try_fetch(timeout=self.timeout_s)
        except Exception as error:  # noqa: BLE001 - the GenTL bindings raise their own exception types
            raise CameraError(f"PhoXi capture failed: {error}") from None
        if buffer is None:
            raise CameraTimeout(f"PhoXi delivered no frame within {self.timeout_s} s of the software trigger")
        with buffer:
            parts = dict(zip(self.component_order, buffer.payload.components))
            if len(parts) != len(COMPONENTS):
                raise CameraError(f"PhoXi frame has {len(buffer.payload.components)} parts, expected {COMPONENTS}")
            return observation_from_components(
                parts["Intensity"], parts["Range"], intrinsics=self.intrinsics, table_from_camera=self.table_from_camera, timestamp_s=self._clock()
            )

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.acquirer.stop()
        self.acquirer.destroy()
        self.harvester.reset()


def open_phoxi(yumi: YumiConfig, camera: CameraConfig, harvester_class: Callable) -> PhoxiCamera:
    """Find the camera (by serial, or the only one found), configure it and start acquisition."""
    producer = Path(yumi.camera_producer_cti)
    if not producer.is_file():
        raise YumiUnavailable(f"GenTL producer {producer} not found (yumi.camera_producer_cti)")
    harvester = harvester_class()
    try:
        harvester.add_file(str(producer), check_existence=True, check_validity=True)
        harvester.update()
        found = [info.property_dict.get("serial_number") for info in harvester.device_info_list]
        if yumi.camera_serial and yumi.camera_serial not in found:
            raise YumiUnavailable(f"no PhoXi with serial {yumi.camera_serial!r} through {producer}; found {found}")
        if not yumi.camera_serial and len(found) != 1:
            raise YumiUnavailable(f"set yumi.camera_serial: {producer} found {len(found)} cameras {found}")
        acquirer = harvester.create({"serial_number": yumi.camera_serial or found[0]})
        nodes = acquirer.remote_device.node_map
        size = (int(nodes.Width.value), int(nodes.Height.value))
        if size != (camera.width_px, camera.height_px):
            raise YumiUnavailable(
                f"PhoXi delivers {size[0]}x{size[1]} px but camera.width_px x camera.height_px is {camera.width_px}x{camera.height_px}; "
                "set its resolution (1032x772 is the 'small' mode) in its user set"
            )
        order = _configure(nodes)
        intrinsics = CameraIntrinsics(
            fx_px=float(nodes.Scan3dFocalLength.value),
            fy_px=float(nodes.Scan3dFocalLength.value) * float(nodes.Scan3dAspectRatio.value),
            cx_px=float(nodes.Scan3dPrincipalPointU.value),
            cy_px=float(nodes.Scan3dPrincipalPointV.value),
            width_px=size[0],
            height_px=size[1],
        )
        acquirer.start()
    except YumiUnavailable:
        harvester.reset()
        raise
    except Exception as error:  # noqa: BLE001 - the GenTL bindings raise their own exception types
        harvester.reset()
        raise YumiUnavailable(f"could not open the PhoXi through {producer}: {error}") from None
    return PhoxiCamera(acquirer, harvester, component_order=order, intrinsics=intrinsics, table_from_camera=table_from_camera(yumi.table_from_camera_xyz_m))


def _configure(nodes: Any) -> tuple[str, ...]:
    """Software trigger, only Intensity and Range enabled, depth as ProjectedC; returns part order."""
    nodes.TriggerSelector.value = "FrameStart"
    nodes.TriggerMode.value = "On"
    nodes.TriggerSource.value = "Software"
    for name in nodes.ComponentSelector.symbolics:
        nodes.ComponentSelector.value = name
        nodes.ComponentEnable.value = name in COMPONENTS
    nodes.Scan3dOutputMode.value = "ProjectedC"
    ids = {}
    for name in COMPONENTS:
        nodes.ComponentSelector.value = name
        ids[name] = int(nodes.ComponentIDValue.value)
    return tuple(sorted(COMPONENTS, key=ids.__getitem__))
