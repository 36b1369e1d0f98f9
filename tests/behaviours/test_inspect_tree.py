"""The inspection tree with scripted perception: it names the adapter each cable reached, and never guesses one."""

import numpy as np
import py_trees
from fakes import ScriptedPerception
from py_trees.common import Status

from behaviours import keys
from behaviours.ticking import tick_until_done
from behaviours.trees import create_tree
from behaviours.trees.inspect import INSPECTION
from config import load_config
from perception.endpoints import TouchingEnd
from perception.inspection import TOUCHING_START_PX, BackTrace, InspectionEnd, InspectionResult

ADAPTERS = [(600.0, 100.0), (60.0, 240.0), (680.0, 340.0)]
ENDS = [(460.0, 550.0), (450.0, 260.0), (640.0, 590.0), (605.0, 112.0)]  # the last is adapter 0's own end


def result(start, adapter=None, ended_by=InspectionEnd.ADAPTER):
    return InspectionResult(start, adapter, ended_by if adapter is None else InspectionEnd.ADAPTER, np.array([start, (5.0, 5.0)]), 20, 0.1)


def back(adapter, to_px, start_index=None, never_left_adapter=False, came_back=False):
    return BackTrace(adapter, np.array([ADAPTERS[adapter], to_px]), start_index, never_left_adapter, came_back, 30, 0.1)


def run(services):
    tree = py_trees.trees.BehaviourTree(create_tree("inspect", load_config()))
    tree.setup(services=services)
    return tick_until_done(tree, period_s=0.001, max_ticks=500), py_trees.blackboard.Blackboard


def events(services, kind):
    return [fields for event, fields in services.record.events if event == kind]


def test_every_cable_traced_to_its_adapter_succeeds_and_records_which_adapter_each_reached(make_services):
    traced = (result(ENDS[0], 2), result(ENDS[1], 0), result(ENDS[2], 1))
    perception = ScriptedPerception(endpoints=[ENDS], adapter_positions=ADAPTERS, inspections=[traced])
    services = make_services(perception)
    status, board = run(services)
    assert status == Status.SUCCESS
    assert perception.inspected == [(ENDS[:3], ADAPTERS)]  # every free end in view (not adapter 0's own), every adapter
    assert [e["adapter_index"] for e in events(services, "inspection_trace")] == [2, 0, 1]
    assert [e["name"] for e in events(services, "picture")] == [f"overlays/inspection_{k:02d}.png" for k in range(3)]
    assert events(services, "inspection") == [{"adapters_reached": [2, 0, 1], "ended_by": ["adapter"] * 3}]
    assert board.get(INSPECTION) == traced
    assert not board.exists(keys.FAILURE)


def test_a_trace_that_ends_elsewhere_is_reported_as_such_and_the_inspection_fails(make_services):
    traced = (result(ENDS[0], 2), result(ENDS[1], None, InspectionEnd.EDGE), result(ENDS[2], 1))
    services = make_services(ScriptedPerception(endpoints=[ENDS], adapter_positions=ADAPTERS, inspections=[traced]))
    status, board = run(services)
    assert status == Status.FAILURE
    trace_events = events(services, "inspection_trace")
    assert (trace_events[1]["adapter_index"], trace_events[1]["ended_by"]) == (None, "edge")
    failure = board.get(keys.FAILURE)
    assert (failure.kind.value, failure.code) == ("perception", "cable_not_at_adapter")
    assert "cable 1 from (450, 260): ended by edge" in failure.message
    assert "adapter 0 reached by 0 traces" in failure.message  # the cable that left the view is not assigned its likely adapter


def test_two_traces_at_one_adapter_are_not_a_success(make_services):
    traced = (result(ENDS[0], 2), result(ENDS[1], 2), result(ENDS[2], 1))
    services = make_services(ScriptedPerception(endpoints=[ENDS], adapter_positions=ADAPTERS, inspections=[traced]))
    status, board = run(services)
    assert status == Status.FAILURE
    assert "adapter 2 reached by 2 traces" in board.get(keys.FAILURE).message


