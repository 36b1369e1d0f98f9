"""The real-hardware backend offline: frames, refusals before any controller call, program
structure, timeouts, grasp sensing, driver errors and the PhoXi frame conversion.

A recording stand-in for the RWS client and one for `abb_motion_program_exec` replace the
controller; everything above them is the backend's real code.
"""
import dataclasses
import sys
import types
from collections import namedtuple

import numpy as np
import pytest

from config import load_config
from hardware.interfaces import ArmCollision, CameraIntrinsics, GraspMissed, GraspMode, GripperTarget, MotionTimeout, OutsideWorkspace
from hardware.motion_checks import check_arm_separation
from hardware.workspace import Workspace
from hardware.yumi import YumiUnavailable, make_yumi_backend
from hardware.yumi.camera import PhoxiCamera, observation_from_components, open_phoxi, table_from_camera
from hardware.yumi.controller import RwsController, bound_session
from hardware.yumi.errors import CameraError, CameraTimeout, ControllerError
from hardware.yumi.gripper import GRIP_IN, MOVE_TO, SIGNALS
from hardware.yumi.motion import (
    TCP_Z_MM,
    RobotFrame,
    RobTarget,
    gripper_robtarget,
    gripper_table_pose,
    quaternion_matrix,
    tcp_robtarget,
)
from hardware.yumi.robot import make_yumi_robot

CONFIG = load_config()
FRAME = RobotFrame.from_config(CONFIG.yumi)
OFFSET_M = CONFIG.yumi.grasp_height_offset_m


class FakeClock:
    """Time that passes only when the code under test sleeps (or per call, if `tick_s`)."""

    def __init__(self, tick_s: float = 0.0):
        self.now, self.tick_s = 0.0, tick_s

    def __call__(self) -> float:
        self.now += self.tick_s
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += seconds


Entry = namedtuple("Entry", "seqnum msgtype title desc")


class FakeRws:
    """Records every call; the arms sit at given table positions, programs run `run_polls` polls."""

    def __init__(self, tcp_table_m=None, run_polls=2, gaps_mm=None, new_events=()):
        self.calls = []
        self.tcp_table_m = tcp_table_m or {"left": (-0.2, 0.0, 0.1), "right": (0.2, 0.0, 0.1)}
        self.run_polls = run_polls
        self.gaps_mm = gaps_mm or {}
        self.new_events = list(new_events)
        self._polls_left = 0
        self._events = [Entry(100, 1, "old", "")]

    def _record(self, name, *args, **kwargs):
        self.calls.append((name, args, kwargs))

    def names(self):
        return [name for name, _, _ in self.calls]

    def get_robtarget(self, mechunit, tool, wobj, coordinate):
        self._record("get_robtarget", mechunit=mechunit, tool=tool, wobj=wobj, coordinate=coordinate)
        arm = {"ROB_L": "left", "ROB_R": "right"}[mechunit]
        tcp = gripper_robtarget(GripperTarget(arm, self.tcp_table_m[arm]), FRAME, height_offset_m=OFFSET_M, robconf=(0, 0, 0, 4), arm_angle_deg=120.0)
        flange = np.asarray(tcp.trans_mm) - quaternion_matrix(tcp.rot_wxyz) @ [0.0, 0.0, TCP_Z_MM]
        return types.SimpleNamespace(trans=flange, rot=np.array(tcp.rot_wxyz), robconf=np.array([0.0, 0.0, 0.0, 4.0]), extax=np.array([120.0] + [9e9] * 5))

    def get_execution_state(self):
        self._record("get_execution_state")
        if self._polls_left > 0:
            self._polls_left -= 1
            return types.SimpleNamespace(ctrlexecstate="running")
        return types.SimpleNamespace(ctrlexecstate="stopped")

    def get_controller_state(self):
        self._record("get_controller_state")
        return "motoron"

    def read_event_log(self):
        self._record("read_event_log")
        return list(reversed(self._events))

    def get_ramdisk_path(self):
        self._record("get_ramdisk_path")
        return "$TEMP"

    def resetpp(self):
        self._record("resetpp")

    def upload_file(self, filename, contents):
        self._record("upload_file", filename, contents)

    def start(self, cycle, tasks):
        self._record("start", cycle=cycle, tasks=tasks)
        self._polls_left = self.run_polls
        self._events += self.new_events

    def stop(self):
        self._record("stop")

    def set_analog_io(self, signal, value, network, unit):
        self._record("set_analog_io", signal, value, network, unit)

    def set_digital_io(self, signal, value, network, unit):
        self._record("set_digital_io", signal, value, network, unit)

    def get_analog_io(self, signal, network, unit):
        self._record("get_analog_io", signal, network, unit)
        return self.gaps_mm.get(signal, 20.0)


