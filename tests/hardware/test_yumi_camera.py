"""The PhoXi camera and the cell calibration, against the stand-in GenICam camera of phoxi_stand_in.py.

What the stand-in mirrors of harvesters, genicam and the PhoXi is listed in its docstring; what
only a real camera can confirm is listed in docs/yumi-cell.md.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import re
import subprocess
import sys
import types
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from config import load_config
from hardware.workspace import Workspace
from hardware.yumi.calibration import (
    Board,
    CalibrationError,
    CalibrationFileError,
    CellCalibration,
    calibrate,
    fit_lens,
    load_calibration,
    main,
    save_calibration,
    table_frame,
)
from hardware.yumi.camera import CoordinateMapLens, DistortionLens, RawFrame, open_phoxi
from hardware.yumi.errors import CameraTimeout, YumiUnavailable


def _stand_in_module():
    name = "_phoxi_stand_in"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name("phoxi_stand_in.py"))
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


si = _stand_in_module()
CONFIG = load_config()
SMALL = dataclasses.replace(CONFIG.camera, width_px=320, height_px=240)
TIMEOUT_S = 10.0


def yumi_config(tmp_path, interface="gigev", **changes):
    producer = tmp_path / f"{interface}.cti"
    producer.write_bytes(b"")
    return dataclasses.replace(
        CONFIG.yumi, camera_interface=interface, camera_producer_cti=str(producer), camera_timeout_s=TIMEOUT_S, **changes
    )


def open_stand_in(tmp_path, device, *, interface=None, camera=SMALL, calibration=None, **changes):
    yumi = yumi_config(tmp_path, interface or device.interface, **changes)
    camera_ = open_phoxi(yumi, camera, si.harvester_for(device), calibration=calibration)
    camera_._monotonic = camera_._clock = device.clock  # simulated time: waiting advances it
    return camera_


def rotation(axis: str, degrees: float) -> np.ndarray:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return {
        "x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    }[axis]


def pose(r: np.ndarray, t) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = r, t
    return out


def centroid(image: np.ndarray, near_xy, radius: int = 8) -> np.ndarray:
    x0, y0 = (int(round(v)) for v in near_xy)
    patch = image[y0 - radius : y0 + radius + 1, x0 - radius : x0 + radius + 1].astype(float)
    patch = np.clip(patch - np.median(image), 0, None)
    ys, xs = np.mgrid[y0 - radius : y0 + radius + 1, x0 - radius : x0 + radius + 1]
    return np.array([(patch * xs).sum(), (patch * ys).sum()]) / patch.sum()


# -- capture -------------------------------------------------------------------------------------
@pytest.mark.parametrize("interface", ["gigev", "photoneo_gentl"])
def test_capture_returns_the_triggered_frames_image_and_depth(tmp_path, interface):
    device = si.PhoxiStandIn(interface, render=si.uniform_frames(level_of=lambda k: 1000 * k, depth_mm_of=lambda k: 950.0 + k))
    camera = open_stand_in(tmp_path, device)
    nodes = device.nodes
    if interface == "gigev":
        assert (nodes["TriggerMode"].value, nodes["TriggerSource"].value, nodes["Scan3dOutputMode"].value) == (
            "On",
            "Software",
            "ProjectedC",
        )
        assert device.enabled == {
            "Intensity": True,
            "Range": True,
            "Confidence": False,
            "Normal": False,
            "CoordinateMapA": True,
            "CoordinateMapB": True,
        }
    else:
        assert (nodes["PhotoneoTriggerMode"].value, nodes["Resolution"].value, nodes["CoordinateSpace"].value) == (
            "Software",
            "Res_320_240",
            "CameraSpace",
        )
        assert device.send == {
            "SendTexture": True,
            "SendPointCloud": False,
            "SendNormalMap": False,
            "SendDepthMap": True,
            "SendConfidenceMap": False,
        }
    lens = device.lens
    assert (camera.intrinsics.fx_px, camera.intrinsics.fy_px, camera.intrinsics.cx_px) == pytest.approx((lens.fx, lens.fy, lens.cx))
    for k in (1, 2):
        observation = camera.capture()
        assert observation.image.shape == (240, 320) and observation.image.dtype == np.uint8
        assert (observation.image == round(1000 * k * 255 / 4095)).all()  # 12-bit scaled by its depth, every pixel resampled
        np.testing.assert_allclose(observation.depth_m, (950.0 + k) / 1000.0, rtol=1e-6)
        assert observation.depth_m.dtype == np.float32
        np.testing.assert_allclose(observation.table_from_camera @ [0, 0, 1.0, 1], [0, 0, 0, 1])  # straight down from 1 m
        assert observation.timestamp_s == device.clock.now
    assert device.triggers == 2 and device.delivered == [1, 2]
    assert StandInAcquirerOf(camera).outstanding == [] and 0 not in StandInAcquirerOf(camera).fetch_timeouts
    camera.close()
    camera.close()  # twice is safe
    assert StandInAcquirerOf(camera).destroyed


def StandInAcquirerOf(camera):  # noqa: N802 - reads as the type it returns
    return camera.acquirer


def test_a_pixel_without_depth_reads_as_the_table(tmp_path):
    def render(k, lens):
        image, depth = si.uniform_frames()(k, lens)
        depth[100:140, 150:200] = 0.0  # the PhoXi's "no reading"
        depth[10, 10] = np.nan
        return image, depth

    camera = open_stand_in(tmp_path, si.PhoxiStandIn(render=render), table_from_camera_xyz_m=(0.0, 0.0, 1.2))
    depth = camera.capture().depth_m
    assert depth[120, 175] == pytest.approx(1.2) and depth[30, 30] == pytest.approx(1.001)
    assert np.isfinite(depth).all()


# -- features, named at open ---------------------------------------------------------------------
@pytest.mark.parametrize(
    "interface, feature",
    [
        ("gigev", "TriggerSoftware"),
        ("gigev", "Scan3dFocalLength"),
        ("gigev", "TimestampLatch"),
        ("gigev", "ComponentIDValue"),
        ("photoneo_gentl", "TriggerFrame"),
        ("photoneo_gentl", "PhotoneoTriggerMode"),
        ("photoneo_gentl", "DistortionCoefficientValue"),
    ],
)
def test_open_names_a_missing_feature(tmp_path, interface, feature):
    log = []
    device = si.PhoxiStandIn(interface, without=(feature,))
    with pytest.raises(YumiUnavailable, match=rf"lacks {feature} of yumi.camera_interface '{interface}'"):
        open_phoxi(yumi_config(tmp_path, interface), SMALL, si.harvester_for(device, log=log))
    assert log[-1] == ("reset",)  # the producer is released


def test_the_wrong_interface_is_refused_naming_the_features_and_the_other_choice(tmp_path):
    photoneo = si.PhoxiStandIn("photoneo_gentl")
    with pytest.raises(YumiUnavailable, match=r"lacks Width, Height, TriggerSelector.*\['photoneo_gentl'\]"):
        open_phoxi(yumi_config(tmp_path, "gigev"), SMALL, si.harvester_for(photoneo))
    with pytest.raises(YumiUnavailable, match=r"lacks PhotoneoTriggerMode.*\['gigev'\]"):
        open_phoxi(yumi_config(tmp_path, "photoneo_gentl"), SMALL, si.harvester_for(si.PhoxiStandIn("gigev")))


def test_open_refuses_an_unset_producer_an_unknown_serial_and_a_wrong_size(tmp_path):
    device = si.PhoxiStandIn()
    with pytest.raises(YumiUnavailable, match="set yumi.camera_producer_cti: the gigev interface needs a GigE Vision GenTL producer"):
        open_phoxi(dataclasses.replace(CONFIG.yumi, camera_producer_cti=""), SMALL, si.harvester_for(device))
    with pytest.raises(YumiUnavailable, match=r"no PhoXi with serial 'PHX-9'.*\['PHX-1'\]"):
        open_phoxi(yumi_config(tmp_path, camera_serial="PHX-9"), SMALL, si.harvester_for(device))
    with pytest.raises(YumiUnavailable, match="delivers 320x240 px but camera.width_px x camera.height_px is 1032x772"):
        open_phoxi(yumi_config(tmp_path), CONFIG.camera, si.harvester_for(device))
    with pytest.raises(YumiUnavailable, match=r"offers resolutions .*none is .* 1032x772"):
        open_phoxi(yumi_config(tmp_path, "photoneo_gentl"), CONFIG.camera, si.harvester_for(si.PhoxiStandIn("photoneo_gentl")))


def test_gigev_without_coordinate_maps_needs_a_calibrated_lens(tmp_path):
    device = si.PhoxiStandIn(with_maps=False)
    with pytest.raises(YumiUnavailable, match="no coordinate maps.*calibrate its lens"):
        open_phoxi(yumi_config(tmp_path), SMALL, si.harvester_for(device))
    lens = device.lens
    calibration = CellCalibration(
        table_from_camera=pose(np.diag([1.0, -1.0, -1.0]), (0, 0, 1.0)),
        image_size_px=(320, 240),
        board=Board(),
        lens=DistortionLens(lens.camera_matrix, lens.distortion, lens.size, source="calibration file"),
    )
    camera = open_stand_in(tmp_path, si.PhoxiStandIn(with_maps=False, clock=device.clock), calibration=calibration)
    assert device.enabled["Intensity"] and "CoordinateMapA" not in device.enabled
    assert camera.capture().image.shape == (240, 320) and camera.lens.source == "calibration file"


# -- stale frames --------------------------------------------------------------------------------
@pytest.mark.parametrize("interface", ["gigev", "photoneo_gentl"])
@pytest.mark.parametrize("arrives", ["during the next capture", "before the next capture"])
def test_a_frame_arriving_after_a_timeout_is_never_returned(tmp_path, interface, arrives):
    late_s = 10.5 if arrives == "during the next capture" else 12.0
    device = si.PhoxiStandIn(interface, delays_s=[late_s, 0.8, 0.8])
    camera = open_stand_in(tmp_path, device)
    start = device.clock.now
    with pytest.raises(CameraTimeout, match="within 10.0 s"):
        camera.capture()
    assert device.clock.now - start == pytest.approx(TIMEOUT_S, abs=0.05)  # yumi.camera_timeout_s bounds the wait
    if arrives == "before the next capture":
        device.clock.now += 5.0  # the session thinks a while; frame 1 lands in the queue meanwhile
    level = {k: round((100 + 10 * k) * 255 / 4095) for k in (1, 2, 3)}
    assert (camera.capture().image == level[2]).all()  # frame 1 came first and was thrown away
    assert (camera.capture().image == level[3]).all()
    assert device.delivered == [1, 2, 3] and camera.discarded_frames == 1
    assert camera.acquirer.outstanding == []  # every buffer, the stale one too, went back to the producer


def test_a_trigger_the_device_drops_does_not_stall_the_gigev_camera(tmp_path):
    """GigE Vision frames carry the device clock: a frame is taken if exposed after its trigger,
    so a trigger that never gives a frame costs one timeout, no more."""
    device = si.PhoxiStandIn(delays_s=[None, 0.8, 12.0, 0.8])
    camera = open_stand_in(tmp_path, device)
    with pytest.raises(CameraTimeout):
        camera.capture()
    assert (camera.capture().image == round(120 * 255 / 4095)).all()  # frame 2
    with pytest.raises(CameraTimeout):
        camera.capture()  # frame 3 is late: it arrives during the next capture's wait
    assert (camera.capture().image == round(140 * 255 / 4095)).all()  # frame 4, not frame 3
    assert device.delivered == [2, 3, 4]


def test_a_frame_repeating_an_earlier_frame_id_is_refused(tmp_path):
    device = si.PhoxiStandIn()
    camera = open_stand_in(tmp_path, device)
    camera.capture()
    original = device.frame

    def replayed(acquirer, number, stamp):  # a producer handing the same frame out again, then the new one
        return original(acquirer, 1 if number == 2 else number, stamp)

    device.frame = replayed
    device.delays_s = [0.8]
    camera.nodes.TriggerSoftware.execute()  # a stray trigger: its frame (id 1 again) is waiting when the capture begins
    device.clock.now += 1.0
    assert (camera.capture().image == round(130 * 255 / 4095)).all() and camera.discarded_frames == 1


# -- undistortion --------------------------------------------------------------------------------
@pytest.mark.parametrize("interface", ["gigev", "photoneo_gentl"])
def test_undistortion_moves_a_distorted_point_to_its_ideal_pixel(tmp_path, interface):
    lens = si.StandInLens((320, 240), 300.0, 300.3, 160.4, 119.6, distortion=(-0.2, 0.08, 6e-4, -4e-4, 0.0))
    ideal_xy = np.array([27.3, 211.6])  # near a corner, where the lens displaces most

    def render(k, lens_):
        ys, xs = np.mgrid[0:240, 0:320]
        ideal = 4000.0 * np.exp(-((xs - ideal_xy[0]) ** 2 + (ys - ideal_xy[1]) ** 2) / (2 * 1.5**2))
        return si.sensor_view_of_ideal(ideal.astype(np.float32), lens_).astype(np.uint16), np.full((240, 320), 1000.0, np.float32)

    camera = open_stand_in(tmp_path, si.PhoxiStandIn(interface, lens=lens, render=render))
    distorted_xy = lens.sensor_pixel_of(ideal_xy)[0]
    assert np.linalg.norm(distorted_xy - ideal_xy) > 4.0  # the sensor sees it 4+ px away
    raw = camera.capture_raw()
    np.testing.assert_allclose(centroid(raw.image, distorted_xy), distorted_xy, atol=0.1)
    observed = camera.capture().image
    np.testing.assert_allclose(centroid(observed, ideal_xy), ideal_xy, atol=0.1)
    assert (
        camera.lens.source
        == {"gigev": "device coordinate maps", "photoneo_gentl": "device camera matrix and distortion coefficients"}[interface]
    )


def test_coordinate_map_inversion_agrees_with_opencvs_distortion_model():
    lens = si.StandInLens((320, 240), 300.0, 300.3, 160.4, 119.6)
    model = CoordinateMapLens(lens.map_a, lens.map_b, _ideal(lens))
    ideal_px = np.array([[5.0, 7.0], [160.4, 119.6], [300.2, 20.9], [87.1, 233.0]])
    normalized = np.c_[(ideal_px[:, 0] - lens.cx) / lens.fx, (ideal_px[:, 1] - lens.cy) / lens.fy]
    np.testing.assert_allclose(model.sensor_pixels(normalized), lens.sensor_pixel_of(ideal_px), atol=0.01)
    np.testing.assert_allclose(model.normalize(lens.sensor_pixel_of(ideal_px)), normalized, atol=1e-4)


def _ideal(lens):
    from hardware.interfaces import CameraIntrinsics

    return CameraIntrinsics(lens.fx, lens.fy, lens.cx, lens.cy, *lens.size)


DOTS_M = np.array([[0.0, 0.0], [0.25, 0.18], [-0.3, 0.2], [-0.22, -0.25], [0.31, -0.21], [0.1, -0.05]])
DOT_PX_PER_M = 400.0


def dot_texture() -> tuple[np.ndarray, np.ndarray]:
    """A 1.4 m x 1.1 m table texture with soft dots at DOTS_M; and the texture's pose on the table."""
    w, h = int(1.4 * DOT_PX_PER_M), int(1.1 * DOT_PX_PER_M)
    ys, xs = np.mgrid[0:h, 0:w]
    texture = np.full((h, w), 30.0)
    for x, y in DOTS_M:
        cx, cy = (x + 0.7) * DOT_PX_PER_M - 0.5, (y + 0.55) * DOT_PX_PER_M - 0.5
        texture += 200.0 * np.exp(-((xs - cx) ** 2 + (ys - cy) ** 2) / (2 * (0.008 * DOT_PX_PER_M) ** 2))
    return np.clip(texture, 0, 255).astype(np.uint8), pose(np.eye(3), (-0.7, -0.55, 0.0))


