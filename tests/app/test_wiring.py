"""The wiring hands the session's settings and the behaviour's choices to perception and planning unchanged."""

import threading
from types import SimpleNamespace

import numpy as np
import pytest

import perception.state
from app.wiring import CableManipulation, CablePerception
from behaviours.jobs import JobFailed
from behaviours.services import SessionClock
from config import load_config
from hardware.workspace import Workspace


@pytest.mark.parametrize("retry", [True, False])
def test_perception_settings_and_the_trees_rules_reach_the_estimate(monkeypatch, retry):
    config = load_config(overrides={"perception": {"tracer": "analytic", "step_px": 9.0, "max_steps": 321}, "cable": {"length_m": 2.0}})
    workspace = Workspace.from_config(config)
    seen = {}
    monkeypatch.setattr(perception.state, "estimate", lambda image, start_xy, **kwargs: seen.update(kwargs))
    observation = SimpleNamespace(image=None, depth_m=None)
    CablePerception(config, workspace, requirements=None).estimate(
        observation, (1.0, 2.0), [(1.0, 2.0), (3.0, 4.0)], knot_rule="heuristic", retry_from_other_end=retry
    )
    if retry:
        assert seen["other_end_retry"].cable_length_px == pytest.approx(2.0 * workspace.px_per_m)
    else:
        assert seen["other_end_retry"] is None
    assert seen["cable_length_px"] == pytest.approx(2.0 * workspace.px_per_m)  # a whole trace must measure it, retry or not
    assert seen["method"] == "analytic" and seen["knot_rule"] == "heuristic"
    assert (seen["step_px"], seen["max_steps"]) == (9.0, 321)
    assert seen["endpoints"] == [(1.0, 2.0), (3.0, 4.0)]


def _stub_planner(monkeypatch, name):
    import manipulation
    from manipulation import PlanFailure

    seen = {}
    monkeypatch.setattr(manipulation, name, lambda *args, **kwargs: seen.update(kwargs) or PlanFailure("no_clearance", "stub"))
    return seen


def _manipulation(config=None):
    config = config or load_config()
    return CableManipulation(
        config,
        backend=SimpleNamespace(workspace=None),
        rng=np.random.default_rng(0),
        requirements=None,
        clock=SessionClock(SimpleNamespace(robot_seconds=0.0), config.compute_costs),
    )


@pytest.mark.parametrize("end, by_length", [("ENDPOINT", False), ("RETRACE", True)])
def test_a_separation_grasps_along_the_trace_only_where_the_far_end_was_found_by_length(monkeypatch, end, by_length):
    seen = _stub_planner(monkeypatch, "plan_endpoint_separation")
    points = np.array([[10.0, 10.0], [50.0, 10.0], [90.0, 12.0]])
    state = SimpleNamespace(trace=SimpleNamespace(points=points, end=SimpleNamespace(name=end)), end_by_length=by_length)
    with pytest.raises(JobFailed) as refused:
        _manipulation().separate_endpoints(observation=None, state=state, cancel=threading.Event())
    assert refused.value.code == "no_clearance"  # the stub planner's refusal, not a precondition
    np.testing.assert_array_equal(seen["endpoints_px"], [points[0], points[-1]])
    assert (seen["trace_px"] is points) if by_length else (seen["trace_px"] is None)


def test_a_separation_from_a_trace_that_reached_no_end_is_refused_by_name():
    state = SimpleNamespace(trace=SimpleNamespace(points=np.zeros((3, 2)), end=SimpleNamespace(name="RETRACE")), end_by_length=False)
    with pytest.raises(JobFailed) as refused:
        _manipulation().separate_endpoints(observation=None, state=state, cancel=threading.Event())
    assert refused.value.code == "one_endpoint"