def fake_abb():
    """The names of `abb_motion_program_exec` the backend uses; programs record their commands."""
    abb = types.SimpleNamespace(
        speeddata=namedtuple("speeddata", "v_tcp v_ori v_leax v_reax"),
        pose=namedtuple("pose", "trans rot"),
        loaddata=namedtuple("loaddata", "mass cog aom ix iy iz"),
        tooldata=namedtuple("tooldata", "robhold tframe tload"),
        confdata=namedtuple("confdata", "cf1 cf4 cf6 cfx"),
        robtarget=namedtuple("robtarget", "trans rot robconf extax"),
        jointtarget=namedtuple("jointtarget", "robax extax"),
        fine="fine",
        programs=[],
    )

    class MotionProgram:
        def __init__(self, tool):
            self.tool, self.commands = tool, []
            abb.programs.append(self)

        def __getattr__(self, name):
            return lambda *args: self.commands.append((name, args))

        def get_program_bytes(self):
            return repr(self.commands).encode()

    abb.MotionProgram = MotionProgram
    return abb


def make_robot(rws, clock=None):
    clock = clock or FakeClock()
    controller = RwsController(rws, "http://controller.test", clock=clock, sleep=clock.sleep)
    abb = fake_abb()
    robot = make_yumi_robot(controller, CONFIG, Workspace.from_config(CONFIG), abb, clock=clock, sleep=clock.sleep)
    return robot, abb, clock


# -- frames ---------------------------------------------------------------------------------------
def test_table_robot_frame_round_trips_points_and_gripper_poses():
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(-0.5, 0.5, 20), rng.uniform(-0.37, 0.37, 20), rng.uniform(0, 0.3, 20)])
    np.testing.assert_allclose(FRAME.to_table_m(FRAME.to_robot_m(points)), points, atol=1e-12)
    frame = RobotFrame((0.05, -0.55, -0.01), np.deg2rad(75.0))
    for point, yaw in zip(points, rng.uniform(-np.pi, np.pi, 20)):
        target = GripperTarget("left", tuple(point), float(yaw))
        robtarget = gripper_robtarget(target, frame, height_offset_m=0.004, robconf=(0, 0, 0, 4), arm_angle_deg=100.0)
        back_m, back_yaw = gripper_table_pose(robtarget, frame, height_offset_m=0.004)
        np.testing.assert_allclose(back_m, point, atol=1e-9)
        assert np.isclose(np.cos(2 * (back_yaw - yaw)), 1.0)  # same closing axis (the gripper is symmetric)


def test_known_table_point_gives_the_expected_robtarget():
    # default cell: robot foot at table (0, -0.6, -0.02), its x axis along table +y
    robtarget = gripper_robtarget(GripperTarget("right", (0.1, 0.0, 0.05), 0.0), FRAME, height_offset_m=0.0, robconf=(1, 0, 1, 4), arm_angle_deg=-130.0)
    np.testing.assert_allclose(robtarget.trans_mm, (600.0, -100.0, 70.0), atol=1e-9)
    # pointing down, fingers closing along table x = robot -y
    np.testing.assert_allclose(robtarget.rot_wxyz, (0.0, np.sqrt(0.5), -np.sqrt(0.5), 0.0), atol=1e-12)
    rotation = quaternion_matrix(robtarget.rot_wxyz)
    np.testing.assert_allclose(rotation[:, 2], (0, 0, -1), atol=1e-12)
    np.testing.assert_allclose(rotation[:, 0], (0, -1, 0), atol=1e-12)
    assert robtarget.robconf == (1, 0, 1, 4) and robtarget.arm_angle_deg == -130.0


def test_tcp_sits_tool_length_below_a_downward_flange():
    flange = RobTarget((400.0, 10.0, 300.0), (0.0, 1.0, 0.0, 0.0), (0, 0, 0, 4), 90.0)
    np.testing.assert_allclose(tcp_robtarget(flange).trans_mm, (400.0, 10.0, 300.0 - TCP_Z_MM), atol=1e-9)


