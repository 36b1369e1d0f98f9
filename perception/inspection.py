"""Multi-cable inspection: trace each cable from a free end and say which adapter it reaches.

HANDLOOM's inspection task: given where the adapters are, follow a cable from its end to the
adapter it plugs into. The adapters are the tracer's known endpoints, so a trace stops at the first
one it comes near; where the cable goes on beyond that adapter (it crosses or passes it), the
adapter is not where it ends, and the cable is traced again without it. A trace that stops
anywhere else (the view's edge, a loop, a cable end away from every adapter, the step budget) is
reported as that, never matched to the nearest adapter: an inspection that guessed would name a
wrong port as confidently as a right one. Where the traces from the free ends leave an adapter
unaccounted for, its cable is traced back from the adapter (`trace_back`), and only a cable both
directions agree on is settled (`agreeing_with_back_traces`).
"""

from __future__ import annotations

import dataclasses
import enum
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from perception.learning.curves import arc_length
from perception.tracing import StopRules, TraceEnd, trace
from perception.tracing.image_input import prepare
from perception.tracing.overlay import draw_trace
from perception.tracing.stopping import AHEAD_MIN_SCORE, MAX_STEPS, STEP_PX, sample

# A detected cable end this close to an adapter is that adapter's own end, not a free end to start
# from: the endpoint detector puts an end at the centre of the adapter's end cap, about half the
# adapter's 3 cm (31 px at the default camera) from the adapter's middle, where its position is.
ADAPTER_OWN_END_PX = 30.0
# A cable ends in its adapter along the adapter's long axis; one that runs past it (beside it, or under it)
# arrives across that axis. On development scenes (A1-A3 1100-1129), of the learned traces that stopped at an
# adapter whose axis is trusted, those at their own arrived within 8 degrees of it (but one, bent just before
# it, at 76), those at another cable's at 17-89 degrees (but two, at 2 and 10, arriving along that adapter's
# own cable); a limit of 15 or of 20 degrees gave the same scenes. The axis is the long axis of the adapter's
# thick core (mask pixels at least 0.75 of the thickest, within 22 px of its middle), trusted where that core
# is at least 8x longer than wide in variance: two adapters lying together are not.
ACROSS_AXIS_DEG = 20.0
_AXIS_WINDOW_PX = 22.0
_AXIS_CORE_SHARE = 0.75
_AXIS_MIN_ELONGATION = 8.0
# An adapter whose own end the detector did not find (its cap lies against another strand) is traced back from
# its tip: the side of its axis where the mask ends within 34 px of its middle, the other side running on past
# 40 px (its cable). On development scenes (A1-A3 1150-1155) 9 of 54 adapters had no end detected at them; at
# the other 45 the mask ended 26 px (up to 34 with cable near) from the middle on the detected end's side, and
# ran on past 40 px on the other. The start lies 20 px from the middle, inside the cap, where the detector puts an
# end (where the mask runs on into a strand touching the cap, nearer its end would be on that strand).
_TIP_ALONG_PX = np.arange(16.0, 42.0, 2.0)
_TIP_REACH_PX = 34.0
_TIP_CABLE_PX = 40.0
_TIP_START_PX = 20.0
# A cable that only crosses (or runs past) an adapter goes on beyond it: cable all along one ray
# this far ahead of the adapter's middle, past its half length (15 px) and its end cap, within a
# narrow fan of the trace's heading. At the adapter a cable ends in, the table lies there (another
# cable nearby crosses such a ray, it does not lie all along it).
_BEYOND_PX = (28.0, 44.0)
_BEYOND_HALF_ANGLE_DEG = 20.0
# An end that runs into another strand (a T junction of the cable's skeleton, which the endpoint
# detector does not count as a free end) is traced from this far back along its own cable: from the
# junction itself the tracer may set off along the other strand. On development scenes (A1-A3 seeds
# 1100-1109) 8, 15 and 25 px reached the same adapters, 0 px two wrong ones.
TOUCHING_START_PX = 15.0
SAME_END_PX = 20.0  # an end against a strand this close to a start already traced is that start's cable end
# A trace runs a little longer than the cable it follows (it stops within a radius of the end, and
# bends where the cable does not): back traces that came to their own cable's start on development
# scenes (A1-A3 1107, 1112, 1116, 1128) measured 0.99-1.03 of the cable's length.
TRACED_LENGTH_ERROR = 0.05
LEFT_ADAPTER_PX = 2 * ADAPTER_OWN_END_PX  # a back trace that got no farther than this from its adapter found no cable
_HEADING_POINTS = 3  # the heading is taken over the last few steps, steadier than the last one
_ADAPTER_COLOUR = (0, 200, 255)  # BGR amber: every adapter
_REACHED_COLOUR = (80, 230, 80)  # BGR green: the one the trace reached


