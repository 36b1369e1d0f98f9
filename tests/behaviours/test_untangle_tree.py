"""The untangling flowchart's branches with scripted perception: each situation leads to its move."""
import dataclasses
import time

import py_trees
import pytest
from py_trees.common import Status

from behaviours import keys
from behaviours.failures import FailureKind
from behaviours.jobs import JobFailed
from behaviours.ticking import tick_until_done
from behaviours.trees import create_tree
from config import load_config

from fakes import Outcome, RecordingManipulation, ScriptedPerception, state


def run(services, *, max_cycles=10, max_minutes=15.0, max_ticks=2000, **session):
    config = load_config(overrides={"session": {"max_cycles": max_cycles, "max_minutes": max_minutes, **session}})
    tree = py_trees.trees.BehaviourTree(create_tree("untangle", config))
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


def test_no_endpoint_perturbs_and_looks_again(make_services):
    services = make_services(ScriptedPerception(endpoints=[[], [(3, 4)]], states=[state()]))
    status, board = run(services)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["perturb", "separation"]
    assert board.get(keys.CYCLE) == 2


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
    # the skipped look gets a perturbation; a second look that skipped cable fails verification
    assert services.manipulation.calls == ["perturb_skipped", "separation", "separation"]
    assert board.get(keys.CYCLE) == 3


@pytest.mark.parametrize("separate", [False, True])
def test_a_skipped_look_the_last_nudge_left_as_it_was_is_separated_when_asked(make_services, separate):
    skipped, whole = state(untraced_px=400.0), state()
    looks = [skipped, skipped, skipped, whole, whole]
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=looks))
    status, _ = run(services, separate_on_repeated_skip=separate)
    assert status == Status.SUCCESS
    if separate:  # the second look repeats the first: separation and a second look, which skipped cable again
        assert services.manipulation.calls == ["perturb_skipped", "separation", "separation"]
    else:
        assert services.manipulation.calls == ["perturb_skipped"] * 3 + ["separation"]


def test_a_skipped_look_unlike_the_one_nudged_is_nudged_again(make_services):
    skipped, other_skipped = state(untraced_px=400.0), state(untraced_px=400.0)
    other_skipped.crossings = (1, 2)
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[skipped, other_skipped, state(), state()]))
    status, _ = run(services, separate_on_repeated_skip=True)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["perturb_skipped", "perturb_skipped", "separation"]


@pytest.mark.parametrize("loosen", [False, True])
def test_a_second_look_that_retraced_without_a_knot_is_loosened_and_looked_at_again_when_asked(make_services, loosen):
    looks = [state(), state(end="RETRACE"), state(), state()]
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=looks))
    status, board = run(services, loosen_retraced_second_look=loosen)
    assert status == Status.SUCCESS
    if loosen:  # the third look, after the partial dilation, verifies in the same cycle
        assert services.manipulation.calls == ["separation", "partial_dilation"]
        assert board.get(keys.CYCLE) == 1
    else:
        assert services.manipulation.calls == ["separation", "separation"]
        assert board.get(keys.CYCLE) == 2


@pytest.mark.parametrize("third_look", [state(untraced_px=400.0), state(knots=1)])
def test_a_loosened_second_look_verifies_only_on_a_complete_trace_without_a_knot(make_services, third_look):
    looks = [state(), state(end="RETRACE"), third_look, state(), state()]
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=looks))
    status, board = run(services, loosen_retraced_second_look=True)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["separation", "partial_dilation", "separation"]
    assert board.get(keys.CYCLE) == 2


def test_a_second_look_that_retraced_in_a_knot_is_not_loosened_inside_verification(make_services):
    looks = [state(), state(end="RETRACE", knots=1), state(), state()]
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=looks))
    status, board = run(services, loosen_retraced_second_look=True)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["separation", "separation"]
    assert board.get(keys.CYCLE) == 2


