"""Between pixels and a demonstration: record a pick-and-place relative to a trace, and map it onto a new trace.

The trace-aligned frame at a pick is the trace's direction there (along) and that direction turned
a quarter (across), both in the image; so a demonstration shown on one lie of the cable lands on
the same part of the cable, displaced the same way relative to it, however the cable now lies.
Crossing visits are given as positions along the trace (segment index + fraction along it, as
`perception.state.Crossing`'s `trace_index + t`), so this module needs nothing of perception.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from manipulation.demonstration import DemonstrationAction, HeldStrand, TracePosition
from manipulation.grasp_poses import TANGENT_HALF_WINDOW_PX, arc_lengths_px, as_trace, point_at_arc, project_onto_trace


@dataclass(frozen=True)
class MappedAction:
    """A demonstration action on the trace of now: where to pick and where to put the pick down."""

    pick_px: tuple[float, float]
    place_px: tuple[float, float]
    pick_arc_m: float
    arm: str | None  # None: the arm nearer the pick and the place
    lift_m: float
    hold_px: tuple[float, float] | None = None  # where the other arm picks up the strand it holds during the carry
    hold_lift_m: float | None = None
    carry_via_px: tuple[float, float] | None = None  # a point the carry passes over on its way, around the holding gripper


def record_action(
    trace_px,
    crossing_positions,
    pick_px,
    place_px,
    *,
    px_per_m: float,
    arm: str,
    lift_m: float,
    crossings: int,
    hold_px=None,
    hold_lift_m: float | None = None,
) -> DemonstrationAction:
    """The demonstration action of picking at `pick_px` and placing at `place_px` on this trace (`crossings` seen on it).

    With `hold_px`, the other arm held the strand there `hold_lift_m` up while the pick was carried under it.
    """
    trace, visits_px = _trace_and_visits(trace_px, crossing_positions, px_per_m)
    pick, place = _pixel(pick_px, "pick_px"), _pixel(place_px, "place_px")
    arc_px = project_onto_trace(trace, pick)[1]
    at_px = point_at_arc(trace, arc_lengths_px(trace), arc_px)
    along, across = _frame(trace, arc_px)
    moved_px = place - at_px
    hold = None
    if hold_px is not None:
        if hold_lift_m is None:
            raise ValueError("a held strand needs hold_lift_m, how high it was held")
        hold_arc_px = project_onto_trace(trace, _pixel(hold_px, "hold_px"))[1]
        hold = HeldStrand(_trace_position(trace, visits_px, hold_arc_px, px_per_m), float(hold_lift_m))
    return DemonstrationAction(
        pick=_trace_position(trace, visits_px, arc_px, px_per_m),
        along_m=float(moved_px @ along / px_per_m),
        across_m=float(moved_px @ across / px_per_m),
        lift_m=float(lift_m),
        arm=arm,
        crossings_before=int(crossings),
        hold=hold,
    )


def map_action(trace_px, crossing_positions, action: DemonstrationAction, *, px_per_m: float, by: str) -> MappedAction:
    """Where `action` picks and places on this trace: its pick found `by` "fraction" (between the same crossing visits) or "arc_length".

    Raises ValueError where the trace cannot hold the pick: fewer crossing visits than the
    interval it lies in, or shorter than its arc length.
    """
    if by not in ("fraction", "arc_length"):
        raise ValueError(f"by must be 'fraction' or 'arc_length', got {by!r}")
    trace, visits_px = _trace_and_visits(trace_px, crossing_positions, px_per_m)
    arc = arc_lengths_px(trace)
    arc_px = _arc_on(arc, visits_px, action.pick, px_per_m, by, "pick")
    pick = point_at_arc(trace, arc, arc_px)
    along, across = _frame(trace, arc_px)
    place = pick + (action.along_m * along + action.across_m * across) * px_per_m
    hold = None if action.hold is None else point_at_arc(trace, arc, _arc_on(arc, visits_px, action.hold.at, px_per_m, by, "held strand"))
    return MappedAction(
        pick_px=(float(pick[0]), float(pick[1])),
        place_px=(float(place[0]), float(place[1])),
        pick_arc_m=float(arc_px / px_per_m),
        arm=action.arm,
        lift_m=action.lift_m,
        hold_px=None if hold is None else (float(hold[0]), float(hold[1])),
        hold_lift_m=None if action.hold is None else action.hold.lift_m,
    )


def carry_moved_aside(mapped: MappedAction, away_px: float) -> MappedAction:
    """`mapped` with its place moved `away_px` square to the carry's line, to the side away from the held strand.

    The arms' room is the gap between the carried end and the held strand; moving the carry's
    line off the strand widens it without moving where the strand is held.
    """
    if mapped.hold_px is None:
        raise ValueError("only an action that holds a strand has a carry to move aside from it")
    if not (np.isfinite(away_px) and away_px >= 0):
        raise ValueError(f"away_px must be a finite distance >= 0, got {away_px!r}")
    pick, place, hold, carry = _carry_pixels(mapped, "no side to move it to")
    square = np.array([-carry[1], carry[0]]) / np.linalg.norm(carry)
    if square @ (hold - pick) >= 0:
        square = -square
    moved = place + away_px * square
    return replace(mapped, place_px=(float(moved[0]), float(moved[1])))


def carry_around_the_hold(mapped: MappedAction, clearance_px: float) -> MappedAction:
    """`mapped` with its carry passing over a point `clearance_px` from the held strand's grasp, on the side its straight line passes.

    The straight carry from pick to place can pass closer to the holding gripper than the arms
    allow; bending it around the hold keeps pick, place and hold where they were mapped, so the
    cable lies as demonstrated.
    """
    if mapped.hold_px is None:
        raise ValueError("only an action that holds a strand has a hold to carry around")
    if not (np.isfinite(clearance_px) and clearance_px > 0):
        raise ValueError(f"clearance_px must be a finite distance > 0, got {clearance_px!r}")
    pick, place, hold, carry = _carry_pixels(mapped, "no line to bend")
    nearest = pick + np.clip((hold - pick) @ carry / float(carry @ carry), 0.0, 1.0) * carry
    away = nearest - hold
    if np.linalg.norm(away) < 1e-9:  # the line runs through the hold: go round on its left
        away = np.array([-carry[1], carry[0]])
    via = hold + clearance_px * away / np.linalg.norm(away)
    return replace(mapped, carry_via_px=(float(via[0]), float(via[1])))


def _carry_pixels(mapped: MappedAction, lacking: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pick, place and hold of a held strand's action as pixels, and the carry from pick to place, which must have a length."""
    pick, place, hold = (
        _pixel(xy, name) for xy, name in ((mapped.pick_px, "pick_px"), (mapped.place_px, "place_px"), (mapped.hold_px, "hold_px"))
    )
    carry = place - pick
    if np.linalg.norm(carry) < 1e-9:
        raise ValueError(f"the carry has no length, so {lacking}")
    return pick, place, hold, carry


