"""Every configuration value reaches the code that uses it: changing it changes what the system does.

Each test loads the config with `load_config(overrides=...)`, builds what the app builds from it
(the simulated world, its camera and robot, a plan, the YuMi backend over the recording stand-ins
of tests/hardware/test_yumi.py, the session's services and tree) and shows the effect of two
values. Scenes are small: a straight or bent cable of 20 segments, a few tenths of a simulated
second.

The perception and session tests go through `app.wiring.make_services`, `app.session.run_session`
and the tree factories, and `perception.tracing.trace(..., step_px=, max_steps=)`.
"""

from __future__ import annotations

import copy
import importlib.util
import json
import sys
import time
from functools import partial
from pathlib import Path

import mujoco
import numpy as np
import pytest

from config import load_config
from hardware.interfaces import ArmCollision, GraspMode, GripperTarget, MotionTimeout, OutsideWorkspace, UnreachableTarget
from hardware.sim.backend import make_sim_backend
from hardware.sim.world import SimWorld
from hardware.workspace import Workspace

TESTS = Path(__file__).resolve().parents[1]
SMALL = {"cable": {"segments": 20}}  # 20 segments: each test's world builds and steps in milliseconds


def config_with(overrides: dict | None = None, *, base: dict = SMALL):
    merged = copy.deepcopy(base)
    for section, values in (overrides or {}).items():
        merged.setdefault(section, {}).update(values)
    return load_config(overrides=merged)


def _load_test_module(relative: str, name: str):
    """A helper module of another test folder (its stand-ins), loaded by path: no package needed."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, TESTS / relative)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def straight_world(config, *, x=(-0.3, 0.3), y=0.0, z=None) -> SimWorld:
    """A straight cable along x, lying on the table unless `z` lifts it."""
    xs = np.linspace(*x, 20)
    height = config.cable.radius_m if z is None else z
    return SimWorld.from_polylines(config, [np.column_stack([xs, np.full_like(xs, y), np.full_like(xs, height)])])


def bent_world(config) -> SimWorld:
    """A half circle of 12 cm radius on the table: the cable's elasticity straightens it."""
    t = np.linspace(0.0, np.pi, 40)
    r = 0.12
    return SimWorld.from_polylines(config, [np.column_stack([r * np.cos(t), r * np.sin(t), np.full_like(t, config.cable.radius_m)])])


def straightening_m(config, seconds: float = 0.3) -> float:
    """How much farther apart the bent cable's ends are after `seconds` of free simulation."""
    world = bent_world(config)
    before = world.cable_points_m(0)
    world.step(seconds)
    after = world.cable_points_m(0)
    return float(np.linalg.norm(after[0] - after[-1]) - np.linalg.norm(before[0] - before[-1]))


def capture(config, world=None, seed: int = 0):
    sim = make_sim_backend(config, world or straight_world(config), seed=seed)
    return sim, sim.camera.capture()


def centre_row(observation) -> np.ndarray:
    """The image row through the straight cable's centreline (y = 0 in the table frame)."""
    return observation.image[int(round(observation.intrinsics.cy_px))].astype(float)


def cable_columns(observation, threshold: float = 80.0) -> int:
    return int((centre_row(observation) > threshold).sum())


def total_mass_kg(world: SimWorld) -> float:
    return float(sum(world.model.body_mass[world.vertex_body_id(0, v)] for v in range(world.config.cable.segments + 1)))


def one_move_plan(config, *targets: GripperTarget):
    from manipulation import Plan, Waypoint

    return Plan("test_move", (Waypoint(tuple(targets), "move"),), Workspace.from_config(config), config.robot)


def plan_problem(config, *targets: GripperTarget):
    """The PlanFailure reason of moving to `targets` under `config`'s workspace and robot, or None."""
    from manipulation import validate

    plan = one_move_plan(config, *targets)
    failure = validate(plan, plan.workspace, config.robot)
    return None if failure is None else failure.reason


