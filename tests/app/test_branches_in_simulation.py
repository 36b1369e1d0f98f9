"""Each branch of the untangling flowchart, reached by a real session in the simulated workcell.

The same perception, manipulation and tree as `make run`; only the cable is laid out so that the
first look takes the branch under test. Cables are short and coarse (80 segments) to keep each
session to a few tens of seconds; one cycle is enough to see which move the tree chose.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from app.backends import backend_from_sim
from app.session import run_session
from config import load_config
from hardware.sim.backend import make_sim_backend
from hardware.sim.world import SimWorld

pytestmark = pytest.mark.slow

SEGMENTS = 80
SETTLE_S = 0.5
DATA = Path(__file__).with_name("data")
U_LEAVING_THE_TOP_M = [(-0.15, 0.5), (-0.15, 0.0), (0.0, -0.15), (0.15, 0.0), (0.15, 0.5)]


def _polyline(xy_m) -> np.ndarray:
    xy = np.asarray(xy_m, dtype=float)
    dense = np.linspace(0.0, 1.0, 200)
    knots = np.linspace(0.0, 1.0, len(xy))
    return np.column_stack([np.interp(dense, knots, xy[:, 0]), np.interp(dense, knots, xy[:, 1])])


def _session(tmp_path, cable_m, *, max_cycles: int = 1, segments: int = SEGMENTS, **session):
    """One session on a single cable along `cable_m` (table metres: (N, 2) on the table, or (N, 3)), with its events."""
    cable_m = np.asarray(cable_m, dtype=float)
    if cable_m.shape[1] == 2:
        cable_m = np.column_stack([_polyline(cable_m), np.zeros(200)])
    length_m = float(np.sum(np.linalg.norm(np.diff(cable_m, axis=0), axis=1)))
    config = load_config(
        overrides={
            "cable": {"segments": segments, "length_m": length_m},
            "session": {"out_dir": str(tmp_path), "max_cycles": max_cycles, "snapshots": "none", **session},
        }
    )
    world = SimWorld.from_polylines(config, [cable_m])  # heights below the cable's radius are raised to it
    world.settle(SETTLE_S)
    summary = run_session(config, printer=lambda *_: None, backend=backend_from_sim(make_sim_backend(config, world)))
    events = [json.loads(line) for line in open(f"{summary.folder}/events.jsonl")]
    return summary, events


def _states(events):
    return [e for e in events if e["type"] == "state"]


def test_no_visible_endpoint_perturbs_and_looks_again(tmp_path):
    # a U whose both ends leave the top of the view: nothing to start a trace from (the paper's
    # branch: our tree's seeking a hidden end would drag one back into view first)
    summary, events = _session(tmp_path, U_LEAVING_THE_TOP_M, tree="handloom")
    endpoints = [e for e in events if e["type"] == "endpoints"]
    assert endpoints and endpoints[0]["endpoints_px"] == []
    assert [a["primitive"] for a in summary.actions] == ["perturbation"] and summary.actions[0]["ok"]
    assert not _states(events)  # the cycle looked again instead of tracing


def test_no_visible_endpoint_drags_cable_leaving_the_view_back_in_by_default(tmp_path):
    summary, events = _session(tmp_path, U_LEAVING_THE_TOP_M)
    assert [e for e in events if e["type"] == "endpoints"][0]["endpoints_px"] == []
    (action,) = summary.actions  # the no-endpoint branch's move: an exposure from where the cable leaves
    assert (action["primitive"], action["behaviour"]) == ("exposure", "Bring Exiting Cable In")
    assert action["ok"] and action["message"] == "exposure done"


def test_trace_leaving_the_view_gets_an_exposure_move(tmp_path):
    summary, events = _session(tmp_path, [(-0.25, -0.1), (0.1, 0.05), (0.7, 0.1)])
    assert _states(events)[0]["trace_end"] == "EDGE"
    assert summary.actions[0]["primitive"] == "exposure" and summary.actions[0]["ok"]


def test_trace_that_loops_back_gets_a_partial_dilation(tmp_path):
    # a D3 cable caught mid-session (benchmark seed 2000) where the learned tracer loops back in the knots
    cable_m = np.load(DATA / "retracing_cable_m.npy").astype(float)
    summary, events = _session(tmp_path, cable_m, segments=120)
    assert _states(events)[0]["trace_end"] == "RETRACE"
    moves = [e for e in events if e["type"] == "action" or (e["type"] == "failure" and e["behaviour"] != "Untangling Session")]
    # the branch is taken; in a tangle this dense it may find no graspable pair and say so, typed
    assert moves[0]["behaviour"] in ("Partial Dilation", "Escalated Partial Dilation")
    assert moves[0]["type"] == "action" or moves[0]["code"] == "no_grasp_points"


def test_knot_gets_a_cage_pinch_dilation(tmp_path):
    config = load_config(overrides={"session": {"scene": "C1", "seed": 0, "out_dir": str(tmp_path), "max_cycles": 1, "snapshots": "none"}})
    summary = run_session(config, printer=lambda *_: None)
    events = [json.loads(line) for line in open(f"{summary.folder}/events.jsonl")]
    first = _states(events)[0]
    assert first["trace_end"] == "ENDPOINT" and first["topology"]["status"] == "knotted"
    assert summary.actions[0]["primitive"] == "cage_pinch_dilation" and summary.actions[0]["ok"]


def test_unknotted_cable_is_verified_and_called_untangled(tmp_path):
    summary, events = _session(tmp_path, [(-0.3, -0.05), (-0.1, 0.1), (0.1, -0.1), (0.3, 0.05)], max_cycles=3)
    assert [a["primitive"] for a in summary.actions] == ["endpoint_separation"]
    assert summary.tree_succeeded and summary.ground_truth_unknotted and summary.result == "success"
    assert len(_states(events)) == 2  # the first look and the second look after separation
