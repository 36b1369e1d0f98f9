"""Where the camera and the robot stand relative to the table: a printed ChArUco board, OpenCV, a file.

The procedure (`python -m hardware.yumi.calibration --help`; docs/yumi-cell.md walks through it):

1. `board`: writes the board to print (and a copy with its corner IDs). Print at 100 %, glue it
   flat, measure one square and pass that size to `solve` if it is not the nominal one.
2. Lay the board flat on the table under the camera. `capture`: one raw frame (no undistortion),
   its depth and the device's lens model, into a folder. A camera without a lens model of its own
   (no coordinate maps) also needs `capture --view N` of the board held at several tilts.
3. Jog the robot's TCP onto at least four corners of the board, spread over it, and write each
   corner's ID and the TCP position the FlexPendant shows (robot base frame, mm) into a YAML file.
4. `solve`: the board's pose in the camera gives the table plane and the camera's pose in the
   table frame; the touched corners give the robot base's pose in it. Written to a versioned
   YAML file, which `yumi.camera_calibration_file` names; `check` reads one back.

The table frame is the one `hardware.workspace` uses: z up from the table surface, origin under
the camera's optical centre, x along the camera's image columns projected onto the table. The
camera then resamples each frame into a view straight down (`hardware.yumi.camera.Rectifier`).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import importlib
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from config import arguments
from hardware.yumi.camera import CoordinateMapLens, DistortionLens, LensModel, RawFrame
from hardware.yumi.errors import YumiUnavailable

FORMAT = "handloom-cell-calibration"
VERSION = 1
TOUCHES_VERSION = 1
MIN_CORNERS = 12  # fewer visible corners than this and the pose is not trusted
MIN_LENS_VIEW_SPAN = 0.7  # views for fitting a lens must reach this share of the image across and down
MAX_CAMERA_TILT_DEG = 30.0  # the resampled straight-down view loses too much of the image beyond this
MAX_ROBOT_TILT_DEG = 2.0  # the motion layer models the robot base's yaw only
CAMERA_HEIGHT_RANGE_M = (0.2, 3.0)
DEPTH_WARNING_MM = 5.0  # the depth camera and the board's pose disagree by more: wrong square size?
TOUCH_WARNING_M = 0.003


class CalibrationError(YumiUnavailable):
    """The calibration could not give a trustworthy result (too few corners, degenerate touches)."""


class CalibrationFileError(CalibrationError):
    """A calibration file the backend refuses; the message names the file and the key."""

    def __init__(self, path: str | Path, key: str, expected: str, found: Any = None):
        self.path, self.key = str(path), key
        got = "" if found is None else f", found {found!r}"
        super().__init__(f"calibration file {path}: {key}: expected {expected}{got}")


@dataclass(frozen=True)
class Board:
    """A ChArUco board: `squares` (columns, rows), square and marker sides, the ArUco dictionary."""

    squares: tuple[int, int] = (8, 6)  # 360 x 270 mm with 45 mm squares: fits A3
    square_m: float = 0.045
    marker_m: float = 0.034
    dictionary: str = "DICT_5X5_100"

    def __post_init__(self):
        """ValueError naming what no board can be; OpenCV would refuse it only with a SystemError."""
        if len(self.squares) != 2 or min(self.squares) < 2:
            raise ValueError(f"squares must be two whole numbers of at least 2 (columns, rows), got {self.squares}")
        if not (math.isfinite(self.square_m) and self.square_m > 0):
            raise ValueError(f"the square's side must be above 0, got {self.square_m} m")
        if not (math.isfinite(self.marker_m) and 0 < self.marker_m < self.square_m):
            raise ValueError(f"the marker's side must be above 0 and below the square's ({self.square_m} m), got {self.marker_m} m")

    def cv(self):
        if not hasattr(cv2.aruco, self.dictionary):
            raise CalibrationError(f"{self.dictionary!r} is not an ArUco dictionary of OpenCV")
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard(tuple(self.squares), self.square_m, self.marker_m, dictionary)

    def corners_m(self) -> np.ndarray:
        """(N, 3) inner corners in the board frame: x along the printed columns, y down the rows, z = 0;
        corner i is the i-th along the rows from the top-left inner corner."""
        return np.asarray(self.cv().getChessboardCorners(), dtype=float)

    def image(self, px_per_m: float) -> np.ndarray:
        """The board at about `px_per_m`, each square a whole number of pixels (else OpenCV shrinks and
        centres the pattern): pixel (c, r) covers [c, c + 1) x [r, r + 1) / `pixels_per_m(px_per_m)`."""
        side = self.square_px(px_per_m)
        return self.cv().generateImage((self.squares[0] * side, self.squares[1] * side), marginSize=0, borderBits=1)

    def square_px(self, px_per_m: float) -> int:
        return max(1, round(self.square_m * px_per_m))

    def pixels_per_m(self, px_per_m: float) -> float:
        return self.square_px(px_per_m) / self.square_m

    def to_dict(self) -> dict:
        return {"squares": list(self.squares), "square_m": self.square_m, "marker_m": self.marker_m, "dictionary": self.dictionary}


@dataclass(frozen=True)
class CellCalibration:
    """The camera's pose in the table frame, and the robot base's if the robot touched the board."""

    table_from_camera: np.ndarray  # (4, 4), the real (tilted) camera
    image_size_px: tuple[int, int]
    board: Board
    table_from_robot: np.ndarray | None = None  # (4, 4) robot base frame -> table frame
    lens: DistortionLens | None = None  # only where the device has no lens model of its own
    lens_source: str = ""
    residuals: Mapping[str, float | int | None] = field(default_factory=dict)
    camera_serial: str = ""
    interface: str = ""
    created_utc: str = ""
    path: str = ""  # the file it was read from

    @property
    def camera_height_m(self) -> float:
        return float(self.table_from_camera[2, 3])

    @property
    def camera_tilt_deg(self) -> float:
        return _angle_deg(self.table_from_camera[:3, 2], np.array([0.0, 0.0, -1.0]))

    @property
    def table_from_robot_xyz_m(self) -> tuple[float, float, float] | None:
        return None if self.table_from_robot is None else tuple(float(v) for v in self.table_from_robot[:3, 3])

    @property
    def table_from_robot_yaw_deg(self) -> float | None:
        if self.table_from_robot is None:
            return None
        return math.degrees(math.atan2(self.table_from_robot[1, 0], self.table_from_robot[0, 0]))


# -- geometry ------------------------------------------------------------------------------------
def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def _rigid(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = rotation, translation
    return pose


def invert(pose: np.ndarray) -> np.ndarray:
    r, t = pose[:3, :3], pose[:3, 3]
    return _rigid(r.T, -r.T @ t)


def detect_board(image: np.ndarray, board: Board) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The board's inner corners seen in `image`: (ids (N,), sensor pixels (N, 2), board points (N, 3))."""
    cv_board = board.cv()
    corners, ids, _, _ = cv2.aruco.CharucoDetector(cv_board).detectBoard(image)
    found = 0 if ids is None else len(ids)
    if found < MIN_CORNERS:
        raise CalibrationError(
            f"found {found} of the board's {len(cv_board.getChessboardCorners())} corners (need {MIN_CORNERS}): "
            f"is the whole {board.squares[0]}x{board.squares[1]} {board.dictionary} board in view, lit and in focus?"
        )
    ids = ids.ravel().astype(int)
    return ids, corners.reshape(-1, 2).astype(float), board.corners_m()[ids]