# -- cable -------------------------------------------------------------------------------------
def test_cable_values_reach_the_scene_and_the_simulated_cable():
    from hardware.sim.scenes import generate_scene

    # length_m: the scene library lays out a cable of that length (single-cable tiers)
    for length_m in (2.0, 2.6):
        scene = generate_scene("D1", 0, load_config(overrides={"cable": {"length_m": length_m}}))
        laid_m = float(np.linalg.norm(np.diff(scene.cables_m[0], axis=0), axis=1).sum())
        assert laid_m == pytest.approx(length_m, rel=0.01)

    # mass_kg / length_m: the simulated cable's mass per metre
    reference = total_mass_kg(straight_world(config_with()))  # 0.6 m of the default 0.09 kg per 3 m
    assert reference == pytest.approx(0.09 * 0.6 / 3.0, rel=0.02)
    assert total_mass_kg(straight_world(config_with({"cable": {"mass_kg": 0.18}}))) == pytest.approx(2 * reference, rel=1e-6)
    assert total_mass_kg(straight_world(config_with({"cable": {"length_m": 1.5}}))) == pytest.approx(2 * reference, rel=1e-6)

    # segments: the simulated vertex chain
    for segments in (12, 30):
        assert straight_world(config_with({"cable": {"segments": segments}})).cable_points_m(0).shape == (segments + 1, 3)

    # radius_m: the cable lies one radius up, and the camera sees it as wide as it is
    widths = {}
    for radius_m in (0.003, 0.006):
        config = config_with({"cable": {"radius_m": radius_m}, "appearance": {"noise_sd": 0.0, "blur_sigma_px": 0.0}})
        world = straight_world(config, z=0.0)
        assert world.cable_points_m(0)[:, 2] == pytest.approx(radius_m)
        sim, observation = capture(config, world)
        column = observation.image[:, int(round(observation.intrinsics.cx_px))].astype(float)
        widths[radius_m] = int((column > 80.0).sum())
        assert widths[radius_m] == pytest.approx(2 * radius_m * sim.workspace.px_per_m, abs=2.0)
    assert widths[0.006] > widths[0.003] + 4


def test_cable_stiffness_damping_and_friction_change_how_a_bent_cable_moves():
    soft, stiff = (straightening_m(config_with({"cable": {"young_pa": y}})) for y in (3.0e5, 3.0e6))
    assert stiff > 2 * soft > 0
    undamped, damped = (straightening_m(config_with({"cable": {"damping": d}})) for d in (0.0, 1.0))
    assert undamped > 2 * damped > 0
    slippery, grippy = (straightening_m(config_with({"cable": {"friction": f}})) for f in (0.0, 2.0))
    assert slippery > 2 * grippy > 0


# -- sim ---------------------------------------------------------------------------------------
def test_sim_values_reach_the_world():
    # timestep_s: one physics step of the world
    for timestep_s in (0.001, 0.003):
        world = straight_world(config_with({"sim": {"timestep_s": timestep_s}}))
        assert world.timestep_s == pytest.approx(timestep_s)
        world.step(world.timestep_s)
        assert world.sim_time_s == pytest.approx(timestep_s)
        world.step(0.01)  # whole steps: 10 of 1 ms, or 3 of 3 ms
        assert world.sim_time_s == pytest.approx(timestep_s + round(0.01 / timestep_s) * timestep_s)

    # settle_s: how long a falling cable is left to settle (both below the earliest early stop)
    for settle_s in (0.05, 0.15):
        world = straight_world(config_with({"sim": {"settle_s": settle_s}}), z=0.3)
        assert world.settle() == pytest.approx(settle_s, abs=world.timestep_s)

    # table_size_m: a cable lying 0.65-0.85 m out stays on a 1.8 m table and falls off a 1.2 m one
    heights = {}
    for width_m in (1.8, 1.2):
        world = straight_world(config_with({"sim": {"table_size_m": [width_m, 1.4]}}), x=(0.65, 0.85))
        world.step(0.3)
        heights[width_m] = float(world.cable_points_m(0)[:, 2].mean())
    assert heights[1.8] == pytest.approx(config_with().cable.radius_m, abs=0.002)
    assert heights[1.2] < -0.05

    # edge_impedance: the solimp of the cable's edge equality (tests/hardware/test_sim_speed_settings.py: its effect)
    for impedance in ((0.9, 0.95), (0.97, 0.995)):
        world = straight_world(config_with({"sim": {"edge_impedance": list(impedance)}}))
        assert world.model.eq_solimp[world.model.eq_type == mujoco.mjtEq.mjEQ_FLEX][0, :2] == pytest.approx(impedance)


# -- appearance --------------------------------------------------------------------------------
QUIET = {"noise_sd": 0.0, "blur_sigma_px": 0.0}


def test_appearance_values_reach_the_rendered_image():
    def look(**values):
        return capture(config_with({"appearance": {**QUIET, **values}}))[1]

    # cable_brightness: the lit cable's grey level
    dim, bright = (centre_row(look(cable_brightness=b)).max() for b in (120.0, 225.0))
    assert bright / dim == pytest.approx(225.0 / 120.0, rel=0.03)

    # background_brightness: the table's grey level
    for background in (18.0, 60.0):
        assert np.median(look(background_brightness=background).image[:50, :50]) == background

    # texture and braid_period_px: a braid modulates the brightness along the cable with its period
    def along_cable(observation):
        row = centre_row(observation)
        columns = np.flatnonzero(row > 80.0)
        return row[columns[10] : columns[-10]]

    assert along_cable(look(texture="smooth")).std() < 1.0
    for period_px in (7.0, 14.0):
        signal = along_cable(look(texture="braided", braid_period_px=period_px))
        assert signal.std() > 5.0
        spectrum = np.abs(np.fft.rfft(signal - signal.mean()))
        frequencies = np.fft.rfftfreq(len(signal))
        assert 1.0 / frequencies[np.argmax(spectrum)] == pytest.approx(period_px, rel=0.1)

    # noise_sd: the sensor noise on the table
    for noise_sd in (0.0, 6.0):
        table = look(noise_sd=noise_sd).image[:100, :100].astype(float)
        assert table.std() == pytest.approx(noise_sd, abs=0.3)

    # blur_sigma_px: how sharp the cable's edges are
    def steepest_edge(observation):
        column = observation.image[:, int(round(observation.intrinsics.cx_px))].astype(float)
        return np.abs(np.diff(column)).max()

    assert steepest_edge(look(blur_sigma_px=0.0)) > 1.5 * steepest_edge(look(blur_sigma_px=2.0))


