"""Grasp poses, plan validation and the planners, on rendered cables (no robot)."""

from dataclasses import replace

import numpy as np
import pytest

from hardware.interfaces import GraspMode, GripperTarget
from manipulation import (
    Grasp,
    Home,
    Plan,
    PlanFailure,
    Release,
    Waypoint,
    check_clearance,
    grasp_pose,
    plan_cage_pinch_dilation,
    plan_endpoint_separation,
    plan_exposure,
    plan_perturbation,
    plan_pick_and_place,
    plan_touching_end_pull,
    validate,
)
from manipulation.primitives import (
    MAX_DILATION_M,
    MAX_GRASP_SLIDE_M,
    PARTIAL_DILATION_M,
    PERTURBATION_HALF_SIDE_M,
    escalated_partial_pull_m,
)


def _px(workspace, xy_m):
    return workspace.table_to_pixel([[xy_m[0], xy_m[1], 0.0]])[0]


def _trace_px(workspace, cable_m):
    return workspace.table_to_pixel(np.column_stack([cable_m[:, :2], np.zeros(len(cable_m))]))


def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def _waypoints(plan):
    return [s for s in plan.steps if isinstance(s, Waypoint)]


def _target(plan, label, arm):
    step = next(s for s in _waypoints(plan) if s.label == label)
    return np.array(next(t.position_m for t in step.targets if t.arm == arm))


@pytest.mark.parametrize("heading_deg", [0.0, 25.0, 60.0, 90.0, 135.0, 170.0])
def test_grasp_closes_across_the_cable_for_any_heading(workspace, observe, straight_cable, heading_deg):
    heading = np.deg2rad(heading_deg)
    direction = np.array([np.cos(heading), np.sin(heading)])
    cable = straight_cable(-0.2 * direction, 0.2 * direction, 0.004)
    observation = observe([cable])
    for trace in (_trace_px(workspace, cable), None):
        pose = grasp_pose(observation, workspace, _px(workspace, (0.0, 0.0)), trace)
        closing = np.array([np.cos(pose.yaw_rad), np.sin(pose.yaw_rad)])
        assert abs(closing @ direction) < 0.03, (heading_deg, trace is None)
        assert -np.pi / 2 <= pose.yaw_rad < np.pi / 2
        np.testing.assert_allclose(pose.position_m[:2], (0.0, 0.0), atol=0.003)


def test_grasp_height_follows_the_depth_of_a_raised_strand(workspace, observe, straight_cable):
    low = straight_cable((-0.2, 0.0), (0.2, 0.0), 0.004)
    raised = straight_cable((0.0, -0.2), (0.0, 0.2), 0.03)
    observation = observe([low, raised])
    on_table = grasp_pose(observation, workspace, _px(workspace, (0.1, 0.0)), _trace_px(workspace, low))
    on_top = grasp_pose(observation, workspace, _px(workspace, (0.0, 0.1)), _trace_px(workspace, raised))
    assert on_table.position_m[2] == pytest.approx(0.004, abs=0.002)
    assert on_top.position_m[2] == pytest.approx(0.03, abs=0.002)


def _plan(workspace, config, steps):
    return Plan("hand_made", tuple(steps), workspace, config.robot)


def test_valid_hand_made_plan_passes(workspace, config):
    steps = [
        Waypoint((GripperTarget("left", (-0.2, 0.0, 0.05)), GripperTarget("right", (0.2, 0.0, 0.05)))),
        Grasp("left", GraspMode.PINCH),
        Home(),
    ]
    assert validate(_plan(workspace, config, steps), workspace, config.robot) is None


@pytest.mark.parametrize(
    "target, reason",
    [
        (GripperTarget("left", (0.0, 0.6, 0.05)), "outside_workspace"),  # beyond the visible area
        (GripperTarget("left", (0.0, 0.0, 0.6)), "outside_workspace"),  # above the ceiling
        (GripperTarget("right", (-0.48, 0.37, 0.05)), "unreachable"),  # far corner from the right base
    ],
)
def test_bad_targets_are_refused_with_their_reason(workspace, config, target, reason):
    failure = validate(_plan(workspace, config, [Waypoint((target,))]), workspace, config.robot)
    assert isinstance(failure, PlanFailure) and failure.reason == reason