def camera_from_board(board_m: np.ndarray, normalized: np.ndarray) -> tuple[np.ndarray, float]:
    """The board's pose in the camera from its corners' normalized ideal coordinates; and the rms
    residual in normalized units (times the focal length: pixels)."""
    eye = np.eye(3)
    ok, rvec, tvec = cv2.solvePnP(board_m, normalized, eye, None, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise CalibrationError("OpenCV found no pose of the board for the corners it detected")
    rvec, tvec = cv2.solvePnPRefineLM(board_m, normalized, eye, None, rvec, tvec)
    projected, _ = cv2.projectPoints(board_m, rvec, tvec, eye, None)
    rms = float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - normalized) ** 2, axis=1))))
    return _rigid(cv2.Rodrigues(rvec)[0], tvec.ravel()), rms


def table_frame(camera_from_board_pose: np.ndarray, thickness_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(table_from_camera, table_from_board) for a board lying flat, its top `thickness_m` above the table."""
    r, t = camera_from_board_pose[:3, :3], camera_from_board_pose[:3, 3]
    up = -r[:, 2]  # OpenCV's board z points into the board, away from a camera that sees it
    if np.dot(up, -t) < 0:
        up = -up
    table_point = t - thickness_m * up
    height = float(-np.dot(up, table_point))
    x = np.array([1.0, 0.0, 0.0]) - up[0] * up  # the image's x axis, projected onto the table
    x /= np.linalg.norm(x)
    camera_from_table = _rigid(np.stack([x, np.cross(up, x), up], axis=1), -height * up)
    table_from_camera = invert(camera_from_table)
    return table_from_camera, table_from_camera @ camera_from_board_pose


def fit_rigid(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The rigid transform taking (N, 3) `source` points onto `target` in least squares (Kabsch)."""
    cs, ct = source.mean(axis=0), target.mean(axis=0)
    u, s, vt = np.linalg.svd((source - cs).T @ (target - ct))
    if s[1] < 1e-6 * max(s[0], 1e-12):
        raise CalibrationError("the touched corners lie on one line: touch at least three corners not in a row")
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rotation = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return _rigid(rotation, ct - rotation @ cs)


def table_from_robot_by_touches(
    touches: Sequence[tuple[int, Sequence[float]]], board: Board, table_from_board: np.ndarray
) -> tuple[np.ndarray, float, float]:
    """The robot base's pose in the table frame from board corners its TCP touched:
    (table_from_robot, rms misfit in m, tilt of the robot's z from the table's in degrees)."""
    if len(touches) < 3:
        raise CalibrationError(f"{len(touches)} touched corners; at least 3 (better 4 or more, spread out) are needed")
    corners = board.corners_m()
    ids = [int(i) for i, _ in touches]
    unknown = [i for i in ids if not 0 <= i < len(corners)]
    if unknown:
        raise CalibrationError(f"corner IDs {unknown} are not on the board (0..{len(corners) - 1})")
    on_table = (table_from_board @ np.c_[corners[ids], np.ones(len(ids))].T).T[:, :3]
    in_robot = np.asarray([p for _, p in touches], dtype=float)
    pose = fit_rigid(in_robot, on_table)
    misfit = (pose[:3, :3] @ in_robot.T).T + pose[:3, 3] - on_table
    rms = float(np.sqrt(np.mean(np.sum(misfit**2, axis=1))))
    return pose, rms, _angle_deg(pose[:3, 2], np.array([0.0, 0.0, 1.0]))


def fit_lens(images: Sequence[np.ndarray], board: Board) -> tuple[DistortionLens, float]:
    """A camera matrix and distortion (k1, k2, p1, p2) from views of the board (OpenCV's calibrateCamera)."""
    if len(images) < 4:
        raise CalibrationError(f"{len(images)} views of the board; fitting a lens needs at least 4, at various tilts")
    cv_board = board.cv()
    objects, pixels = [], []
    for index, image in enumerate(images):
        try:
            ids, corners, _ = detect_board(image, board)
        except CalibrationError as error:
            raise CalibrationError(f"view {index}: {error}") from None
        o, p = cv_board.matchImagePoints(corners.reshape(-1, 1, 2).astype(np.float32), ids.reshape(-1, 1))
        objects.append(o.astype(np.float32))
        pixels.append(p.astype(np.float32))
    h, w = images[0].shape[:2]
    seen = np.concatenate([p.reshape(-1, 2) for p in pixels])
    span = (seen.max(axis=0) - seen.min(axis=0)) / [w, h]
    if span.min() < MIN_LENS_VIEW_SPAN:
        raise CalibrationError(
            f"the views' corners cover {100 * span[0]:.0f} % of the image's width and {100 * span[1]:.0f} % of its height "
            f"(need {100 * MIN_LENS_VIEW_SPAN:.0f} %): hold the board near each corner of the view too"
        )
    # k3 fixed at 0: with a handful of views it only trades off against k2 and bends the image's corners
    rms, matrix, distortion, _, _ = cv2.calibrateCamera(objects, pixels, (w, h), None, None, flags=cv2.CALIB_FIX_K3)
    return DistortionLens(matrix, distortion.ravel(), (w, h), source="calibration file"), float(rms)


def calibrate(
    table_view: RawFrame,
    board: Board,
    *,
    touches: Sequence[tuple[int, Sequence[float]]] | None = None,
    thickness_m: float = 0.0,
    lens: DistortionLens | None = None,
    lens_fit_rms_px: float | None = None,
    camera_serial: str = "",
    interface: str = "",
) -> CellCalibration:
    """The calibration from one raw frame of the board lying on the table (and, optionally, touches).

    `lens` (fitted from views) replaces the frame's own lens model; one of the two must exist.
    """
    use = lens or table_view.lens
    if use is None:
        raise CalibrationError("the camera gives no lens model: capture views of the board at several tilts (capture --view) to fit one")
    ids, pixels, board_m = detect_board(table_view.image, board)
    normalized = use.normalize(pixels)
    pose, rms = camera_from_board(board_m, normalized)
    table_from_camera, table_from_board = table_frame(pose, thickness_m)
    focal = float(np.mean([use.ideal.fx_px, use.ideal.fy_px]))
    residuals: dict[str, float | int | None] = {"board_corners": int(len(ids)), "board_reprojection_rms_px": rms * focal}
    if lens_fit_rms_px is not None:
        residuals["lens_fit_rms_px"] = float(lens_fit_rms_px)
    residuals["depth_minus_board_mm"] = _depth_check_mm(table_view.depth_m, pixels, board_m, pose)
    table_from_robot = None
    if touches:
        table_from_robot, touch_rms, tilt = table_from_robot_by_touches(touches, board, table_from_board)
        if tilt > MAX_ROBOT_TILT_DEG:
            raise CalibrationError(
                f"the robot base is tilted {tilt:.1f} deg from the table's vertical (at most {MAX_ROBOT_TILT_DEG}); "
                "the motion layer models its yaw only: level the table or the robot, or check the touches"
            )
        residuals.update(touch_rms_m=touch_rms, robot_tilt_deg=tilt)
    h, w = table_view.image.shape[:2]
    result = CellCalibration(
        table_from_camera=table_from_camera,
        image_size_px=(w, h),
        board=board,
        table_from_robot=table_from_robot,
        lens=lens,
        lens_source=use.source,
        residuals=residuals,
        camera_serial=camera_serial,
        interface=interface,
        created_utc=datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    )
    if result.camera_tilt_deg > MAX_CAMERA_TILT_DEG:
        raise CalibrationError(f"the camera is tilted {result.camera_tilt_deg:.1f} deg from straight down (at most {MAX_CAMERA_TILT_DEG})")
    return result


def _depth_check_mm(depth_m: np.ndarray | None, pixels: np.ndarray, board_m: np.ndarray, pose: np.ndarray) -> float | None:
    """Median of the depth camera's Z minus the board pose's Z at the corners: a scale check."""
    if depth_m is None:
        return None
    h, w = depth_m.shape
    cols = np.clip(np.rint(pixels[:, 0]).astype(int), 0, w - 1)
    rows = np.clip(np.rint(pixels[:, 1]).astype(int), 0, h - 1)
    measured = depth_m[rows, cols]
    predicted = (pose[:3, :3] @ board_m.T).T[:, 2] + pose[2, 3]
    good = np.isfinite(measured) & (measured > 0)
    return float(np.median(measured[good] - predicted[good]) * 1000.0) if good.sum() >= 3 else None


# -- the file ------------------------------------------------------------------------------------
def _matrix(pose: np.ndarray | None):
    return None if pose is None else [[float(v) for v in row] for row in np.asarray(pose)]


def save_calibration(calibration: CellCalibration, path: str | Path) -> Path:
    lens = calibration.lens
    data = {
        "format": FORMAT,
        "version": VERSION,
        "created_utc": calibration.created_utc,
        "camera": {
            "serial": calibration.camera_serial,
            "interface": calibration.interface,
            "image_size_px": list(calibration.image_size_px),
        },
        "table_from_camera": _matrix(calibration.table_from_camera),
        "table_from_robot": _matrix(calibration.table_from_robot),
        "lens_source": calibration.lens_source,
        "lens": None if lens is None else {"camera_matrix": _matrix(lens.camera_matrix), "distortion": [float(v) for v in lens.distortion]},
        "board": calibration.board.to_dict(),
        "residuals": {k: (None if v is None else (int(v) if isinstance(v, int) else float(v))) for k, v in calibration.residuals.items()},
    }
    header = (
        "# Written by `python -m hardware.yumi.calibration solve`; named by yumi.camera_calibration_file.\n"
        "# Poses are 4x4, metres; table frame: z up from the table, origin under the camera's optical centre.\n"
    )
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None))
    return out


