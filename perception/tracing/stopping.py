"""When a trace stops (EDGE, ENDPOINT, RETRACE, FINISHED) and the stepping loop both tracers share.

Each tracer only proposes the next point (`Stepper`); `follow` asks for points until a rule fires, so
the analytic and the learned tracer stop, and drop looping points, in exactly the same way. Where
no cable lies ahead, or a proposal lands off the cable, the trace ends on the cable's tip.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields
from typing import Protocol

import numpy as np

from perception.tracing.image_input import CableImage, TraceInputError
from perception.tracing.result import TraceEnd

# The paper stopped 50 px (top/bottom) and 30 px (left/right) from the border of a 773 x 1032 image.
# Our crops are zero-padded at the border; on the 46 benchmark traces whose cable leaves the image,
# both tracers succeeded equally often with any buffer from 0 to 32 px (benchmarks/results/
# tracing_edge.md). One step keeps the last point a step from the border, close to where the cable exits.
EDGE_BUFFER_X_PX = 12.0
EDGE_BUFFER_Y_PX = 12.0
ENDPOINT_RADIUS_PX = 15.0  # a known endpoint this close ends the trace ...
ENDPOINT_MIN_PATH_PX = 36.0  # ... once the trace is this long (so the start's own endpoint does not)
RETRACE_POINTS = 10  # this many latest points all near an earlier stretch of the trace ...
# ... within this distance: the trace is looping; those points are dropped. The paper used ~10 px, but
# two touching strands of our 4 mm cable lie 8.3 px apart, and at 10 px 1 of 60 true cable paths of
# the benchmark scenes (resampled at 12 px) counted as a retrace; at <= 8 px none did. A trace that
# really runs back along itself stays within ~2 px of its old points; 6 px also spares a 3 mm cable.
RETRACE_RADIUS_PX = 6.0
RETRACE_GAP_POINTS = 3  # the points just before the latest ones are not "earlier": they are the same stretch
STEP_PX = 12.0  # the paper's step, ~12 px ahead (a session passes perception.step_px)
MAX_STEPS = 500  # enough for the 3 m cable at 12 px per step (a session passes perception.max_steps)
AHEAD_MIN_SCORE = 0.5  # cable score below which a pixel straight ahead is past the cable's tip
# Share of the best ray ahead that must lie on the cable mask, or the cable has ended. Counted on the
# mask, not as the mean score: a braided or printed jacket's dark pitch holds its mean score near 0.5 of
# its lit top, so traces stopped on it in mid-cable (on photo-style development scenes, seeds 100-129:
# 21 of 101 learned traces stopped early, 6 with the mask; on the sim development scenes, seeds 500-503,
# the 60 learned traces came out point for point the same).
AHEAD_MIN_ON_CABLE = 0.5
AHEAD_HALF_ANGLE_RAD = np.deg2rad(70.0)  # the fan of headings searched for cable ahead


@dataclass(frozen=True)
class StopRules:
    step_px: float = STEP_PX
    max_steps: int = MAX_STEPS
    edge_buffer_x_px: float = EDGE_BUFFER_X_PX
    edge_buffer_y_px: float = EDGE_BUFFER_Y_PX
    endpoint_radius_px: float = ENDPOINT_RADIUS_PX
    endpoint_min_path_px: float = ENDPOINT_MIN_PATH_PX
    retrace_points: int = RETRACE_POINTS
    retrace_radius_px: float = RETRACE_RADIUS_PX

    def __post_init__(self):
        """Refuse rules no trace can follow, naming the field: a library caller has no config check before it."""
        for field in fields(self):
            value = getattr(self, field.name)
            if field.type == "int":
                need, ok = "a whole number of at least 1", isinstance(value, numbers.Integral) and value >= 1
            elif field.name == "step_px":
                need, ok = "a finite number of pixels above 0", isinstance(value, numbers.Real) and math.isfinite(value) and value > 0
            else:
                need, ok = "a finite number of pixels, 0 or more", isinstance(value, numbers.Real) and math.isfinite(value) and value >= 0
            if isinstance(value, bool) or not ok:
                raise TraceInputError(f"{field.name} must be {need}, got {value!r}")


class Stepper(Protocol):
    def next_point(self, points: np.ndarray) -> np.ndarray | None:
        """The next trace point after `points` ((N, 2), N >= 1), or None if there is no cable ahead."""


def follow(
    stepper: Stepper,
    points: np.ndarray,
    cable: CableImage,
    rules: StopRules,
    endpoints: np.ndarray | None = None,
) -> tuple[np.ndarray, TraceEnd, int]:
    """Extend `points` with the stepper until a rule fires: (points kept, why it stopped, steps taken)."""
    score = cable.score
    trace = np.empty((max(rules.max_steps, len(points)) + 2, 2))  # room for every step and a final tip
    count = steps = len(points)
    trace[:count] = points
    while True:
        end = stop_reason(trace[:count], score.shape, rules, endpoints, steps)
        if end is not None:
            break
        ahead = count < 2 or cable_ahead(cable.mask, trace[count - 1], heading(trace[:count]), rules.step_px)
        proposal = stepper.next_point(trace[:count]) if ahead else None
        if proposal is None or not sample(cable.mask, np.asarray(proposal, dtype=float)):
            tip = _tip(trace[:count], score, rules, proposal)
            if tip is not None:
                trace[count] = tip
                count, steps = count + 1, steps + 1
            end = _end_of_visible_cable(trace[count - 1], score.shape, rules)
            break
        trace[count] = proposal
        count, steps = count + 1, steps + 1
    if end is TraceEnd.RETRACE:
        count -= rules.retrace_points
    return trace[:count].copy(), end, steps


def stop_reason(
    points: np.ndarray,
    shape_hw: tuple[int, int],
    rules: StopRules,
    endpoints: np.ndarray | None = None,
    steps: int | None = None,
) -> TraceEnd | None:
    """The rule that stops a trace made of `points`, checked in the order EDGE, ENDPOINT, RETRACE, FINISHED."""
    if at_edge(points, shape_hw, rules):
        return TraceEnd.EDGE
    if endpoints is not None and at_known_endpoint(points, endpoints, rules):
        return TraceEnd.ENDPOINT
    if is_retrace(points, rules):
        return TraceEnd.RETRACE
    if (len(points) if steps is None else steps) >= rules.max_steps:
        return TraceEnd.FINISHED
    return None


def at_edge(points: np.ndarray, shape_hw: tuple[int, int], rules: StopRules) -> bool:
    """The newest point is off the image, or in the border buffer after the trace was once inside it."""
    height, width = shape_hw
    bx, by = rules.edge_buffer_x_px, rules.edge_buffer_y_px
    x, y = points[:, 0], points[:, 1]
    in_buffer = (x < bx) | (x > width - 1 - bx) | (y < by) | (y > height - 1 - by)
    off_image = (x[-1] < 0) | (x[-1] > width - 1) | (y[-1] < 0) | (y[-1] > height - 1)
    return bool(off_image or (in_buffer[-1] and not in_buffer.all()))


def at_known_endpoint(points: np.ndarray, endpoints: np.ndarray, rules: StopRules) -> bool:
    """Within the radius of a known endpoint other than the start's own, after a long enough path."""
    if len(points) < 2 or _length(points) < rules.endpoint_min_path_px:
        return False
    away_from_start = np.linalg.norm(endpoints - points[0], axis=1) > rules.endpoint_radius_px
    near = np.linalg.norm(endpoints - points[-1], axis=1) <= rules.endpoint_radius_px
    return bool(np.any(near & away_from_start))


