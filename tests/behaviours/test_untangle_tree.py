"""The untangling trees' branches with scripted perception: each situation leads to its move."""

import dataclasses
import time

import py_trees
import pytest
from fakes import FakeRobot, Outcome, RecordingManipulation, ScriptedPerception, state
from py_trees.common import Status

from behaviours import keys
from behaviours.failures import FailureKind
from behaviours.jobs import JobFailed
from behaviours.ticking import tick_until_done
from behaviours.trees import create_tree
from config import load_config


def run(services, *, tree="untangle", max_cycles=10, max_minutes=15.0, max_ticks=2000, **session):
    config = load_config(overrides={"session": {"max_cycles": max_cycles, "max_minutes": max_minutes, **session}})
    tree = py_trees.trees.BehaviourTree(create_tree(tree, config))
    tree.setup(services=services)
    status = tick_until_done(tree, period_s=0.001, max_ticks=max_ticks)
    return status, py_trees.blackboard.Blackboard


def test_no_knot_is_verified_by_separation_and_a_second_look(make_services):
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[state()]))
    status, board = run(services)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["separation"]
    assert board.get(keys.UNTANGLED) is True


def test_knot_leads_to_dilation_then_verification(make_services):
    perception = ScriptedPerception(endpoints=[[(1, 1)]], states=[state(knots=1), state(), state()])
    services = make_services(perception)
    status, _ = run(services)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["dilation", "separation"]


@pytest.mark.parametrize("end, move", [("EDGE", "expose"), ("RETRACE", "partial_dilation")])
def test_trace_end_selects_the_move(make_services, end, move):
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[state(end=end), state(), state()]))
    status, _ = run(services)
    assert status == Status.SUCCESS
    assert services.manipulation.calls[0] == move


def test_the_paper_perturbs_anywhere_when_no_endpoint_is_seen_and_looks_again(make_services):
    services = make_services(ScriptedPerception(endpoints=[[], [(3, 4)]], states=[state()], exits=[(0, 5)]))
    status, board = run(services, tree="handloom")
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["perturb", "separation"]
    assert board.get(keys.CYCLE) == 2


@pytest.mark.parametrize(
    "exits, touching, refuse, moves",
    [
        ([(0, 5)], [object()], (), ["expose_exit"]),  # cable leaving the view is dragged back in first
        ([(0, 5)], [object()], ("expose_exit",), ["expose_exit", "end_pull"]),  # no plan for it: pull an end off a strand
        ([], [], (), ["perturb"]),  # nothing hides an end: perturb anywhere, as the paper
        ([(0, 5)], [], ("expose_exit",), ["expose_exit", "perturb"]),
    ],
)
def test_a_look_with_no_endpoint_seeks_a_hidden_end_by_the_first_way_the_arms_can_make(make_services, exits, touching, refuse, moves):
    perception = ScriptedPerception(endpoints=[[], [(3, 4)]], states=[state()], exits=exits, touching=touching)
    services = make_services(perception, RecordingManipulation(FakeRobot(), refuse=refuse))
    status, board = run(services)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == [*moves, "separation"]
    assert board.get(keys.STALLED) == 0  # a way the arms could not make is declined, not a stalled move
    assert [a["primitive"] for a in board.get(keys.ACTIONS)][:1] == [
        {"expose_exit": "exposure", "end_pull": "perturbation", "perturb": "perturbation"}[moves[-1]]
    ]


def test_a_seeking_move_that_ran_and_failed_is_not_followed_by_another_way(make_services):
    perception = ScriptedPerception(endpoints=[[], [(3, 4)]], states=[state()], exits=[(0, 5)], touching=[object()])
    services = make_services(perception)
    services.manipulation.outcome = Outcome(ok=False, reason="grasp_missed", message="no cable at the pinch")
    run(services, max_cycles=1)
    assert services.manipulation.calls == ["expose_exit"]
    assert _failures(services)[:2] == [("precondition", "no_endpoints"), ("execution", "grasp_missed")]