@dataclass(frozen=True, eq=False)  # compared by identity: the trace is an array
class BackTrace:
    """One adapter's cable traced back from the adapter's own end: to a start already traced, or to wherever it stopped."""

    adapter_index: int
    trace_px: np.ndarray  # (N, 2) (x, y) from the adapter's own end
    start_index: int | None  # the start (of those given) it came back to
    never_left_adapter: bool  # it never got farther than LEFT_ADAPTER_PX from its own adapter: no cable found
    came_back: bool  # it left its own adapter and stopped there again: it began or ended at its cable's free end
    steps: int
    elapsed_s: float


class InspectionEnd(enum.Enum):
    """Where one cable's trace ended."""

    ADAPTER = "adapter"  # at one of the given adapters
    EDGE = "edge"  # the cable leaves the view
    RETRACE = "retrace"  # the trace ran back along itself (a knot it could not follow)
    LOST = "lost"  # no cable ahead, away from every adapter: a free end, or the trace lost its cable
    STEP_LIMIT = "step_limit"  # the tracer's step budget ran out
    OVER_LENGTH = "over_length"  # it came to an adapter longer than any cable: it left its own cable on the way


_FROM_TRACE_END = {TraceEnd.EDGE: InspectionEnd.EDGE, TraceEnd.RETRACE: InspectionEnd.RETRACE, TraceEnd.FINISHED: InspectionEnd.STEP_LIMIT}


@dataclass(frozen=True, eq=False)  # compared by identity: the trace is an array
class InspectionResult:
    """One cable traced from `start_px`: the adapter it reached (index into the adapters given), or None."""

    start_px: tuple[float, float]
    adapter_index: int | None  # set exactly when ended_by is ADAPTER
    ended_by: InspectionEnd
    trace_px: np.ndarray  # (N, 2) (x, y) from the start
    steps: int  # tracer steps taken, over every trace made
    elapsed_s: float
    passed_adapters: tuple[int, ...] = ()  # adapters the cable ran past (a trace stopped there, but the cable goes on)


def inspect_cables(
    image: np.ndarray,
    starts_px: Sequence,
    adapters_px: Sequence,
    *,
    method: str = "learned",
    step_px: float = STEP_PX,
    max_steps: int = MAX_STEPS,
    model=None,
    cable_length_px: float | None = None,
) -> tuple[InspectionResult, ...]:
    """Trace the cable at each start ((x, y) px near its free end) in a greyscale image to an adapter.

    `adapters_px` ((x, y) per adapter) end the traces; `method`, `step_px`, `max_steps` and `model`
    are the tracer's (`perception.tracing.trace`). With `cable_length_px` (the longest cable the
    workcell holds), a trace that comes to an adapter longer than that, beyond the tracer's own
    length error, names none (OVER_LENGTH): it ran from its cable onto another on the way.
    """
    adapters = _points(adapters_px, "adapters_px")
    if len(adapters) == 0:
        raise ValueError("inspection needs the adapters' positions: adapters_px is empty")
    _check_cable_length(cable_length_px)
    rules = StopRules(step_px=step_px, max_steps=max_steps)
    results = (_inspect_one(image, start, adapters, method, rules, model) for start in _points(starts_px, "starts_px"))
    return tuple(_no_longer_than(r, cable_length_px) for r in results)


