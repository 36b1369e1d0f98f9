"""The faster physics settings (4 ms steps, hard edge impedance) keep the cable what it was.

A longer step softens the cable's inextensible edges (their solref is 2 dt, MuJoCo's stiffest);
the harder edge impedance must give that back, and the tiers' knots must survive settling.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from config import load_config
from hardware.interfaces import GraspMode, GripperTarget
from hardware.sim.backend import make_sim_backend
from hardware.sim.ground_truth import ground_truth
from hardware.sim.scenes import build_scene_world, generate_scene
from hardware.sim.world import SimWorld
from hardware.workspace import Workspace

BEFORE = Path(__file__).resolve().parents[2] / "benchmarks" / "results" / "sim_speed_before.yaml"


def _straight_world(config) -> SimWorld:
    xs = np.linspace(-0.3, 0.3, 40)
    return SimWorld.from_polylines(config, [np.column_stack([xs, np.zeros_like(xs), np.full_like(xs, config.cable.radius_m)])])


def _lifted_stretch(config) -> float:
    """Longest edge over its rest length, minus 1, while one end hangs the cable from a quick lift."""
    world = _straight_world(config)
    sim = make_sim_backend(config, world)
    end = world.cable_points_m(0)[0]
    sim.robot.move(GripperTarget("left", (end[0], end[1], 0.0)))
    sim.robot.grasp("left", GraspMode.PINCH)
    sim.robot.move(GripperTarget("left", (end[0] + 0.1, end[1], 0.3)))
    rest_m = world.cable_length_m(0) / config.cable.segments
    return float(np.linalg.norm(np.diff(world.cable_points_m(0), axis=0), axis=1).max() / rest_m - 1)


def _edge_solimp(world: SimWorld) -> np.ndarray:
    flex_equalities = np.flatnonzero(world.model.eq_type == mujoco.mjtEq.mjEQ_FLEX)
    assert len(flex_equalities) == 1
    return world.model.eq_solimp[flex_equalities[0], :3]


def test_edges_carry_the_configured_impedance():
    for impedance in ((0.9, 0.95), (0.97, 0.995)):
        config = load_config(overrides={"cable": {"segments": 20}, "sim": {"edge_impedance": list(impedance)}})
        assert _edge_solimp(_straight_world(config)) == pytest.approx([*impedance, 0.001])


@pytest.mark.parametrize("impedance", [(0.95, 1.0), (0.0, 0.99)])
def test_edge_impedance_outside_zero_one_names_the_key(impedance):
    config = load_config(overrides={"cable": {"segments": 20}, "sim": {"edge_impedance": list(impedance)}})
    with pytest.raises(ValueError, match=r"sim\.edge_impedance"):
        _straight_world(config)


def test_defaults_stretch_a_lifted_cable_no_more_than_the_slower_settings_did():
    small = {"cable": {"segments": 60}}
    now = _lifted_stretch(load_config(overrides=small))
    before = _lifted_stretch(load_config(BEFORE, overrides=small))
    soft = _lifted_stretch(load_config(overrides={**small, "sim": {"edge_impedance": [0.9, 0.95]}}))
    assert now <= before * 1.05
    assert soft > 1.2 * now  # the impedance is what holds the longer step's edges: without it they stretch


@pytest.mark.slow
@pytest.mark.parametrize("tier", ["D2", "D3"])
def test_densest_tiers_keep_their_knot_through_a_full_settle_under_the_defaults(tier):
    config = load_config()
    scene = generate_scene(tier, 0, config)
    world = build_scene_world(scene, config)  # raises SceneRejected if a promise breaks
    assert ground_truth(world, Workspace.from_config(config)).cables[0].knot_name == scene.expected[0]