def test_a_workcell_without_adapter_positions_stops_before_tracing(make_services):
    perception = ScriptedPerception(endpoints=[ENDS], adapter_positions=[], inspections=[()])
    services = make_services(perception)
    status, board = run(services)
    assert status == Status.FAILURE
    assert board.get(keys.FAILURE).code == "no_adapters"
    assert perception.inspected == []


def test_a_cable_whose_end_lies_against_a_strand_is_traced_from_that_end_when_its_adapter_is_unreached(make_services):
    free = ENDS[:2] + ENDS[3:]  # the detector misses (640, 590): that end runs into another strand
    touching = TouchingEnd((640.0, 575.0), (0.0, 1.0))
    start = (640.0, 575.0 + TOUCHING_START_PX)
    first, second = (result(ENDS[0], 2), result(ENDS[1], 0)), (result(start, 1),)
    perception = ScriptedPerception(endpoints=[free], touching=[touching], adapter_positions=ADAPTERS, inspections=[first, second])
    services = make_services(perception)
    status, board = run(services)
    assert status == Status.SUCCESS
    assert perception.inspected == [(ENDS[:2], ADAPTERS), ([start], ADAPTERS)]
    assert [r.adapter_index for r in board.get(INSPECTION)] == [2, 0, 1]
    assert events(services, "touching_end_trace") == [{"start_px": list(start), "adapter_index": 1, "ended_by": "adapter", "kept": True}]
    assert [e["name"] for e in events(services, "picture")] == [f"overlays/inspection_{k:02d}.png" for k in range(3)]


def test_a_trace_from_an_end_against_a_strand_to_an_adapter_already_reached_adds_no_cable(make_services):
    free = ENDS[:2] + ENDS[3:]
    first, second = (result(ENDS[0], 2), result(ENDS[1], 0)), (result((640.0, 590.0), 0),)
    perception = ScriptedPerception(
        endpoints=[free], touching=[TouchingEnd((640.0, 575.0), (0.0, 1.0))], adapter_positions=ADAPTERS, inspections=[first, second]
    )
    services = make_services(perception)
    status, board = run(services)
    assert status == Status.FAILURE
    assert [r.adapter_index for r in board.get(INSPECTION)] == [2, 0]
    assert "adapter 1 reached by 0 traces" in board.get(keys.FAILURE).message
    assert events(services, "touching_end_trace")[0]["kept"] is False


def test_with_every_adapter_reached_no_end_against_a_strand_is_traced(make_services):
    traced = (result(ENDS[0], 2), result(ENDS[1], 0), result(ENDS[2], 1))
    perception = ScriptedPerception(
        endpoints=[ENDS], touching=[TouchingEnd((10.0, 10.0), (1.0, 0.0))], adapter_positions=ADAPTERS, inspections=[traced]
    )
    status, _ = run(make_services(perception))
    assert status == Status.SUCCESS and len(perception.inspected) == 1


def test_two_traces_at_one_adapter_are_traced_again_by_the_other_tracer_which_can_settle_it(make_services):
    traced = (result(ENDS[0], 2), result(ENDS[1], 2), result(ENDS[2], 1))
    settled = (result(ENDS[0], 2), result(ENDS[1], 0))
    perception = ScriptedPerception(endpoints=[ENDS], adapter_positions=ADAPTERS, inspections=[traced], second_opinions=[settled])
    services = make_services(perception)
    status, board = run(services)
    assert status == Status.SUCCESS
    assert perception.inspected[1] == ([ENDS[0], ENDS[1]], ADAPTERS, "other tracer")  # only the disputed ones
    assert [r.adapter_index for r in board.get(INSPECTION)] == [2, 0, 1]
    assert [(e["cable"], e["adapter_index"]) for e in events(services, "second_opinion_trace")] == [(0, 2), (1, 0)]


def test_a_second_opinion_that_does_not_settle_the_dispute_fails_naming_what_it_found(make_services):
    traced = (result(ENDS[0], 2), result(ENDS[1], None, InspectionEnd.LOST), result(ENDS[2], 1))
    perception = ScriptedPerception(
        endpoints=[ENDS], adapter_positions=ADAPTERS, inspections=[traced], second_opinions=[(result(ENDS[1], 1),)]
    )
    services = make_services(perception)
    status, board = run(services)
    assert status == Status.FAILURE
    assert "adapter 1 reached by 2 traces" in board.get(keys.FAILURE).message


