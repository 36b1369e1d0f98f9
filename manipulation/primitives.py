"""The untangling primitives (SGTM 2.0 / HANDLOOM) as planners: observation pixels -> a validated Plan.

Each planner is a pure function of pixels, the observation (depth, for grasp heights and
clearance), the workspace and the robot limits; it returns a `Plan` that has passed `validate`, or
a `PlanFailure` saying why none exists. Nothing here moves a robot.

Every plan picks from above (approach `lift_height_m` over the grasp, descend, close), does its
motion, lowers the cable, opens, retreats upward and homes, so the next picture is unobstructed.
"""

from __future__ import annotations

from dataclasses import replace
from itertools import islice

import numpy as np

from config import RobotConfig
from hardware.interfaces import ARMS, Arm, GraspMode, GripperTarget, HardwareError, Observation
from hardware.workspace import Workspace
from manipulation.grasp_poses import (
    GraspPose,
    arc_lengths_px,
    as_trace,
    cable_mask,
    cable_pixels_near,
    grasp_pose,
    point_at_arc,
    project_onto_trace,
)
from manipulation.plans import Grasp, Home, Plan, PlanFailure, Release, Step, Waypoint
from manipulation.validation import check_clearance, validate

MAX_DILATION_M = 0.57  # SGTM's longest cage-pinch pull
MIN_DILATION_M = 0.05  # a full dilation pulls at least as far as a partial one
PARTIAL_DILATION_M = 0.05  # the partial dilation's fixed separation
MIN_EFFECTIVE_PULL_M = 0.02  # a dilation the reach cuts shorter than this would not move the knot
DILATION_HEIGHT_M = 0.05  # the grippers pull apart this high, so the knot slides over the table
WIGGLE_STAGES = 4  # a wiggling pull zig-zags sideways this many times on its way
WIGGLE_M = 0.01  # by this much either side of the pull line
SEPARATION_HEIGHT_M = 0.4  # endpoint separation lifts this high (capped below the workspace ceiling) ...
SEPARATION_MARGIN_M = 0.15  # ... and holds the ends this far inside the visible area's sides (a dropped pile pushes them out)
SPAN_SLACK_FRACTION = 0.8  # lifted ends keep apart at most this share of what the cable's length allows
EXPOSURE_PULL_M = 0.35  # an exposure move drags the cable this far toward the centre ...
EXPOSURE_PULL_FRACTION = 0.8  # ... or this fraction of the way there, whichever is shorter
LOW_LIFT_M = 0.03  # exposure and perturbation lift only this high: little cable hangs, slides and whips
PERTURBATION_HALF_SIDE_M = 0.05  # the random offset is uniform in a 10 cm x 10 cm square
PERTURBATION_DRAWS = 50  # offsets drawn before giving up on a square with no reachable point
TOUCHING_END_PULL_M = 0.05  # an end pressed against another strand is pulled back along its own cable this far
ENDPOINT_INSET_M = 0.02  # endpoint grasps close this far in from the tip, so the fingers catch cable
PLACE_HEIGHT_M = 0.004  # the gripper opens at about the height of a lying cable's centre, so it is set down, not dropped
CABLE_SEARCH_PX = 6.0  # a grasp pixel must have cable this close
MAX_GRASP_SLIDE_M = 0.04  # a dilation or exposure grasp with no room may move this far along the trace ...
SLIDE_STEP_PX = 2.0  # ... trying points this far apart, nearest first
MAX_HOLD_SLIDE_M = 0.03  # a held strand the arms cannot hold where the demonstration did is held up to this far along it


def escalated_partial_pull_m(repeats: int) -> float:
    """A partial dilation that already ran `repeats` times from an unchanged look pulls twice as far each time."""
    return min(PARTIAL_DILATION_M * 2.0**repeats, MAX_DILATION_M)


