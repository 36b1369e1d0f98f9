"""Checking the tracer's image, finding the cable pixels in it, and snapping the start onto the cable.

Both tracers work from one `CableImage`: the validated greyscale image, a brightness score that is 1
on the cable's centre and 0 on the table, the cable mask (>= 0.4 of the way from the table's to the
cable's brightness: the paper's rule, on a black table) and that mask eroded, so a masked heatmap
peak lies inside the cable, not on its rim. Brightness is first closed (a small grey closing): an
over strand's shaded rims would otherwise cut the under strand where it passes beneath, and both
tracers would then prefer turning onto the over strand (on the development scenes, seeds 500-505,
the analytic tracer went from 41 to 66 of 90 traces with it).

Bad arguments (`check_image`, `check_start`) are refused with one `TraceInputError` naming the
argument, before any work; a good image with no cable near the start is a plain ValueError.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

MASK_FRACTION = 0.4  # a cable pixel is at least this far from the table's brightness to the cable's
MIN_CONTRAST = 25.0  # grey levels between table and cable below which no cable is visible
SNAP_RADIUS_PX = 25.0  # how far the given start may be from the nearest cable pixel
_SCORE_BLUR_PX = 1.0  # smooths the score so it peaks on the centreline, not on texture or noise
_CENTRE_RADIUS_PX = 4  # after snapping to the rim, move to the brightest pixel this close
_CLOSING_KERNEL = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))  # 3 x 3 and 7 x 7 measured worse
_CABLE_PERCENTILE = 90.0  # of the bright (Otsu) class: the cable's lit top, robust to shading and texture


class TraceInputError(ValueError):
    """An argument of a trace is malformed (the image's shape or dtype, a start point, the endpoints)."""


@dataclass(frozen=True)
class CableImage:
    grey: np.ndarray  # (H, W) uint8
    background: float  # table brightness (grey levels)
    brightness: float  # cable brightness (grey levels, its lit top)
    score: np.ndarray  # (H, W) float32 in [0, 1]: smoothed (grey - background) / (brightness - background)
    mask: np.ndarray  # (H, W) bool: cable pixels
    eroded: np.ndarray  # (H, W) bool: cable pixels away from the cable's rim

    @property
    def shape_hw(self) -> tuple[int, int]:
        return self.grey.shape


def as_greyscale(image: np.ndarray) -> np.ndarray:
    """The (H, W) uint8 image (H x W x 3 with equal channels is taken as one); TraceInputError for anything else."""
    check_image(image)
    if image.ndim == 3:
        image = image[..., 0]
    return np.ascontiguousarray(image)


def check_image(image) -> None:
    """An H x W uint8 greyscale image (or H x W x 3 with equal channels), non-empty."""
    if not isinstance(image, np.ndarray):
        raise TraceInputError(f"image must be a numpy array, got {type(image).__name__}")
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] != 3):
        raise TraceInputError(f"image shape must be H x W (greyscale) or H x W x 3, got {image.shape}")
    if image.size == 0:
        raise TraceInputError(f"image is empty (shape {image.shape})")
    if np.issubdtype(image.dtype, np.floating) and not np.all(np.isfinite(image)):
        raise TraceInputError(f"image dtype must be uint8, got {image.dtype} with non-finite values (NaN or inf)")
    if image.dtype != np.uint8:
        raise TraceInputError(f"image dtype must be uint8, got {image.dtype}")
    if image.ndim == 3 and not (np.array_equal(image[..., 0], image[..., 1]) and np.array_equal(image[..., 0], image[..., 2])):
        raise TraceInputError(f"image shape {image.shape} has 3 unequal channels: the tracer needs greyscale (equal channels)")


def check_start(start_xy, shape_hw: tuple[int, int]) -> np.ndarray:
    """The start as a finite (x, y) pixel inside an image of `shape_hw`."""
    try:
        start = np.asarray(start_xy, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise TraceInputError(f"start_xy must be two finite numbers (x, y), got {start_xy!r}") from None
    if start.shape != (2,) or not np.all(np.isfinite(start)):
        raise TraceInputError(f"start_xy must be two finite numbers (x, y), got {start_xy!r}")
    height, width = shape_hw[:2]
    if not (0 <= start[0] <= width - 1 and 0 <= start[1] <= height - 1):
        raise TraceInputError(f"start_xy ({start[0]:g}, {start[1]:g}) is outside the {width} x {height} image")
    return start


def prepare(image: np.ndarray) -> CableImage:
    """Validate the image and find its cable pixels; ValueError if there is no visible cable."""
    grey = as_greyscale(image)
    threshold, _ = cv2.threshold(grey, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    histogram = np.bincount(grey.ravel(), minlength=256)
    split = int(threshold) + 1
    dark, bright = histogram[:split], histogram[split:]
    background = _percentile(dark, 50.0) if dark.any() else _percentile(histogram, 50.0)
    brightness = split + _percentile(bright, _CABLE_PERCENTILE) if bright.any() else background
    if brightness - background < MIN_CONTRAST:
        raise ValueError(
            f"no cable visible in the image: brightest class {brightness:.0f} vs table {background:.0f} "
            f"grey levels (need a contrast of at least {MIN_CONTRAST:.0f})"
        )
    normalised = (grey.astype(np.float32) - background) / (brightness - background)
    normalised = cv2.morphologyEx(normalised, cv2.MORPH_CLOSE, _CLOSING_KERNEL)
    mask = normalised >= MASK_FRACTION
    score = np.clip(cv2.GaussianBlur(normalised, (0, 0), _SCORE_BLUR_PX), 0.0, 1.0)
    eroded = cv2.erode(mask.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    return CableImage(grey, background, brightness, score, mask, eroded)


def _percentile(histogram: np.ndarray, q: float) -> float:
    """The q-th percentile grey level of a histogram (bin k = level k), without sorting a frame."""
    cumulative = np.cumsum(histogram)
    return float(np.searchsorted(cumulative, q / 100.0 * cumulative[-1]))


def snap_start(cable: CableImage, start_xy, max_distance_px: float = SNAP_RADIUS_PX) -> np.ndarray:
    """The cable-centre pixel nearest `start_xy`; ValueError saying how far the cable is if too far."""
    start = check_start(start_xy, cable.shape_hw)
    rows, cols = np.nonzero(cable.mask)
    distance = np.hypot(cols - start[0], rows - start[1])
    nearest = int(np.argmin(distance))
    if distance[nearest] > max_distance_px:
        raise ValueError(
            f"no cable near the start {tuple(np.round(start, 1))}: the nearest cable pixel is "
            f"{distance[nearest]:.1f} px away (limit {max_distance_px:.0f} px)"
        )
    x, y, r = int(cols[nearest]), int(rows[nearest]), _CENTRE_RADIUS_PX
    window = cable.score[max(y - r, 0) : y + r + 1, max(x - r, 0) : x + r + 1]
    dy, dx = np.unravel_index(int(np.argmax(window)), window.shape)
    return np.array([max(x - r, 0) + dx, max(y - r, 0) + dy], dtype=float)