def test_grippers_too_close_is_an_arm_collision(workspace, config):
    steps = [Waypoint((GripperTarget("left", (0.0, 0.0, 0.05)), GripperTarget("right", (0.03, 0.0, 0.05))))]
    assert validate(_plan(workspace, config, steps), workspace, config.robot).reason == "arm_collision"


def test_paths_that_pass_through_each_other_are_an_arm_collision(workspace, config):
    # each end pose is fine, but the grippers swap y positions in a straight line at the same x
    start = Waypoint((GripperTarget("left", (-0.01, 0.2, 0.05)), GripperTarget("right", (0.01, -0.2, 0.05))))
    swap = Waypoint((GripperTarget("left", (-0.01, -0.2, 0.05)), GripperTarget("right", (0.01, 0.2, 0.05))))
    assert validate(_plan(workspace, config, [start]), workspace, config.robot) is None
    assert validate(_plan(workspace, config, [start, swap]), workspace, config.robot).reason == "arm_collision"


def test_crossed_arms_are_an_arm_collision(workspace, config):
    steps = [Waypoint((GripperTarget("left", (0.25, 0.1, 0.05)), GripperTarget("right", (-0.25, 0.1, 0.05))))]
    assert validate(_plan(workspace, config, steps), workspace, config.robot).reason == "arm_collision"


def test_grasp_before_reaching_the_cable_is_degenerate(workspace, config):
    assert validate(_plan(workspace, config, [Grasp("left", GraspMode.PINCH)]), workspace, config.robot).reason == "degenerate_input"


def test_dilation_pulls_apart_along_the_joining_line_by_the_trace_length(workspace, config, observe, straight_cable):
    cable = straight_cable((-0.3, -0.1), (0.3, 0.1), 0.004)
    observation, trace = observe([cable]), _trace_px(workspace, cable)
    pinch_m, cage_m = np.array([0.15, 0.05]), np.array([-0.15, -0.05])
    plan = plan_cage_pinch_dilation(
        observation, workspace, pinch_px=_px(workspace, pinch_m), cage_px=_px(workspace, cage_m), trace_px=trace, robot_config=config.robot
    )
    assert isinstance(plan, Plan), plan
    assert plan.parameters["pinch_arm"] == "right" and plan.parameters["cage_arm"] == "left"  # left arm takes the smaller x
    grasps = [s for s in plan.steps if isinstance(s, Grasp)]
    assert {(g.arm, g.mode) for g in grasps} == {("right", GraspMode.PINCH), ("left", GraspMode.CAGE)}
    assert plan.parameters["trace_between_m"] == pytest.approx(np.linalg.norm(pinch_m - cage_m), abs=0.01)
    end_pinch, end_cage = (_target(plan, "pull 1/1", arm)[:2] for arm in ("right", "left"))
    line = (pinch_m - cage_m) / np.linalg.norm(pinch_m - cage_m)
    assert abs(_cross(line, end_pinch - pinch_m)) < 0.003 and abs(_cross(line, end_cage - cage_m)) < 0.003
    assert np.linalg.norm(end_pinch - end_cage) - np.linalg.norm(pinch_m - cage_m) == pytest.approx(plan.parameters["pull_m"], abs=0.005)
    assert plan.parameters["pull_m"] == pytest.approx(plan.parameters["trace_between_m"], abs=0.005)