# -- camera ------------------------------------------------------------------------------------
def test_camera_values_reach_the_observation():
    # width_px, height_px: the image and depth shape
    for width, height in ((640, 480), (320, 200)):
        _, observation = capture(config_with({"camera": {"width_px": width, "height_px": height, "focal_px": float(width)}}))
        assert observation.image.shape == observation.depth_m.shape == (height, width)
        assert (observation.intrinsics.width_px, observation.intrinsics.height_px) == (width, height)

    # focal_px and height_above_table_m: how many pixels the 0.6 m cable spans, and the table's depth
    def span_and_table_depth(**camera):
        _, observation = capture(config_with({"camera": camera, "appearance": QUIET}))
        return cable_columns(observation), float(np.median(observation.depth_m[:50, :50]))

    across_m = 0.6 + 2 * config_with().cable.radius_m  # the drawn cable, end caps included
    span, depth = span_and_table_depth()
    assert span == pytest.approx(across_m * 1032.0, abs=4) and depth == pytest.approx(1.0, abs=0.001)
    span, _ = span_and_table_depth(focal_px=516.0)
    assert span == pytest.approx(across_m * 516.0, abs=4)
    span, depth = span_and_table_depth(height_above_table_m=2.0)
    assert span == pytest.approx(across_m * 1032.0 / 2.0, abs=4) and depth == pytest.approx(2.0, abs=0.001)

    # depth_noise_sd_m: the noise on the depth image
    for sd_m in (0.0005, 0.005):
        _, observation = capture(config_with({"camera": {"depth_noise_sd_m": sd_m}}))
        assert float(observation.depth_m[:100, :100].std()) == pytest.approx(sd_m, rel=0.05)


# -- workspace ---------------------------------------------------------------------------------
def test_workspace_values_bound_what_a_plan_and_the_robot_may_reach():
    # visible_size_m: x = 0.45 m lies inside a 1.0 m wide workspace, not inside a 0.8 m one
    far_right = GripperTarget("right", (0.45, 0.0, 0.1))
    assert plan_problem(config_with(), far_right) is None
    narrow = config_with({"workspace": {"visible_size_m": [0.8, 0.75]}})
    assert plan_problem(narrow, far_right) == "outside_workspace"
    sim = make_sim_backend(narrow, straight_world(narrow))
    with pytest.raises(OutsideWorkspace):
        sim.robot.move(far_right)
    assert sim.robot.robot_seconds == 0.0  # refused before any motion

    # reach_margin_m: 0.94 m from the left base is in reach, less a 10 cm margin it is not
    stretched = GripperTarget("left", (0.3, 0.2, 0.05))
    assert plan_problem(config_with(), stretched) is None
    assert plan_problem(config_with({"workspace": {"reach_margin_m": 0.1}}), stretched) == "unreachable"

    # min_height_m and max_height_m: the heights a gripper may go to
    low, high = GripperTarget("left", (-0.1, 0.0, 0.005)), GripperTarget("left", (-0.1, 0.0, 0.3))
    assert plan_problem(config_with(), low) is None and plan_problem(config_with(), high) is None
    assert plan_problem(config_with({"workspace": {"min_height_m": 0.02}}), low) == "outside_workspace"
    assert plan_problem(config_with({"workspace": {"max_height_m": 0.2}}), high) == "outside_workspace"


# -- robot -------------------------------------------------------------------------------------
def straight_cable_sim(overrides: dict | None = None):
    config = config_with(overrides)
    return config, make_sim_backend(config, straight_world(config))