def plan_cage_pinch_dilation(
    observation: Observation,
    workspace: Workspace,
    *,
    pinch_px,
    cage_px,
    trace_px: np.ndarray,
    robot_config: RobotConfig,
    partial: bool = False,
    partial_pull_m: float = PARTIAL_DILATION_M,
    wiggle: bool = False,
) -> Plan | PlanFailure:
    """Pinch one point, cage the other, pull them apart along the line joining them, put down.

    A full dilation pulls the grippers apart by the trace length between the two points (at least
    `MIN_DILATION_M`, at most `MAX_DILATION_M`, less where the reach or the workspace ends); a
    partial one by `partial_pull_m` (the paper's `PARTIAL_DILATION_M` unless escalated, see
    `escalated_partial_pull_m`).
    """
    trace = as_trace(trace_px)
    picks, at_px = {}, {}
    for role, xy_px, mode in (("pinch", pinch_px, GraspMode.PINCH), ("cage", cage_px, GraspMode.CAGE)):
        found = _grasp_along_trace(observation, workspace, xy_px, trace, mode)
        if isinstance(found, PlanFailure):
            return PlanFailure(found.reason, f"{role}: {found.message}")
        picks[role], at_px[role] = found
    pinch, cage = picks["pinch"], picks["cage"]
    apart = np.subtract(pinch.position_m[:2], cage.position_m[:2])
    if np.linalg.norm(apart) < 1e-3:
        return PlanFailure("degenerate_input", "the pinch and cage points coincide")
    direction = {"pinch": apart / np.linalg.norm(apart), "cage": -apart / np.linalg.norm(apart)}
    trace_between_m = abs(project_onto_trace(trace, at_px["pinch"])[1] - project_onto_trace(trace, at_px["cage"])[1]) / workspace.px_per_m
    wanted_m = partial_pull_m if partial else float(np.clip(trace_between_m, MIN_DILATION_M, MAX_DILATION_M))
    start = {role: (*picks[role].position_m[:2], DILATION_HEIGHT_M) for role in picks}
    by_x = _arms_by_x({"pinch": pinch.position_m, "cage": cage.position_m})

    def plan_with(arms: dict) -> Plan | PlanFailure:
        room = {role: _room_along(workspace, arms[role], start[role], direction[role], wanted_m) for role in picks}
        share = _share_pull(wanted_m, room["pinch"], room["cage"])
        if share["pinch"] + share["cage"] < MIN_EFFECTIVE_PULL_M:
            return PlanFailure("unreachable", f"the grippers can separate only {share['pinch'] + share['cage']:.3f} m along the pull line")

        def at(role: str, fraction: float, sway_m: np.ndarray) -> GripperTarget:
            xy = np.add(start[role][:2], direction[role] * share[role] * fraction) + sway_m
            return _target(arms[role], xy, DILATION_HEIGHT_M, picks[role].yaw_rad)

        stages = WIGGLE_STAGES if wiggle else 1
        side = np.array([-direction["pinch"][1], direction["pinch"][0]])
        pull = []
        for stage in range(1, stages + 1):
            sway = WIGGLE_M * (1 if stage % 2 else -1) * side if stage < stages else np.zeros(2)
            pull.append(Waypoint((at("pinch", stage / stages, sway), at("cage", stage / stages, sway)), f"pull {stage}/{stages}"))
        ends = [(t.arm, t.position_m[:2], t.yaw_rad) for t in pull[-1].targets]
        steps = (
            *_pick_steps(workspace, robot_config, [(arms["pinch"], pinch, GraspMode.PINCH), (arms["cage"], cage, GraspMode.CAGE)]),
            Waypoint((at("pinch", 0.0, np.zeros(2)), at("cage", 0.0, np.zeros(2))), "lift"),
            *pull,
            *_put_down_steps(workspace, robot_config, ends),
            Home(),
        )
        parameters = {
            "pinch_arm": arms["pinch"],
            "cage_arm": arms["cage"],
            "trace_between_m": trace_between_m,
            "wanted_m": wanted_m,
            "pull_m": share["pinch"] + share["cage"],
            "partial": partial,
            "wiggle": wiggle,
            "pinch_px": tuple(float(v) for v in at_px["pinch"]),
            "cage_px": tuple(float(v) for v in at_px["cage"]),
        }
        return _checked(Plan("partial_dilation" if partial else "cage_pinch_dilation", steps, workspace, robot_config, parameters))

    # the left arm on the point with smaller x keeps the arms apart unless the points line up
    # front to back, or one lies beyond that arm's reach; then the other assignment may work
    first = plan_with(by_x)
    if isinstance(first, PlanFailure) and first.reason in ("arm_collision", "unreachable"):
        swapped = plan_with({"pinch": by_x["cage"], "cage": by_x["pinch"]})
        return swapped if isinstance(swapped, Plan) else first
    return first