def test_a_tilted_camera_is_resampled_to_the_straight_down_view_the_workspace_assumes(tmp_path):
    lens = si.StandInLens((320, 240), 260.0, 260.2, 161.0, 118.5)
    table_from_sensor = pose(np.diag([1.0, -1.0, -1.0]) @ rotation("x", 4.0) @ rotation("y", -3.0) @ rotation("z", 1.5), (0, 0, 1.1))
    texture, table_from_texture = dot_texture()
    image, depth_mm = si.sensor_view_of_table(texture, DOT_PX_PER_M, table_from_texture, table_from_sensor, lens, supersample=3)
    device = si.PhoxiStandIn(lens=lens, render=lambda k, _: (image, depth_mm))
    calibration = CellCalibration(table_from_camera=table_from_sensor, image_size_px=(320, 240), board=Board())
    camera = open_stand_in(tmp_path, device, calibration=calibration)
    observation = camera.capture()
    workspace = dataclasses.replace(Workspace.from_config(CONFIG), intrinsics=camera.intrinsics, camera_height_m=camera.height_m)
    expected = workspace.table_to_pixel(np.c_[DOTS_M, np.zeros(len(DOTS_M))])
    found = np.array([centroid(observation.image, xy, radius=6) for xy in expected])
    assert np.abs(found - expected).max() < 0.15  # px; 1 px is 4 mm here
    centre = np.linalg.inv(table_from_sensor) @ [0, 0, 0, 1.0]  # the table's origin in the sensor's frame
    seen_raw = lens.sensor_pixel_of([[lens.cx + lens.fx * centre[0] / centre[2], lens.cy + lens.fy * centre[1] / centre[2]]])[0]
    np.testing.assert_allclose(centroid(camera.capture_raw().image, seen_raw, radius=6), seen_raw, atol=0.2)
    assert np.linalg.norm(seen_raw - expected[0]) > 10.0  # the raw sensor sees the table's centre far off
    # the table, straight below, everywhere: to 0.5 mm, as depth is taken from the nearest sensor pixel (no blending across edges)
    np.testing.assert_allclose(observation.depth_m[20:220, 20:300], 1.1, atol=5e-4)
    back = workspace.pixel_to_table(found, observation.depth_m[np.rint(found[:, 1]).astype(int), np.rint(found[:, 0]).astype(int)])
    np.testing.assert_allclose(back[:, :2], DOTS_M, atol=0.001)


