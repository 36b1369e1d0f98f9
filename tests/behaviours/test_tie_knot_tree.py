"""The tie-knot tree with scripted perception and manipulation: it replays each action and stops when the cable diverges."""

import dataclasses
import time
from types import SimpleNamespace

import numpy as np
import py_trees
import pytest
from fakes import FakeRobot, Outcome, ScriptedManipulation, ScriptedPerception, state
from py_trees.common import Status

from behaviours import keys
from behaviours.failures import FailureKind
from behaviours.jobs import JobFailed
from behaviours.ticking import tick_until_done
from behaviours.trees import TREE_FACTORIES, create_tree
from behaviours.trees.tie_knot import STARTS_OVER
from config import load_config
from manipulation.demonstration import Demonstration, DemonstrationAction, DemonstrationError, TracePosition, save_demonstration
from perception.endpoints.tees import TouchingEnd
from perception.inspection import BackTrace, InspectionEnd, InspectionResult

ADAPTER = (600.0, 300.0)
TARGET_END = (100.0, 300.0)
DISTRACTOR_ENDS = [(200.0, 50.0), (220.0, 550.0)]
ENDS = [DISTRACTOR_ENDS[0], TARGET_END, DISTRACTOR_ENDS[1]]


def demonstration() -> Demonstration:
    actions = tuple(
        DemonstrationAction(TracePosition(0.1 * (k + 1), k, 0.5), 0.05, 0.1 * (k + 1), 0.05 + 0.01 * k, ("left", "right")[k % 2], k)
        for k in range(3)
    )
    return Demonstration(knot="3_1", replay_by="fraction", final_crossings=3, actions=actions)