def test_robot_speed_timeout_and_grasp_time_reach_the_simulated_robot():
    into_view = GripperTarget("right", (0.2, -0.35, 0.1))  # 0.25 m from where the right gripper parks

    # speed_m_per_s: a 0.2 m move takes distance / speed of robot time
    for speed in (0.2, 0.4):
        _, sim = straight_cable_sim({"robot": {"speed_m_per_s": speed}})
        sim.robot.move(into_view)
        before = sim.robot.robot_seconds
        sim.robot.move(GripperTarget("right", (0.2, -0.15, 0.1)))
        assert sim.robot.robot_seconds - before == pytest.approx(0.2 / speed, abs=sim.world.timestep_s)

    # motion_timeout_s: a 1.33 s move (0.4 m at 0.3 m/s) is refused under a 1 s limit, made under 2 s
    target = GripperTarget("right", (0.2, 0.05, 0.1))
    _, sim = straight_cable_sim({"robot": {"motion_timeout_s": 1.0}})
    sim.robot.move(into_view)
    with pytest.raises(MotionTimeout):
        sim.robot.move(target)
    _, sim = straight_cable_sim({"robot": {"motion_timeout_s": 2.0}})
    sim.robot.move(into_view)
    before = sim.robot.robot_seconds
    sim.robot.move(target)
    assert sim.robot.robot_seconds - before == pytest.approx(0.4 / 0.3, abs=sim.world.timestep_s)

    # grasp_seconds: closing the fingers on the cable takes that long
    for grasp_s in (0.3, 1.2):
        _, sim = straight_cable_sim({"robot": {"grasp_seconds": grasp_s}})
        sim.robot.move(GripperTarget("left", (-0.1, 0.0, 0.004)))
        before = sim.robot.robot_seconds
        sim.robot.grasp("left", GraspMode.PINCH)
        assert sim.robot.robot_seconds - before == pytest.approx(grasp_s)


def test_robot_geometry_reaches_the_workcell_and_the_plans():
    # left_base_m, right_base_m, lift_height_m: where the grippers park (above their bases)
    config, sim = straight_cable_sim({"robot": {"left_base_m": [-0.3, -0.5], "right_base_m": [0.25, -0.55], "lift_height_m": 0.15}})
    np.testing.assert_allclose(sim.robot.gripper_position_m("left"), (-0.3, -0.5, 0.15))
    np.testing.assert_allclose(sim.robot.gripper_position_m("right"), (0.25, -0.55, 0.15))

    # left_base_m / right_base_m: which targets each arm reaches
    left_corner, right_corner = GripperTarget("left", (-0.45, 0.3, 0.05)), GripperTarget("right", (0.45, 0.3, 0.05))
    assert plan_problem(config_with(), left_corner) is None and plan_problem(config_with(), right_corner) is None
    assert plan_problem(config_with({"robot": {"left_base_m": [0.4, -0.6]}}), left_corner) == "unreachable"
    assert plan_problem(config_with({"robot": {"right_base_m": [-0.4, -0.6]}}), right_corner) == "unreachable"

    # reach_m and lift_height_m: a pick-and-place plan from the camera's view of the cable
    from manipulation import Plan, plan_pick_and_place

    def pick_and_place(overrides):
        config, sim = straight_cable_sim(overrides)
        observation = sim.camera.capture()
        pick_px, place_px = sim.workspace.table_to_pixel(np.array([[0.1, 0.0, 0.0], [0.2, 0.2, 0.0]]))
        return plan_pick_and_place(observation, sim.workspace, pick_px=pick_px, place_px=place_px, robot_config=config.robot)

    for lift_m in (0.05, 0.15):
        plan = pick_and_place({"robot": {"lift_height_m": lift_m}})
        assert isinstance(plan, Plan)
        approach, descend = plan.steps[0].targets[0], plan.steps[1].targets[0]
        assert approach.position_m[2] - descend.position_m[2] == pytest.approx(lift_m)
    refused = pick_and_place({"robot": {"reach_m": 0.7}})  # the place point is 0.8-0.9 m from either base
    assert not isinstance(refused, Plan) and refused.reason == "unreachable"

    # min_arm_separation_m: grippers ending 8 cm apart may move with a 6 cm minimum, not with 10 cm
    together = {"left": GripperTarget("left", (-0.04, 0.0, 0.1)), "right": GripperTarget("right", (0.04, 0.0, 0.1))}
    _, sim = straight_cable_sim({"robot": {"min_arm_separation_m": 0.1}})
    with pytest.raises(ArmCollision):
        sim.robot.move(together)
    assert plan_problem(config_with({"robot": {"min_arm_separation_m": 0.1}}), *together.values()) == "arm_collision"
    _, sim = straight_cable_sim({"robot": {"min_arm_separation_m": 0.06}})
    sim.robot.move(together)
    np.testing.assert_allclose(sim.robot.gripper_position_m("right"), (0.04, 0.0, 0.1))


def test_robot_reach_refuses_the_simulated_robots_motion():
    target = GripperTarget("left", (0.3, 0.2, 0.05))  # 0.94 m from the left base
    _, sim = straight_cable_sim({"robot": {"reach_m": 0.9}})
    with pytest.raises(UnreachableTarget):
        sim.robot.move(target)
    _, sim = straight_cable_sim({"robot": {"reach_m": 1.0}})
    sim.robot.move(target)
    np.testing.assert_allclose(sim.robot.gripper_position_m("left"), target.position_m)


# -- faults ------------------------------------------------------------------------------------
def faulty_backend(overrides: dict, seed: int = 0):
    """The session backend `app.backends.backend_from_sim` makes of the straight-cable workcell under these `faults:` values."""
    from app.backends import backend_from_sim

    config = config_with({"faults": overrides, "session": {"seed": seed}})
    backend = backend_from_sim(make_sim_backend(config, straight_world(config)), config.faults, config.session.seed)
    return config, backend