def test_partial_dilation_separates_five_cm_and_wiggle_zigzags(workspace, config, observe, straight_cable):
    cable = straight_cable((-0.3, 0.0), (0.3, 0.0), 0.004)
    observation, trace = observe([cable]), _trace_px(workspace, cable)
    kwargs = dict(pinch_px=_px(workspace, (0.1, 0.0)), cage_px=_px(workspace, (-0.1, 0.0)), trace_px=trace, robot_config=config.robot)
    partial = plan_cage_pinch_dilation(observation, workspace, partial=True, **kwargs)
    assert partial.parameters["pull_m"] == pytest.approx(PARTIAL_DILATION_M)
    escalated = plan_cage_pinch_dilation(observation, workspace, partial=True, partial_pull_m=escalated_partial_pull_m(2), **kwargs)
    assert escalated.parameters["pull_m"] == pytest.approx(4 * PARTIAL_DILATION_M)
    wiggled = plan_cage_pinch_dilation(observation, workspace, wiggle=True, **kwargs)
    lateral = [_target(wiggled, s.label, "right")[1] for s in _waypoints(wiggled) if s.label.startswith("pull")]
    assert len(lateral) > 2 and max(lateral) > 0.005 and min(lateral) < -0.005 and lateral[-1] == pytest.approx(0.0, abs=1e-6)


def test_escalated_partial_pull_doubles_per_repeat_up_to_the_longest_pull():
    assert [escalated_partial_pull_m(r) for r in range(3)] == pytest.approx(
        [PARTIAL_DILATION_M, 2 * PARTIAL_DILATION_M, 4 * PARTIAL_DILATION_M]
    )
    assert escalated_partial_pull_m(20) == MAX_DILATION_M


def test_dilation_is_cut_short_by_the_reach_and_refused_when_nothing_is_left(workspace, config, observe, straight_cable):
    cable = straight_cable((-0.5, 0.3), (0.5, 0.3), 0.004)
    observation, trace = observe([cable]), _trace_px(workspace, cable)
    at_the_sides = plan_cage_pinch_dilation(
        observation,
        workspace,
        pinch_px=_px(workspace, (0.497, 0.3)),
        cage_px=_px(workspace, (-0.497, 0.3)),
        trace_px=trace,
        robot_config=config.robot,
    )
    assert isinstance(at_the_sides, PlanFailure) and at_the_sides.reason == "unreachable"
    inner = plan_cage_pinch_dilation(
        observation,
        workspace,
        pinch_px=_px(workspace, (0.4, 0.3)),
        cage_px=_px(workspace, (-0.4, 0.3)),
        trace_px=trace,
        robot_config=config.robot,
    )
    assert isinstance(inner, Plan) and 0.05 < inner.parameters["pull_m"] < inner.parameters["wanted_m"]


@pytest.mark.parametrize("mode", [GraspMode.PINCH, GraspMode.CAGE])
def test_grasp_on_a_crossing_has_no_clearance(workspace, observe, straight_cable, mode):
    a = straight_cable((-0.3, 0.0), (0.3, 0.0), 0.004)
    b = straight_cable((0.0, -0.3), (0.0, 0.3), 0.012)
    observation, trace = observe([a, b]), _trace_px(workspace, a)
    yaw = np.pi / 2  # fingers close across the x-axis cable
    at_crossing = check_clearance(observation, workspace, _px(workspace, (0.0, 0.0)), yaw, trace, mode)
    assert isinstance(at_crossing, PlanFailure) and at_crossing.reason == "no_clearance"
    assert check_clearance(observation, workspace, _px(workspace, (0.1, 0.0)), yaw, trace, mode) is None


def test_cage_needs_more_room_than_a_pinch(workspace, observe, straight_cable):
    a = straight_cable((-0.3, 0.0), (0.3, 0.0), 0.004)
    b = straight_cable((0.0, -0.3), (0.0, 0.3), 0.012)
    observation, trace = observe([a, b]), _trace_px(workspace, a)
    beside_crossing = _px(workspace, (0.018, 0.0))  # the other strand is 1.8 cm away: outside the fingers, inside a ring
    assert check_clearance(observation, workspace, beside_crossing, np.pi / 2, trace, GraspMode.PINCH) is None
    assert check_clearance(observation, workspace, beside_crossing, np.pi / 2, trace, GraspMode.CAGE).reason == "no_clearance"