# -- refusals before anything is sent ---------------------------------------------------------
def test_out_of_workspace_target_is_refused_before_any_controller_call():
    rws = FakeRws()
    robot, abb, _ = make_robot(rws)
    with pytest.raises(OutsideWorkspace):
        robot.move(GripperTarget("left", (0.9, 0.0, 0.05)))
    with pytest.raises(OutsideWorkspace):
        robot.move({"left": GripperTarget("left", (-0.2, 0.0, 0.05)), "right": GripperTarget("right", (0.2, 0.0, 0.9))})
    assert rws.calls == [] and abb.programs == []


def test_crossing_paths_are_refused_before_any_motion_is_sent():
    rws = FakeRws()
    robot, abb, _ = make_robot(rws)
    with pytest.raises(ArmCollision):
        robot.move({"left": GripperTarget("left", (0.2, 0.0, 0.1)), "right": GripperTarget("right", (-0.2, 0.0, 0.1))})
    assert set(rws.names()) == {"get_robtarget"} and abb.programs == []
    np.testing.assert_allclose(robot.gripper_position_m("right"), rws.tcp_table_m["right"], atol=1e-9)


def test_separation_check_allows_grippers_that_start_close_and_separate():
    start = {"left": np.array([0.0, 0.0, 0.1]), "right": np.array([0.03, 0.0, 0.1])}
    check_arm_separation(start, {"left": np.array([-0.2, 0.0, 0.1]), "right": np.array([0.2, 0.0, 0.1])}, 0.06)
    with pytest.raises(ArmCollision):
        check_arm_separation(start, {"left": np.array([0.03, 0.0, 0.1]), "right": np.array([0.0, 0.0, 0.1])}, 0.06)


# -- motions -----------------------------------------------------------------------------------
def test_both_arms_move_together_as_one_synchronized_multimove():
    rws = FakeRws()
    robot, abb, clock = make_robot(rws)
    robot.move({"left": GripperTarget("left", (-0.25, 0.1, 0.05)), "right": GripperTarget("right", (0.25, 0.1, 0.05), 0.3)})
    uploads = {args[0]: args[1] for name, args, _ in rws.calls if name == "upload_file"}
    assert set(uploads) == {"$TEMP/motion_program.bin", "$TEMP/motion_program2.bin"}
    (start,) = [kwargs for name, _, kwargs in rws.calls if name == "start"]
    assert start == {"cycle": "once", "tasks": ["T_ROB_L", "T_ROB_R"]}
    for program in abb.programs:
        assert [name for name, _ in program.commands] == ["SyncMoveOn", "MoveL", "SyncMoveOff"]
        speed = program.commands[1][1][1]
        assert speed.v_tcp == pytest.approx(CONFIG.robot.speed_m_per_s * 1000.0)
    left_target = abb.programs[0].commands[1][1][0]
    expected = FRAME.to_robot_m(np.array([-0.25, 0.1, 0.05])) * 1000.0
    np.testing.assert_allclose(left_target.trans, expected, atol=1e-9)
    assert left_target.extax[0] == pytest.approx(120.0)  # the arm keeps its current arm angle
    assert robot.robot_seconds == pytest.approx(clock.now)  # every second spent was robot time
    assert robot.robot_seconds > 0


def test_one_arm_runs_alone_without_synchronization():
    rws = FakeRws()
    robot, abb, _ = make_robot(rws)
    robot.move(GripperTarget("right", (0.25, -0.1, 0.08)))
    (start,) = [kwargs for name, _, kwargs in rws.calls if name == "start"]
    assert start["tasks"] == ["T_ROB_R"]
    assert [name for name, _ in abb.programs[0].commands] == ["MoveL"]


def test_a_motion_that_overruns_is_stopped_and_reported():
    rws = FakeRws(run_polls=10**6)
    robot, _, clock = make_robot(rws)
    with pytest.raises(MotionTimeout, match="still running"):
        robot.move(GripperTarget("left", (-0.25, 0.1, 0.05)))
    assert "stop" in rws.names()
    assert clock.now <= CONFIG.robot.motion_timeout_s + 1.0


def test_an_error_in_the_event_log_fails_the_motion():
    rws = FakeRws(new_events=[Entry(101, 3, "Joint out of range", "rax_2 at its limit")])
    robot, _, _ = make_robot(rws)
    with pytest.raises(ControllerError, match="Joint out of range"):
        robot.move(GripperTarget("left", (-0.25, 0.1, 0.05)))


def test_home_folds_both_arms_with_synchronized_joint_moves_after_opening():
    rws = FakeRws()
    robot, abb, _ = make_robot(rws)
    robot.home()
    names = rws.names()
    assert names.index("set_analog_io") < names.index("start")  # grippers open first
    assert [[name for name, _ in p.commands] for p in abb.programs] == [["SyncMoveOn", "MoveAbsJ", "SyncMoveOff"]] * 2
    assert [p.commands[1][1][0].extax[0] for p in abb.programs] == [135.0, -135.0]