def faults_met(backend, calls) -> list[str]:
    from hardware.interfaces import HardwareError

    for call in calls:
        try:
            call()
        except HardwareError:
            pass
    return [] if backend.faults is None else [fault.fault for fault in backend.faults.faults]


def test_fault_rates_reach_the_simulated_camera():
    from hardware.sim.faults import CAMERA_FAULTS

    for name in CAMERA_FAULTS:
        met = {}
        for rate in (0.0, 1.0):
            _, backend = faulty_backend({name: rate})
            move_away = partial(backend.robot.move, GripperTarget("right", (0.1, 0.1, 0.1)))
            met[rate] = faults_met(backend, [backend.camera.capture, move_away, backend.camera.capture])
        assert met == {0.0: [], 1.0: [name] * (1 if name == "frame_late" else 2)}, name  # the first frame is never late


def test_fault_rates_reach_the_simulated_robot():
    on_cable, above = GripperTarget("right", (0.1, 0.0, 0.0)), GripperTarget("right", (0.1, 0.0, 0.1))
    for name in ("command_failure", "command_timeout", "protective_stop", "grasp_slip", "grasp_miss", "cable_shift"):
        met = {}
        for rate in (0.0, 1.0):
            _, backend = faulty_backend({name: rate})
            robot = backend.robot if backend.faults is None else backend.robot.inner
            robot.move(on_cable)  # onto the cable, fault-free
            met[rate] = faults_met(backend, [partial(backend.robot.grasp, "right", GraspMode.PINCH), partial(backend.robot.move, above)])
        assert met == {0.0: [], 1.0: [name]}, name


def test_cable_shift_max_and_the_session_seed_reach_the_injected_faults():
    shifts = {}
    for max_m in (0.001, 0.05):
        config, backend = faulty_backend({"cable_shift": 1.0, "cable_shift_max_m": max_m})
        backend.robot.inner.move(GripperTarget("right", (0.1, 0.0, 0.0)))
        before = backend.robot.world.cable_points_m(0)[0].copy()
        faults_met(backend, [partial(backend.robot.grasp, "right", GraspMode.CAGE)])
        shifts[max_m] = float(np.linalg.norm((backend.robot.world.cable_points_m(0)[0] - before)[:2]))
    assert 0.0 < shifts[0.001] <= 0.0011 < shifts[0.05] <= 0.0501

    def drops(seed: int) -> list[bool]:
        _, backend = faulty_backend({"frame_drop": 0.5}, seed=seed)
        dropped = []
        for _ in range(12):
            before = len(backend.faults.faults)
            faults_met(backend, [backend.camera.capture])
            dropped.append(len(backend.faults.faults) > before)
        return dropped

    assert drops(0) == drops(0) and drops(0) != drops(1)


def test_the_session_records_each_injected_fault(tmp_path):
    from app.backends import backend_from_sim
    from app.session import run_session

    session = {"out_dir": str(tmp_path), "max_minutes": 0.02, "max_cycles": 2, "snapshots": "none"}
    config = config_with({"session": session, "faults": {"frame_black": 1.0}, "perception": {"tracer": "analytic"}})
    sim = make_sim_backend(config, straight_world(config), seed=config.session.seed)
    summary = run_session(config, printer=lambda line: None, backend=backend_from_sim(sim, config.faults, config.session.seed))
    events = [json.loads(line) for line in (Path(summary.folder) / "events.jsonl").read_text().splitlines()]
    assert [e["fault"] for e in events if e["type"] == "fault_injected"] == ["frame_black"] * 6  # 3 pictures a cycle, 2 cycles
    assert summary.result == "cycle_limit/max_cycles"


# -- yumi --------------------------------------------------------------------------------------
# The yumi section's keys are shown reaching the controller in tests/hardware/test_yumi_config.py (against a
# stand-in RWS controller) and the camera in tests/hardware/test_yumi_camera.py (against a stand-in camera).


def test_yumi_camera_pose_must_put_the_table_origin_under_the_camera():
    from hardware.yumi import make_yumi_backend

    with pytest.raises(ValueError, match="table_from_camera_xyz_m"):
        make_yumi_backend(load_config(overrides={"yumi": {"table_from_camera_xyz_m": [0.1, 0.0, 1.0]}}))


# -- perception (the tracer's step and budget: perception.tracing.trace and app wiring) ---------
def rendered_straight_cable(config):
    """The sim camera's image of the straight 0.6 m cable, and its left end in pixels."""
    sim, observation = capture(config)
    left_end_px = sim.workspace.table_to_pixel(sim.world.cable_points_m(0)[:1])[0]
    return sim, observation, left_end_px