def plan_endpoint_separation(
    observation: Observation,
    workspace: Workspace,
    *,
    endpoints_px,
    robot_config: RobotConfig,
    cable_length_m: float | None = None,
    trace_px: np.ndarray | None = None,
) -> Plan | PlanFailure:
    """Pinch both ends, pull them apart and up (the hanging cable sheds loops), lay it down inside the view.

    The ends go to mirror points left and right of the workspace centre, as far apart as the
    reach and the view allow; with `cable_length_m` known, also short enough that the lifted
    cable never pulls taut (`SPAN_SLACK_FRACTION`). Ends that lie farther apart than that come
    closer: the lift is what sheds the loops. With `trace_px` (the trace from the first end to
    the second), each grasp lies on it, in from its end: an end lying against another strand
    leaves the cable pixels around it no clue which strand is its own.
    """
    ends_px = np.asarray(endpoints_px, dtype=float)
    if ends_px.shape != (2, 2):
        raise ValueError(f"endpoints_px must be two pixels, shape (2, 2), got {ends_px.shape}")
    trace = None if trace_px is None else as_trace(trace_px)
    inward = (None, None) if trace is None else (trace, trace[::-1])
    picks = []
    for index, tip_px in enumerate(ends_px):
        pick = _endpoint_grasp(observation, workspace, tip_px, inward[index])
        if isinstance(pick, PlanFailure):
            return PlanFailure(pick.reason, f"endpoint {index}: {pick.message}")
        picks.append(pick)
    arms = _arms_by_x({0: picks[0].position_m, 1: picks[1].position_m})
    by_arm = {arms[i]: picks[i] for i in (0, 1)}
    height_m = min(SEPARATION_HEIGHT_M, workspace.max_height_m - PLACE_HEIGHT_M)
    half_span_m = _widest_half_span(workspace, height_m)
    if half_span_m is None:
        return PlanFailure("unreachable", "no symmetric pair of points across the workspace centre is within both arms' reach")
    if cable_length_m is not None:
        if cable_length_m <= 0:
            raise ValueError(f"cable_length_m must be positive, got {cable_length_m}")
        height_m = min(height_m, SPAN_SLACK_FRACTION * cable_length_m / 4)
        half_span_m = min(half_span_m, SPAN_SLACK_FRACTION * (cable_length_m / 2 - height_m))
    spread = {"left": (-half_span_m, 0.0), "right": (half_span_m, 0.0)}
    steps = (
        *_pick_steps(workspace, robot_config, [(arm, by_arm[arm], GraspMode.PINCH) for arm in ARMS]),
        Waypoint(
            tuple(
                _target(arm, by_arm[arm].position_m[:2], _lift_z(workspace, robot_config, by_arm[arm]), by_arm[arm].yaw_rad) for arm in ARMS
            ),
            "lift",
        ),
        Waypoint(tuple(_target(arm, spread[arm], height_m, by_arm[arm].yaw_rad) for arm in ARMS), "pull apart and up"),
        *_put_down_steps(workspace, robot_config, [(arm, spread[arm], by_arm[arm].yaw_rad) for arm in ARMS]),
        Home(),
    )
    parameters = {
        "half_span_m": half_span_m,
        "height_m": height_m,
        "left_grasp_m": by_arm["left"].position_m,
        "right_grasp_m": by_arm["right"].position_m,
    }
    return _checked(Plan("endpoint_separation", steps, workspace, robot_config, parameters))