# -- grasps ------------------------------------------------------------------------------------
def test_pinch_that_closes_past_the_cable_is_a_missed_grasp():
    gap_signal = SIGNALS["left"].actual_mm
    robot, _, _ = make_robot(FakeRws(gaps_mm={gap_signal: 0.4}))
    with pytest.raises(GraspMissed, match="nothing between the fingers"):
        robot.grasp("left", GraspMode.PINCH)
    rws = FakeRws(gaps_mm={gap_signal: 7.2})
    robot, _, _ = make_robot(rws)
    robot.grasp("left", GraspMode.PINCH)
    commands = [args[1] for name, args, _ in rws.calls if name == "set_analog_io" and args[0] == SIGNALS["left"].command]
    assert commands == [GRIP_IN]


def test_cage_moves_to_the_cage_gap_and_release_opens():
    rws = FakeRws()
    robot, _, _ = make_robot(rws)
    robot.grasp("right", GraspMode.CAGE)
    robot.release("right")
    signals = SIGNALS["right"]
    sets = [(args[0], args[1]) for name, args, _ in rws.calls if name == "set_analog_io"]
    assert sets == [
        (signals.target_mm, CONFIG.yumi.cage_gap_mm),
        (signals.command, MOVE_TO),
        (signals.target_mm, CONFIG.yumi.gripper_open_mm),
        (signals.command, MOVE_TO),
    ]


# -- connecting ----------------------------------------------------------------------------------
def test_missing_drivers_give_yumi_unavailable_with_the_install_hint(monkeypatch):
    for name in ("abb_robot_client", "abb_robot_client.rws", "abb_motion_program_exec", "harvesters", "harvesters.core"):
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(YumiUnavailable, match=r"pip install -e '\.\[yumi\]'"):
        make_yumi_backend(CONFIG)


def test_unreachable_controller_gives_yumi_unavailable_naming_the_url(monkeypatch):
    constructed = []

    class RWS:
        def __init__(self, *args):
            constructed.append(args)

    drivers = {
        "requests": types.SimpleNamespace(Timeout=TimeoutError),
        "abb_robot_client.rws": types.SimpleNamespace(RWS=RWS),
        "abb_motion_program_exec": fake_abb(),
        "harvesters.core": types.SimpleNamespace(Harvester=object),
    }
    for name, module in drivers.items():
        monkeypatch.setitem(sys.modules, name, module)
    config = load_config(overrides={"yumi": {"rws_url": "http://127.0.0.1:9", "request_timeout_s": 0.5}})
    with pytest.raises(YumiUnavailable, match=r"http://127\.0\.0\.1:9"):
        make_yumi_backend(config)
    assert constructed == []


def test_bounded_session_adds_a_timeout_and_reports_it_as_timeout_error():
    class SlowTimeout(Exception):
        pass

    class Session:
        trust_env = True

        def __init__(self):
            self.kwargs = None

        def request(self, method, url, **kwargs):
            self.kwargs = kwargs
            raise SlowTimeout("read timed out")

    session = Session()
    bound_session(session, 2.5, SlowTimeout)
    with pytest.raises(TimeoutError, match="2.5 s"):
        session.request("GET", "http://controller.test/rw/panel/ctrlstate")
    assert session.kwargs == {"timeout": 2.5} and session.trust_env is False


# -- camera ------------------------------------------------------------------------------------
Part = namedtuple("Part", "data width height data_format")
INTRINSICS = CameraIntrinsics(1030.0, 1031.0, 515.0, 386.0, 1032, 772)


def phoxi_parts():
    h, w = 772, 1032
    raw = np.zeros(h * w, dtype=np.uint16)
    raw[0], raw[1] = 4095, 2048
    range_mm = np.full(h * w, 980.0, dtype=np.float32)
    range_mm[5] = 0.0  # no reading
    return Part(raw, w, h, "Mono12"), Part(range_mm, w, h, "Coord3D_C32f")