def spacing_px(points: np.ndarray) -> float:
    return float(np.median(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def test_perception_step_and_budget_reach_the_tracer():
    from perception.tracing import FINISHED, trace

    _, observation, start = rendered_straight_cable(config_with())
    for step_px in (8.0, 20.0):
        result = trace(observation.image, start, method="analytic", step_px=step_px, max_steps=500)
        assert spacing_px(result.points) == pytest.approx(step_px, rel=0.15)
    short = trace(observation.image, start, method="analytic", step_px=12.0, max_steps=10)
    whole = trace(observation.image, start, method="analytic", step_px=12.0, max_steps=500)
    assert short.end is FINISHED and short.steps == 10
    assert whole.end is not FINISHED and whole.length_px > 3 * short.length_px


def session_perception(config):
    """The perception service exactly as a session wires it, over the straight-cable workcell."""
    from app.backends import backend_from_sim
    from app.wiring import make_services

    sim, observation, start = rendered_straight_cable(config)
    services = make_services(config, backend_from_sim(sim), record=None)
    return services, observation, start


def test_perception_values_reach_the_sessions_tracer():
    from perception.tracing import FINISHED

    seen = {}
    for step_px, max_steps in ((8.0, 500), (20.0, 500), (12.0, 10)):
        config = config_with({"perception": {"tracer": "analytic", "step_px": step_px, "max_steps": max_steps}})
        services, observation, start = session_perception(config)
        try:
            state = services.perception.estimate(observation, start, [start], knot_rule="invariants", retry_from_other_end=False)
        finally:
            services.close()
        assert state.trace.method == "analytic"
        seen[(step_px, max_steps)] = state.trace
    assert spacing_px(seen[(8.0, 500)].points) == pytest.approx(8.0, rel=0.15)
    assert spacing_px(seen[(20.0, 500)].points) == pytest.approx(20.0, rel=0.15)
    assert seen[(12.0, 10)].end is FINISHED and seen[(12.0, 10)].steps == 10


def test_perception_tracer_and_topology_limit_reach_the_estimate(monkeypatch):
    import perception.state

    calls = []
    real_estimate = perception.state.estimate

    def recording_estimate(*args, **kwargs):
        calls.append(kwargs)
        return real_estimate(*args, **kwargs)

    monkeypatch.setattr(perception.state, "estimate", recording_estimate)
    methods = {}
    for tracer, limit_s in (("analytic", 0.5), ("learned", 3.0)):
        config = config_with({"perception": {"tracer": tracer, "topology_time_limit_s": limit_s}})
        services, observation, start = session_perception(config)
        try:
            state = services.perception.estimate(observation, start, [start], knot_rule="invariants", retry_from_other_end=False)
            methods[tracer] = state.trace.method
        finally:
            services.close()
        assert calls[-1]["topology_time_limit_s"] == limit_s
    assert methods == {"analytic": "analytic", "learned": "learned"}


# -- session -----------------------------------------------------------------------------------
def test_session_backend_scene_and_seed_choose_the_workcell(monkeypatch):
    from app.backends import SessionSetupError, make_backend

    described = {}
    for seed in (0, 1):
        lines = []
        config = load_config(overrides={"session": {"scene": "C1", "seed": seed}, "sim": {"settle_s": 0.3}})
        backend = make_backend(config, printer=lines.append)
        described[seed] = (lines[-1], backend.ground_truth().closures)
        backend.close()
    assert described[0] != described[1]  # another seed, another knot
    assert all(line.startswith(f"scene: C1 seed {seed}") for seed, (line, _) in described.items())

    with pytest.raises(SessionSetupError, match="'Z9'"):
        make_backend(load_config(overrides={"session": {"scene": "Z9"}}), printer=lambda line: None)

    for name in ("abb_robot_client", "abb_robot_client.rws", "abb_motion_program_exec", "harvesters", "harvesters.core"):
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(SessionSetupError, match="yumi"):
        make_backend(load_config(overrides={"session": {"backend": "yumi"}}), printer=lambda line: None)


def short_session(tmp_path, **session):
    """A session over the straight-cable workcell that the time limit ends within a second or two."""
    from app.backends import backend_from_sim
    from app.session import run_session

    values = {"out_dir": str(tmp_path), "max_minutes": 0.01, "snapshots": "none", **session}
    config = config_with({"session": values, "perception": {"tracer": "analytic"}})
    lines = []
    sim = make_sim_backend(config, straight_world(config), seed=config.session.seed)
    summary = run_session(config, printer=lines.append, backend=backend_from_sim(sim))
    return config, summary, lines


def test_session_tree_snapshots_and_out_dir_shape_the_run(tmp_path):
    from behaviours.trees import TREE_FACTORIES, create_tree

    runs = {}
    for tree, snapshots, seed in (("untangle", "none", 3), ("handloom", "every", 4)):
        config, summary, lines = short_session(tmp_path / tree, tree=tree, snapshots=snapshots, seed=seed)
        folder = Path(summary.folder)
        assert folder.parent == tmp_path / tree and folder.name.endswith(f"_{tree}_sim_D1_s{seed}")
        events = [json.loads(line) for line in (folder / "events.jsonl").read_text().splitlines()]
        start = [event for event in events if event["type"] == "session_start"]
        assert start and start[0]["tree"] == tree and start[0]["seed"] == seed
        names = {behaviour.name for behaviour in create_tree(tree, config).iterate()}
        runs[tree] = (names, (folder / "snapshots.txt").read_text(), lines)

    # tree: each run ticked its own tree (some of each tree's behaviours never appear in the other's)
    for tree, (names, text, _) in runs.items():
        assert all(name in text for name in names)
        other_text = next(t for other, (_, t, _) in runs.items() if other != tree)
        assert any(name not in other_text for name in names)
    # snapshots: printed at every tick, or never (always recorded)
    assert not any(line.startswith("\n--- tick") for line in runs["untangle"][2]) and runs["untangle"][1]
    assert sum(line.startswith("\n--- tick") for line in runs["handloom"][2]) >= 2

    assert "no_such_tree" not in TREE_FACTORIES
    with pytest.raises(ValueError, match="no_such_tree"):
        short_session(tmp_path / "unknown", tree="no_such_tree")


def test_session_time_limit_ends_the_session_on_the_session_clock(tmp_path):
    _, summary, _ = short_session(tmp_path, max_minutes=0.01)
    assert summary.result == "time_limit/time_limit"
    assert summary.session_seconds >= 0.6


def test_compute_clock_and_costs_set_what_the_session_clock_charges(tmp_path):
    """Modelled: each call costs its row of compute_costs (an estimate also per traced step); measured: its wall time."""
    from behaviours.services import COMPUTE_CALLS, SessionClock, modelled_cost

    costs = config_with({"compute_costs": {"estimate_s": 0.7, "estimate_per_trace_step_s": 0.01, "plan_s": 0.2}}).compute_costs
    assert modelled_cost(costs, "estimate", trace_steps=30) == pytest.approx(0.7 + 0.3)
    assert modelled_cost(costs, "plan") == 0.2
    for call in COMPUTE_CALLS:
        doubled = config_with({"compute_costs": {f"{call}_s": 2 * getattr(costs, f"{call}_s") + 0.1}}).compute_costs
        assert modelled_cost(doubled, call) > modelled_cost(costs, call)

    robot = type("Robot", (), {"robot_seconds": 5.0})()
    modelled, measured = SessionClock(robot, costs), SessionClock(robot, None)
    for clock in (modelled, measured):
        clock.add_compute("plan", measured_s=0.03)
    assert (modelled.seconds, modelled.measured_compute_seconds) == (pytest.approx(5.2), pytest.approx(0.03))
    assert measured.seconds == pytest.approx(5.03)

    for mode in ("modelled", "measured"):
        _, summary, _ = short_session(tmp_path / mode, compute_clock=mode)
        charged, spent = summary.charged_compute_seconds, summary.measured_compute_seconds
        assert summary.compute_clock == mode and charged > 0
        assert (charged == pytest.approx(spent)) == (mode == "measured")


def behaviour_fakes():
    return _load_test_module("behaviours/fakes.py", "_behaviour_stand_ins")


def run_tree(config, perception, manipulation=None, robot=None, max_ticks: int = 3000):
    """The configured tree over the scripted stand-ins of tests/behaviours/fakes.py."""
    import py_trees
    from py_trees.common import Status

    from behaviours import keys
    from behaviours.services import Services, SessionClock
    from behaviours.trees import create_tree

    fakes = behaviour_fakes()
    robot = robot or fakes.FakeRobot()
    manipulation = manipulation or fakes.RecordingManipulation(robot)
    services = Services(
        camera=fakes.FakeCamera(),
        robot=robot,
        perception=perception,
        manipulation=manipulation,
        record=fakes.ListRecord(),
        clock=SessionClock(robot),
        rng=np.random.default_rng(0),
    )
    keys.reset_blackboard()
    tree = py_trees.trees.BehaviourTree(create_tree(config.session.tree, config))
    try:
        tree.setup(services=services)
        for _ in range(max_ticks):
            tree.tick()
            if tree.root.status in (Status.SUCCESS, Status.FAILURE):
                break
            time.sleep(0.001)
        failures = [(f["kind"], f["code"]) for kind, f in services.record.events if kind == "failure"]
        return tree.root.status, failures, manipulation
    finally:
        services.close()


def test_session_cycle_time_and_stall_limits_reach_the_tree():
    from behaviours.failures import FailureKind
    from behaviours.jobs import JobFailed

    fakes = behaviour_fakes()

    def failing_perception():
        return fakes.ScriptedPerception(endpoints=[[(1.0, 1.0)]], states=[JobFailed(FailureKind.PERCEPTION, "trace_failed", "unreadable")])

    # max_cycles: every cycle fails, the session ends after that many
    for max_cycles in (2, 3):
        config = load_config(overrides={"session": {"max_cycles": max_cycles}})
        _, failures, _ = run_tree(config, failing_perception())
        assert failures.count(("perception", "trace_failed")) == max_cycles
        assert failures[-1] == ("cycle_limit", "max_cycles")

    # max_minutes: 90 s of robot time already spent is past a 1-minute limit, not a 2-minute one
    results = {}
    for max_minutes in (1.0, 2.0):
        robot = fakes.FakeRobot()
        robot.robot_seconds = 90.0
        config = load_config(overrides={"session": {"max_minutes": max_minutes, "max_cycles": 2}})
        _, failures, _ = run_tree(config, failing_perception(), robot=robot)
        results[max_minutes] = failures[-1]
    assert results == {1.0: ("time_limit", "time_limit"), 2.0: ("cycle_limit", "max_cycles")}

    # stalled_moves_before_perturbing: refused dilations in a row before the tree perturbs instead
    for stalled in (1, 3):
        robot = fakes.FakeRobot()
        manipulation = fakes.RecordingManipulation(robot, refuse={"dilation"})
        perception = fakes.ScriptedPerception(endpoints=[[(1.0, 1.0)]], states=[fakes.state(knots=1)])
        config = load_config(overrides={"session": {"stalled_moves_before_perturbing": stalled, "max_cycles": stalled + 2}})
        run_tree(config, perception, manipulation, robot)
        assert "perturb_tangle" in manipulation.calls
        assert manipulation.calls.index("perturb_tangle") == stalled
        assert manipulation.calls[:stalled] == ["dilation"] * stalled


def test_session_demonstration_is_the_file_the_tie_knot_tree_replays(tmp_path):
    from manipulation.demonstration import Demonstration, DemonstrationAction, TracePosition, save_demonstration
    from perception.inspection import InspectionEnd, InspectionResult

    fakes = behaviour_fakes()
    calls = {}
    for count in (1, 2):
        path = tmp_path / f"demo_{count}.yaml"
        actions = tuple(DemonstrationAction(TracePosition(0.1, 0, 0.2), 0.05, 0.05, 0.05, "left", 0) for _ in range(count))
        save_demonstration(Demonstration("3_1", "arc_length", 0, actions), path)
        end, adapter = (1.0, 1.0), (90.0, 90.0)  # the end is no adapter's own (30 px)
        perception = fakes.ScriptedPerception(
            endpoints=[[end]],
            states=[fakes.state()],
            adapter_positions=[adapter],
            inspections=[(InspectionResult(end, 0, InspectionEnd.ADAPTER, np.array([end, adapter]), 5, 0.0),)],
        )
        robot = fakes.FakeRobot()
        manipulation = fakes.RecordingManipulation(robot)
        config = load_config(overrides={"session": {"tree": "tie-knot", "demonstration": str(path)}})
        run_tree(config, perception, manipulation, robot)
        calls[count] = (manipulation.calls, [by for _, by in manipulation.mapped])
    assert calls == {1: (["pick_and_place"], ["arc_length"]), 2: (["pick_and_place"] * 2, ["arc_length"] * 2)}


def test_yumi_adapters_m_are_what_the_real_cells_inspection_traces_to():
    from app.backends import _fixed_adapters
    from hardware.workspace import Workspace

    def adapters(listed):
        config = load_config(overrides={"yumi": {"adapters_m": listed}})
        return _fixed_adapters(config, Workspace.from_config(config))()

    workspace = Workspace.from_config(load_config())
    assert adapters([]) == ()
    one, two = adapters([[0.3, -0.2]]), adapters([[0.3, -0.2], [-0.1, 0.05]])
    np.testing.assert_allclose(one, workspace.table_to_pixel(np.array([[0.3, -0.2, 0.0]])))
    assert len(two) == 2 and two[0] == one[0] and two[1] != one[0]


def test_the_workcells_longest_cable_is_where_an_inspections_back_trace_is_cut():
    """The simulated cell's comes from its world, whatever `cable.length_m` says; the real cell's is `cable.length_m`."""
    from app.backends import backend_from_sim
    from app.wiring import make_services

    config = config_with({"cable": {"length_m": 2.0}})
    world = straight_world(config, x=(-0.3, 0.3))
    backend = backend_from_sim(make_sim_backend(config, world))
    assert backend.longest_cable_m == pytest.approx(world.cable_length_m(0)) == pytest.approx(0.6)
    perception = make_services(config, backend, record=None).perception
    assert perception.longest_cable_px == pytest.approx(0.6 * Workspace.from_config(config).px_per_m)


def test_the_real_cells_longest_cable_is_cable_length_m(monkeypatch):
    import types

    import hardware.yumi
    from app.backends import _yumi_backend

    config = config_with({"cable": {"length_m": 2.4}})
    cell = types.SimpleNamespace(camera=None, robot=None, workspace=Workspace.from_config(config), close=lambda: None)
    monkeypatch.setattr(hardware.yumi, "make_yumi_backend", lambda config: cell)
    assert _yumi_backend(config).longest_cable_m == 2.4