def test_dilation_slides_a_crowded_grasp_along_the_trace_or_refuses(workspace, config, observe, straight_cable):
    a = straight_cable((-0.3, 0.0), (0.3, 0.0), 0.004)
    b = straight_cable((0.0, -0.3), (0.0, 0.3), 0.012)
    observation, trace = observe([a, b]), _trace_px(workspace, a)
    kwargs = dict(cage_px=_px(workspace, (-0.2, 0.0)), trace_px=trace, robot_config=config.robot)
    slid = plan_cage_pinch_dilation(observation, workspace, pinch_px=_px(workspace, (0.0, 0.0)), **kwargs)
    assert isinstance(slid, Plan), slid
    shift_px = abs(slid.parameters["pinch_px"][0] - _px(workspace, (0.0, 0.0))[0])
    assert 4.0 < shift_px <= MAX_GRASP_SLIDE_M * workspace.px_per_m  # off the crossing strand, not far
    assert abs(slid.parameters["pinch_px"][1] - _px(workspace, (0.0, 0.0))[1]) < 1.0  # still on the traced cable
    parallel = straight_cable((-0.3, 0.015), (0.3, 0.015), 0.004)  # a second strand 1.5 cm away all along
    crowded = observe([a, parallel])
    refused = plan_cage_pinch_dilation(crowded, workspace, pinch_px=_px(workspace, (0.1, 0.0)), **kwargs)
    assert isinstance(refused, PlanFailure) and refused.reason == "no_clearance"


def test_planners_refuse_bad_pixels_with_a_reason(workspace, config, observe, straight_cable):
    observation = observe([straight_cable((-0.3, 0.0), (0.3, 0.0), 0.004)])
    off_image = plan_exposure(observation, workspace, exit_px=(-5.0, 100.0), robot_config=config.robot)
    assert off_image.reason == "outside_workspace"
    no_cable = plan_exposure(observation, workspace, exit_px=_px(workspace, (0.0, 0.2)), robot_config=config.robot)
    assert no_cable.reason == "degenerate_input"
    with pytest.raises(ValueError, match="endpoints_px"):
        plan_endpoint_separation(observation, workspace, endpoints_px=[(1.0, 2.0)], robot_config=config.robot)


def test_pick_and_place_to_an_unreachable_corner_is_refused(workspace, config, observe, straight_cable):
    observation = observe([straight_cable((-0.3, 0.0), (0.3, 0.0), 0.004)])
    corner_px = _px(workspace, (0.49, 0.37))  # beyond both arms' reach
    failure = plan_pick_and_place(observation, workspace, pick_px=_px(workspace, (0.1, 0.0)), place_px=corner_px, robot_config=config.robot)
    assert isinstance(failure, PlanFailure) and failure.reason == "unreachable"
    ok = plan_pick_and_place(
        observation, workspace, pick_px=_px(workspace, (0.1, 0.0)), place_px=_px(workspace, (0.2, 0.2)), robot_config=config.robot
    )
    assert isinstance(ok, Plan) and ok.parameters["arm"] == "right"
    np.testing.assert_allclose(_target(ok, "lower", "right")[:2], (0.2, 0.2), atol=0.002)


