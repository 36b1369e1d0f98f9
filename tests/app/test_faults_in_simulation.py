"""A real simulated session on a D1 scene with every fault injected often: it keeps going and ends cleanly."""

import json
from pathlib import Path

import pytest

from app.session import run_session
from behaviours.failures import SESSION_ENDING_CODES
from config import load_config

pytestmark = pytest.mark.slow

# far above a real cell's rates (config/defaults.yaml), so that a short session meets most of them
FAULTS = {
    "grasp_miss": 0.2,
    "grasp_slip": 0.3,
    "cable_shift": 0.2,
    "frame_drop": 0.15,
    "frame_late": 0.15,
    "frame_black": 0.1,
    "frame_saturated": 0.1,
    "depth_nan": 0.1,
    "command_timeout": 0.03,
    "command_failure": 0.1,
    "protective_stop": 0.1,
}
# what the tree records for each fault it meets (a cable shift leaves no failure of its own)
ANSWERS = {
    "frame_drop": "perception/frame_unavailable",
    "frame_late": "perception/frame_stale",
    "frame_black": "perception/frame_black",
    "frame_saturated": "perception/frame_saturated",
    "depth_nan": "perception/depth_nan",
    "grasp_miss": "execution/grasp_missed",
    "grasp_slip": "execution/grasp_slipped",
    "command_timeout": "execution/timeout",
    "command_failure": "execution/command_failed",
    "protective_stop": "execution/protective_stop",
}


def test_a_d1_session_under_frequent_faults_records_each_and_ends_cleanly(tmp_path):
    session = {"scene": "D1", "seed": 0, "out_dir": str(tmp_path), "max_minutes": 1.5, "snapshots": "none"}
    config = load_config(overrides={"session": session, "faults": FAULTS})
    summary = run_session(config, printer=lambda *_: None)

    folder = Path(summary.folder)
    assert json.loads((folder / "summary.json").read_text())["result"] == summary.result
    events = [json.loads(line) for line in (folder / "events.jsonl").read_text().splitlines()]
    assert events[-1]["type"] == "session_end"
    injected = [e["fault"] for e in events if e["type"] == "fault_injected"]
    failures = [f"{e['kind']}/{e['code']}" for e in events if e["type"] == "failure"]
    assert len(set(injected)) >= 5, injected  # the session met many kinds of fault
    # each fault the tree met it answered with its typed reason; the last may have come in a move the time limit stopped,
    # and a late frame is refused only after a move (before one it shows the cable as it is)
    for fault in set(injected[:-1]) & set(ANSWERS) - {"frame_late"}:
        assert ANSWERS[fault] in failures, (fault, failures)
    assert not any(f.split("/")[1] in SESSION_ENDING_CODES for f in failures)  # no fault ended the session
    assert summary.result in ("success", "time_limit/time_limit"), summary.result
    if "protective_stop" in injected and summary.result != "success":
        assert any(e["type"] == "arms_recovered" for e in events)


def test_the_adapters_stay_known_behind_a_faulty_camera():
    """The inspection's adapters come from the world, not the camera, so camera faults do not hide them."""
    import numpy as np

    from app.backends import backend_from_sim
    from hardware.sim.backend import make_sim_backend
    from hardware.sim.scenes.scene import ADAPTER_RADII
    from hardware.sim.world import SimWorld

    config = load_config(overrides={"cable": {"segments": 30}, "faults": {"frame_black": 1.0}})
    xs = np.linspace(-0.3, 0.3, 20)
    world = SimWorld.from_polylines(config, [np.column_stack([xs, np.zeros_like(xs), np.full_like(xs, config.cable.radius_m)])])
    profile = np.full(31, config.cable.radius_m)
    profile[-2:] = ADAPTER_RADII * config.cable.radius_m  # the last vertices carry the adapter, as the scene library draws it
    world.set_cable_radius_profile(0, profile)
    sim = make_sim_backend(config, world)
    faulty, plain = backend_from_sim(sim, config.faults), backend_from_sim(sim)
    assert faulty.camera is not sim.camera  # the faults are on
    ((x, y),) = faulty.adapters_px()
    assert faulty.adapters_px() == plain.adapters_px()
    end_x, end_y = sim.workspace.table_to_pixel(world.cable_points_m(0)[-1:])[0]
    assert np.hypot(x - end_x, y - end_y) < 0.03 * sim.workspace.px_per_m
