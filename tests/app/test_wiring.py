"""The wiring hands the session's perception settings to perception unchanged, and refuses moves it cannot aim."""
import threading
from types import SimpleNamespace

import numpy as np
import pytest

import perception.state
from app.wiring import CableManipulation, CablePerception
from behaviours.jobs import JobFailed
from config import load_config
from hardware.workspace import Workspace


@pytest.mark.parametrize("retry", [True, False])
def test_perception_settings_reach_the_estimate(monkeypatch, retry):
    config = load_config(overrides={"perception": {"tracer": "analytic", "knot_rule": "heuristic", "retry_from_other_end": retry,
                                                    "retrace_spanning_cable_is_end": not retry},
                                    "cable": {"length_m": 2.0}})
    workspace = Workspace.from_config(config)
    seen = {}
    monkeypatch.setattr(perception.state, "estimate", lambda image, start_xy, **kwargs: seen.update(kwargs))
    observation = type("Observation", (), {"image": None, "depth_m": None})()
    CablePerception(config, workspace, requirements=None).estimate(observation, (1.0, 2.0), [(1.0, 2.0), (3.0, 4.0)])
    if retry:
        assert seen["other_end_retry"].cable_length_px == pytest.approx(2.0 * workspace.px_per_m)
    else:
        assert seen["other_end_retry"] is None
    assert seen["cable_length_px"] == pytest.approx(2.0 * workspace.px_per_m)  # a whole trace must measure it, retry or not
    assert seen["method"] == "analytic" and seen["knot_rule"] == "heuristic"
    assert seen["endpoints"] == [(1.0, 2.0), (3.0, 4.0)]
    assert seen["retrace_spanning_cable_is_end"] is (not retry)


@pytest.mark.parametrize("by_length", [False, True])
def test_a_separation_grasps_along_the_trace_only_where_the_far_end_was_found_by_length(monkeypatch, by_length):
    import manipulation
    from manipulation import PlanFailure

    seen = {}
    monkeypatch.setattr(manipulation, "plan_endpoint_separation", lambda *args, **kwargs: seen.update(kwargs) or PlanFailure("no_clearance", "stub"))
    cable = CableManipulation(load_config(), backend=SimpleNamespace(workspace=None), rng=np.random.default_rng(0), requirements=None)
    points = np.array([[10.0, 10.0], [50.0, 10.0], [90.0, 12.0]])
    state = SimpleNamespace(trace=SimpleNamespace(points=points, end=SimpleNamespace(name="ENDPOINT")), end_by_length=by_length)
    with pytest.raises(JobFailed):
        cable.separate_endpoints(observation=None, state=state, cancel=threading.Event())
    np.testing.assert_array_equal(seen["endpoints_px"], [points[0], points[-1]])
    assert (seen["trace_px"] is points) if by_length else (seen["trace_px"] is None)


def test_perturbing_skipped_cable_when_nothing_was_skipped_is_refused_by_name():
    config = load_config()
    manipulation = CableManipulation(config, backend=None, rng=np.random.default_rng(0), requirements=None)
    state = SimpleNamespace(coverage=SimpleNamespace(untraced_px=0.0, skipped_xy=None))
    with pytest.raises(JobFailed) as refused:
        manipulation.perturb_skipped(observation=None, state=state, cancel=threading.Event())
    assert refused.value.code == "nothing_skipped"


def test_a_short_trace_with_nothing_in_view_untraced_is_perturbed_beside_its_crowded_spot(monkeypatch):
    config = load_config()
    manipulation = CableManipulation(config, backend=None, rng=np.random.default_rng(0), requirements=None)
    aimed = []
    monkeypatch.setattr(manipulation, "perturb_tangle", lambda observation, state, near_px, cancel: aimed.append(near_px) or "perturbed")
    short = SimpleNamespace(coverage=SimpleNamespace(untraced_px=0.0, skipped_xy=(40.0, 50.0)))
    assert manipulation.perturb_skipped(observation=None, state=short, cancel=threading.Event()) == "perturbed"
    assert aimed == [(40.0, 50.0)]