def plan_exposure(
    observation: Observation,
    workspace: Workspace,
    *,
    exit_px,
    robot_config: RobotConfig,
    trace_px: np.ndarray | None = None,
) -> Plan | PlanFailure:
    """Pinch the cable where the trace leaves the image and drag it toward the workspace centre.

    With `trace_px`, an exit beyond both arms' reach (the far corners of the view) moves back
    along the trace to the last point an arm reaches, and a crowded one slides along the trace to
    the nearest point with room.
    """
    if trace_px is None:
        pick = _grasp(observation, workspace, exit_px, None)
    else:
        trace = as_trace(trace_px)
        found = _grasp_along_trace(observation, workspace, _reachable_exit(workspace, trace, exit_px), trace, GraspMode.PINCH)
        pick = found if isinstance(found, PlanFailure) else found[0]
    if isinstance(pick, PlanFailure):
        return pick
    arm = _nearest_reaching_arm(workspace, [pick.position_m])
    start = np.asarray(pick.position_m[:2])
    to_centre = -start
    distance = float(np.linalg.norm(to_centre))
    if distance < 1e-3:
        return PlanFailure("degenerate_input", "the exit point is at the workspace centre already")
    pull_m = min(EXPOSURE_PULL_M, EXPOSURE_PULL_FRACTION * distance)
    end = start + to_centre / distance * pull_m
    steps = (
        *_pick_steps(workspace, robot_config, [(arm, pick, GraspMode.PINCH)]),
        Waypoint((_target(arm, start, LOW_LIFT_M, pick.yaw_rad),), "lift"),
        Waypoint((_target(arm, end, LOW_LIFT_M, pick.yaw_rad),), "drag toward centre"),
        *_put_down_steps(workspace, robot_config, [(arm, end, pick.yaw_rad)]),
        Home(),
    )
    return _checked(Plan("exposure", steps, workspace, robot_config, {"arm": arm, "pull_m": pull_m, "grasp_m": pick.position_m}))


def plan_perturbation(
    observation: Observation,
    workspace: Workspace,
    *,
    endpoint_px=None,
    rng: np.random.Generator,
    robot_config: RobotConfig,
    grasp_px=None,
    trace_px: np.ndarray | None = None,
) -> Plan | PlanFailure:
    """Pinch near an endpoint (or at `grasp_px`), lift, shift by a uniform random offset in a 10 cm square, put down.

    Exactly one of `endpoint_px` (the pinch closes a little in from that tip) and `grasp_px` (it
    closes there, along `trace_px` if given) says where. Offsets whose target the arm cannot
    reach are redrawn, so the offset stays uniform over the reachable part of the square.
    """
    if (endpoint_px is None) == (grasp_px is None):
        raise ValueError("plan_perturbation needs exactly one of endpoint_px (grasp in from a tip) and grasp_px (grasp there)")
    if endpoint_px is not None:
        pick = _endpoint_grasp(observation, workspace, np.asarray(endpoint_px, dtype=float))
    else:
        pick = _grasp(observation, workspace, grasp_px, None if trace_px is None else as_trace(trace_px))
    if isinstance(pick, PlanFailure):
        return pick
    arm = _nearest_reaching_arm(workspace, [pick.position_m])
    start = np.asarray(pick.position_m[:2])
    for _ in range(PERTURBATION_DRAWS):
        offset = rng.uniform(-PERTURBATION_HALF_SIDE_M, PERTURBATION_HALF_SIDE_M, size=2)
        if _allowed(workspace, _target(arm, start + offset, LOW_LIFT_M, pick.yaw_rad)):
            break
    else:
        return PlanFailure("unreachable", f"no offset in the 10 cm square around {_fmt(start, 3)} m is reachable by the {arm} arm")
    return _low_shift(workspace, robot_config, arm, pick, offset, {})


def plan_touching_end_pull(
    observation: Observation, workspace: Workspace, *, end_px, stem_direction, robot_config: RobotConfig
) -> Plan | PlanFailure:
    """Pinch a cable just behind an end that runs into another strand, and pull it back along itself, off that strand.

    `end_px` is where the end meets the other strand, `stem_direction` the (dx, dy) image direction
    of its own cable from there (perception.endpoints.TouchingEnd). A look with no free end often
    has one pressed against or tucked under another strand; a nudge in a random direction frees it
    only by chance, this pull on purpose, so the next look can start a trace there.
    """
    end = _one_pixel(end_px, "end_px")
    direction = np.asarray(stem_direction, dtype=float).reshape(-1)
    if direction.shape != (2,) or not np.isfinite(direction).all() or np.linalg.norm(direction) < 1e-9:
        raise ValueError(f"stem_direction must be a nonzero (dx, dy), got {stem_direction!r}")
    direction /= np.linalg.norm(direction)
    grasp_px = end + direction * ENDPOINT_INSET_M * workspace.px_per_m
    pick = _grasp(observation, workspace, grasp_px, None)
    if isinstance(pick, PlanFailure):
        return pick
    grasp_table, ahead_table = workspace.pixel_to_table(np.stack([grasp_px, grasp_px + direction]))[:, :2]
    offset = TOUCHING_END_PULL_M * (ahead_table - grasp_table) / np.linalg.norm(ahead_table - grasp_table)
    arm = _nearest_reaching_arm(workspace, [pick.position_m])
    if not _allowed(workspace, _target(arm, np.asarray(pick.position_m[:2]) + offset, LOW_LIFT_M, pick.yaw_rad)):
        return PlanFailure("unreachable", f"the {arm} arm cannot pull the end at {_fmt(end, 1)} px back along its cable")
    return _low_shift(workspace, robot_config, arm, pick, offset, {"touching_end_px": (float(end[0]), float(end[1]))})


