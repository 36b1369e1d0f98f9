"""The trees' answers to faults of the cell, with scripted stand-ins: each fault is recorded with a typed
reason, a look retries its picture, stopped arms are recovered, and the session goes on to its next cycle."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import py_trees
import pytest
from fakes import FakeRobot, Outcome, ScriptedManipulation, ScriptedPerception, state
from py_trees.common import Status

from behaviours import keys
from behaviours.failures import SESSION_ENDING_CODES, FailureKind
from behaviours.jobs import JobFailed
from behaviours.ticking import tick_until_done
from behaviours.trees import create_tree
from behaviours.trees.subtrees import CAPTURE_ATTEMPTS
from config import load_config
from hardware.interfaces import FrameUnavailable, ProtectiveStop

TREES = ("untangle", "handloom")


def frame(timestamp_s: float, kind: str = "good"):
    image = np.zeros((8, 8), np.uint8)
    image[3:5] = 200
    depth = np.ones((8, 8), np.float32)
    if kind == "black":
        image[:] = 0
    elif kind == "saturated":
        image[:] = 255
    elif kind == "depth_nan":
        depth[:] = np.nan
    return SimpleNamespace(image=image, depth_m=depth, timestamp_s=timestamp_s)


class ScriptedCamera:
    """Each capture takes the next of `script` ("good", "black", "saturated", "depth_nan", "drop", "late"),
    then good frames; time runs on by a second a capture, and "late" hands over the frame before."""

    def __init__(self, script):
        self.script, self.captures, self.previous = list(script), 0, None

    def capture(self):
        self.captures += 1
        kind = self.script.pop(0) if self.script else "good"
        fresh = frame(float(self.captures), "good" if kind in ("drop", "late") else kind)
        previous, self.previous = self.previous, fresh
        if kind == "drop":
            raise FrameUnavailable("the camera delivered no frame")
        return previous if kind == "late" else fresh


def run(services, tree: str, **session):
    config = load_config(overrides={"session": {"max_cycles": 10, **session}})
    behaviour_tree = py_trees.trees.BehaviourTree(create_tree(tree, config))
    behaviour_tree.setup(services=services)
    status = tick_until_done(behaviour_tree, period_s=0.001, max_ticks=3000)
    failures = [(f["kind"], f["code"], f["behaviour"]) for kind, f in services.record.events if kind == "failure"]
    return status, failures, py_trees.blackboard.Blackboard


def no_knot():
    return ScriptedPerception(endpoints=[[(1, 1)]], states=[state()])


def knot_then_none():
    return ScriptedPerception(endpoints=[[(1, 1)]], states=[state(knots=1), state()])


@pytest.mark.parametrize("tree", TREES)
@pytest.mark.parametrize(
    "kind, code",
    [
        ("drop", "frame_unavailable"),
        ("black", "frame_black"),
        ("saturated", "frame_saturated"),
        ("depth_nan", "depth_nan"),
    ],
)
def test_an_unusable_picture_is_taken_again_within_the_same_cycle(make_services, tree, kind, code):
    services = make_services(no_knot())
    services.camera = ScriptedCamera([kind])
    status, failures, board = run(services, tree)
    assert failures == [("perception", code, "Capture")]  # the refused picture, typed
    assert status == Status.SUCCESS and board.get(keys.CYCLE) == 1  # the retry's picture was looked at
    assert services.camera.captures == 3  # the refused one, its retry, the second look


@pytest.mark.parametrize("tree", TREES)
def test_a_late_frame_from_before_the_last_move_is_refused_as_stale(make_services, tree):
    services = make_services(knot_then_none())
    services.camera = ScriptedCamera(["good", "late"])  # the second cycle's first picture is the first cycle's again
    status, failures, board = run(services, tree)
    assert services.manipulation.calls == ["dilation", "separation"]
    assert failures == [("perception", "frame_stale", "Capture")]
    assert status == Status.SUCCESS and board.get(keys.CYCLE) == 2
    actions = board.get(keys.ACTIONS)
    assert actions[0]["look_timestamp_s"] == 1.0 and actions[1]["look_timestamp_s"] == 3.0  # stale 2nd picture refused


def test_a_late_frame_with_no_move_since_shows_the_cable_as_it_is_and_is_used(make_services):
    unreadable = JobFailed(FailureKind.PERCEPTION, "trace_failed", "unreadable")
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[unreadable, state()]))
    services.camera = ScriptedCamera(["good", "late"])  # the second cycle's picture is the first's, and nothing moved between
    status, failures, board = run(services, "untangle")
    assert [code for _, code, _ in failures] == ["trace_failed"]
    assert status == Status.SUCCESS and board.get(keys.CYCLE) == 2


@pytest.mark.parametrize("tree", TREES)
def test_a_look_with_no_usable_picture_fails_its_cycle_and_the_next_cycle_looks_again(make_services, tree):
    services = make_services(no_knot())
    services.camera = ScriptedCamera(["drop", "black", "saturated"])
    status, failures, board = run(services, tree)
    assert [code for _, code, _ in failures] == ["frame_unavailable", "frame_black", "frame_saturated"][:CAPTURE_ATTEMPTS]
    assert status == Status.SUCCESS and board.get(keys.CYCLE) == 2
    assert not any(code in SESSION_ENDING_CODES for _, code, _ in failures)


@pytest.mark.parametrize("tree", TREES)
@pytest.mark.parametrize("reason", ["timeout", "command_failed", "grasp_slipped", "grasp_missed", "protective_stop"])
def test_a_move_that_failed_in_the_robot_is_recorded_typed_and_the_next_cycle_looks_again(make_services, tree, reason):
    robot = FakeRobot()
    services = make_services(knot_then_none(), ScriptedManipulation(robot, [Outcome(ok=False, reason=reason, message="injected")]), robot)
    status, failures, board = run(services, tree)
    assert failures == [("execution", reason, "Cage-Pinch Dilation")]
    assert services.manipulation.calls == ["dilation", "separation"]
    assert status == Status.SUCCESS and board.get(keys.CYCLE) == 2
    assert board.get(keys.ACTIONS)[0]["reason"] == reason
    stopped = reason == "protective_stop"
    assert robot.recoveries == (["reset", "home"] if stopped else [])  # only a latched stop needs more than the executor's homing
    recovered = [fields for kind, fields in services.record.events if kind == "arms_recovered"]
    assert recovered == ([{"behaviour": "Recover Arms", "after": reason, "failed_in": "Cage-Pinch Dilation"}] if stopped else [])


def test_stopped_arms_are_recovered_before_the_next_look_and_only_once(make_services):
    robot = FakeRobot()
    order = []
    robot.reset = lambda: order.append("reset")
    services = make_services(knot_then_none(), ScriptedManipulation(robot, [Outcome(ok=False, reason="protective_stop")]), robot)
    camera = ScriptedCamera([])
    services.camera = SimpleNamespace(capture=lambda: order.append("capture") or camera.capture())
    status, _, _ = run(services, "untangle")
    assert status == Status.SUCCESS
    assert order == ["capture", "reset", "capture", "capture"]  # reset after the failed move, before the second cycle's look


def test_a_recovery_that_fails_is_recorded_and_tried_again_the_next_cycle(make_services):
    robot = FakeRobot()
    homes = []

    def home():
        homes.append("home")
        if len(homes) == 1:
            raise ProtectiveStop("still stopped")

    robot.home = home
    services = make_services(knot_then_none(), ScriptedManipulation(robot, [Outcome(ok=False, reason="protective_stop")]), robot)
    status, failures, board = run(services, "untangle")
    assert failures[:2] == [("execution", "protective_stop", "Cage-Pinch Dilation"), ("execution", "protective_stop", "Recover Arms")]
    assert status == Status.SUCCESS and len(homes) == 2 and board.get(keys.CYCLE) == 3


@pytest.mark.parametrize("tree", TREES)
def test_faults_on_every_move_never_end_the_session_before_its_time_limit(make_services, tree):
    robot = FakeRobot()
    reasons = ["protective_stop", "timeout", "command_failed", "grasp_slipped"] * 20
    manipulation = ScriptedManipulation(robot, [Outcome(ok=False, reason=r) for r in reasons])
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[state(knots=1)]), manipulation, robot)
    services.camera = ScriptedCamera(["drop", "black", "late", "depth_nan"] * 5)
    status, failures, _ = run(services, tree, max_minutes=1.0, max_cycles=100)
    assert status == Status.FAILURE and failures[-1][:2] == ("time_limit", "time_limit")
    assert robot.robot_seconds >= 60.0 and len(manipulation.calls) >= 12  # one 5 s move a cycle until the minute was spent


@pytest.mark.parametrize("tree", TREES)
def test_a_stopped_controller_ends_the_session_naming_it_instead_of_cycling(make_services, tree):
    """An emergency stop or motors off on the real cell needs a person: each further cycle would fail the same way."""
    robot = FakeRobot()
    stopped = Outcome(ok=False, reason="controller_stopped", message="the controller is in state 'emergencystop'")
    services = make_services(knot_then_none(), ScriptedManipulation(robot, [stopped]), robot)
    status, failures, board = run(services, tree)
    assert status == Status.FAILURE and board.get(keys.CYCLE) == 1
    assert services.manipulation.calls == ["dilation"]
    assert [code for _, code, _ in failures] == ["controller_stopped"]