def trace_back(
    image: np.ndarray,
    ends_px: Sequence,
    adapters_px: Sequence,
    adapter_indices: Sequence[int],
    starts_px: Sequence,
    *,
    method: str = "learned",
    step_px: float = STEP_PX,
    max_steps: int = MAX_STEPS,
    model=None,
    cable_length_px: float | None = None,
) -> tuple[BackTrace, ...]:
    """Trace each adapter of `adapter_indices` back along its cable, from its own end (the detected end in `ends_px` at it).

    The trace stops at the `starts_px` already traced, or where the cable ends. Adapters do not stop
    it: it looks for a cable end, and one that never left its own adapter found no cable
    (`never_left_adapter`). A cable joins one adapter to one free end, and the endpoint detector
    takes a free end that lies close to an adapter for the adapter's own end. So a back trace that
    stopped at another adapter stopped at a free end lying there; one that came back to its own
    (`came_back`) began or ended at its cable's free end, lying beside the adapter. An adapter with
    no end detected at it is traced from the tip its mask shows (`_adapter_tip`), or not at all where
    the mask does not show one. A trace run the other way crosses the same crossings from
    the other side, so where a forward trace took a wrong strand the back trace often does not.
    With `cable_length_px` (the longest cable the workcell holds), a back trace longer than that is
    cut there: it ran past its cable's end, which lies on another strand with no gap to stop at, and
    went on along that strand. One that came to a start is kept whole if it is longer only by the
    tracer's own length error (TRACED_LENGTH_ERROR).
    """
    _check_cable_length(cable_length_px)
    adapters, ends, starts = _points(adapters_px, "adapters_px"), _points(ends_px, "ends_px"), _points(starts_px, "starts_px")
    rules = StopRules(step_px=step_px, max_steps=max_steps)
    mask = prepare(image).mask
    traces = []
    for index in adapter_indices:
        own = _nearest(ends, adapters[index], ADAPTER_OWN_END_PX)
        start = ends[own] if own is not None else _adapter_tip(mask, adapters[index])
        if start is None:
            continue
        traced = trace(image, start, method=method, endpoints=starts, rules=rules, model=model)
        points = traced.points if cable_length_px is None else _within_length(traced.points, starts, cable_length_px)
        last = points[-1]
        left = bool(np.linalg.norm(points - adapters[index], axis=1).max() > LEFT_ADAPTER_PX)
        traces.append(
            BackTrace(
                adapter_index=int(index),
                trace_px=points,
                start_index=_nearest(starts, last, SAME_END_PX),
                never_left_adapter=not left,
                came_back=left and bool(np.linalg.norm(last - adapters[index]) <= ADAPTER_OWN_END_PX),
                steps=traced.steps,
                elapsed_s=traced.elapsed_s,
            )
        )
    return tuple(traces)


def ends_not_traced(backs: Sequence[BackTrace]) -> tuple[tuple[float, float], ...]:
    """Cable ends the first traces missed: where each back trace to no traced start stopped, and began if it came back."""
    return tuple(end for _, end in _new_ends(backs))


def agreeing_with_back_traces(
    results: Sequence[InspectionResult], backs: Sequence[BackTrace], forwards: Sequence[InspectionResult]
) -> tuple:
    """`results` settled by the back traces where both ways agree.

    A disputed trace (`disputed`) whose start one back trace, and only one, came to takes that
    back trace's adapter. A forward trace from a new end (`forwards`, one per `ends_not_traced`)
    that reaches the adapter its back trace came from is that cable, added. Anything else (a back
    trace to an undisputed start, two to one start, a forward trace elsewhere) changes nothing.
    """
    claims = Counter(b.start_index for b in backs if b.start_index is not None)
    contested = set(disputed(results))
    revised = list(results)
    for back in backs:
        k = back.start_index
        if k is not None and k in contested and claims[k] == 1:
            first = results[k]
            revised[k] = InspectionResult(
                first.start_px,
                back.adapter_index,
                InspectionEnd.ADAPTER,
                back.trace_px[::-1].copy(),
                first.steps + back.steps,
                first.elapsed_s + back.elapsed_s,
            )
    added = tuple(f for (b, _), f in zip(_new_ends(backs), forwards, strict=True) if f.adapter_index == b.adapter_index)
    return tuple(revised) + added


def revised_indices(results: Sequence[InspectionResult], revised: Sequence[InspectionResult]) -> tuple[int, ...]:
    """The traces of `revised` that are not those of `results`: replaced, or added after them."""
    return tuple(k for k, r in enumerate(revised) if k >= len(results) or r is not results[k])


def free_ends(ends_px: Sequence, adapters_px: Sequence, *, own_end_px: float = ADAPTER_OWN_END_PX) -> tuple[tuple[float, float], ...]:
    """The cable ends in `ends_px` that are not an adapter's own end: where "every cable in view" starts."""
    adapters = _points(adapters_px, "adapters_px")
    ends = _points(ends_px, "ends_px")
    if len(adapters) == 0:
        return tuple((float(x), float(y)) for x, y in ends)
    nearest = np.linalg.norm(ends[:, None, :] - adapters[None, :, :], axis=-1).min(axis=1, initial=np.inf)
    return tuple((float(x), float(y)) for (x, y), distance in zip(ends, nearest) if distance > own_end_px)