def _low_shift(
    workspace: Workspace, robot_config: RobotConfig, arm: Arm, pick: GraspPose, offset_m: np.ndarray, parameters: dict
) -> Plan | PlanFailure:
    """A perturbation's steps: pinch, lift low, shift by `offset_m` over the table, put down."""
    start = np.asarray(pick.position_m[:2])
    steps = (
        *_pick_steps(workspace, robot_config, [(arm, pick, GraspMode.PINCH)]),
        Waypoint((_target(arm, start, LOW_LIFT_M, pick.yaw_rad),), "lift"),
        Waypoint((_target(arm, start + offset_m, LOW_LIFT_M, pick.yaw_rad),), "shift"),
        *_put_down_steps(workspace, robot_config, [(arm, start + offset_m, pick.yaw_rad)]),
        Home(),
    )
    parameters = {"arm": arm, "offset_m": (float(offset_m[0]), float(offset_m[1])), "grasp_m": pick.position_m, **parameters}
    return _checked(Plan("perturbation", steps, workspace, robot_config, parameters))


def plan_pick_and_place(
    observation: Observation,
    workspace: Workspace,
    *,
    pick_px,
    place_px,
    robot_config: RobotConfig,
    arm: Arm | None = None,
    trace_px: np.ndarray | None = None,
    hold_px=None,
    hold_lift_m: float | None = None,
    carry_via_px=None,
) -> Plan | PlanFailure:
    """Pinch the cable at one pixel and put it down at another (knot tying from demonstrations).

    With `hold_px`, the other arm first pinches the strand there and holds it `hold_lift_m` up
    while the pick is carried under it at `robot_config.lift_height_m`, then lays it back on
    top: a pass under a strand, which a pick-and-place alone cannot make. Both grasps close
    before anything lifts, so each lands where the picture showed its cable. Where the arms
    could not hold the strand there (too near the carried end, or crossing), it is held at the
    nearest point along the trace, within `MAX_HOLD_SLIDE_M`, where they can. With `carry_via_px`, the
    carry under passes over that pixel on its way to the place, around the holding gripper.
    """
    trace = None if trace_px is None else as_trace(trace_px)
    pick = _grasp(observation, workspace, pick_px, trace)
    if isinstance(pick, PlanFailure):
        return pick
    place_xy_px = np.asarray(place_px, dtype=float)
    if place_xy_px.shape != (2,) or not np.isfinite(place_xy_px).all():
        raise ValueError(f"place_px must be one pixel (x, y), got {place_px!r}")
    place_m = workspace.pixel_to_table(place_xy_px[None])[0]
    if arm is None:
        arm = _nearest_reaching_arm(workspace, [pick.position_m, place_m])
    elif arm not in ARMS:
        raise ValueError(f"arm must be one of {ARMS} or None, got {arm!r}")
    lift_z = _lift_z(workspace, robot_config, pick)
    parameters = {"arm": arm, "grasp_m": pick.position_m, "place_m": tuple(float(v) for v in place_m[:2])}
    if hold_px is None:
        if carry_via_px is not None:
            raise ValueError("carry_via_px bends a carry round a held strand; this carry holds none (hold_px is None)")
        steps = (
            *_pick_steps(workspace, robot_config, [(arm, pick, GraspMode.PINCH)]),
            Waypoint((_target(arm, place_m[:2], lift_z, pick.yaw_rad),), "carry"),
            *_put_down_steps(workspace, robot_config, [(arm, place_m[:2], pick.yaw_rad)]),
            Home(),
        )
        return _checked(Plan("pick_and_place", steps, workspace, robot_config, parameters))
    if hold_lift_m is None or not hold_lift_m > 0:
        raise ValueError(f"a held strand needs a positive hold_lift_m, got {hold_lift_m!r}")
    hold_arm = next(other for other in ARMS if other != arm)
    via = () if carry_via_px is None else (_carry_via(workspace, carry_via_px, arm, lift_z, pick.yaw_rad),)
    above = replace(robot_config, lift_height_m=hold_lift_m)  # approach and retreat above the held strand's height
    first = None
    for slide_px, hold_xy in _along_trace(workspace, trace, hold_px, MAX_HOLD_SLIDE_M):
        hold = _grasp(observation, workspace, hold_xy, trace)
        if isinstance(hold, PlanFailure):
            plan = PlanFailure(hold.reason, f"the held strand: {hold.message}")
        else:
            steps = (
                *_pick_steps(workspace, above, [(hold_arm, hold, GraspMode.PINCH), (arm, pick, GraspMode.PINCH)]),
                Waypoint(
                    (
                        _target(hold_arm, hold.position_m[:2], _lift_z(workspace, above, hold), hold.yaw_rad),
                        _target(arm, pick.position_m[:2], lift_z, pick.yaw_rad),
                    ),
                    "hold strand up",
                ),
                *via,
                Waypoint((_target(arm, place_m[:2], lift_z, pick.yaw_rad),), "carry under"),
                *_put_down_steps(workspace, above, [(arm, place_m[:2], pick.yaw_rad)]),
                *_put_down_steps(workspace, above, [(hold_arm, hold.position_m[:2], hold.yaw_rad)]),
                Home(),
            )
            held = {
                "hold_arm": hold_arm,
                "hold_m": hold.position_m,
                "hold_lift_m": float(hold_lift_m),
                "hold_slide_m": slide_px / workspace.px_per_m,  # the arms' room moved the hold this far along the trace
            }
            plan = _checked(Plan("pick_and_place", steps, workspace, robot_config, parameters | held))
        if isinstance(plan, Plan):
            return plan
        first = first or plan
    return first