# -- calibration ---------------------------------------------------------------------------------
BOARD = Board()
BOARD_PX_PER_M = 2000.0  # 90 px squares
FULL = (1032, 772)
TOUCHED = [0, 6, 17, 28, 34]


def true_table_from_camera() -> np.ndarray:
    """A camera 1.02 m up, tilted 3 deg and 2 deg, and yawed so its x axis projects onto the table's x."""
    tilted = np.diag([1.0, -1.0, -1.0]) @ rotation("x", 3.0) @ rotation("y", -2.0)
    yaw = math.degrees(math.atan2(tilted[1, 0], tilted[0, 0]))
    return pose(rotation("z", -yaw) @ tilted, (0.0, 0.0, 1.02))


def board_on_table(thickness_m: float = 0.0) -> np.ndarray:
    """The board lying face up (its z, OpenCV's, points into the table), turned 20 deg."""
    return pose(rotation("z", 20.0) @ np.diag([1.0, -1.0, -1.0]), (-0.17, 0.08, thickness_m))


TRUE_TABLE_FROM_ROBOT = pose(rotation("z", 88.5), (0.02, -0.58, -0.015))


@pytest.fixture(scope="module")
def full_lens():
    return si.StandInLens(FULL, 1030.0, 1031.0, 516.3, 385.1, distortion=(-0.05, 0.03, 3e-4, -2e-4, 0.0))