def is_retrace(points: np.ndarray, rules: StopRules) -> bool:
    """The newest `retrace_points` points all lie near an earlier stretch (either direction): a loop."""
    window = rules.retrace_points
    earlier = points[: len(points) - window - RETRACE_GAP_POINTS]
    if len(earlier) < 2:
        return False
    if distances_to_polyline(points[-1:], earlier)[0] > rules.retrace_radius_px:
        return False  # the newest point alone is clear of the earlier trace, the usual case: the rest need not be measured
    distance = distances_to_polyline(points[-window:], earlier)
    return bool(np.all(distance <= rules.retrace_radius_px))


def distances_to_polyline(query: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """(Q,) distance from each query point to the nearest segment of an (M >= 2, 2) polyline."""
    a, b = polyline[:-1], polyline[1:]
    d = b - a
    rel = query[:, None, :] - a[None, :, :]
    t = np.clip((rel * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-12), 0.0, 1.0)
    return np.linalg.norm(rel - t[..., None] * d, axis=-1).min(axis=1)


def cable_ahead(mask: np.ndarray, point: np.ndarray, heading_rad: float, step_px: float) -> bool:
    """Is there cable within one step ahead, inside a fan of headings (a bend counts, a gap does not)?"""
    angles = heading_rad + np.linspace(-AHEAD_HALF_ANGLE_RAD, AHEAD_HALF_ANGLE_RAD, 29)
    radii = np.linspace(0.3, 1.0, 6) * step_px
    xy = point + radii[None, :, None] * np.stack([np.cos(angles), np.sin(angles)], -1)[:, None, :]
    return bool(sample(mask, xy).mean(axis=1).max() >= AHEAD_MIN_ON_CABLE)


def extend_to_tip(score: np.ndarray, point: np.ndarray, heading_rad: float, max_px: float) -> np.ndarray:
    """The last on-cable pixel straight ahead (at most `max_px` on): where the cable really ends."""
    direction = np.array([np.cos(heading_rad), np.sin(heading_rad)])
    along = point + np.arange(1.0, max_px + 1.0)[:, None] * direction
    on_cable = sample(score, along) >= AHEAD_MIN_SCORE
    run = int(np.argmin(on_cable)) if not on_cable.all() else len(on_cable)
    return along[run - 1] if run else point


def sample(score: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Nearest-pixel lookup of (..., 2) points; 0 outside the image."""
    height, width = score.shape
    col, row = np.rint(xy[..., 0]).astype(np.int64), np.rint(xy[..., 1]).astype(np.int64)
    inside = (col >= 0) & (col < width) & (row >= 0) & (row < height)
    return np.where(inside, score[np.clip(row, 0, height - 1), np.clip(col, 0, width - 1)], 0.0)


def heading(points: np.ndarray) -> float:
    """Direction of the last step."""
    dx, dy = points[-1] - points[-2]
    return float(np.arctan2(dy, dx))


def _length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def _tip(trace: np.ndarray, score: np.ndarray, rules: StopRules, toward: np.ndarray | None) -> np.ndarray | None:
    """The cable's last pixel straight ahead (toward an off-cable proposal, else along the last step)."""
    if toward is None and len(trace) < 2:
        return None
    direction = np.asarray(toward, dtype=float) - trace[-1] if toward is not None else trace[-1] - trace[-2]
    tip = extend_to_tip(score, trace[-1], float(np.arctan2(direction[1], direction[0])), rules.step_px)
    return tip if np.linalg.norm(tip - trace[-1]) >= 2.0 else None


def _end_of_visible_cable(last: np.ndarray, shape_hw: tuple[int, int], rules: StopRules) -> TraceEnd:
    """No cable ahead: the cable's end, unless the trace stands at the image border (EDGE)."""
    height, width = shape_hw
    x, y = last
    margin = rules.step_px + 2.0
    near_border = x < margin or y < margin or x > width - 1 - margin or y > height - 1 - margin
    return TraceEnd.EDGE if near_border else TraceEnd.ENDPOINT