@pytest.mark.parametrize("pull_m, wiggle", [(0.05, False), (0.2, True)])
def test_a_dilation_pulls_as_far_and_wiggles_as_the_behaviour_asks(monkeypatch, pull_m, wiggle):
    seen = _stub_planner(monkeypatch, "plan_cage_pinch_dilation")
    state = SimpleNamespace(
        grasp=SimpleNamespace(pinch_px=(10.0, 10.0), cage_px=(40.0, 10.0)), trace=SimpleNamespace(points=np.zeros((5, 2)))
    )
    with pytest.raises(JobFailed):
        _manipulation().dilate(None, state, partial=True, near_knot=False, partial_pull_m=pull_m, wiggle=wiggle, cancel=threading.Event())
    assert seen["partial"] is True
    assert seen["partial_pull_m"] == pytest.approx(pull_m) and seen["wiggle"] is wiggle


@pytest.mark.parametrize("near_knot, partial, grasped", [(True, True, "near"), (False, True, "state"), (True, False, "state")])
def test_only_a_partial_dilation_asked_to_grasps_next_to_the_knot(monkeypatch, near_knot, partial, grasped):
    import importlib

    import perception.endpoints

    seen = _stub_planner(monkeypatch, "plan_cage_pinch_dilation")
    monkeypatch.setattr(perception.endpoints, "cable_mask", lambda image: None)
    near = SimpleNamespace(pinch_px=(1.0, 2.0), cage_px=(3.0, 4.0))
    grasp_points_module = importlib.import_module("perception.state.grasp_points")  # the package's attribute of that name is the function
    monkeypatch.setattr(grasp_points_module, "near_knot_grasp_points", lambda state, mask, requirements: near)
    state = SimpleNamespace(
        grasp=SimpleNamespace(pinch_px=(10.0, 10.0), cage_px=(40.0, 10.0)), trace=SimpleNamespace(points=np.zeros((5, 2)))
    )
    with pytest.raises(JobFailed):
        _manipulation().dilate(
            SimpleNamespace(image=None),
            state,
            partial=partial,
            near_knot=near_knot,
            partial_pull_m=0.05,
            wiggle=False,
            cancel=threading.Event(),
        )
    expected = near if grasped == "near" else state.grasp
    assert (seen["pinch_px"], seen["cage_px"]) == (expected.pinch_px, expected.cage_px)


def test_a_full_dilation_without_grasp_points_is_refused_by_name():
    state = SimpleNamespace(grasp=None, trace=SimpleNamespace(points=np.zeros((5, 2))))
    with pytest.raises(JobFailed) as refused:
        _manipulation().dilate(None, state, partial=False, near_knot=False, partial_pull_m=0.05, wiggle=False, cancel=threading.Event())
    assert refused.value.code == "no_grasp_points"


def test_perturbing_anywhere_with_no_cable_in_view_is_refused_by_name():
    with pytest.raises(JobFailed) as refused:
        _manipulation().perturb_anywhere(SimpleNamespace(image=np.zeros((40, 60), np.uint8)), threading.Event())
    assert refused.value.code == "no_cable"


def test_an_end_pull_is_planned_from_the_end_and_its_own_cables_direction(monkeypatch):
    from perception.endpoints import TouchingEnd

    seen = _stub_planner(monkeypatch, "plan_touching_end_pull")
    end = TouchingEnd((50.0, 60.0), (0.0, 1.0))
    with pytest.raises(JobFailed):
        _manipulation().pull_end_off_strand(None, end, threading.Event())
    assert (seen["end_px"], seen["stem_direction"]) == (end.xy, end.stem_direction)


@pytest.mark.parametrize(("tracer", "other"), [("learned", "analytic"), ("analytic", "learned")])
def test_an_inspection_runs_the_sessions_tracer_and_a_second_opinion_the_other_one(monkeypatch, tracer, other):
    import perception.inspection

    config = load_config(overrides={"perception": {"tracer": tracer}})
    methods = []
    monkeypatch.setattr(perception.inspection, "inspect_cables", lambda image, starts, adapters, **kwargs: methods.append(kwargs["method"]))
    perception_service = CablePerception(config, Workspace.from_config(config), requirements=None)
    observation = SimpleNamespace(image=None, depth_m=None)
    perception_service.inspect(observation, [(1.0, 2.0)], [(300.0, 300.0)])
    perception_service.inspect(observation, [(1.0, 2.0)], [(300.0, 300.0)], other_tracer=True)
    assert methods == [tracer, other]