@pytest.fixture(scope="module")
def board_view(full_lens):
    texture = BOARD.image(BOARD_PX_PER_M)
    image, depth_mm = si.sensor_view_of_table(
        texture, BOARD_PX_PER_M, board_on_table(), true_table_from_camera(), full_lens, background=150
    )
    rng = np.random.default_rng(3)
    image = np.clip(image + rng.normal(0, 2.0, image.shape), 0, 255).astype(np.uint8)
    return image, depth_mm / 1000.0


def touches(noise_mm: float = 0.3, seed: int = 5):
    rng = np.random.default_rng(seed)
    corners = BOARD.corners_m()[TOUCHED]
    on_table = (board_on_table() @ np.c_[corners, np.ones(len(corners))].T).T
    in_robot = (np.linalg.inv(TRUE_TABLE_FROM_ROBOT) @ on_table.T).T[:, :3] + rng.normal(0, noise_mm / 1000.0, (len(corners), 3))
    return list(zip(TOUCHED, in_robot.tolist()))


def rotation_error_deg(a: np.ndarray, b: np.ndarray) -> float:
    return math.degrees(math.acos(np.clip((np.trace(a[:3, :3].T @ b[:3, :3]) - 1) / 2, -1, 1)))


@pytest.mark.parametrize("lens_kind", ["coordinate maps", "camera matrix"])
def test_calibration_recovers_the_camera_and_robot_poses_from_a_rendered_board(full_lens, board_view, lens_kind):
    image, depth_m = board_view
    if lens_kind == "coordinate maps":
        lens = CoordinateMapLens(full_lens.map_a, full_lens.map_b, _ideal(full_lens))
    else:
        lens = DistortionLens(
            full_lens.camera_matrix, full_lens.distortion, FULL, source="device camera matrix and distortion coefficients"
        )
    result = calibrate(RawFrame(image, depth_m, lens, None, None), BOARD, touches=touches())
    truth = true_table_from_camera()
    # stated tolerances: camera 1 mm in height and 0.1 deg in attitude; robot base 2 mm and 0.2 deg
    assert result.camera_height_m == pytest.approx(1.02, abs=0.001)
    assert rotation_error_deg(result.table_from_camera, truth) < 0.1
    np.testing.assert_allclose(result.table_from_camera[:2, 3], 0.0, atol=1e-9)
    np.testing.assert_allclose(result.table_from_robot_xyz_m, TRUE_TABLE_FROM_ROBOT[:3, 3], atol=0.002)
    assert result.table_from_robot_yaw_deg == pytest.approx(88.5, abs=0.2)
    r = result.residuals
    assert r["board_corners"] == 35 and r["board_reprojection_rms_px"] < 0.3
    assert abs(r["depth_minus_board_mm"]) < 1.0 and r["touch_rms_m"] < 0.002 and r["robot_tilt_deg"] < 0.3