def _carry_via(workspace: Workspace, via_px, arm: Arm, lift_z: float, yaw_rad: float) -> Waypoint:
    xy = _one_pixel(via_px, "carry_via_px")
    return Waypoint((_target(arm, workspace.pixel_to_table(xy[None])[0][:2], lift_z, yaw_rad),), "carry around the hold")


def _along_trace(workspace: Workspace, trace: np.ndarray | None, xy_px, max_slide_m: float):
    """(slide, point): `xy_px` (slide 0), then trace points ever farther along the trace either way, up to
    `max_slide_m` of arc (none without a trace); the slide is in px of arc, negative toward the trace's start."""
    xy = np.asarray(xy_px, dtype=float).reshape(-1)
    yield 0.0, xy
    if trace is None:
        return
    arc = arc_lengths_px(trace)
    start = project_onto_trace(trace, xy)[1]
    for shift in np.arange(SLIDE_STEP_PX, max_slide_m * workspace.px_per_m + 1e-9, SLIDE_STEP_PX):
        for slide in (shift, -shift):
            if 0.0 <= start + slide <= arc[-1]:
                yield float(slide), point_at_arc(trace, arc, start + slide)


def _grasp(
    observation: Observation, workspace: Workspace, xy_px, trace: np.ndarray | None, mode: GraspMode = GraspMode.PINCH
) -> GraspPose | PlanFailure:
    """A grasp pose at a pixel that must show cable with room for the gripper closing there in `mode`."""
    xy = np.asarray(xy_px, dtype=float).reshape(-1)
    if xy.shape != (2,) or not np.isfinite(xy).all():
        raise ValueError(f"a grasp pixel must be two finite numbers (x, y), got {xy_px!r}")
    if not workspace.in_image(xy)[0]:
        return PlanFailure("outside_workspace", f"pixel {_fmt(xy, 1)} is outside the image")
    if len(cable_pixels_near(cable_mask(observation, workspace), xy, CABLE_SEARCH_PX)) == 0:
        return PlanFailure("degenerate_input", f"no cable within {CABLE_SEARCH_PX} px of {_fmt(xy, 1)}")
    try:
        pose = grasp_pose(observation, workspace, xy, trace)
    except ValueError as error:
        return PlanFailure("degenerate_input", str(error))
    return check_clearance(observation, workspace, xy, pose.yaw_rad, trace, mode) or pose