def starts_behind_touching_ends(touching_ends: Sequence, traced_starts_px: Sequence, *, back_px: float = TOUCHING_START_PX) -> tuple:
    """Where to trace from each end against another strand (`perception.endpoints.TouchingEnd`), but those already traced."""
    traced = _points(traced_starts_px, "traced_starts_px")
    starts = []
    for end in touching_ends:
        start = np.asarray(end.xy, float) + back_px * np.asarray(end.stem_direction, float)
        if len(traced) == 0 or np.linalg.norm(traced - np.asarray(end.xy, float), axis=1).min() > SAME_END_PX:
            starts.append((float(start[0]), float(start[1])))
    return tuple(starts)


def reaching_unreached(results: Sequence[InspectionResult], more: Sequence[InspectionResult]) -> tuple[InspectionResult, ...]:
    """Of `more`, the first trace to each adapter that none of `results` reached: only a cable the first traces missed is added."""
    reached = {r.adapter_index for r in results if r.adapter_index is not None}
    kept = []
    for result in more:
        if result.adapter_index is not None and result.adapter_index not in reached:
            reached.add(result.adapter_index)
            kept.append(result)
    return tuple(kept)


def disputed(results: Sequence[InspectionResult]) -> tuple[int, ...]:
    """Indices of the traces that cannot all be right: those that ended elsewhere, and every trace at an adapter another also reached."""
    reached = Counter(r.adapter_index for r in results if r.adapter_index is not None)
    return tuple(k for k, r in enumerate(results) if r.adapter_index is None or reached[r.adapter_index] > 1)


def with_second_opinions(results: Sequence[InspectionResult], indices: Sequence[int], again: Sequence[InspectionResult]) -> tuple:
    """`results` with the trace at each of `indices` replaced by its second opinion in `again` (same order)."""
    replaced = list(results)
    for index, result in zip(indices, again, strict=True):
        replaced[index] = result
    return tuple(replaced)


def ended_elsewhere(results: Sequence[InspectionResult]) -> tuple[InspectionResult, ...]:
    """The traces that stopped away from every adapter."""
    return tuple(r for r in results if r.adapter_index is None)


def unreached_adapters(results: Sequence[InspectionResult], adapter_count: int) -> tuple[int, ...]:
    """Adapters no trace reached: each is a cable not traced yet, or one whose trace went wrong."""
    reached = {r.adapter_index for r in results}
    return tuple(index for index in range(adapter_count) if index not in reached)


def adapters_not_reached_once(results: Sequence[InspectionResult], adapter_count: int) -> tuple[int, ...]:
    """Adapters that no trace reached, or more than one did (then at least one of those traces is wrong)."""
    reached = Counter(r.adapter_index for r in results if r.adapter_index is not None)
    return tuple(index for index in range(adapter_count) if reached[index] != 1)


def every_cable_at_an_adapter(results: Sequence[InspectionResult], adapter_count: int) -> bool:
    """The inspection's success: every trace reached an adapter, and each adapter was reached by exactly one."""
    return not ended_elsewhere(results) and not adapters_not_reached_once(results, adapter_count)