def test_an_adapter_left_unreached_is_traced_back_and_a_new_end_whose_trace_reaches_it_is_its_cable(make_services):
    free = ENDS[:2] + ENDS[3:]  # the detector misses (640, 590), and no end against a strand explains it
    first, forward = (result(ENDS[0], 2), result(ENDS[1], 0)), (result(ENDS[2], 1),)
    perception = ScriptedPerception(
        endpoints=[free], adapter_positions=ADAPTERS, inspections=[first, forward], back_traces=[(back(1, ENDS[2]),)]
    )
    services = make_services(perception)
    status, board = run(services)
    assert status == Status.SUCCESS
    assert perception.inspected[1:] == [([1], [ENDS[0], ENDS[1]], "back"), ([ENDS[2]], ADAPTERS)]
    assert [r.adapter_index for r in board.get(INSPECTION)] == [2, 0, 1]
    assert events(services, "back_trace") == [
        {
            "adapter_index": 1,
            "start_index": None,
            "never_left_adapter": False,
            "came_back": False,
            "end_px": list(ENDS[2]),
            "trace_points": 2,
        }
    ]
    assert events(services, "picture")[-1]["name"] == "overlays/inspection_02_both_ways.png"


def test_two_traces_at_one_adapter_are_settled_by_back_traces_that_each_come_to_one_of_them(make_services):
    traced = (result(ENDS[0], 2), result(ENDS[1], 2), result(ENDS[2], 1))  # the other tracer agrees: still disputed
    backs = (back(0, ENDS[1], start_index=1), back(2, ENDS[0], start_index=0))
    perception = ScriptedPerception(endpoints=[ENDS], adapter_positions=ADAPTERS, inspections=[traced], back_traces=[backs])
    services = make_services(perception)
    status, board = run(services)
    assert status == Status.SUCCESS
    assert perception.inspected[-1] == ([0, 2], [ENDS[0], ENDS[1], ENDS[2]], "back")  # the unreached and the twice-reached
    assert [r.adapter_index for r in board.get(INSPECTION)] == [2, 0, 1]
    assert board.get(INSPECTION)[1].trace_px[0].tolist() == list(ENDS[1])  # the back trace, run from the cable's end


def test_back_traces_that_do_not_agree_with_a_forward_trace_settle_nothing(make_services):
    free = ENDS[:2] + ENDS[3:]
    first = (result(ENDS[0], 2), result(ENDS[1], 0))
    backs = (back(1, ENDS[1], start_index=1), back(1, (300.0, 300.0)))  # to an undisputed start; to an end whose trace goes elsewhere
    perception = ScriptedPerception(
        endpoints=[free], adapter_positions=ADAPTERS, inspections=[first, (result((300.0, 300.0), 0),)], back_traces=[backs]
    )
    services = make_services(perception)
    status, board = run(services)
    assert status == Status.FAILURE
    assert [r.adapter_index for r in board.get(INSPECTION)] == [2, 0]
    assert "adapter 1 reached by 0 traces" in board.get(keys.FAILURE).message


def test_an_adapter_the_first_back_trace_leaves_unsettled_is_settled_both_ways_by_the_other_tracer(make_services):
    free = ENDS[:2] + ENDS[3:]
    first = (result(ENDS[0], 2), result(ENDS[1], 0))
    lost_way, other_way = (back(1, (300.0, 300.0)),), (back(1, ENDS[2]),)  # the session's tracer strays; the other comes to the end
    perception = ScriptedPerception(
        endpoints=[free],
        adapter_positions=ADAPTERS,
        inspections=[first, (result((300.0, 300.0), 0),)],
        second_opinions=[(result(ENDS[2], 1),)],  # the other tracer's forward trace from the end its back trace found
        back_traces=[lost_way, other_way],
    )
    services = make_services(perception)
    status, board = run(services)
    assert status == Status.SUCCESS
    assert perception.inspected[-2:] == [([1], [ENDS[0], ENDS[1]], "back by the other tracer"), ([ENDS[2]], ADAPTERS, "other tracer")]
    assert [r.adapter_index for r in board.get(INSPECTION)] == [2, 0, 1]