def test_calibration_round_trips_its_file(full_lens, board_view, tmp_path):
    image, depth_m = board_view
    lens = DistortionLens(full_lens.camera_matrix, full_lens.distortion, FULL, source="calibration file")
    result = calibrate(
        RawFrame(image, depth_m, None, None, None), BOARD, touches=touches(), lens=lens, camera_serial="PHX-1", interface="gigev"
    )
    path = save_calibration(result, tmp_path / "cell" / "calibration.yaml")
    loaded = load_calibration(path)
    np.testing.assert_array_equal(loaded.table_from_camera, result.table_from_camera)
    np.testing.assert_array_equal(loaded.table_from_robot, result.table_from_robot)
    np.testing.assert_array_equal(loaded.lens.camera_matrix, lens.camera_matrix)
    np.testing.assert_array_equal(loaded.lens.distortion, lens.distortion)
    same = ("image_size_px", "board", "residuals", "camera_serial", "interface", "created_utc", "lens_source")
    assert {k: getattr(loaded, k) for k in same} == {k: getattr(result, k) for k in same}
    assert loaded.path == str(path) and yaml.safe_load(path.read_text())["version"] == 1


def valid_file_data(tmp_path) -> dict:
    calibration = CellCalibration(
        table_from_camera=true_table_from_camera(),
        image_size_px=FULL,
        board=BOARD,
        table_from_robot=TRUE_TABLE_FROM_ROBOT,
        residuals={"board_corners": 35},
    )
    return yaml.safe_load(save_calibration(calibration, tmp_path / "good.yaml").read_text())


def _set(data, key, value):
    *parents, last = key.split(".")
    for part in parents:
        data = data[part]
    if value is KeyError:
        del data[last]
    else:
        data[last] = value