def test_a_knot_seen_again_after_separation_is_not_untangled(make_services):
    # first look: no knot; the second look after separation reveals one; then it is untied
    perception = ScriptedPerception(endpoints=[[(1, 1)]], states=[state(), state(knots=1), state(knots=1), state(), state()])
    services = make_services(perception)
    status, board = run(services)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["separation", "dilation", "separation"]
    assert board.get(keys.CYCLE) == 3


def _failures(services) -> list[tuple[str, str]]:
    return [(event["kind"], event["code"]) for kind, event in services.record.events if kind == "failure"]


def test_incomplete_trace_without_knot_is_not_called_untangled(make_services):
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[state(end="FINISHED")]))
    status, board = run(services, max_cycles=3)
    assert status == Status.FAILURE
    assert board.get(keys.UNTANGLED) is False


def test_trace_that_skipped_cable_perturbs_it_and_is_not_called_untangled(make_services):
    skipped, whole = state(untraced_px=400.0), state()
    perception = ScriptedPerception(endpoints=[[(1, 1)]], states=[skipped, whole, skipped, whole, whole])
    services = make_services(perception)
    status, board = run(services)
    assert status == Status.SUCCESS
    # the skipped look gets a perturbation of the untraced cable; a second look that skipped cable fails verification
    assert services.manipulation.calls == ["perturb_untraced", "separation", "separation"]
    assert board.get(keys.CYCLE) == 3


def test_a_trace_short_of_the_cable_with_nothing_untraced_is_perturbed_where_its_strands_crowd(make_services):
    short = state(length_fraction=0.9)
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[short, state(), state()]))
    status, _ = run(services)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["perturb_tangle", "separation"]
    assert services.manipulation.aims == [(5.0, 5.0)]  # the crowded spot the coverage found


def test_a_second_look_that_retraced_without_a_knot_is_loosened_and_looked_at_again(make_services):
    looks = [state(), state(end="RETRACE"), state(), state()]
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=looks))
    status, board = run(services)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["separation", "partial_dilation"]  # the third look verifies in the same cycle
    assert board.get(keys.CYCLE) == 1


def test_the_paper_verifies_a_second_look_only_on_a_trace_that_reaches_an_end(make_services):
    looks = [state(), state(end="RETRACE"), state(), state()]
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=looks))
    status, board = run(services, tree="handloom")
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["separation", "separation"]
    assert board.get(keys.CYCLE) == 2


@pytest.mark.parametrize("third_look", [state(untraced_px=400.0), state(knots=1)])
def test_a_loosened_second_look_verifies_only_on_a_complete_trace_without_a_knot(make_services, third_look):
    looks = [state(), state(end="RETRACE"), third_look, state(), state()]
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=looks))
    status, board = run(services)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["separation", "partial_dilation", "separation"]
    assert board.get(keys.CYCLE) == 2


def test_a_second_look_that_retraced_in_a_knot_is_not_loosened_inside_verification(make_services):
    looks = [state(), state(end="RETRACE", knots=1), state(), state()]
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=looks))
    status, board = run(services)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["separation", "separation"]
    assert board.get(keys.CYCLE) == 2


def test_the_paper_verifies_on_any_trace_that_reaches_an_end(make_services):
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[state(untraced_px=400.0)]))
    status, _ = run(services, tree="handloom")
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["separation"]


@pytest.mark.parametrize(
    "tree, moves", [("untangle", ["separation"]), ("handloom", ["partial_dilation", "partial_dilation", "separation"])]
)
def test_a_retrace_that_spans_the_cable_is_verified_as_at_the_far_end_only_by_ours(make_services, tree, moves):
    far_end = state(end="RETRACE", end_by_length=True, length_fraction=1.0)
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[far_end, far_end, state(), state()]))
    status, _ = run(services, tree=tree)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == moves


def test_each_tree_traces_with_its_own_knot_rule_and_retry(make_services):
    for tree, rules in (("untangle", ("invariants", True)), ("handloom", ("heuristic", False))):
        keys.reset_blackboard()
        perception = ScriptedPerception(endpoints=[[(1, 1)]], states=[state()])
        run(make_services(perception), tree=tree)
        assert set(perception.rules) == {rules}