def load_calibration(path: str | Path) -> CellCalibration:
    """Read and check a calibration file; anything wrong is a `CalibrationFileError` naming the key."""
    p = Path(path)
    if not p.is_file():
        raise CalibrationFileError(p, "<file>", "an existing file (python -m hardware.yumi.calibration solve writes one)")
    try:
        data = yaml.safe_load(p.read_text())
    except UnicodeDecodeError:
        raise CalibrationFileError(p, "<file>", "a UTF-8 text file") from None
    except yaml.YAMLError as error:
        raise CalibrationFileError(p, "<file>", f"valid YAML ({error})") from None
    if not isinstance(data, dict):
        raise CalibrationFileError(p, "<root>", "a mapping", type(data).__name__)
    if data.get("format") != FORMAT:
        raise CalibrationFileError(p, "format", repr(FORMAT), data.get("format"))
    if data.get("version") != VERSION:
        raise CalibrationFileError(p, "version", f"{VERSION} (re-run the calibration to write this version)", data.get("version"))
    camera = _section(p, data, "camera")
    size = camera.get("image_size_px")
    if not (isinstance(size, list) and len(size) == 2 and all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in size)):
        raise CalibrationFileError(p, "camera.image_size_px", "two positive integers [width, height]", size)
    table_from_camera = _pose(p, data, "table_from_camera")
    if np.abs(table_from_camera[:2, 3]).max() > 1e-6:
        raise CalibrationFileError(
            p, "table_from_camera", "the camera's x and y at 0 (the table origin is under the camera)", table_from_camera[:2, 3].tolist()
        )
    lo, hi = CAMERA_HEIGHT_RANGE_M
    if not lo <= table_from_camera[2, 3] <= hi:
        raise CalibrationFileError(p, "table_from_camera", f"a camera height in [{lo}, {hi}] m", float(table_from_camera[2, 3]))
    tilt = _angle_deg(table_from_camera[:3, 2], np.array([0.0, 0.0, -1.0]))
    if tilt > MAX_CAMERA_TILT_DEG:
        raise CalibrationFileError(p, "table_from_camera", f"a camera looking down within {MAX_CAMERA_TILT_DEG} deg", f"{tilt:.1f} deg")
    table_from_robot = None if data.get("table_from_robot") is None else _pose(p, data, "table_from_robot")
    lens = None
    if data.get("lens") is not None:
        spec = _section(p, data, "lens")
        try:
            lens = DistortionLens(spec.get("camera_matrix"), spec.get("distortion"), tuple(size), source=f"calibration file {p}")
        except Exception as error:  # noqa: BLE001 - numpy's or the lens's own complaint, either way the file's fault
            raise CalibrationFileError(p, "lens", "camera_matrix (3x3) and distortion (4, 5, 8, 12 or 14 numbers)", str(error)) from None
    board_spec = _section(p, data, "board")
    try:
        board = Board(
            tuple(int(v) for v in board_spec["squares"]),
            float(board_spec["square_m"]),
            float(board_spec["marker_m"]),
            str(board_spec["dictionary"]),
        )
    except (KeyError, TypeError, ValueError) as error:
        raise CalibrationFileError(p, "board", "squares, square_m, marker_m and dictionary", str(error)) from None
    residuals = data.get("residuals") or {}
    if not isinstance(residuals, dict) or not all(
        v is None or (isinstance(v, int | float) and not isinstance(v, bool)) for v in residuals.values()
    ):
        raise CalibrationFileError(p, "residuals", "a mapping of names to numbers", residuals)
    return CellCalibration(
        table_from_camera=table_from_camera,
        image_size_px=(size[0], size[1]),
        board=board,
        table_from_robot=table_from_robot,
        lens=lens,
        lens_source=str(data.get("lens_source", "")),
        residuals=residuals,
        camera_serial=str(camera.get("serial", "")),
        interface=str(camera.get("interface", "")),
        created_utc=str(data.get("created_utc", "")),
        path=str(p),
    )


