"""The wiring hands the session's perception settings to perception unchanged."""
import pytest

import perception.state
from app.wiring import CablePerception
from config import load_config
from hardware.workspace import Workspace


@pytest.mark.parametrize("retry", [True, False])
def test_perception_settings_reach_the_estimate(monkeypatch, retry):
    config = load_config(overrides={"perception": {"tracer": "analytic", "knot_rule": "heuristic", "retrace_from_other_end": retry}})
    seen = {}
    monkeypatch.setattr(perception.state, "estimate", lambda image, start_xy, **kwargs: seen.update(kwargs))
    observation = type("Observation", (), {"image": None, "depth_m": None})()
    CablePerception(config, Workspace.from_config(config), requirements=None).estimate(observation, (1.0, 2.0), [(1.0, 2.0), (3.0, 4.0)])
    assert seen["retrace_from_other_ends"] is retry
    assert seen["method"] == "analytic" and seen["knot_rule"] == "heuristic"
    assert seen["endpoints"] == [(1.0, 2.0), (3.0, 4.0)]