def test_running_out_of_cycles_ends_the_session_with_its_own_reason(make_services):
    services = make_services(ScriptedPerception(endpoints=[[], [], []], states=[state()]))
    services.manipulation.refuse = {"perturb"}
    status, board = run(services, tree="handloom", max_cycles=3)
    assert status == Status.FAILURE
    failure = board.get(keys.FAILURE)
    assert (failure.kind.value, failure.code) == ("cycle_limit", "max_cycles")
    assert "3 cycles" in failure.message and "no_clearance" in failure.message  # the last cycle's reason is kept
    assert _failures(services)[-1] == ("cycle_limit", "max_cycles")


def test_perception_error_ends_the_cycle_with_its_typed_reason(make_services):
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[ValueError("no cable near the start")]))
    status, board = run(services, max_cycles=2)
    assert status == Status.FAILURE
    assert _failures(services) == [("perception", "trace_failed")] * 2 + [("cycle_limit", "max_cycles")]
    assert "no cable near the start" in board.get(keys.FAILURE).message


def test_failed_dilation_is_recorded_and_retried_not_taken_for_no_knot(make_services):
    perception = ScriptedPerception(endpoints=[[(1, 1)]], states=[state(knots=1), state(knots=1), state(), state()])
    services = make_services(perception)
    services.manipulation.outcome = Outcome(ok=False, reason="grasp_missed", message="no cable at pinch")
    status, board = run(services, max_cycles=2)
    assert services.manipulation.calls == ["dilation", "dilation"]
    assert status == Status.FAILURE
    assert _failures(services) == [("execution", "grasp_missed")] * 2 + [("cycle_limit", "max_cycles")]
    assert [a["reason"] for a in board.get(keys.ACTIONS)] == ["grasp_missed", "grasp_missed"]


def test_refused_moves_give_way_to_a_perturbation_then_are_tried_again(make_services):
    perception = ScriptedPerception(endpoints=[[(1, 1)]], states=[state(knots=1)])
    services = make_services(perception)
    services.manipulation.refuse = {"dilation"}
    status, board = run(services, max_cycles=5)
    assert services.manipulation.calls == ["dilation", "dilation", "perturb_tangle", "dilation", "dilation"]
    assert [a["primitive"] for a in board.get(keys.ACTIONS)] == ["perturbation"]  # refusals never moved the robot
    assert board.get(keys.STALLED) == 2 and _failures(services)[-2] == ("planning", "no_clearance")
    assert status == Status.FAILURE


def test_missed_grasps_also_give_way_to_a_perturbation(make_services):
    perception = ScriptedPerception(endpoints=[[(1, 1)]], states=[state(knots=1)])
    services = make_services(perception)
    services.manipulation.outcome = Outcome(ok=False, reason="grasp_missed", message="no cable at the cage")
    run(services, max_cycles=3)
    assert services.manipulation.calls == ["dilation", "dilation", "perturb_tangle"]


def test_session_time_limit_stops_the_session(make_services):
    perception = ScriptedPerception(endpoints=[[(1, 1)]], states=[state(knots=1)])
    services = make_services(perception)
    services.manipulation.outcome = dataclasses.replace(Outcome(), robot_seconds=40.0)
    status, board = run(services, max_cycles=100, max_minutes=1.0)
    assert status == Status.FAILURE
    assert board.get(keys.FAILURE).code == "time_limit"
    assert len(services.manipulation.calls) == 2  # 80 robot seconds passed the 60 s limit


def test_preempting_a_running_action_cancels_it(make_services):
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[state(knots=1)]))
    services.manipulation = RecordingManipulation(services.robot, block=True)
    config = load_config()
    tree = py_trees.trees.BehaviourTree(create_tree("untangle", config))
    tree.setup(services=services)
    for _ in range(400):
        tree.tick()
        if services.manipulation.calls:
            break
        time.sleep(0.005)
    assert tree.root.status == Status.RUNNING
    tree.root.stop(Status.INVALID)
    assert services.manipulation.cancelled.wait(timeout=5.0)