def draw_inspection(image: np.ndarray, result: InspectionResult, adapters_px: Sequence) -> np.ndarray:
    """A BGR picture of one cable's trace, the adapters (the reached one green) and what it ended at."""
    picture = draw_trace(image, result.trace_px, thickness_px=2)
    for index, (x, y) in enumerate(_points(adapters_px, "adapters_px")):
        colour = _REACHED_COLOUR if index == result.adapter_index else _ADAPTER_COLOUR
        cv2.circle(picture, (int(round(x)), int(round(y))), 14, colour, 2, cv2.LINE_AA)
        cv2.putText(picture, str(index), (int(round(x)) + 16, int(round(y)) - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.6, colour, 2, cv2.LINE_AA)
    start = tuple(round(v) for v in result.start_px)
    ended = f"adapter {result.adapter_index}" if result.adapter_index is not None else f"ended by {result.ended_by.value}, no adapter"
    caption = f"from ({start[0]}, {start[1]}): {ended}, {len(result.trace_px)} points"
    cv2.putText(picture, caption, (10, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1, cv2.LINE_AA)
    return picture


def _inspect_one(image, start: np.ndarray, adapters: np.ndarray, method: str, rules: StopRules, model) -> InspectionResult:
    """Trace to the first adapter where the cable ends; one it runs past (across, or along it) is dropped and traced again."""
    cable = prepare(image)
    score = cable.score
    passed: list[int] = []
    steps, elapsed = 0, 0.0
    while True:
        kept = np.array([k for k in range(len(adapters)) if k not in passed], dtype=int)
        traced = trace(image, start, method=method, endpoints=adapters[kept], rules=rules, model=model)
        steps, elapsed = steps + traced.steps, elapsed + traced.elapsed_s
        adapter = _reached(traced, adapters, kept, rules.endpoint_radius_px)
        if adapter is None or not (
            _runs_across(cable.mask, traced.points, adapters[adapter]) or _cable_goes_on(score, traced.points, adapters[adapter])
        ):
            break
        passed.append(adapter)
    ended_by = InspectionEnd.ADAPTER if adapter is not None else _FROM_TRACE_END.get(traced.end, InspectionEnd.LOST)
    return InspectionResult((float(start[0]), float(start[1])), adapter, ended_by, traced.points, steps, elapsed, tuple(passed))


def _no_longer_than(result: InspectionResult, cable_length_px: float | None) -> InspectionResult:
    """The result, or OVER_LENGTH where it reached an adapter by a trace longer than any cable."""
    if cable_length_px is None or result.adapter_index is None:
        return result
    if arc_length(result.trace_px)[-1] <= _longest_trace_px(cable_length_px):
        return result
    return dataclasses.replace(result, adapter_index=None, ended_by=InspectionEnd.OVER_LENGTH)


def _reached(traced, adapters: np.ndarray, kept: np.ndarray, radius_px: float) -> int | None:
    """The adapter (of those `kept`, not the start's own) the trace stopped at, if it stopped at one."""
    if traced.end is not TraceEnd.ENDPOINT or len(kept) == 0:
        return None
    distance = np.linalg.norm(adapters[kept] - traced.points[-1], axis=1)
    distance[np.linalg.norm(adapters[kept] - traced.points[0], axis=1) <= radius_px] = np.inf
    return int(kept[np.argmin(distance)]) if distance.min() <= radius_px else None


def _arrival(points: np.ndarray) -> np.ndarray:
    """The trace's last few steps as one vector: the direction it arrives in, steadier than its last step."""
    return points[-1] - points[max(0, len(points) - 1 - _HEADING_POINTS)]


def _runs_across(mask: np.ndarray, points: np.ndarray, adapter_px: np.ndarray) -> bool:
    """The trace arrives across the adapter's long axis: its cable runs past the adapter, it does not end in it."""
    axis = _adapter_axis(mask, adapter_px)
    if axis is None or len(points) < 2:
        return False
    heading = _arrival(points)
    cosine = abs(float(heading @ axis)) / max(float(np.linalg.norm(heading)), 1e-9)
    return bool(np.degrees(np.arccos(min(1.0, cosine))) > ACROSS_AXIS_DEG)


def _adapter_axis(mask: np.ndarray, middle_px: np.ndarray) -> np.ndarray | None:
    """Unit vector along the adapter's long axis, from its thick core in the mask; None where the core is not elongated."""
    height, width = mask.shape
    x0, y0 = float(middle_px[0]), float(middle_px[1])
    rows = slice(max(0, int(y0 - _AXIS_WINDOW_PX)), min(height, int(y0 + _AXIS_WINDOW_PX) + 1))
    cols = slice(max(0, int(x0 - _AXIS_WINDOW_PX)), min(width, int(x0 + _AXIS_WINDOW_PX) + 1))
    if rows.start >= rows.stop or cols.start >= cols.stop:
        return None
    window = np.pad(mask[rows, cols], 1).astype(np.uint8)  # table around it: a cable cut by its edge is not thick there
    thickness = cv2.distanceTransform(window, cv2.DIST_L2, 5)[1:-1, 1:-1]
    ys, xs = np.mgrid[rows, cols]
    inside = (xs - x0) ** 2 + (ys - y0) ** 2 <= _AXIS_WINDOW_PX**2
    thickest = thickness[inside].max(initial=0.0)
    if thickest <= 0.0:
        return None
    core = inside & (thickness >= _AXIS_CORE_SHARE * thickest)
    if core.sum() < 5:
        return None
    spread, directions = np.linalg.eigh(np.cov(np.vstack([xs[core], ys[core]]).astype(float)))
    return directions[:, 1] if spread[1] >= _AXIS_MIN_ELONGATION * max(spread[0], 1e-9) else None


def _adapter_tip(mask: np.ndarray, middle_px: np.ndarray) -> np.ndarray | None:
    """The adapter's own end where the detector found none (it ran into another strand): the side of its long axis where
    the mask ends, opposite the side its cable leaves by. None where the axis or the side cannot be told."""
    axis = _adapter_axis(mask, middle_px)
    if axis is None:
        return None
    reach = []
    for side in (axis, -axis):
        off = np.flatnonzero(sample(mask, middle_px + _TIP_ALONG_PX[:, None] * side) == 0)
        reach.append(_TIP_ALONG_PX[off[0]] if len(off) else np.inf)
    tip = int(np.argmin(reach))
    if not (reach[tip] <= _TIP_REACH_PX and reach[1 - tip] >= _TIP_CABLE_PX):
        return None
    return middle_px + _TIP_START_PX * (axis if tip == 0 else -axis)


def _cable_goes_on(score: np.ndarray, points: np.ndarray, adapter_px: np.ndarray) -> bool:
    """Cable lies straight ahead beyond the adapter's far side: the trace crosses or passes it, it does not end there."""
    if len(points) < 2:
        return False
    heading = float(np.arctan2(*_arrival(points)[::-1]))
    angles = heading + np.deg2rad(_BEYOND_HALF_ANGLE_DEG) * np.linspace(-1.0, 1.0, 5)
    along = np.linspace(*_BEYOND_PX, 9)
    xy = adapter_px + along[None, :, None] * np.stack([np.cos(angles), np.sin(angles)], -1)[:, None, :]
    return bool(sample(score, xy).min(axis=1).max() >= AHEAD_MIN_SCORE)


def _within_length(points: np.ndarray, starts: np.ndarray, length_px: float) -> np.ndarray:
    """A back trace no longer than its cable: cut at `length_px`, unless it came to a start within the tracer's length error."""
    arc = arc_length(points)
    at_start = _nearest(starts, points[-1], SAME_END_PX) is not None
    if arc[-1] <= length_px or (at_start and arc[-1] <= _longest_trace_px(length_px)):
        return points
    inside = int(np.searchsorted(arc, length_px, side="right"))
    end = [np.interp(length_px, arc, points[:, k]) for k in (0, 1)]
    return np.vstack([points[:inside], end])


def _new_ends(backs: Sequence[BackTrace]) -> list[tuple[BackTrace, tuple[float, float]]]:
    """(back trace, cable end) for each end a back trace to no traced start found: two if it came back to its adapter."""
    found = [b for b in backs if b.start_index is None and not b.never_left_adapter]
    return [(b, (float(b.trace_px[k][0]), float(b.trace_px[k][1]))) for b in found for k in ((-1, 0) if b.came_back else (-1,))]


def _longest_trace_px(cable_length_px: float) -> float:
    """The longest a trace of one cable of this length measures: the cable and the tracer's own length error."""
    return (1.0 + TRACED_LENGTH_ERROR) * cable_length_px


def _check_cable_length(cable_length_px: float | None) -> None:
    if cable_length_px is not None and not cable_length_px > 0:
        raise ValueError(f"cable_length_px must be positive or None, got {cable_length_px}")


def _nearest(points: np.ndarray, xy, within_px: float) -> int | None:
    """Index of the point of `points` nearest `xy`, if it lies within `within_px`."""
    if len(points) == 0:
        return None
    distance = np.linalg.norm(points - np.asarray(xy, float), axis=1)
    return int(np.argmin(distance)) if distance.min() <= within_px else None


def _points(xy, name: str) -> np.ndarray:
    points = np.asarray(xy, dtype=float)
    if points.size == 0:
        return np.zeros((0, 2))
    if points.ndim != 2 or points.shape[1] != 2 or not np.all(np.isfinite(points)):
        raise ValueError(f"{name} must be a list of finite (x, y) pixel pairs, got shape {points.shape}")
    return points