def test_phoxi_components_become_a_valid_observation():
    intensity, depth = phoxi_parts()
    pose = table_from_camera((0.0, 0.0, 1.0))
    obs = observation_from_components(intensity, depth, intrinsics=INTRINSICS, table_from_camera=pose, timestamp_s=12.5)
    assert obs.image.dtype == np.uint8 and obs.image.shape == (772, 1032)
    assert obs.depth_m.dtype == np.float32 and obs.depth_m.shape == (772, 1032)
    assert obs.image[0, 0] == 255 and obs.image[0, 1] == 128 and obs.image[0, 2] == 0
    assert obs.depth_m[0, 0] == pytest.approx(0.98)
    assert obs.depth_m[0, 5] == pytest.approx(1.0)  # a hole reads as the table
    np.testing.assert_allclose(obs.table_from_camera @ [0, 0, 1.0, 1], [0, 0, 0, 1])  # 1 m along the axis hits the table
    with pytest.raises(CameraError, match="expected 1032x772"):
        observation_from_components(Part(intensity.data[:100], 10, 10, "Mono12"), depth, intrinsics=INTRINSICS, table_from_camera=pose, timestamp_s=0.0)


class FakeNode:
    def __init__(self, value=None, symbolics=()):
        self.value, self.symbolics, self.executed = value, symbolics, 0

    def execute(self):
        self.executed += 1


class FakeNodes:
    def __init__(self):
        self.enabled = {}
        self.TriggerSelector, self.TriggerMode, self.TriggerSource = FakeNode(), FakeNode(), FakeNode()
        self.TriggerSoftware, self.Scan3dOutputMode = FakeNode(), FakeNode()
        self.Width, self.Height = FakeNode(1032), FakeNode(772)
        self.Scan3dFocalLength, self.Scan3dAspectRatio = FakeNode(1100.0), FakeNode(1.0)
        self.Scan3dPrincipalPointU, self.Scan3dPrincipalPointV = FakeNode(516.0), FakeNode(385.0)
        self.ComponentSelector = FakeNode("Range", ("Range", "Intensity", "Confidence", "Normal"))
        nodes = self

        class Enable:
            @property
            def value(self):
                return nodes.enabled[nodes.ComponentSelector.value]

            @value.setter
            def value(self, on):
                nodes.enabled[nodes.ComponentSelector.value] = on

        class Ids:
            @property
            def value(self):
                return {"Intensity": 7, "Range": 3, "Confidence": 9, "Normal": 4}[nodes.ComponentSelector.value]

        self.ComponentEnable, self.ComponentIDValue = Enable(), Ids()


class FakeBuffer:
    def __init__(self, parts):
        self.payload = types.SimpleNamespace(components=parts)
        self.queued = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.queued = True


class FakeAcquirer:
    def __init__(self, frames):
        self.remote_device = types.SimpleNamespace(node_map=FakeNodes())
        self.frames, self.started = list(frames), False

    def start(self):
        self.started = True

    def try_fetch(self, timeout):
        return self.frames.pop(0) if self.frames else None


def test_open_phoxi_configures_the_camera_and_captures_parts_by_component_id(tmp_path):
    producer = tmp_path / "producer.cti"
    producer.write_bytes(b"")
    intensity, depth = phoxi_parts()
    acquirer = FakeAcquirer([FakeBuffer([depth, intensity])])  # Range (ID 3) arrives before Intensity (ID 7)

    class Harvester:
        device_info_list = [types.SimpleNamespace(property_dict={"serial_number": "PHX-1"})]

        def add_file(self, path, check_existence, check_validity):
            self.path = path

        def update(self):
            pass

        def create(self, search):
            assert search == {"serial_number": "PHX-1"}
            return acquirer

        def reset(self):
            pass

    camera = open_phoxi(dataclasses.replace(CONFIG.yumi, camera_producer_cti=str(producer)), CONFIG.camera, Harvester)
    nodes = acquirer.remote_device.node_map
    assert (nodes.TriggerMode.value, nodes.TriggerSource.value, nodes.Scan3dOutputMode.value) == ("On", "Software", "ProjectedC")
    assert nodes.enabled == {"Range": True, "Intensity": True, "Confidence": False, "Normal": False}
    assert acquirer.started and camera.component_order == ("Range", "Intensity")
    assert (camera.intrinsics.fx_px, camera.intrinsics.cx_px) == (1100.0, 516.0)
    obs = camera.capture()
    assert nodes.TriggerSoftware.executed == 1
    assert obs.image[0, 0] == 255 and obs.depth_m[0, 0] == pytest.approx(0.98)
    with pytest.raises(CameraTimeout):
        camera.capture()


def test_phoxi_camera_needs_both_components_named():
    with pytest.raises(ValueError, match="component_order"):
        PhoxiCamera(FakeAcquirer([]), None, component_order=("Intensity",), intrinsics=INTRINSICS, table_from_camera=np.eye(4))