@pytest.mark.parametrize("escalate, repeats, pull_m, wiggle", [(False, 2, 0.05, False), (True, 0, 0.05, False), (True, 2, 0.2, True)])
def test_a_repeated_partial_dilation_escalates_only_when_configured(monkeypatch, escalate, repeats, pull_m, wiggle):
    import manipulation
    from manipulation import PlanFailure

    seen = {}
    monkeypatch.setattr(manipulation, "plan_cage_pinch_dilation", lambda *args, **kwargs: seen.update(kwargs) or PlanFailure("no_clearance", "stub"))
    config = load_config(overrides={"session": {"escalate_repeated_dilations": escalate, "partial_dilation_near_knot": False}})
    cable = CableManipulation(config, backend=SimpleNamespace(workspace=None), rng=np.random.default_rng(0), requirements=None)
    state = SimpleNamespace(grasp=SimpleNamespace(pinch_px=(10.0, 10.0), cage_px=(40.0, 10.0)), trace=SimpleNamespace(points=np.zeros((5, 2))))
    with pytest.raises(JobFailed):
        cable.dilate(None, state, True, repeats, threading.Event())
    assert seen["partial"] is True
    assert seen["partial_pull_m"] == pytest.approx(pull_m) and seen["wiggle"] is wiggle


@pytest.mark.parametrize("near_knot, partial, grasped", [(True, True, "near"), (False, True, "state"), (True, False, "state")])
def test_only_a_partial_dilation_grasps_next_to_the_knot_and_only_when_configured(monkeypatch, near_knot, partial, grasped):
    import importlib

    import manipulation
    import perception.endpoints
    from manipulation import PlanFailure

    seen = {}
    monkeypatch.setattr(manipulation, "plan_cage_pinch_dilation", lambda *args, **kwargs: seen.update(kwargs) or PlanFailure("no_clearance", "stub"))
    monkeypatch.setattr(perception.endpoints, "cable_mask", lambda image: None)
    near = SimpleNamespace(pinch_px=(1.0, 2.0), cage_px=(3.0, 4.0))
    grasp_points_module = importlib.import_module("perception.state.grasp_points")  # the package's attribute of that name is the function
    monkeypatch.setattr(grasp_points_module, "near_knot_grasp_points", lambda state, mask, requirements: near)
    config = load_config(overrides={"session": {"partial_dilation_near_knot": near_knot}})
    cable = CableManipulation(config, backend=SimpleNamespace(workspace=None), rng=np.random.default_rng(0), requirements=None)
    state = SimpleNamespace(grasp=SimpleNamespace(pinch_px=(10.0, 10.0), cage_px=(40.0, 10.0)), trace=SimpleNamespace(points=np.zeros((5, 2))))
    with pytest.raises(JobFailed):
        cable.dilate(SimpleNamespace(image=None), state, partial, 0, threading.Event())
    expected = near if grasped == "near" else state.grasp
    assert (seen["pinch_px"], seen["cage_px"]) == (expected.pinch_px, expected.cage_px)


@pytest.mark.parametrize(
    "seek, exposure_plans, pull_plans, expected",
    [(True, True, True, "exposure"), (True, False, True, "pull"), (True, False, False, "anywhere"), (False, True, True, "anywhere")],
)
def test_a_look_with_no_endpoint_seeks_a_hidden_end_only_when_configured(monkeypatch, seek, exposure_plans, pull_plans, expected):
    import manipulation
    import perception.endpoints
    from manipulation import PlanFailure
    from perception.endpoints import TouchingEnd

    end = TouchingEnd((50.0, 60.0), (0.0, 1.0))
    monkeypatch.setattr(perception.endpoints, "detect_cable_exits", lambda image: ((3.0, 25.0),))
    monkeypatch.setattr(perception.endpoints, "detect_touching_ends", lambda image: (end,))
    asked = []

    def planner(name, plans):
        return lambda observation, workspace, **kwargs: asked.append((name, kwargs)) or (name if plans else PlanFailure("unreachable", "stub"))

    monkeypatch.setattr(manipulation, "plan_exposure", planner("exposure", exposure_plans))
    monkeypatch.setattr(manipulation, "plan_touching_end_pull", planner("pull", pull_plans))
    monkeypatch.setattr(manipulation, "plan_perturbation", lambda observation, workspace, **kwargs: "anywhere")
    config = load_config(overrides={"session": {"seek_hidden_endpoints": seek}})
    cable = CableManipulation(config, backend=SimpleNamespace(workspace=None), rng=np.random.default_rng(0), requirements=None)
    monkeypatch.setattr(cable, "_any_cable_pixel", lambda observation: (1.0, 2.0))
    monkeypatch.setattr(cable, "_run", lambda plan, cancel: plan)
    assert cable.perturb(SimpleNamespace(image=None), None, threading.Event()) == expected
    if seek:
        assert asked[0] == ("exposure", {"exit_px": (3.0, 25.0), "robot_config": config.robot})
    if seek and not exposure_plans:
        assert asked[1] == ("pull", {"end_px": end.xy, "stem_direction": end.stem_direction, "robot_config": config.robot})
    assert seek or asked == []