def test_a_pass_under_holds_the_other_strand_up_while_the_pick_is_carried_beneath_it(workspace, config, observe, straight_cable):
    from manipulation.plans import Grasp, Release

    observation = observe([straight_cable((-0.3, 0.0), (0.3, 0.0), 0.004), straight_cable((0.15, -0.2), (0.15, 0.2), 0.004)])
    low = replace(config.robot, lift_height_m=0.011)

    def plan_under(**hold):
        pick, place = _px(workspace, (-0.1, 0.0)), _px(workspace, (0.05, 0.2))
        return plan_pick_and_place(observation, workspace, pick_px=pick, place_px=place, robot_config=low, arm="left", **hold)

    plan = plan_under(hold_px=_px(workspace, (0.15, 0.1)), hold_lift_m=0.09)
    assert isinstance(plan, Plan), plan
    assert (plan.parameters["arm"], plan.parameters["hold_arm"]) == ("left", "right")
    assert plan.parameters["hold_slide_m"] == 0.0  # held where asked
    held, carried = _target(plan, "hold strand up", "right"), _target(plan, "carry under", "left")
    assert held[2] == pytest.approx(0.004 + 0.09, abs=0.003) and carried[2] == pytest.approx(0.004 + 0.011, abs=0.003)
    grasps = [i for i, s in enumerate(plan.steps) if isinstance(s, Grasp)]
    assert sorted(plan.steps[i].arm for i in grasps) == ["left", "right"]
    assert plan.steps.index(next(s for s in _waypoints(plan) if s.label == "hold strand up")) > max(grasps)  # both close before any lift
    assert [s.arm for s in plan.steps if isinstance(s, Release)] == ["left", "right"]  # the held strand goes down last, on top
    with pytest.raises(ValueError, match="hold_lift_m"):
        plan_under(hold_px=_px(workspace, (0.15, 0.1)))
    nowhere = plan_under(hold_px=_px(workspace, (0.3, 0.3)), hold_lift_m=0.09)
    assert isinstance(nowhere, PlanFailure) and nowhere.message.startswith("the held strand: ")


def test_a_held_strand_too_near_the_carried_end_is_held_farther_along_the_trace(workspace, config, observe, straight_cable):
    from manipulation.primitives import MAX_HOLD_SLIDE_M

    cable = straight_cable((-0.3, 0.0), (0.3, 0.0), 0.004)
    observation = observe([cable])
    low = replace(config.robot, lift_height_m=0.011)

    def plan_under(trace_px):
        pick, place, hold = _px(workspace, (-0.1, 0.0)), _px(workspace, (-0.1, 0.2)), _px(workspace, (-0.06, 0.0))
        return plan_pick_and_place(
            observation,
            workspace,
            pick_px=pick,
            place_px=place,
            robot_config=low,
            arm="left",
            hold_px=hold,
            hold_lift_m=0.09,
            trace_px=trace_px,
        )

    refused = plan_under(None)  # held 4 cm from the carried end's path: the grippers would come too close
    assert isinstance(refused, PlanFailure) and refused.reason == "arm_collision"
    plan = plan_under(_trace_px(workspace, cable))
    assert isinstance(plan, Plan), plan
    held_x = plan.parameters["hold_m"][0]
    assert -0.1 + config.robot.min_arm_separation_m <= held_x <= -0.06 + MAX_HOLD_SLIDE_M + 0.002  # just far enough, along the cable
    assert plan.parameters["hold_slide_m"] == pytest.approx(held_x + 0.06, abs=0.002)  # the record says how far, and which way


def test_a_carry_bent_over_a_waypoint_passes_a_hold_its_straight_line_would_come_too_near(workspace, config, observe, straight_cable):
    observation = observe([straight_cable((-0.3, -0.3), (-0.3, -0.15), 0.004), straight_cable((-0.27, 0.0), (0.2, 0.0), 0.004)])
    low = replace(config.robot, lift_height_m=0.011)

    def carry(**via):
        pick, place, hold = _px(workspace, (-0.3, -0.2)), _px(workspace, (-0.3, 0.15)), _px(workspace, (-0.26, 0.0))
        return plan_pick_and_place(
            observation, workspace, pick_px=pick, place_px=place, robot_config=low, arm="left", hold_px=hold, hold_lift_m=0.04, **via
        )

    straight = carry()  # the carried end would pass 4 cm from the holding gripper
    assert isinstance(straight, PlanFailure) and straight.reason == "arm_collision"
    bent = carry(carry_via_px=_px(workspace, (-0.335, 0.0)))
    assert isinstance(bent, Plan), bent
    labels = [s.label for s in _waypoints(bent)]
    assert labels.index("hold strand up") < labels.index("carry around the hold") < labels.index("carry under")
    np.testing.assert_allclose(_target(bent, "carry around the hold", "left")[:2], (-0.335, 0.0), atol=0.002)
    np.testing.assert_allclose(_target(bent, "carry under", "left")[:2], (-0.3, 0.15), atol=0.002)  # the place as asked
    with pytest.raises(ValueError, match="carry_via_px"):
        carry(carry_via_px=(float("nan"), 0.0))
    with pytest.raises(ValueError, match="holds none"):
        plan_pick_and_place(
            observation,
            workspace,
            pick_px=_px(workspace, (-0.3, -0.2)),
            place_px=_px(workspace, (-0.3, 0.15)),
            robot_config=low,
            carry_via_px=_px(workspace, (-0.335, 0.0)),
        )