BAD_FILES = {
    "a list, not a mapping": (None, "<root>"),
    "no format": (("format", KeyError), "format"),
    "a later version": (("version", 2), "version"),
    "a 3x4 pose": (("table_from_camera", [[1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 1]]), "table_from_camera"),
    "a scaled rotation": (("table_from_camera", [[1.1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 1], [0, 0, 0, 1]]), "table_from_camera"),
    "a mirror": (("table_from_camera", [[-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 1], [0, 0, 0, 1]]), "table_from_camera"),
    "origin not under the camera": (
        ("table_from_camera", [[1, 0, 0, 0.1], [0, -1, 0, 0], [0, 0, -1, 1], [0, 0, 0, 1]]),
        "table_from_camera",
    ),
    "a camera 5 m up": (("table_from_camera", [[1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 5.0], [0, 0, 0, 1]]), "table_from_camera"),
    "a camera looking up": (("table_from_camera", [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 1.0], [0, 0, 0, 1]]), "table_from_camera"),
    "a robot pose not rigid": (("table_from_robot", [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]), "table_from_robot"),
    "three distortion coefficients": (
        ("lens", {"camera_matrix": [[1000, 0, 516], [0, 1000, 386], [0, 0, 1]], "distortion": [0.1, 0.0, 0.0]}),
        "lens",
    ),
    "one image size": (("camera.image_size_px", [1032]), "camera.image_size_px"),
    "a board without squares": (("board.squares", KeyError), "board"),
    "a marker larger than its square": (("board.marker_m", 0.05), "board"),
    "text residuals": (("residuals", {"board_corners": "many"}), "residuals"),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_a_bad_calibration_file_is_refused_naming_the_key(tmp_path, case):
    change, key = BAD_FILES[case]
    data = valid_file_data(tmp_path)
    if change is None:
        data = [data]
    else:
        _set(data, *change)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(CalibrationFileError, match=rf"calibration file {path}: {key}: expected") as refused:
        load_calibration(path)
    assert refused.value.key == key and isinstance(refused.value, YumiUnavailable)


def test_a_missing_or_unreadable_calibration_file_is_refused(tmp_path):
    with pytest.raises(CalibrationFileError, match=r"missing.yaml: <file>: expected an existing file"):
        load_calibration(tmp_path / "missing.yaml")
    (tmp_path / "broken.yaml").write_text("table_from_camera: [[1, 0\n")
    with pytest.raises(CalibrationFileError, match=r"broken.yaml: <file>: expected valid YAML"):
        load_calibration(tmp_path / "broken.yaml")
    (tmp_path / "binary.yaml").write_bytes(b"\xff\xfe\x00format")
    with pytest.raises(CalibrationFileError, match=r"binary.yaml: <file>: expected a UTF-8 text file"):
        load_calibration(tmp_path / "binary.yaml")


def test_the_backend_loads_the_calibration_file_the_config_names(tmp_path):
    tilted = pose(np.diag([1.0, -1.0, -1.0]) @ rotation("x", 2.0), (0.0, 0.0, 0.95))
    path = save_calibration(
        CellCalibration(table_from_camera=tilted, image_size_px=(320, 240), board=BOARD, table_from_robot=TRUE_TABLE_FROM_ROBOT),
        tmp_path / "c.yaml",
    )
    camera = open_stand_in(tmp_path, si.PhoxiStandIn(), camera_calibration_file=str(path))
    np.testing.assert_allclose(camera.table_from_sensor, tilted)
    assert camera.height_m == pytest.approx(0.95) and camera.calibration.table_from_robot_yaw_deg == pytest.approx(88.5)
    np.testing.assert_allclose(camera.capture().table_from_camera @ [0, 0, 0.95, 1], [0, 0, 0, 1])
    path.write_text(path.read_text().replace("version: 1", "version: 0"))
    log = []
    with pytest.raises(CalibrationFileError, match="version"):
        open_phoxi(yumi_config(tmp_path, camera_calibration_file=str(path)), SMALL, si.harvester_for(si.PhoxiStandIn(), log=log))
    assert log == []  # refused before the camera is touched
    wrong_size = save_calibration(CellCalibration(table_from_camera=tilted, image_size_px=FULL, board=BOARD), tmp_path / "w.yaml")
    with pytest.raises(YumiUnavailable, match=r"made at \(1032, 772\) px, the camera is configured for \(320, 240\)"):
        open_phoxi(yumi_config(tmp_path, camera_calibration_file=str(wrong_size)), SMALL, si.harvester_for(si.PhoxiStandIn()))