def _trace_position(trace: np.ndarray, visits_px: np.ndarray, arc_px: float, px_per_m: float) -> TracePosition:
    interval = int(np.searchsorted(visits_px, arc_px, side="right"))
    bounds = np.concatenate([[0.0], visits_px, [arc_lengths_px(trace)[-1]]])
    start, end = bounds[interval], bounds[interval + 1]
    fraction = float(np.clip((arc_px - start) / (end - start), 0.0, 1.0)) if end > start else 0.0
    return TracePosition(arc_m=float(arc_px / px_per_m), interval=interval, fraction=fraction)


def _arc_on(arc: np.ndarray, visits_px: np.ndarray, position: TracePosition, px_per_m: float, by: str, what: str) -> float:
    """Arc length (px) of `position` on this trace, found `by` fraction between crossing visits or by arc length."""
    if by == "fraction":
        interval = position.interval
        if interval > len(visits_px):
            raise ValueError(f"the {what} lies after crossing visit {interval}, but the trace has {len(visits_px)} visits")
        bounds = np.concatenate([[0.0], visits_px, [arc[-1]]])
        return float(bounds[interval] + position.fraction * (bounds[interval + 1] - bounds[interval]))
    arc_px = position.arc_m * px_per_m
    if arc_px > arc[-1]:
        raise ValueError(f"the {what} lies {position.arc_m:.3f} m along the cable, but the trace is {arc[-1] / px_per_m:.3f} m long")
    return float(arc_px)