def _grasp_along_trace(
    observation: Observation, workspace: Workspace, xy_px, trace: np.ndarray, mode: GraspMode
) -> tuple[GraspPose, np.ndarray] | PlanFailure:
    """A grasp at `xy_px`, or, if the gripper has no room there, at the nearest trace point within
    `MAX_GRASP_SLIDE_M` of arc that has: the paper steps along the trace the same way when its
    chosen point is not graspable, and only the planner knows the gripper's footprint."""
    xy = np.asarray(xy_px, dtype=float).reshape(-1)
    first = _grasp(observation, workspace, xy, trace, mode)
    if not (isinstance(first, PlanFailure) and first.reason == "no_clearance"):
        return first if isinstance(first, PlanFailure) else (first, xy)
    for _, candidate in islice(_along_trace(workspace, trace, xy, MAX_GRASP_SLIDE_M), 1, None):
        if workspace.in_image(candidate)[0]:
            pose = _grasp(observation, workspace, candidate, trace, mode)
            if isinstance(pose, GraspPose):
                return pose, candidate
    return PlanFailure(first.reason, f"{first.message}; no room within {MAX_GRASP_SLIDE_M * 100:.0f} cm along the trace either")


def _reachable_exit(workspace: Workspace, trace: np.ndarray, exit_px) -> np.ndarray:
    """The trace point nearest `exit_px` or before it along the trace that some arm reaches (else `exit_px`)."""
    exit_xy = np.asarray(exit_px, dtype=float).reshape(-1)
    upto = int(np.argmin(np.linalg.norm(trace - exit_xy, axis=1)))
    reached = np.nonzero(workspace.reached_by_either(workspace.pixel_to_table(trace[: upto + 1], None)))[0]
    if len(reached) == 0 or reached[-1] == upto:
        return exit_xy
    return trace[reached[-1]]


def _one_pixel(xy_px, name: str) -> np.ndarray:
    xy = np.asarray(xy_px, dtype=float).reshape(-1)
    if xy.shape != (2,) or not np.isfinite(xy).all():
        raise ValueError(f"{name} must be one pixel (x, y), got {xy_px!r}")
    return xy


def _endpoint_grasp(
    observation: Observation, workspace: Workspace, tip_px: np.ndarray, inward_trace: np.ndarray | None = None
) -> GraspPose | PlanFailure:
    """Grasp `ENDPOINT_INSET_M` in from a cable tip, on the cable (the tip itself slips out of the fingers).

    Inward is along `inward_trace` (a trace starting at the tip) if given, else toward the cable around the tip.
    """
    tip = _one_pixel(tip_px, "an endpoint")
    if not workspace.in_image(tip)[0]:
        return PlanFailure("outside_workspace", f"endpoint {_fmt(tip, 1)} is outside the image")
    inset_px = ENDPOINT_INSET_M * workspace.px_per_m
    if inward_trace is not None:
        arc = arc_lengths_px(inward_trace)
        picked = _grasp_along_trace(
            observation, workspace, point_at_arc(inward_trace, arc, min(inset_px, arc[-1])), inward_trace, GraspMode.PINCH
        )
        return picked if isinstance(picked, PlanFailure) else picked[0]
    mask = cable_mask(observation, workspace)
    near = cable_pixels_near(mask, tip, inset_px)
    if len(near) == 0:
        return PlanFailure("degenerate_input", f"no cable within {inset_px:.0f} px of endpoint {_fmt(tip, 1)}")
    inward = near.mean(axis=0) - tip
    aim = tip + inward / np.linalg.norm(inward) * inset_px if np.linalg.norm(inward) > 1.0 else tip
    candidates = cable_pixels_near(mask, tip, 2 * inset_px)
    grasp_px = candidates[np.argmin(np.linalg.norm(candidates - aim, axis=1))]
    return _grasp(observation, workspace, grasp_px, None)


def _pick_steps(workspace: Workspace, robot_config: RobotConfig, picks: list[tuple[Arm, GraspPose, GraspMode]]) -> tuple[Step, ...]:
    """Approach above each grasp together, descend together, then close each gripper."""
    above = Waypoint(
        tuple(_target(arm, pose.position_m[:2], _lift_z(workspace, robot_config, pose), pose.yaw_rad) for arm, pose, _ in picks), "approach"
    )
    at = Waypoint(tuple(GripperTarget(arm, pose.position_m, pose.yaw_rad) for arm, pose, _ in picks), "descend")
    return (above, at, *(Grasp(arm, mode) for arm, _, mode in picks))