def test_calibration_refuses_too_few_corners_and_degenerate_touches(full_lens, board_view):
    image, depth_m = board_view
    lens = CoordinateMapLens(full_lens.map_a, full_lens.map_b, _ideal(full_lens))
    with pytest.raises(CalibrationError, match="found 0 of the board's 35 corners"):
        calibrate(RawFrame(np.full_like(image, 128), depth_m, lens, None, None), BOARD)
    in_a_row = [(i, p) for i, p in touches() if i in (0, 6)] + [(3, touches()[0][1])]
    corners = BOARD.corners_m()
    row = [(i, (corners[i] * [1, 1, 0] + [0.3, 0.1, 0.02]).tolist()) for i in (0, 3, 6)]
    with pytest.raises(CalibrationError, match="on one line"):
        calibrate(RawFrame(image, depth_m, lens, None, None), BOARD, touches=row)
    with pytest.raises(CalibrationError, match="at least 3"):
        calibrate(RawFrame(image, depth_m, lens, None, None), BOARD, touches=in_a_row[:2])
    with pytest.raises(CalibrationError, match="not on the board"):
        calibrate(RawFrame(image, depth_m, lens, None, None), BOARD, touches=[(99, (0, 0, 0))] + touches()[:3])
    with pytest.raises(CalibrationError, match="no lens model"):
        calibrate(RawFrame(image, depth_m, None, None, None), BOARD)


def test_table_frame_follows_the_workspace_convention_for_a_thick_board():
    """Origin under the optical centre, z up, the camera's x projected onto the table as x; a board
    10 mm thick puts the table 10 mm below its face."""
    truth = true_table_from_camera()
    camera_from_board = np.linalg.inv(truth) @ board_on_table(0.010)
    table_from_camera, table_from_board = table_frame(camera_from_board, thickness_m=0.010)
    np.testing.assert_allclose(table_from_camera, truth, atol=1e-12)
    np.testing.assert_allclose(table_from_board, board_on_table(0.010), atol=1e-12)


# views for fitting a lens: (board centre x, y on the table, tilt about x, about y), spread over the image
LENS_VIEWS = [
    (0.0, 0.0, 0, 0),
    (-0.3, 0.2, 25, -10),
    (0.3, 0.2, -20, 15),
    (-0.3, -0.2, 15, 20),
    (0.3, -0.2, -15, -20),
    (0.0, 0.22, 30, 0),
    (0.0, -0.22, 0, 30),
]


def test_a_lens_fitted_from_views_maps_table_points_to_their_pixels(full_lens, board_view):
    """For a camera with neither coordinate maps nor a camera matrix of its own: a lens fitted from
    tilted views, then the table pose solved with it, puts every table point where the sensor sees it."""
    texture = BOARD.image(BOARD_PX_PER_M)
    centre = np.array([BOARD.squares[0] * BOARD.square_m / 2, BOARD.squares[1] * BOARD.square_m / 2, 0.0])
    views = []
    for index, (x, y, ax, ay) in enumerate(LENS_VIEWS):
        r = rotation("z", 15.0 * index) @ rotation("x", ax) @ rotation("y", ay) @ np.diag([1.0, -1.0, -1.0])
        table_from_board = pose(r, np.array([x, y, 0.05]) - r @ centre)
        image, _ = si.sensor_view_of_table(
            texture, BOARD_PX_PER_M, table_from_board, true_table_from_camera(), full_lens, supersample=1, background=150
        )
        views.append(image)
    with pytest.raises(CalibrationError, match="cover"):
        fit_lens(views[:1] * 4, BOARD)  # four views of one spot say nothing of the image's edges
    lens, rms_px = fit_lens(views, BOARD)
    assert rms_px < 0.3
    image, depth_m = board_view
    result = calibrate(RawFrame(image, depth_m, None, None, None), BOARD, lens=lens, lens_fit_rms_px=rms_px)
    assert result.lens is lens and result.residuals["lens_fit_rms_px"] == rms_px
    xs, ys = np.meshgrid(np.linspace(-0.4, 0.4, 9), np.linspace(-0.3, 0.3, 7))
    table_points = np.c_[xs.ravel(), ys.ravel(), np.zeros(xs.size), np.ones(xs.size)]
    truth = true_table_from_camera()

    def sensor_px(table_from_camera, to_pixels):
        p = (np.linalg.inv(table_from_camera) @ table_points.T).T
        return to_pixels(p[:, :2] / p[:, 2:3])

    seen = sensor_px(
        truth, lambda n: full_lens.sensor_pixel_of(np.c_[full_lens.cx + full_lens.fx * n[:, 0], full_lens.cy + full_lens.fy * n[:, 1]])
    )
    predicted = sensor_px(result.table_from_camera, lens.sensor_pixels)
    inside = (seen[:, 0] > 0) & (seen[:, 0] < FULL[0] - 1) & (seen[:, 1] > 0) & (seen[:, 1] < FULL[1] - 1)
    assert inside.sum() > 40 and np.abs(predicted - seen)[inside].max() < 0.75  # px (1 px is about 1 mm of table), image edges included