CABLE_ENDS = ("free", "adapter")  # a target's trace runs from its free end to its adapter


def put_back_where_it_began(trace_px, first_trace_px, *, px_per_m: float, end: str, arc_m: float, lift_m: float) -> MappedAction:
    """The point `arc_m` from `end` of this trace, picked and carried back to where the same point lay on `first_trace_px`
    (the trace the replay began on), `lift_m` up.

    A pass under that pulls its loop out leaves the cable bent back on itself and its adapter
    dragged along, and the demonstration's first action, placed in a frame along the cable, then
    folds the end over its own strand. The adapter's end, then the free end, put back where they
    began lay the cable out as the scene did, the state the demonstration starts from; and those
    places were in view and in reach.
    """
    if end not in CABLE_ENDS:
        raise ValueError(f"end must be one of {CABLE_ENDS}, got {end!r}")
    if not (px_per_m > 0 and arc_m >= 0):
        raise ValueError(f"px_per_m must be positive and arc_m not negative, got {px_per_m} and {arc_m}")
    points = []
    for name, xy in (("the trace", trace_px), ("the first trace", first_trace_px)):
        trace = as_trace(xy)
        arc = arc_lengths_px(trace)
        if arc[-1] <= arc_m * px_per_m:
            raise ValueError(f"{name} is {arc[-1] / px_per_m:.3f} m long, too short for a point {arc_m} m from its {end} end")
        points.append(point_at_arc(trace, arc, arc_m * px_per_m if end == "free" else arc[-1] - arc_m * px_per_m))
    pick, place = points
    return MappedAction(
        pick_px=(float(pick[0]), float(pick[1])),
        place_px=(float(place[0]), float(place[1])),
        pick_arc_m=float(arc_m),
        arm=None,
        lift_m=float(lift_m),
    )


def crossing_arcs_px(trace_px, crossing_positions) -> np.ndarray:
    """Arc length (px) of each crossing visit along the trace, sorted; positions are segment index + fraction."""
    trace = as_trace(trace_px)
    positions = np.asarray(crossing_positions, dtype=float).reshape(-1)
    if not np.isfinite(positions).all() or (positions < 0).any() or (positions > len(trace) - 1).any():
        raise ValueError(f"crossing positions must lie on the trace's {len(trace) - 1} segments, got {positions.tolist()}")
    arc = arc_lengths_px(trace)
    return np.sort(np.interp(positions, np.arange(len(trace)), arc))


def _trace_and_visits(trace_px, crossing_positions, px_per_m: float) -> tuple[np.ndarray, np.ndarray]:
    if not px_per_m > 0:
        raise ValueError(f"px_per_m must be positive, got {px_per_m}")
    trace = as_trace(trace_px)
    return trace, crossing_arcs_px(trace, crossing_positions)


def _frame(trace: np.ndarray, arc_px: float) -> tuple[np.ndarray, np.ndarray]:
    """(along, across) unit vectors at arc length `arc_px`: taken by arc, not by the nearest point, which at a crossing is ambiguous."""
    arc = arc_lengths_px(trace)
    chord = point_at_arc(trace, arc, min(arc_px + TANGENT_HALF_WINDOW_PX, arc[-1])) - point_at_arc(
        trace, arc, max(arc_px - TANGENT_HALF_WINDOW_PX, 0.0)
    )
    if np.linalg.norm(chord) < 1e-9:
        raise ValueError("the trace has no length around the pick")
    along = chord / np.linalg.norm(chord)
    return along, np.array([-along[1], along[0]])


def _pixel(xy, name: str) -> np.ndarray:
    point = np.asarray(xy, dtype=float).reshape(-1)
    if point.shape != (2,) or not np.isfinite(point).all():
        raise ValueError(f"{name} must be one finite pixel (x, y), got {xy!r}")
    return point