def test_the_paper_verifies_on_any_trace_that_reaches_an_end(make_services):
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[state(untraced_px=400.0)]))
    config = load_config(overrides={"perception": {"verify_whole_trace": False}})
    tree = py_trees.trees.BehaviourTree(create_tree("untangle", config))
    tree.setup(services=services)
    assert tick_until_done(tree, period_s=0.001, max_ticks=2000) == Status.SUCCESS
    assert services.manipulation.calls == ["separation"]


def test_running_out_of_cycles_ends_the_session_with_its_own_reason(make_services):
    services = make_services(ScriptedPerception(endpoints=[[], [], []], states=[state()]))
    services.manipulation.refuse = {"perturb"}
    status, board = run(services, max_cycles=3)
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
    with pytest.raises(ValueError, match="available trees: untangle"):
        create_tree("knit", load_config())


def test_fake_knot_is_untied_only_by_the_heuristic_baseline(make_services):
    fake = state()
    fake.topology.heuristic_knots = (0,)  # the paper's rule sees a knot, the invariants see the unknot
    for rule, expected in (("invariants", ["separation"]), ("heuristic", ["dilation", "separation"])):
        keys.reset_blackboard()
        services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[fake, state(), state()]))
        config = load_config(overrides={"perception": {"knot_rule": rule}, "session": {"max_cycles": 5}})
        tree = py_trees.trees.BehaviourTree(create_tree("untangle", config))
        tree.setup(services=services)
        assert tick_until_done(tree, period_s=0.001, max_ticks=2000) == Status.SUCCESS
        assert services.manipulation.calls == expected


def test_a_dilation_from_an_unchanged_look_is_told_it_repeats_until_another_move_runs(make_services):
    retrace = state(end="RETRACE")
    looks = [retrace, retrace, retrace, state(end="EDGE"), retrace, state(), state()]
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=looks))
    services.manipulation.outcome = Outcome(parameters={"pull_m": 0.05})
    status, board = run(services)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["partial_dilation"] * 3 + ["expose", "partial_dilation", "separation"]
    assert all(action["plan"] == {"pull_m": 0.05} for action in board.get(keys.ACTIONS))  # each move's plan is recorded
    assert services.manipulation.dilation_repeats == [0, 1, 2, 0]
    assert board.get(keys.LAST_MOVE) is None  # the separation that verified is no dilation to repeat


@pytest.mark.parametrize("runs, told", [(False, [0, 0, 0, 0]), (True, [0, 1, 2, 0])])
def test_partial_dilations_from_changing_looks_count_as_repeats_only_with_the_run_rule(make_services, runs, told):
    looks = [state(end="RETRACE"), state(end="RETRACE", knots=1), state(end="RETRACE"), state(end="EDGE"), state(end="RETRACE"), state(), state()]
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=looks))
    status, _ = run(services, escalate_partial_dilation_runs=runs)
    assert status == Status.SUCCESS
    assert services.manipulation.calls == ["partial_dilation"] * 3 + ["expose", "partial_dilation", "separation"]
    assert services.manipulation.dilation_repeats == told  # the exposure ends the run


def test_a_missed_dilation_is_no_repeat_to_escalate(make_services):
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[state(knots=1)]))
    services.manipulation.outcome = Outcome(ok=False, reason="grasp_missed", message="no cable at the cage")
    run(services, max_cycles=2)
    assert services.manipulation.dilation_repeats == [0, 0]


def test_no_cable_in_view_ends_the_session_with_that_reason_instead_of_cycling(make_services):
    services = make_services(ScriptedPerception(endpoints=[[]], states=[state()]))

    def nothing_to_perturb(observation, near_px, cancel):
        services.manipulation.calls.append("perturb")
        raise JobFailed(FailureKind.PRECONDITION, "no_cable", "no cable in view to perturb: it left the workspace")

    services.manipulation.perturb = nothing_to_perturb
    status, board = run(services, max_cycles=10)
    assert status == Status.FAILURE
    assert services.manipulation.calls == ["perturb"] and board.get(keys.CYCLE) == 1
    assert board.get(keys.FAILURE).code == "no_cable"
    assert ("cycle_limit", "max_cycles") not in _failures(services)