def test_the_command_line_prints_a_board_captures_solves_and_checks_the_file(full_lens, board_view, tmp_path, capsys, monkeypatch):
    assert main(["board", "--out", str(tmp_path / "board.png"), "--dpi", "100"]) == 0
    printed = cv2.imread(str(tmp_path / "board.png"), cv2.IMREAD_GRAYSCALE)
    assert printed.shape == (6 * 177, 8 * 177) and (tmp_path / "board-corners.png").is_file()
    image, depth_m = board_view
    device = si.PhoxiStandIn(lens=full_lens, render=lambda k, lens: (image, depth_m * 1000.0))
    monkeypatch.setitem(sys.modules, "harvesters.core", types.SimpleNamespace(Harvester=si.harvester_for(device)))
    cell = tmp_path / "cell.yaml"
    cell.write_text(yaml.safe_dump({"yumi": {"camera_producer_cti": yumi_config(tmp_path).camera_producer_cti, "camera_serial": "PHX-1"}}))
    assert main(["capture", "--config", str(cell), "--out", str(tmp_path / "capture")]) == 0
    assert device.triggers == 1 and sorted(p.name for p in (tmp_path / "capture").iterdir()) == [
        "capture.yaml",
        "lens.npz",
        "table-depth.npy",
        "table.png",
    ]
    corners = [{"corner": i, "robot_xyz_mm": [1000.0 * v for v in p]} for i, p in touches()]
    (tmp_path / "touches.yaml").write_text(yaml.safe_dump({"version": 1, "touches": corners}))
    out = tmp_path / "cell-calibration.yaml"
    assert main(["solve", "--capture", str(tmp_path / "capture"), "--touches", str(tmp_path / "touches.yaml"), "--out", str(out)]) == 0
    assert main(["check", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "1.020" in printed and "yaw 88.5" in printed and "lens: device coordinate maps" in printed
    loaded = load_calibration(out)
    assert loaded.camera_serial == "PHX-1" and loaded.lens is None  # the device's maps stay the lens
    out.write_text("version: 1\n")
    assert main(["check", str(out)]) == 2
    assert "format: expected" in capsys.readouterr().err


@pytest.mark.parametrize(
    "options, message",
    [
        (["--squares", "0", "5"], "squares must be two whole numbers of at least 2"),
        (["--square-mm", "30", "--marker-mm", "40"], "the marker's side must be above 0 and below the square's"),
        (["--dpi", "1"], "at 1 dpi a square is 2 px, too few to draw its marker"),
        (["--out", "{missing}/board.png"], "could not write .*missing/board.png"),
    ],
)
def test_a_board_that_cannot_be_drawn_or_written_is_refused_by_name(tmp_path, capsys, options, message):
    """Before, OpenCV's SystemError or assertion as a traceback, or 'wrote' for a file cv2.imwrite never wrote."""
    options = [o.format(missing=tmp_path / "missing") for o in options]
    out = [] if "--out" in options else ["--out", str(tmp_path / "board.png")]
    assert main(["board", *options, *out]) == 2
    assert re.search(message, capsys.readouterr().err)
    assert not list(tmp_path.glob("*.png"))


def test_a_capture_folder_without_its_picture_is_named(tmp_path, capsys):
    assert main(["solve", "--capture", str(tmp_path / "nothing"), "--out", str(tmp_path / "cal.yaml")]) == 2
    assert "nothing/table.png is missing or not a picture: run `capture` first" in capsys.readouterr().err


def test_the_camera_keys_reach_the_camera_through_the_config_loader(tmp_path):
    """yumi.camera_interface picks the feature names, yumi.camera_timeout_s bounds the wait for a
    frame, yumi.camera_calibration_file gives the camera's pose (each as load_config reads it)."""
    producer = tmp_path / "producer.cti"
    producer.write_bytes(b"")
    tilted = pose(np.diag([1.0, -1.0, -1.0]) @ rotation("y", 3.0), (0.0, 0.0, 1.3))
    calibration_file = save_calibration(
        CellCalibration(table_from_camera=tilted, image_size_px=(320, 240), board=BOARD), tmp_path / "cal.yaml"
    )
    for interface, trigger in (("gigev", "TriggerSoftware"), ("photoneo_gentl", "TriggerFrame")):
        for timeout_s, calibration in ((2.0, ""), (7.5, str(calibration_file))):
            yumi = {
                "camera_interface": interface,
                "camera_producer_cti": str(producer),
                "camera_timeout_s": timeout_s,
                "camera_calibration_file": calibration,
            }
            config = load_config(overrides={"camera": {"width_px": 320, "height_px": 240}, "yumi": yumi})
            device = si.PhoxiStandIn(interface, delays_s=[None])
            camera = open_phoxi(config.yumi, config.camera, si.harvester_for(device))
            camera._monotonic = device.clock
            start = device.clock.now
            with pytest.raises(CameraTimeout):
                camera.capture()
            assert device.clock.now - start == pytest.approx(timeout_s, abs=0.05) and device.nodes[trigger].executed == 1
            assert camera.height_m == pytest.approx(1.3 if calibration else 1.0)


def test_the_calibration_command_runs_without_a_module_loaded_twice():
    """The package imported its calibration module, so `python -m` warned that it found it already loaded."""
    ran = subprocess.run(
        [sys.executable, "-W", "error::RuntimeWarning", "-m", "hardware.yumi.calibration", "--help"],
        capture_output=True,
        text=True,
        cwd=Path(__file__).resolve().parents[2],
        check=False,
    )
    assert ran.returncode == 0, ran.stderr