def _section(path: Path, data: dict, key: str) -> dict:
    value = data.get(key)
    if not isinstance(value, dict):
        raise CalibrationFileError(path, key, "a mapping", value)
    return value


def _pose(path: Path, data: dict, key: str) -> np.ndarray:
    value = data.get(key)
    try:
        pose = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise CalibrationFileError(path, key, "a 4x4 matrix of numbers", value) from None
    if pose.shape != (4, 4) or not np.isfinite(pose).all():
        raise CalibrationFileError(path, key, "a 4x4 matrix of numbers", value)
    rotation = pose[:3, :3]
    if not np.allclose(pose[3], [0, 0, 0, 1]) or np.abs(rotation.T @ rotation - np.eye(3)).max() > 1e-6 or np.linalg.det(rotation) < 0:
        raise CalibrationFileError(path, key, "a rigid transform (orthonormal rotation, last row 0 0 0 1)", value)
    return pose


def load_touches(path: str | Path) -> list[tuple[int, tuple[float, float, float]]]:
    """`touches:` entries of {corner: ID, robot_xyz_mm: [x, y, z]} (robot base frame) -> (ID, metres)."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as error:
        raise CalibrationError(f"touches file {p}: {error}") from None
    if not isinstance(data, dict) or data.get("version") != TOUCHES_VERSION or not isinstance(data.get("touches"), list):
        raise CalibrationError(f"touches file {p}: expected version: {TOUCHES_VERSION} and a list under touches:")
    out = []
    for index, entry in enumerate(data["touches"]):
        try:
            corner = entry["corner"]
            xyz = [float(v) / 1000.0 for v in entry["robot_xyz_mm"]]
            if isinstance(corner, bool) or not isinstance(corner, int) or len(xyz) != 3:
                raise ValueError
        except (KeyError, TypeError, ValueError):
            raise CalibrationError(
                f"touches file {p}: touches[{index}]: expected {{corner: ID, robot_xyz_mm: [x, y, z]}}, found {entry!r}"
            ) from None
        out.append((corner, (xyz[0], xyz[1], xyz[2])))
    return out


# -- the capture folder ----------------------------------------------------------------------------
def save_capture(folder: Path, frame: RawFrame, *, name: str = "table", serial: str = "", interface: str = "") -> None:
    folder.mkdir(parents=True, exist_ok=True)
    _write_png(folder / f"{name}.png", frame.image)
    if name != "table":
        return
    np.save(folder / "table-depth.npy", frame.depth_m)
    lens = frame.lens
    if isinstance(lens, CoordinateMapLens):
        k = lens.ideal
        np.savez(
            folder / "lens.npz", kind="coordinate_maps", map_a=lens.map_a, map_b=lens.map_b, ideal=[k.fx_px, k.fy_px, k.cx_px, k.cy_px]
        )
    elif isinstance(lens, DistortionLens):
        np.savez(folder / "lens.npz", kind="distortion", camera_matrix=lens.camera_matrix, distortion=lens.distortion)
    (folder / "capture.yaml").write_text(
        yaml.safe_dump({"serial": serial, "interface": interface, "lens": "none" if lens is None else lens.source})
    )


def read_capture(folder: Path) -> tuple[RawFrame, dict]:
    from hardware.interfaces import CameraIntrinsics

    table = folder / "table.png"
    image = cv2.imread(str(table), cv2.IMREAD_GRAYSCALE) if table.is_file() else None
    if image is None:
        raise CalibrationError(f"{table} is missing or not a picture: run `capture` first")
    depth_file = folder / "table-depth.npy"
    depth = np.load(depth_file) if depth_file.is_file() else None
    lens: LensModel | None = None
    if (folder / "lens.npz").is_file():
        saved = np.load(folder / "lens.npz")
        h, w = image.shape
        if str(saved["kind"]) == "coordinate_maps":
            fx, fy, cx, cy = (float(v) for v in saved["ideal"])
            lens = CoordinateMapLens(saved["map_a"], saved["map_b"], CameraIntrinsics(fx, fy, cx, cy, w, h))
        else:
            lens = DistortionLens(
                saved["camera_matrix"], saved["distortion"], (w, h), source="device camera matrix and distortion coefficients"
            )
    meta = yaml.safe_load((folder / "capture.yaml").read_text()) if (folder / "capture.yaml").is_file() else {}
    return RawFrame(image=image, depth_m=depth, lens=lens, frame_id=None, device_time_ns=None), meta or {}


# -- the command line ------------------------------------------------------------------------------
def _board_from(args) -> Board:
    try:
        return Board((args.squares[0], args.squares[1]), args.square_mm / 1000.0, args.marker_mm / 1000.0, args.dictionary)
    except ValueError as error:
        raise CalibrationError(f"board: {error}") from None


def _board_image(board: Board, dpi: float) -> np.ndarray:
    try:
        return board.image(dpi / 0.0254)
    except cv2.error:
        raise CalibrationError(
            f"at {dpi:g} dpi a square is {board.square_px(dpi / 0.0254)} px, too few to draw its marker: raise --dpi"
        ) from None


def _write_png(path: Path, image: np.ndarray) -> None:
    """cv2.imwrite says only False where a picture could not be written; a user must hear it."""
    if not cv2.imwrite(str(path), image):
        raise CalibrationError(f"could not write {path}: does its folder exist, and can it be written?")


def _open_camera(config_path: str | None):
    from config import load_config
    from hardware.yumi.camera import open_phoxi

    config = load_config(config_path)
    try:
        harvesters = importlib.import_module("harvesters.core")
    except ImportError:
        raise YumiUnavailable("capturing needs harvesters: pip install -e '.[yumi]'") from None
    yumi = dataclasses.replace(config.yumi, camera_calibration_file="")  # raw frames: no earlier calibration applies
    return open_phoxi(yumi, config.camera, harvesters.Harvester, require_lens=False), yumi


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m hardware.yumi.calibration", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    commands = parser.add_subparsers(dest="command", required=True)

    def board_options(p):
        p.add_argument("--squares", type=int, nargs=2, default=[8, 6], metavar=("COLUMNS", "ROWS"))
        p.add_argument("--square-mm", type=arguments.positive, default=45.0, help="the printed square's side, as measured")
        p.add_argument("--marker-mm", type=arguments.positive, default=34.0)
        p.add_argument("--dictionary", default="DICT_5X5_100")

    p_board = commands.add_parser("board", help="write the board to print, and a copy with corner IDs")
    board_options(p_board)
    p_board.add_argument("--out", type=Path, default=Path("board.png"))
    p_board.add_argument("--dpi", type=arguments.positive, default=300.0)

    p_capture = commands.add_parser("capture", help="one raw frame of the board from the configured camera")
    p_capture.add_argument("--config", help="the cell's config file (yumi.camera_* keys)")
    p_capture.add_argument("--out", type=Path, required=True, help="the capture folder")
    p_capture.add_argument("--view", type=int, help="save as view N (board held tilted, for fitting a lens)")

    p_solve = commands.add_parser("solve", help="solve the poses from a capture folder and write the calibration file")
    board_options(p_solve)
    p_solve.add_argument("--capture", type=Path, required=True)
    p_solve.add_argument("--touches", type=Path, help="YAML: version: 1, touches: [{corner: ID, robot_xyz_mm: [x, y, z]}, ...]")
    p_solve.add_argument("--board-thickness-mm", type=arguments.non_negative, default=0.0)
    p_solve.add_argument("--fit-lens", action="store_true", help="fit a lens from the view-*.png images (camera without its own)")
    p_solve.add_argument("--out", type=Path, required=True)

    p_check = commands.add_parser("check", help="read a calibration file back and summarize it")
    p_check.add_argument("file", type=Path)

    args = parser.parse_args(argv)
    try:
        if args.command == "board":
            board = _board_from(args)
            image = _board_image(board, args.dpi)
            _write_png(args.out, image)
            annotated = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
            scale = board.pixels_per_m(args.dpi / 0.0254)
            for i, (x, y, _) in enumerate(board.corners_m()):
                cv2.putText(
                    annotated,
                    str(i),
                    (int(x * scale) + 4, int(y * scale) - 4),
                    cv2.FONT_HERSHEY_SIMPLEX,
                    scale * board.square_m / 150,
                    (0, 0, 255),
                    2,
                )
            ids_path = args.out.with_name(args.out.stem + "-corners" + args.out.suffix)
            _write_png(ids_path, annotated)
            square_mm = board.square_px(args.dpi / 0.0254) / args.dpi * 25.4
            print(
                f"wrote {args.out} ({image.shape[1]} x {image.shape[0]} px, squares of {square_mm:.2f} mm at {args.dpi:.0f} dpi: "
                f"print at 100 %) and {ids_path}; measure a printed square and give solve its side as --square-mm"
            )
        elif args.command == "capture":
            camera, yumi = _open_camera(args.config)
            try:
                frame = camera.capture_raw()
            finally:
                camera.close()
            name = "table" if args.view is None else f"view-{args.view:02d}"
            save_capture(args.out, frame, name=name, serial=yumi.camera_serial, interface=yumi.camera_interface)
            print(f"wrote {args.out / (name + '.png')} (lens: {'none' if frame.lens is None else frame.lens.source})")
        elif args.command == "solve":
            board = _board_from(args)
            frame, meta = read_capture(args.capture)
            lens, lens_rms = None, None
            if args.fit_lens:
                views = [cv2.imread(str(v), cv2.IMREAD_GRAYSCALE) for v in sorted(args.capture.glob("view-*.png"))]
                lens, lens_rms = fit_lens([frame.image, *views], board)
            touches = load_touches(args.touches) if args.touches else None
            result = calibrate(
                frame,
                board,
                touches=touches,
                thickness_m=args.board_thickness_mm / 1000.0,
                lens=lens,
                lens_fit_rms_px=lens_rms,
                camera_serial=str(meta.get("serial", "")),
                interface=str(meta.get("interface", "")),
            )
            save_calibration(result, args.out)
            print(f"wrote {args.out}")
            _summarize(result)
        else:
            _summarize(load_calibration(args.file))
    except YumiUnavailable as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


def _summarize(calibration: CellCalibration) -> None:
    r = calibration.residuals
    print(
        f"camera: {calibration.camera_height_m:.4f} m above the table, tilted {calibration.camera_tilt_deg:.2f} deg; lens: {calibration.lens_source}"
    )
    print(f"board: {r.get('board_corners')} corners, reprojection rms {r.get('board_reprojection_rms_px', float('nan')):.3f} px")
    depth = r.get("depth_minus_board_mm")
    if depth is not None:
        warn = "  <- check the square size you measured" if abs(depth) > DEPTH_WARNING_MM else ""
        print(f"depth camera minus board pose: {depth:+.1f} mm{warn}")
    if calibration.table_from_robot is None:
        print("robot: not calibrated (no touches): yumi.table_from_robot_* from the config apply")
    else:
        x, y, z = calibration.table_from_robot_xyz_m
        warn = "  <- re-touch: the corners do not fit one pose" if r.get("touch_rms_m", 0.0) > TOUCH_WARNING_M else ""
        print(f"robot base in the table frame: ({x:.4f}, {y:.4f}, {z:.4f}) m, yaw {calibration.table_from_robot_yaw_deg:.2f} deg")
        print(
            f"touches: rms {1000 * r.get('touch_rms_m', float('nan')):.1f} mm, robot tilt {r.get('robot_tilt_deg', float('nan')):.2f} deg{warn}"
        )


if __name__ == "__main__":
    sys.exit(main())
