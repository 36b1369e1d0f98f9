"""Injected faults behind the hardware interface: each at rate 1.0 happens, at 0.0 never; seeded, they repeat."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from app.backends import backend_from_sim
from config import load_config
from hardware.interfaces import (
    CommandFailed,
    FrameUnavailable,
    GraspMissed,
    GraspMode,
    GraspSlipped,
    GripperTarget,
    MotionTimeout,
    ProtectiveStop,
)
from hardware.sim.backend import make_sim_backend
from hardware.sim.faults import CAMERA_FAULTS, FAULT_TYPES, FaultLog, FaultyCamera, FaultyRobot, fault_rngs, with_faults
from hardware.sim.robot import SimRobot
from hardware.sim.world import SimWorld
from manipulation import Grasp, Home, Plan, Waypoint, execute

CONFIG = load_config(overrides={"cable": {"segments": 20}, "robot": {"motion_timeout_s": 5.0}})  # a short wait on each timeout
OFF = CONFIG.faults
ABOVE_CABLE = (0.1, 0.0, 0.1)
ON_CABLE = (0.1, 0.0, 0.0)


def rates(**values: float):
    return dataclasses.replace(OFF, **values)


def straight_sim():
    x = np.linspace(-0.3, 0.3, 20)
    world = SimWorld.from_polylines(CONFIG, [np.column_stack([x, np.zeros_like(x), np.full_like(x, CONFIG.cable.radius_m)])])
    world.settle(0.3)
    return make_sim_backend(CONFIG, world)


def faulty(sim, seed: int = 0, **values: float):
    camera, robot, log = with_faults(sim.camera, sim.robot, sim.world, rates(**values), seed)
    return camera, robot, log


def injected(log: FaultLog) -> list[str]:
    return [fault.fault for fault in log.faults]


# -- camera --------------------------------------------------------------------------------------
def test_a_dropped_frame_raises_the_typed_camera_error():
    sim = straight_sim()
    camera, _, log = faulty(sim, frame_drop=1.0)
    with pytest.raises(FrameUnavailable) as raised:
        camera.capture()
    assert raised.value.reason == "frame_unavailable" and injected(log) == ["frame_drop"]


@pytest.mark.parametrize(
    "fault, unusable",
    [
        ("frame_black", lambda o: o.image.max() == 0),
        ("frame_saturated", lambda o: o.image.min() == 255),
        ("depth_nan", lambda o: np.isnan(o.depth_m).all()),
    ],
)
def test_black_saturated_and_depthless_frames_come_as_observations(fault, unusable):
    sim = straight_sim()
    camera, _, log = faulty(sim, **{fault: 1.0})
    observation = camera.capture()
    assert unusable(observation) and observation.timestamp_s == sim.world.sim_time_s
    assert injected(log) == [fault]


def test_a_late_frame_is_the_one_before_with_its_old_timestamp_and_the_first_is_never_late():
    sim = straight_sim()
    camera, _, log = faulty(sim, frame_late=1.0)
    first = camera.capture()
    assert injected(log) == [] and first.timestamp_s == sim.world.sim_time_s
    sim.robot.move(GripperTarget("right", ABOVE_CABLE))  # time passes on the cell
    late = camera.capture()
    assert late is first and late.timestamp_s < sim.world.sim_time_s
    assert injected(log) == ["frame_late"]


def test_no_camera_fault_at_rate_zero_and_the_frames_are_the_inner_cameras():
    plain, sim = straight_sim(), straight_sim()
    camera, _, log = faulty(sim)
    for _ in range(5):
        expected, got = plain.camera.capture(), camera.capture()
        assert np.array_equal(expected.image, got.image) and np.array_equal(expected.depth_m, got.depth_m)
    assert log.faults == []


def test_camera_faults_are_seeded_and_repeat_exactly():
    def sequence(seed: int) -> list[str]:
        sim = straight_sim()
        camera, _, log = faulty(sim, seed, **{name: 0.15 for name in CAMERA_FAULTS})
        for _ in range(30):
            try:
                camera.capture()
            except FrameUnavailable:
                pass
        return [f"{fault.fault}: {fault.detail}" for fault in log.faults]

    first = sequence(4)
    assert first and sequence(4) == first
    assert sequence(5) != first


# -- robot ---------------------------------------------------------------------------------------
def holding_pinch(sim, robot: FaultyRobot) -> None:
    """The right gripper pinching the cable at x = 0.1 m (the fault-free robot put it there)."""
    robot.inner.move(GripperTarget("right", ON_CABLE))
    robot.inner.grasp("right", GraspMode.PINCH)


def test_a_refused_command_moves_nothing():
    sim = straight_sim()
    _, robot, log = faulty(sim, command_failure=1.0)
    before = sim.world.gripper_position_m("right")
    with pytest.raises(CommandFailed) as raised:
        robot.move(GripperTarget("right", ABOVE_CABLE))
    assert raised.value.reason == "command_failed" and injected(log) == ["command_failure"]
    assert np.array_equal(sim.world.gripper_position_m("right"), before)


def test_a_timed_out_command_waits_the_timeout_on_the_robots_clock_and_the_cells():
    sim = straight_sim()
    _, robot, log = faulty(sim, command_timeout=1.0)
    robot_s, sim_s = robot.robot_seconds, sim.world.sim_time_s
    with pytest.raises(MotionTimeout):
        robot.move(GripperTarget("right", ABOVE_CABLE))
    waited = CONFIG.robot.motion_timeout_s
    assert robot.robot_seconds == pytest.approx(robot_s + waited)
    assert sim.world.sim_time_s == pytest.approx(sim_s + waited, abs=CONFIG.sim.timestep_s)
    assert injected(log) == ["command_timeout"]


def test_a_protective_stop_ends_the_move_partway_and_latches_until_reset():
    sim = straight_sim()
    _, robot, log = faulty(sim, protective_stop=1.0)
    robot.inner.move(GripperTarget("right", ON_CABLE))
    with pytest.raises(ProtectiveStop) as raised:
        robot.move(GripperTarget("right", ABOVE_CABLE))
    assert raised.value.reason == "protective_stop"
    height = sim.world.gripper_position_m("right")[2]
    assert 0.0 <= height < ABOVE_CABLE[2]  # stopped short of the target
    for call in (lambda: robot.move(GripperTarget("right", ABOVE_CABLE)), robot.home, lambda: robot.grasp("right", GraspMode.PINCH)):
        with pytest.raises(ProtectiveStop, match="latched"):
            call()
    assert sim.world.gripper_position_m("right")[2] == height and injected(log) == ["protective_stop"]
    robot.reset()
    robot.home()  # moves again once reset
    assert np.allclose(sim.world.gripper_position_m("right"), sim.world.park_position_m("right"))


def test_a_pinch_slips_partway_through_a_move():
    sim = straight_sim()
    _, robot, log = faulty(sim, grasp_slip=1.0)
    robot.move(GripperTarget("right", ABOVE_CABLE))  # nothing held: no slip
    holding_pinch(sim, robot)
    with pytest.raises(GraspSlipped) as raised:
        robot.move(GripperTarget("right", ABOVE_CABLE))
    assert raised.value.reason == "grasp_slipped" and sim.world.attachment("right") is None
    assert sim.world.gripper_position_m("right")[2] < ABOVE_CABLE[2]
    assert injected(log) == ["grasp_slip"]


def test_a_missed_grasp_closes_on_nothing():
    sim = straight_sim()
    _, robot, log = faulty(sim, grasp_miss=1.0)
    robot.inner.move(GripperTarget("right", ON_CABLE))
    with pytest.raises(GraspMissed):
        robot.grasp("right", GraspMode.PINCH)
    assert sim.world.attachment("right") is None and injected(log) == ["grasp_miss"]


def test_the_cable_shifts_before_a_moves_first_grasp_only():
    sim = straight_sim()
    _, robot, log = faulty(sim, cable_shift=1.0)
    before = sim.world.cable_points_m(0).copy()
    robot.inner.move(GripperTarget("right", ON_CABLE))
    robot.grasp("right", GraspMode.PINCH)
    moved = sim.world.cable_points_m(0) - before
    assert np.allclose(moved, moved[0], atol=1e-3)  # the whole cable, translated
    assert 0.0 < np.linalg.norm(moved[0, :2]) <= CONFIG.faults.cable_shift_max_m + 1e-3 and abs(moved[0, 2]) < 1e-3
    chain = sim.world.cable_points_m(0)
    x, y, _ = chain[np.argmin(np.abs(chain[:, 0] + 0.1))]
    robot.inner.move(GripperTarget("left", (float(x), float(y), 0.0)))
    shifted = chain.copy()
    robot.grasp("left", GraspMode.CAGE)  # the right gripper holds the cable: it cannot shift now
    assert np.allclose(sim.world.cable_points_m(0), shifted, atol=1e-3)
    assert injected(log) == ["cable_shift"]


def test_no_robot_fault_at_rate_zero_and_the_motion_is_the_inner_robots():
    plain, sim = straight_sim(), straight_sim()
    _, robot, log = faulty(sim)
    for each in (plain.robot, robot):
        each.move(GripperTarget("right", ON_CABLE))
        each.grasp("right", GraspMode.PINCH)
        each.move(GripperTarget("right", ABOVE_CABLE))
        each.home()
    assert np.array_equal(plain.world.cable_points_m(0), sim.world.cable_points_m(0))
    assert robot.robot_seconds == plain.robot.robot_seconds and log.faults == []


def test_robot_faults_are_seeded_and_repeat_exactly():
    def sequence(seed: int) -> list[str]:
        sim = straight_sim()
        _, robot, log = faulty(sim, seed, command_failure=0.5)
        refused = []
        for target in [ABOVE_CABLE, (0.0, 0.1, 0.1)] * 6:
            try:
                robot.move(GripperTarget("right", target))
                refused.append(False)
            except CommandFailed:
                refused.append(True)
        assert sum(refused) == len(log.faults)
        return refused

    first = sequence(1)
    assert any(first) and not all(first) and sequence(1) == first
    assert any(sequence(seed) != first for seed in (2, 3))


def test_the_generators_are_the_session_seeds_own_streams():
    camera_a, robot_a = fault_rngs(7)
    camera_b, robot_b = fault_rngs(7)
    assert camera_a.random() == camera_b.random() and robot_a.random() == robot_b.random()
    assert fault_rngs(7)[0].random() != fault_rngs(7)[1].random()


# -- through the executor and the backend --------------------------------------------------------
def pick_plan(sim) -> Plan:
    steps = (
        Waypoint((GripperTarget("right", ABOVE_CABLE),)),
        Waypoint((GripperTarget("right", ON_CABLE),)),
        Grasp("right", GraspMode.PINCH),
    )
    return Plan("pick", (*steps, Waypoint((GripperTarget("right", ABOVE_CABLE),)), Home()), sim.workspace, CONFIG.robot)


@pytest.mark.parametrize("fault, reason", [("command_timeout", "timeout"), ("command_failure", "command_failed")])
def test_a_failed_command_fails_the_plan_with_its_reason_and_the_executor_homes_the_arms(fault, reason):
    sim = straight_sim()
    _, robot, _ = faulty(sim, **{fault: 1.0})
    result = execute(pick_plan(sim), robot)
    assert not result.ok and result.reason == reason and "recovery failed" not in result.message
    assert np.allclose(sim.world.gripper_position_m("right"), sim.world.park_position_m("right"))


def test_a_protective_stop_fails_the_plan_and_leaves_the_arms_for_a_reset():
    sim = straight_sim()
    _, robot, _ = faulty(sim, protective_stop=1.0)
    result = execute(pick_plan(sim), robot)
    assert not result.ok and result.reason == "protective_stop" and "arms left for a reset" in result.message
    assert "recovery failed" not in result.message  # no release or home tried while the stop is latched
    robot.reset()
    robot.home()
    assert np.allclose(sim.world.gripper_position_m("right"), sim.world.park_position_m("right"))


def test_the_backend_injects_faults_only_when_a_rate_is_above_zero():
    sim = straight_sim()
    plain = backend_from_sim(sim, OFF, seed=0)
    assert plain.robot is sim.robot and plain.camera is sim.camera and plain.faults is None
    backend = backend_from_sim(sim, rates(frame_black=1.0), seed=0)
    assert isinstance(backend.camera, FaultyCamera) and isinstance(backend.robot, FaultyRobot)
    assert isinstance(backend.robot.inner, SimRobot)
    heard = []
    backend.camera.capture()
    backend.faults.listen(heard.append)  # a listener hears of faults before it listened too
    backend.camera.capture()
    assert [fault.fault for fault in heard] == ["frame_black", "frame_black"]


def test_every_fault_type_has_a_rate_in_the_config():
    assert set(FAULT_TYPES) <= {field.name for field in dataclasses.fields(OFF)}
    assert all(getattr(OFF, name) == 0.0 for name in FAULT_TYPES)  # off by default


def test_each_fault_preset_sets_its_one_fault_type_and_nothing_else():
    from pathlib import Path

    folder = Path(__file__).resolve().parents[2] / "config" / "presets" / "faults"
    assert sorted(p.stem for p in folder.glob("*.yaml")) == sorted(FAULT_TYPES)
    for preset in folder.glob("*.yaml"):
        config = load_config(preset)
        changed = {name for name in FAULT_TYPES if getattr(config.faults, name) != 0.0}
        assert changed == {preset.stem} and dataclasses.replace(config, faults=load_config().faults) == load_config(), preset