def test_perturbation_offset_stays_in_the_ten_cm_square(workspace, config, observe, straight_cable):
    observation = observe([straight_cable((-0.3, 0.0), (0.1, 0.0), 0.004)])
    tip_px = _px(workspace, (0.1, 0.0))
    offsets = []
    for seed in range(150):
        plan = plan_perturbation(observation, workspace, endpoint_px=tip_px, rng=np.random.default_rng(seed), robot_config=config.robot)
        assert isinstance(plan, Plan), plan
        offset = np.array(plan.parameters["offset_m"])
        grasp_xy = np.array(plan.parameters["grasp_m"][:2])
        np.testing.assert_allclose(_target(plan, "shift", plan.parameters["arm"])[:2] - grasp_xy, offset, atol=1e-9)
        offsets.append(offset)
    offsets = np.array(offsets)
    assert np.abs(offsets).max() <= PERTURBATION_HALF_SIDE_M
    assert offsets.min(axis=0).max() < -0.04 and offsets.max(axis=0).min() > 0.04  # fills the square, not a corner
    again = plan_perturbation(observation, workspace, endpoint_px=tip_px, rng=np.random.default_rng(7), robot_config=config.robot)
    assert again.parameters["offset_m"] == tuple(offsets[7])
    assert 0.01 < np.linalg.norm(np.array(again.parameters["grasp_m"][:2]) - (0.1, 0.0)) < 0.03  # grasped inset from the tip


def test_an_end_against_another_strand_is_pulled_back_along_its_own_cable(workspace, config, observe, straight_cable):
    from perception.endpoints import detect_touching_ends

    through = straight_cable((-0.3, 0.0), (0.2, 0.0), 0.004)
    stem = straight_cable((-0.05, -0.25), (-0.05, -0.008), 0.004)  # its end lies against the other strand
    observation = observe([through, stem])
    ends = detect_touching_ends(observation.image)
    assert len(ends) == 1 and np.linalg.norm(ends[0].xy - _px(workspace, (-0.05, 0.0))) < 10.0
    plan = plan_touching_end_pull(
        observation, workspace, end_px=ends[0].xy, stem_direction=ends[0].stem_direction, robot_config=config.robot
    )
    assert isinstance(plan, Plan), plan
    grasp_xy = np.array(plan.parameters["grasp_m"][:2])
    assert abs(grasp_xy[0] + 0.05) < 0.005 and -0.035 < grasp_xy[1] < -0.01  # on its own cable, just behind the end
    np.testing.assert_allclose(plan.parameters["offset_m"], (0.0, -0.05), atol=0.005)  # straight away from the strand
    np.testing.assert_allclose(_target(plan, "shift", plan.parameters["arm"])[:2], grasp_xy + plan.parameters["offset_m"], atol=1e-9)
    with pytest.raises(ValueError, match="stem_direction"):
        plan_touching_end_pull(observation, workspace, end_px=ends[0].xy, stem_direction=(0.0, 0.0), robot_config=config.robot)