def _put_down_steps(workspace: Workspace, robot_config: RobotConfig, places: list[tuple[Arm, np.ndarray, float]]) -> tuple[Step, ...]:
    """Lower to just over the table, open, retreat straight up (the plan then goes home)."""
    retreat_z = min(PLACE_HEIGHT_M + robot_config.lift_height_m, workspace.max_height_m)
    return (
        Waypoint(tuple(_target(arm, xy, PLACE_HEIGHT_M, yaw) for arm, xy, yaw in places), "lower"),
        *(Release(arm) for arm, _, _ in places),
        Waypoint(tuple(_target(arm, xy, retreat_z, yaw) for arm, xy, yaw in places), "retreat"),
    )


def _target(arm: Arm, xy_m, z_m: float, yaw_rad: float) -> GripperTarget:
    return GripperTarget(arm, (float(xy_m[0]), float(xy_m[1]), float(z_m)), float(yaw_rad))


def _lift_z(workspace: Workspace, robot_config: RobotConfig, pose: GraspPose) -> float:
    return min(pose.position_m[2] + robot_config.lift_height_m, workspace.max_height_m)


def _arms_by_x(points_m: dict) -> dict:
    """Two roles -> arms: the left arm takes the point with the smaller x, so the arms never cross."""
    first, second = sorted(points_m, key=lambda role: points_m[role][0])
    return {first: "left", second: "right"}


def _nearest_reaching_arm(workspace: Workspace, points_m: list) -> Arm:
    """The arm whose base is nearest the first point among those reaching every point (nearest overall if none does)."""

    def distance(arm: Arm) -> float:
        return float(np.hypot(*np.subtract(points_m[0][:2], workspace.arm_bases_m[arm])))

    reaching = [arm for arm in ARMS if all(workspace.reaches(arm, p) for p in points_m)]
    return min(reaching or ARMS, key=distance)


def _allowed(workspace: Workspace, target: GripperTarget) -> bool:
    try:
        workspace.check_target(target)
    except HardwareError:
        return False
    return True


def _room_along(workspace: Workspace, arm: Arm, start_m, direction: np.ndarray, limit_m: float) -> float:
    """How far the gripper can move from `start_m` along `direction` within the workspace and its reach.

    The allowed region (a rectangle cut by a disc) is convex, so bisection finds its boundary.
    """

    def allowed(distance_m: float) -> bool:
        xy = np.asarray(start_m[:2]) + direction * distance_m
        return _allowed(workspace, _target(arm, xy, start_m[2], 0.0))

    if not allowed(0.0):
        return 0.0
    if allowed(limit_m):
        return limit_m
    lo, hi = 0.0, limit_m
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if allowed(mid) else (lo, mid)
    return lo


def _share_pull(wanted_m: float, room_pinch_m: float, room_cage_m: float) -> dict:
    """Split a separation between the grippers: half each, the rest to whichever has room left."""
    pinch = min(wanted_m / 2, room_pinch_m)
    cage = min(wanted_m - pinch, room_cage_m)
    pinch = min(wanted_m - cage, room_pinch_m)
    return {"pinch": pinch, "cage": cage}


def _widest_half_span(workspace: Workspace, height_m: float) -> float | None:
    """Largest a with (-a, 0) reachable by the left arm and (a, 0) by the right, inside the side margins."""
    limit = workspace.visible_size_m[0] / 2 - SEPARATION_MARGIN_M
    room_left = _room_along(workspace, "left", (0.0, 0.0, height_m), np.array([-1.0, 0.0]), limit)
    room_right = _room_along(workspace, "right", (0.0, 0.0, height_m), np.array([1.0, 0.0]), limit)
    span = min(room_left, room_right)
    return span if span > 0 else None


def _fmt(values, digits: int) -> str:
    return "(" + ", ".join(f"{float(v):.{digits}f}" for v in values) + ")"


def _checked(plan: Plan) -> Plan | PlanFailure:
    return validate(plan, plan.workspace, plan.robot_config) or plan