def looks(*crossings: int, last_knot: str | None = "3_1"):
    """One scripted state per look, showing these many crossings (two visits each); the last look's invariants name `last_knot`."""
    out = []
    for count in crossings:
        cable = state()
        cable.crossings = tuple(SimpleNamespace(crossing_id=k // 2, trace_index=k, t=0.5) for k in range(2 * count))
        cable.crossing_count = count
        cable.topology.name = "0_1"
        out.append(cable)
    out[-1].topology.name = last_knot
    return out


def inspections(reaching=(TARGET_END,)):
    def result(start):
        hit = start in reaching
        return InspectionResult(
            start, 0 if hit else None, InspectionEnd.ADAPTER if hit else InspectionEnd.LOST, np.array([start, ADAPTER]), 30, 0.1
        )

    return [tuple(result(end) for end in ENDS)]


def run(services, tmp_path, demo: Demonstration | None = None, **session):
    path = tmp_path / "demo.yaml"
    save_demonstration(demo or demonstration(), path)
    config = load_config(overrides={"session": {"tree": "tie-knot", "demonstration": str(path), **session}})
    tree = py_trees.trees.BehaviourTree(create_tree(config.session.tree, config))
    tree.setup(services=services)
    return tick_until_done(tree, period_s=0.001, max_ticks=2000), py_trees.blackboard.Blackboard


def perception(crossings, reaching=(TARGET_END,), last_knot="3_1"):
    states = looks(*crossings, last_knot=last_knot)
    return ScriptedPerception(endpoints=[ENDS], states=states, adapter_positions=[ADAPTER], inspections=inspections(reaching))


def test_tie_knot_is_registered_by_name():
    assert "tie-knot" in TREE_FACTORIES


def test_each_action_is_mapped_picked_and_placed_and_checked_until_the_knot_is_tied(make_services, tmp_path):
    scripted = perception([0, 1, 2, 3])
    services = make_services(scripted)
    status, board = run(services, tmp_path)
    assert status == Status.SUCCESS and not board.exists(keys.FAILURE)
    manipulation = services.manipulation
    assert manipulation.calls == ["pick_and_place"] * 3
    assert [(action, by) for action, by in manipulation.mapped] == [(a, "fraction") for a in demonstration().actions]
    assert [m.arm for m in manipulation.placed] == ["left", "right", "left"]
    assert scripted.rules == [("invariants", False)] * 4  # one trace of the target per look: before, and after each action
    assert [a["primitive"] for a in board.get(keys.ACTIONS)] == ["pick_and_place"] * 3


def test_an_action_that_holds_a_strand_passes_it_to_the_move_and_the_record(make_services, tmp_path):
    from dataclasses import replace

    from manipulation.demonstration import HeldStrand

    demo = demonstration()
    held = replace(demo.actions[2], hold=HeldStrand(TracePosition(0.4, 2, 0.3), 0.09))
    services = make_services(perception([0, 1, 2, 3]))
    status, _ = run(services, tmp_path, replace(demo, actions=(*demo.actions[:2], held)))
    assert status == Status.SUCCESS
    assert [m.hold_px for m in services.manipulation.placed] == [None, None, (0.4, 1.0)]
    assert services.manipulation.placed[2].hold_lift_m == 0.09
    mapped = [fields for kind, fields in services.record.events if kind == "mapped_action"]
    assert [m["hold_px"] for m in mapped] == [None, None, [0.4, 1.0]]


def held_last_action() -> Demonstration:
    from manipulation.demonstration import HeldStrand

    demo = demonstration()
    held = dataclasses.replace(demo.actions[2], hold=HeldStrand(TracePosition(0.4, 2, 0.3), 0.09))
    return dataclasses.replace(demo, actions=(*demo.actions[:2], held))


@pytest.mark.parametrize(
    "slides, moved",
    [
        ([0.004], False),  # the arms have room within 7 mm of the mapped hold: the carry as mapped
        ([-0.009, 0.0], True),  # the hold would move 9 mm; with the carry aside it is held where mapped
        ([0.009, 0.009], False),  # moving the carry aside would not keep the hold either
        ([0.022], False),  # the hold would move 2.2 cm: no small loop's one step, left as mapped
        ([None, 0.002], True),  # no plan as mapped at all
    ],
)
def test_a_hold_the_arms_room_would_move_far_moves_the_carry_aside_instead(make_services, tmp_path, slides, moved):
    services = make_services(perception([0, 1, 2, 3]))
    services.manipulation.hold_slides = list(slides)
    status, _ = run(services, tmp_path, held_last_action())
    assert status == Status.SUCCESS
    pick, place, hold = (np.array(xy) for xy in (services.manipulation.placed[2].pick_px, (0.35, 1.3), (0.4, 1.0)))
    placed = np.array(services.manipulation.placed[2].place_px)
    if not moved:
        assert np.allclose(placed, place)
    else:  # 2 cm (20 px at the fakes' scale) square to the carry, on the side away from the held strand
        shift = placed - place
        assert np.isclose(np.linalg.norm(shift), 20.0) and np.isclose(shift @ (place - pick), 0.0)
        assert shift @ (hold - pick) < 0
    (room,) = [fields for kind, fields in services.record.events if kind == "hold_room"]
    assert room.get("moved_aside", False) is moved and room["slide_as_mapped_m"] == slides[0]


@pytest.mark.parametrize(
    "slides, clearance_m",
    [
        ([0.004, 0.0], None),  # a plan with the carry straight: it stays straight
        ([None, None, None, None, 0.001], 0.072),  # no straight plan, none aside, none bent 6.2 cm: bent 7.2 cm
        ([None] * 8, None),  # no bend gives the arms room: straight, and the move says why
    ],
)
def test_a_carry_the_arms_cannot_make_straight_is_bent_round_the_hold(make_services, tmp_path, slides, clearance_m):
    services = make_services(perception([0, 1, 2, 3]))
    services.manipulation.hold_slides = list(slides)
    status, _ = run(services, tmp_path, held_last_action())
    assert status == Status.SUCCESS
    carried = services.manipulation.placed[2]
    bends = [fields for kind, fields in services.record.events if kind == "carry_around"]
    if clearance_m is None:
        assert carried.carry_via_px is None and bends == []
        return
    assert np.linalg.norm(np.subtract(carried.carry_via_px, carried.hold_px)) == pytest.approx(1000.0 * clearance_m)
    assert carried.place_px == pytest.approx((0.35, 1.3)) and carried.hold_px == (0.4, 1.0)  # where the cable goes is as mapped
    assert [b["clearance_m"] for b in bends] == [clearance_m]


def test_a_bend_round_the_hold_needs_a_distance_to_bend_by():
    from behaviours.trees.tie_knot import CarryAroundTheHold

    for clearance_m, up_to_m, step_m in ((0.0, 0.1, 0.01), (0.09, 0.075, 0.01), (0.075, 0.1, 0.0)):
        with pytest.raises(ValueError, match="a bend needs 0 < clearance_m <= up_to_m and step_m > 0"):
            CarryAroundTheHold("Carry Around", clearance_m=clearance_m, up_to_m=up_to_m, step_m=step_m)


def test_the_target_is_traced_from_its_free_end_to_its_adapter_among_distractors(make_services, tmp_path):
    scripted = perception([0, 1, 2, 3])
    starts = []
    estimate = scripted.estimate

    def recording(observation, start_xy, endpoints, **rules):
        starts.append((start_xy, list(endpoints)))
        return estimate(observation, start_xy, endpoints, **rules)

    scripted.estimate = recording
    run(make_services(scripted), tmp_path)
    assert starts == [(TARGET_END, [TARGET_END, ADAPTER])] * 4
    assert scripted.inspected[0] == (ENDS, [ADAPTER])  # every free end in view (none lies at the adapter), traced to it


def test_a_last_action_that_leaves_other_crossings_than_demonstrated_fails_the_replay(make_services, tmp_path):
    services = make_services(perception([0, 1, 2, 2]))
    status, board = run(services, tmp_path)
    assert status == Status.FAILURE and services.manipulation.calls == ["pick_and_place"] * 3
    failure = board.get(keys.FAILURE)
    assert failure.behaviour == "Matches Demonstration After The Last Action?"
    assert failure.message == "after the last action (3): the cable shows 2 crossing(s), the demonstration 3"


def test_a_loop_pulled_out_by_the_last_action_puts_the_cable_back_as_it_began_and_starts_the_replay_over(make_services, tmp_path):
    scripted = perception([0, 1, 2, 0, 0, 0, 0, 1, 2, 3])  # no crossing after the last action; two looks to put back; again
    first = scripted.states[0]
    services = make_services(scripted)
    status, board = run(services, tmp_path)
    assert status == Status.SUCCESS
    manipulation = services.manipulation
    assert [(end, start is first) for end, _, start in manipulation.put_back] == [("adapter", True), ("free", True)]
    assert manipulation.calls == ["pick_and_place"] * 8  # three actions, two moves putting the cable back, three actions again
    actions = demonstration().actions
    again = [actions[0], actions[0], *actions[1:]]  # the first action mapped on the look of now, then on the first look
    assert [action for action, _ in manipulation.mapped] == [*actions, *again]
    assert board.get(STARTS_OVER) == 1
    failures = [f["message"] for kind, f in services.record.events if kind == "failure"]
    assert failures == ["after the last action (3): the cable shows 0 crossing(s), the demonstration 3"]


def test_the_first_action_after_starting_over_places_as_on_the_first_look_and_finds_its_pick_anew(make_services, tmp_path):
    scripted = perception([0, 1, 2, 0, 0, 0, 0, 1, 2, 3])  # the loop pulled out by the last action; put back; again
    first = scripted.states[0]
    services = make_services(scripted)
    manipulation = services.manipulation
    mapping = manipulation.map_action

    def turned(cable, action, *, by):  # every look but the first finds the cable's end turned: pick and place 25 px over
        mapped = mapping(cable, action, by=by)
        if cable is first:
            return mapped
        return dataclasses.replace(
            mapped, pick_px=(mapped.pick_px[0] + 25.0, mapped.pick_px[1]), place_px=(mapped.place_px[0] + 25.0, mapped.place_px[1])
        )

    manipulation.map_action = turned
    status, _ = run(services, tmp_path)
    assert status == Status.SUCCESS
    first_action, again, second_again = manipulation.placed[0], manipulation.placed[5], manipulation.placed[6]
    assert again.place_px == first_action.place_px and again.pick_px == (first_action.pick_px[0] + 25.0, first_action.pick_px[1])
    assert second_again.place_px == manipulation.placed[1].place_px  # action 2 of the replay begun again: the place as mapped
    events = [f for kind, f in services.record.events if kind == "place_as_first_look"]
    assert len(events) == 1 and events[0]["place_px"] == list(first_action.place_px)
    assert events[0]["as_mapped_px"] == [first_action.place_px[0] + 25.0, first_action.place_px[1]]


def test_placing_as_on_the_first_look_in_a_tree_that_never_starts_over_keeps_the_mapping(make_services):
    from behaviours.trees.tie_knot import MAPPED_ACTION, STEP, PlaceAsOnTheFirstLook
    from manipulation.demonstration_mapping import MappedAction

    keys.reset_blackboard()
    board = py_trees.blackboard.Blackboard
    mapped = MappedAction(pick_px=(10.0, 10.0), place_px=(40.0, 50.0), pick_arc_m=0.1, arm="left", lift_m=0.05)
    board.set(MAPPED_ACTION, mapped)
    board.set(STEP, 0)  # no start-over decorator above it: its count was never written
    node = PlaceAsOnTheFirstLook("Place The First Action As On The First Look After Starting Over")
    node.setup(services=make_services(perception([0])))
    for _ in range(1000):
        node.tick_once()
        if node.status != Status.RUNNING:
            break
        time.sleep(0.001)
    assert (
        node.status == Status.SUCCESS
        and board.get(MAPPED_ACTION) == mapped
        and node.feedback_message == "the first replay: the place as mapped"
    )


def test_a_loop_lost_on_every_replay_starts_over_until_the_sessions_time_limit(make_services, tmp_path):
    services = make_services(perception([0, 1, 0]))  # action 2 never finds the loop action 1 laid: 0 crossings, every look after
    status, board = run(services, tmp_path, max_minutes=1.0)
    assert status == Status.FAILURE and board.get(keys.FAILURE).code == "time_limit"
    assert board.get(STARTS_OVER) >= 2 and len(services.manipulation.put_back) >= 4


@pytest.mark.parametrize(
    "read, named", [("0_1", "the trace's knot invariants name 0_1"), (None, "the trace's knot invariants could not name the knot")]
)
def test_the_demonstrated_crossings_with_another_knot_read_off_them_fail_the_replay(make_services, tmp_path, read, named):
    services = make_services(perception([0, 1, 2, 3], last_knot=read))
    status, board = run(services, tmp_path)
    assert status == Status.FAILURE and services.manipulation.calls == ["pick_and_place"] * 3
    failure = board.get(keys.FAILURE)
    assert (failure.behaviour, failure.kind, failure.code) == ("Shows The Demonstrated Knot?", FailureKind.POSTCONDITION, "knot_not_seen")
    assert failure.message == f"{named}; the demonstration ties 3_1"


def test_the_snapshot_says_which_action_runs(make_services, tmp_path):
    services = make_services(perception([0, 1, 2, 3]))
    path = tmp_path / "demo.yaml"
    save_demonstration(demonstration(), path)
    config = load_config(overrides={"session": {"tree": "tie-knot", "demonstration": str(path)}})
    tree = py_trees.trees.BehaviourTree(create_tree(config.session.tree, config))
    tree.setup(services=services)
    replay = next(node for node in tree.root.iterate() if node.name == "Replay Each Demonstration Action")
    seen = set()
    for _ in range(5000):
        tree.tick()
        seen.add(replay.feedback_message)
        if tree.root.status == Status.SUCCESS:
            break
        time.sleep(0.001)
    assert {"3_1: action 1 of 3", "3_1: action 2 of 3", "3_1: action 3 of 3", "3_1: all 3 actions replayed"} <= seen


def test_a_cable_that_diverges_from_the_demonstration_stops_the_replay_naming_the_action(make_services, tmp_path):
    services = make_services(perception([0, 1, 1]))  # action 2 left one crossing, where the demonstration had two
    status, board = run(services, tmp_path)
    assert status == Status.FAILURE
    assert services.manipulation.calls == ["pick_and_place"] * 2  # action 3 never ran
    failure = board.get(keys.FAILURE)
    assert (failure.kind, failure.code) == (FailureKind.POSTCONDITION, "demonstration_diverged")
    assert failure.behaviour == "Matches Demonstration Before Action?"
    assert failure.message == "before action 3 of 3: the cable shows 1 crossing(s), the demonstration 2"


def test_a_first_look_unlike_the_demonstrations_start_moves_nothing(make_services, tmp_path):
    services = make_services(perception([2]))
    status, board = run(services, tmp_path)
    assert status == Status.FAILURE and services.manipulation.calls == []
    assert board.get(keys.FAILURE).message == "before action 1 of 3: the cable shows 2 crossing(s), the demonstration 0"


def test_no_cable_at_the_adapter_from_any_end_leaves_the_target_unknown_and_moves_nothing(make_services, tmp_path):
    services = make_services(perception([0], reaching=()))
    status, board = run(services, tmp_path)
    assert status == Status.FAILURE and services.manipulation.calls == []
    failure = board.get(keys.FAILURE)
    assert (failure.kind, failure.code) == (FailureKind.PERCEPTION, "no_target_cable")
    assert "0 of 0 traces from where a back trace from an adapter stopped reached an adapter" in failure.message
    tried = [fields["message"] for kind, fields in services.record.events if kind == "failure"]
    assert any("0 of 3 traces from a free end reached an adapter" in m for m in tried)
    assert any("0 of 0 traces from an end against a strand reached an adapter" in m for m in tried)


def test_two_free_ends_at_the_adapter_leave_the_target_unknown_without_tracing_ends_against_strands(make_services, tmp_path):
    scripted = perception([0], reaching=(TARGET_END, DISTRACTOR_ENDS[0]))
    scripted.touching = [TouchingEnd((400.0, 300.0), (-1.0, 0.0))]
    services = make_services(scripted)
    status, board = run(services, tmp_path)
    assert status == Status.FAILURE and services.manipulation.calls == []
    assert "2 of 3 traces from a free end reached an adapter" in board.get(keys.FAILURE).message
    assert len(scripted.inspected) == 1


def test_an_end_against_a_strand_whose_cable_reaches_the_adapter_is_the_target_when_no_free_end_is(make_services, tmp_path):
    scripted = perception([0, 1, 2, 3], reaching=())
    scripted.touching = [TouchingEnd((400.0, 300.0), (-1.0, 0.0))]
    behind = (385.0, 300.0)  # traced from 15 px back along its own cable
    tied = InspectionResult(behind, 0, InspectionEnd.ADAPTER, np.array([behind, ADAPTER]), 30, 0.1)
    scripted.inspections = [inspections(reaching=())[0], (tied,)]
    services = make_services(scripted)
    status, board = run(services, tmp_path)
    assert status == Status.SUCCESS
    assert scripted.inspected[1] == ([behind], [ADAPTER])
    assert board.get("/target_end") == behind


def _back_trace_to(end_px) -> BackTrace:
    return BackTrace(
        0, np.array([ADAPTER, (350.0, 300.0), end_px]), None, never_left_adapter=False, came_back=False, steps=20, elapsed_s=0.1
    )


@pytest.mark.parametrize("forward_reaches", [True, False])
def test_a_cable_no_end_leads_to_is_the_target_where_its_back_trace_and_the_trace_forward_from_where_that_stopped_agree(
    make_services, tmp_path, forward_reaches
):
    """A slipped move can lay the free end along a strand, where it is neither free nor a junction the detector sees."""
    laid_along = (400.0, 320.0)
    scripted = perception([0, 1, 2, 3], reaching=())
    scripted.back_traces = [(_back_trace_to(laid_along),)]
    forward = InspectionResult(
        laid_along,
        0 if forward_reaches else None,
        InspectionEnd.ADAPTER if forward_reaches else InspectionEnd.LOST,
        np.array([laid_along, ADAPTER]),
        20,
        0.1,
    )
    scripted.inspections = [inspections(reaching=())[0], (forward,)]
    services = make_services(scripted)
    status, board = run(services, tmp_path)
    back_events = [fields for kind, fields in services.record.events if kind == "target_back_trace"]
    assert back_events[0]["end_px"] == list(laid_along) and back_events[0]["forward_agrees"] is forward_reaches
    assert scripted.inspected[1] == ([0], [], "back") and scripted.inspected[2] == ([laid_along], [ADAPTER])
    if forward_reaches:
        assert status == Status.SUCCESS and board.get("/target_end") == laid_along
    else:
        assert status == Status.FAILURE and board.get(keys.FAILURE).code == "no_target_cable" and services.manipulation.calls == []


@pytest.mark.parametrize("reason", ["timeout", "command_failed", "grasp_slipped", "grasp_missed", "protective_stop"])
def test_an_action_a_robot_fault_interrupted_is_taken_again_from_a_new_look_and_the_replay_goes_on(make_services, tmp_path, reason):
    robot = FakeRobot()
    faulted = ScriptedManipulation(robot, [Outcome(), Outcome(ok=False, reason=reason, message="injected")])
    scripted = perception([0, 1, 1, 2, 3])  # the faulted action 2 left the cable as it was: the new look still shows 1 crossing
    services = make_services(scripted, faulted, robot)
    status, board = run(services, tmp_path)
    assert status == Status.SUCCESS
    assert faulted.calls == ["pick_and_place"] * 4
    first, second, third = demonstration().actions
    assert [action for action, _ in faulted.mapped] == [first, second, second, third]  # action 2 mapped again on its new look
    failures = [(f["kind"], f["code"], f["behaviour"]) for kind, f in services.record.events if kind == "failure"]
    assert failures == [("execution", reason, "Pick And Place")]
    assert len(scripted.rules) == 5  # a look before each try, and after the last action
    assert robot.recoveries == (["reset", "home"] if reason == "protective_stop" else [])


@pytest.mark.parametrize("reason", ["grasp_slipped", "protective_stop"])
def test_an_interrupted_action_whose_new_look_shows_the_crossings_after_it_counts_as_taken(make_services, tmp_path, reason):
    robot = FakeRobot()
    faulted = ScriptedManipulation(robot, [Outcome(), Outcome(ok=False, reason=reason, message="injected")])
    scripted = perception([0, 1, 2, 2, 3])  # the fault came after action 2 had laid its crossing: the new look shows 2, as after it
    services = make_services(scripted, faulted, robot)
    status, board = run(services, tmp_path)
    assert status == Status.SUCCESS and board.get(keys.FAILURE).code == reason
    first, second, third = demonstration().actions
    assert [action for action, _ in faulted.mapped] == [first, second, third]  # action 2 not taken again
    assert faulted.calls == ["pick_and_place"] * 3


def test_a_look_showing_the_crossings_after_an_action_no_fault_interrupted_still_diverges(make_services, tmp_path):
    services = make_services(perception([0, 2]))  # before action 2 the cable already shows what action 2 should make
    status, board = run(services, tmp_path)
    assert status == Status.FAILURE and board.get(keys.FAILURE).code == "demonstration_diverged"
    assert services.manipulation.calls == ["pick_and_place"]


def test_an_interrupted_action_whose_new_look_shows_neither_count_stops_the_replay(make_services, tmp_path):
    robot = FakeRobot()
    faulted = ScriptedManipulation(robot, [Outcome(), Outcome(ok=False, reason="grasp_slipped", message="injected")])
    services = make_services(perception([0, 1, 3]), faulted, robot)
    status, board = run(services, tmp_path)
    assert status == Status.FAILURE and board.get(keys.FAILURE).code == "demonstration_diverged"
    assert "before action 2 of 3: the cable shows 3 crossing(s), the demonstration 1" in board.get(keys.FAILURE).message


def test_a_retried_action_puts_its_pick_down_where_the_first_try_aimed_and_finds_its_pick_anew(make_services, tmp_path):
    robot = FakeRobot()
    faulted = ScriptedManipulation(robot, [Outcome(), Outcome(ok=False, reason="command_failed", message="injected")])
    mapping = faulted.map_action

    def moved_on(state, action, *, by):  # each look finds the pick 10 px farther along: the interrupted carry moved it
        mapped = mapping(state, action, by=by)
        shift = 10.0 * (len(faulted.mapped) - 1)
        return dataclasses.replace(
            mapped,
            pick_px=(mapped.pick_px[0] + shift, mapped.pick_px[1]),
            place_px=(mapped.place_px[0] + shift, mapped.place_px[1]),
        )

    faulted.map_action = moved_on
    services = make_services(perception([0, 1, 1, 2, 3]), faulted, robot)
    status, board = run(services, tmp_path)
    assert status == Status.SUCCESS
    first_try, retry = faulted.placed[1], faulted.placed[2]  # action 2, before and after the fault
    assert retry.place_px == first_try.place_px and retry.pick_px == (first_try.pick_px[0] + 10.0, first_try.pick_px[1])
    assert faulted.placed[3].place_px == (0.3 + 0.05 + 30.0, 1.3)  # action 3, a first try: the place as mapped


def test_a_retry_whose_first_try_never_reached_its_mapping_keeps_its_own_place_not_the_last_actions():
    from behaviours.trees.tie_knot import FIRST_TRY_PLACE, MAPPED_ACTION, STEP, PlaceWhereTheFirstTryAimed
    from manipulation.demonstration_mapping import MappedAction

    keys.reset_blackboard()
    board = py_trees.blackboard.Blackboard
    mapped = MappedAction(pick_px=(10.0, 10.0), place_px=(40.0, 50.0), pick_arc_m=0.1, arm="left", lift_m=0.05)
    for key, value in ((MAPPED_ACTION, mapped), (STEP, 1), (keys.ROBOT_FAULT_RETRIES, 1), (FIRST_TRY_PLACE, (0, (5.0, 5.0)))):
        board.set(key, value)  # a fault before action 2's mapping (its arms' recovery failed): the place kept is action 1's
    node = PlaceWhereTheFirstTryAimed("Place Where The First Try Aimed")
    node.tick_once()
    assert node.status == Status.SUCCESS and board.get(MAPPED_ACTION).place_px == (40.0, 50.0)
    assert board.get(FIRST_TRY_PLACE) == (1, (40.0, 50.0))


def test_faults_on_every_try_never_end_the_replay_before_the_sessions_time_limit(make_services, tmp_path):
    robot = FakeRobot()
    reasons = ["grasp_missed", "protective_stop", "timeout", "command_failed", "grasp_slipped"] * 10
    faulted = ScriptedManipulation(robot, [Outcome(ok=False, reason=r, message="injected") for r in reasons])
    services = make_services(perception([0]), faulted, robot)
    status, board = run(services, tmp_path, max_minutes=1.0)
    assert status == Status.FAILURE and board.get(keys.FAILURE).code == "time_limit"
    assert len(faulted.calls) >= 12 and {m.pick_arc_m for m in faulted.placed} == {0.1}  # action 1, tried 5 s a try for the minute


@pytest.mark.parametrize(
    "outcome, kind",
    [
        (Outcome(ok=False, reason="controller_stopped"), FailureKind.EXECUTION),
        (Outcome(ok=False, reason="cancelled"), FailureKind.CANCELLED),
    ],
)
def test_a_stopped_controller_or_a_cancelled_move_is_not_taken_again(make_services, tmp_path, outcome, kind):
    robot = FakeRobot()
    faulted = ScriptedManipulation(robot, [outcome])
    services = make_services(perception([0]), faulted, robot)
    status, board = run(services, tmp_path)
    assert status == Status.FAILURE and faulted.calls == ["pick_and_place"]
    assert board.get(keys.FAILURE).kind == kind


def test_an_action_the_trace_cannot_hold_is_a_typed_failure_before_any_motion(make_services, tmp_path):
    services = make_services(perception([0]))

    def refuse(state, action, *, by):
        raise JobFailed(
            FailureKind.PRECONDITION, "action_not_on_trace", "the pick lies 0.100 m along the cable, but the trace is 0.05 m long"
        )

    services.manipulation.map_action = refuse
    status, board = run(services, tmp_path)
    assert status == Status.FAILURE and services.manipulation.calls == []
    assert board.get(keys.FAILURE).code == "action_not_on_trace"


def test_a_bad_or_missing_demonstration_file_fails_when_the_tree_is_built(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: handloom-demonstration/9\n")
    for path, named in ((str(bad), "bad.yaml: field 'format'"), ("", "session.demonstration"), (str(tmp_path / "no.yaml"), "no.yaml")):
        config = load_config(overrides={"session": {"tree": "tie-knot", "demonstration": path}})
        with pytest.raises(DemonstrationError, match=named):
            create_tree("tie-knot", config)


def test_a_carry_aside_whose_window_is_empty_is_refused_when_the_tree_is_built():
    from behaviours.trees.tie_knot import CarryAsideForTheHold

    with pytest.raises(ValueError, match="hold_within_m must lie in"):
        CarryAsideForTheHold("Carry Aside", hold_within_m=0.02, slide_up_to_m=0.015, carry_aside_m=0.02)