def test_endpoint_separation_spreads_the_ends_inside_the_view(workspace, config, observe, straight_cable):
    cable = straight_cable((0.2, -0.1), (-0.1, 0.15), 0.004)
    observation = observe([cable])
    plan = plan_endpoint_separation(
        observation, workspace, endpoints_px=[_px(workspace, (0.2, -0.1)), _px(workspace, (-0.1, 0.15))], robot_config=config.robot
    )
    assert isinstance(plan, Plan), plan
    np.testing.assert_allclose(plan.parameters["left_grasp_m"][:2], (-0.1, 0.15), atol=0.025)
    high_left, high_right = _target(plan, "pull apart and up", "left"), _target(plan, "pull apart and up", "right")
    assert high_left[0] < -0.3 and high_right[0] > 0.3 and high_left[2] > 0.3
    for arm in ("left", "right"):
        assert workspace.in_visible_area(_target(plan, "lower", arm))
    assert isinstance(plan.steps[-1], Home) and sum(isinstance(s, Release) for s in plan.steps) == 2


def test_an_end_against_another_strand_is_grasped_on_its_own_cable_along_the_trace(workspace, config, observe, straight_cable):
    own = straight_cable((0.3, 0.05), (0.0, 0.05), 0.004)
    beside_the_end = straight_cable((-0.009, -0.15), (-0.009, 0.25), 0.004)  # touches the end at (0, 0.05)
    observation = observe([own, beside_the_end])
    ends_px = [_px(workspace, (0.3, 0.05)), _px(workspace, (0.0, 0.05))]
    by_pixels = plan_endpoint_separation(observation, workspace, endpoints_px=ends_px, robot_config=config.robot)
    assert by_pixels.parameters["left_grasp_m"][0] < -0.005  # the cable around the end is mostly the other strand
    along = plan_endpoint_separation(
        observation, workspace, endpoints_px=ends_px, robot_config=config.robot, trace_px=_trace_px(workspace, own)
    )
    np.testing.assert_allclose(along.parameters["left_grasp_m"][:2], (0.02, 0.05), atol=0.003)  # ENDPOINT_INSET_M in, on its own cable
    np.testing.assert_allclose(along.parameters["right_grasp_m"][:2], (0.28, 0.05), atol=0.003)


def test_exposure_beyond_both_arms_grasps_the_last_reachable_trace_point(workspace, config, observe, straight_cable):
    cable = straight_cable((0.0, -0.2), (0.6, 0.5), 0.004)  # leaves the view by its far corner
    observation = observe([cable])
    exit_m = np.array([0.488, 0.369])
    assert not workspace.reached_by_either(exit_m[None])[0]
    plan = plan_exposure(
        observation, workspace, exit_px=_px(workspace, exit_m), robot_config=config.robot, trace_px=_trace_px(workspace, cable)
    )
    assert isinstance(plan, Plan), plan
    grasp_m = np.asarray(plan.parameters["grasp_m"])
    assert workspace.reached_by_either(grasp_m[None])[0]
    assert np.linalg.norm(grasp_m[:2] - exit_m) < 0.1  # as near the exit as the reach allows


def test_exposure_drags_the_exit_point_toward_the_centre(workspace, config, observe, straight_cable):
    cable = straight_cable((0.2, 0.0), (0.6, 0.2), 0.004)
    observation = observe([cable])
    exit_m = np.array([0.47, 0.135])
    plan = plan_exposure(
        observation, workspace, exit_px=_px(workspace, exit_m), robot_config=config.robot, trace_px=_trace_px(workspace, cable)
    )
    assert isinstance(plan, Plan), plan
    end = _target(plan, "drag toward centre", plan.parameters["arm"])[:2]
    assert plan.parameters["arm"] == "right"
    assert np.linalg.norm(end) < np.linalg.norm(exit_m) - 0.2
    assert abs(_cross(exit_m / np.linalg.norm(exit_m), end)) < 0.01