def test_unknown_tree_lists_the_available_ones():
    with pytest.raises(ValueError, match="available trees: handloom, inspect, tie-knot, untangle, or a tree file"):
        create_tree("knit", load_config())


def test_fake_knot_is_untied_only_by_the_heuristic_baseline(make_services):
    fake = state()
    fake.topology.heuristic_knots = (0,)  # the paper's rule sees a knot, the invariants see the unknot
    for tree, expected in (("untangle", ["separation"]), ("handloom", ["dilation", "separation"])):
        keys.reset_blackboard()
        services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[fake, state(), state()]))
        status, _ = run(services, tree=tree, max_cycles=5)
        assert status == Status.SUCCESS
        assert services.manipulation.calls == expected


def test_a_dilation_from_an_unchanged_look_escalates_until_another_move_runs(make_services):
    retrace = state(end="RETRACE")
    looks = [retrace, retrace, retrace, state(end="EDGE"), retrace, state(), state()]
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=looks))
    services.manipulation.outcome = Outcome(parameters={"pull_m": 0.05})
    status, board = run(services)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["partial_dilation"] * 3 + ["expose", "partial_dilation", "separation"]
    assert all(action["plan"] == {"pull_m": 0.05} for action in board.get(keys.ACTIONS))  # each move's plan is recorded
    asked = services.manipulation.dilations
    assert [(d["pull_m"], d["wiggle"]) for d in asked] == [(0.05, False), (0.1, True), (0.2, True), (0.05, False)]
    assert all(d["near_knot"] for d in asked)  # partial dilations grasp next to the knot
    escalated = [a["behaviour"] for a in board.get(keys.ACTIONS) if a["primitive"] == "partial_dilation"]
    assert escalated == ["Partial Dilation", "Escalated Partial Dilation", "Escalated Partial Dilation", "Partial Dilation"]
    assert board.get(keys.LAST_MOVE) is None  # the separation that verified is no dilation to repeat


def test_the_paper_never_escalates_a_repeated_dilation(make_services):
    retrace = state(end="RETRACE")
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[retrace, retrace, state(), state()]))
    run(services, tree="handloom")
    assert [(d["pull_m"], d["wiggle"], d["near_knot"]) for d in services.manipulation.dilations] == [(0.05, False, False)] * 2


def test_a_failed_escalated_dilation_is_not_followed_by_a_plain_one(make_services):
    knot = state(knots=1)
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[knot]))
    services.manipulation.outcome = Outcome(ok=True)
    perception_looks = services.perception
    perception_looks.states = [knot, knot, state(), state()]
    run(services, max_cycles=1)
    services.manipulation.outcome = Outcome(ok=False, reason="execution_failed", message="arm stopped")
    keys_before = len(services.manipulation.calls)
    run(services, max_cycles=1)
    assert services.manipulation.calls[keys_before:] == ["dilation"]  # one escalated attempt, nothing after it in that cycle
    assert services.manipulation.dilations[-1]["wiggle"] is True


def test_a_missed_dilation_is_no_repeat_to_escalate(make_services):
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[state(knots=1)]))
    services.manipulation.outcome = Outcome(ok=False, reason="grasp_missed", message="no cable at the cage")
    run(services, max_cycles=2)
    assert [d["wiggle"] for d in services.manipulation.dilations] == [False, False]


def test_no_cable_in_view_ends_the_session_with_that_reason_instead_of_cycling(make_services):
    services = make_services(ScriptedPerception(endpoints=[[]], states=[state()]))

    def nothing_to_perturb(observation, cancel):
        services.manipulation.calls.append("perturb")
        raise JobFailed(FailureKind.PRECONDITION, "no_cable", "no cable in view to perturb: it left the workspace")

    services.manipulation.perturb_anywhere = nothing_to_perturb
    status, board = run(services, max_cycles=10)
    assert status == Status.FAILURE
    assert services.manipulation.calls == ["perturb"] and board.get(keys.CYCLE) == 1
    assert board.get(keys.FAILURE).code == "no_cable"
    assert ("cycle_limit", "max_cycles") not in _failures(services)
