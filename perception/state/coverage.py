"""How much visible cable a trace left out.

A trace that reaches an end may still have jumped across a crossing onto a later strand and so
skipped a loop; a knot in that loop is never seen, and "no knot" on such a trace is a guess. The
untraced length is the cable area farther than one cable width from the trace, divided by the
cable's width; pieces shorter than a few widths (the wide blob where strands cross, a speck) do not
count.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.endpoints.mask import cable_width_px

MAX_UNTRACED_PX = 60.0  # whole traces of the benchmark's scenes leave 0-30 px; skipped loops 90-1600 px
MIN_PIECE_WIDTHS = 4.0  # an untraced piece shorter than this many cable widths is a crossing's blob


@dataclass(frozen=True)
class Coverage:
    untraced_px: float  # length of visible cable the trace did not follow, in image pixels
    skipped_xy: tuple[float, float] | None  # the untraced cable pixel farthest from the trace (None: nothing skipped)

    @property
    def whole(self) -> bool:
        """The trace followed about all the cable in view."""
        return self.untraced_px <= MAX_UNTRACED_PX


def trace_coverage(mask: np.ndarray, points_xy: np.ndarray) -> Coverage:
    """Untraced cable of a (H, W) bool cable mask, given the trace's (N, 2) (x, y) points."""
    mask = np.asarray(mask, bool)
    points = np.asarray(points_xy, np.float64)
    if mask.ndim != 2:
        raise ValueError(f"mask must be (H, W), got shape {mask.shape}")
    if points.ndim != 2 or points.shape[1] != 2 or len(points) == 0:
        raise ValueError(f"points_xy must be (N, 2) with N >= 1, got shape {points.shape}")
    width_px = max(cable_width_px(mask, points), 1.0)
    on_trace = np.full(mask.shape, 255, np.uint8)
    cv2.polylines(on_trace, [np.rint(points).astype(np.int32).reshape(-1, 1, 2)], False, 0, 1)
    distance_px = cv2.distanceTransform(on_trace, cv2.DIST_L2, 5)
    far = (mask & (distance_px > width_px)).astype(np.uint8)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(far, connectivity=8)
    pieces = [k for k in range(1, count) if stats[k, cv2.CC_STAT_AREA] >= MIN_PIECE_WIDTHS * width_px * width_px]
    if not pieces:
        return Coverage(0.0, None)
    skipped = np.isin(labels, pieces)
    untraced_px = float(skipped.sum()) / width_px
    row, col = np.unravel_index(int(np.argmax(np.where(skipped, distance_px, -1.0))), mask.shape)
    return Coverage(untraced_px, (float(col), float(row)))
