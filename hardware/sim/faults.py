"""Faults of a real cell, injected behind the hardware interface so the tree meets them as it would there.

`FaultyCamera` and `FaultyRobot` wrap the simulated camera and robot; each call draws its faults
from its own seeded generator, always the same count of numbers per call, so a session with one
fault rate changed meets the other faults at the same calls. At most one fault per call, the
first of its kind's list (`CAMERA_FAULTS`, `MOVE_FAULTS`, `GRASP_FAULTS`) whose draw falls under
its rate. Every injected fault goes to the `FaultLog`, which the session record listens to.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from config.schema import FaultsConfig
from hardware.interfaces import (
    ARMS,
    Arm,
    BimanualRobot,
    Camera,
    CommandFailed,
    FrameUnavailable,
    GraspMissed,
    GraspMode,
    GraspSlipped,
    GripperTarget,
    HardwareError,
    MotionTimeout,
    Observation,
    ProtectiveStop,
)
from hardware.motion_checks import goals_of
from hardware.sim.robot import SimRobot
from hardware.sim.world import PinchAttachment, SimWorld

CAMERA_FAULTS = ("frame_drop", "frame_late", "frame_black", "frame_saturated", "depth_nan")
MOVE_FAULTS = ("command_failure", "command_timeout", "protective_stop", "grasp_slip")
GRASP_FAULTS = ("grasp_miss", "cable_shift")
FAULT_TYPES = CAMERA_FAULTS + MOVE_FAULTS + GRASP_FAULTS
_CAMERA_STREAM, _ROBOT_STREAM = 1, 2  # the generators' streams beside the session seed


@dataclass(frozen=True)
class InjectedFault:
    fault: str  # one of FAULT_TYPES
    detail: str


class FaultLog:
    """Every injected fault, in order; each listener hears of those before it listened and of each after."""

    def __init__(self):
        self.faults: list[InjectedFault] = []
        self._listeners: list[Callable[[InjectedFault], None]] = []

    def listen(self, listener: Callable[[InjectedFault], None]) -> None:
        for fault in self.faults:
            listener(fault)
        self._listeners.append(listener)

    def add(self, fault: str, detail: str) -> None:
        injected = InjectedFault(fault, detail)
        self.faults.append(injected)
        for listener in self._listeners:
            listener(injected)


def any_faults(rates: FaultsConfig) -> bool:
    return any(getattr(rates, name) > 0.0 for name in FAULT_TYPES)


def fault_rngs(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The camera's and the robot's generators for a session seed: independent of each other and of the camera noise."""
    return np.random.default_rng((seed, _CAMERA_STREAM)), np.random.default_rng((seed, _ROBOT_STREAM))


def _first_fault(names: tuple[str, ...], draws: np.ndarray, rates: FaultsConfig, cannot: tuple[str, ...] = ()) -> str | None:
    """The first of `names` whose draw falls under its rate, leaving out those that `cannot` happen at this call."""
    for name, draw in zip(names, draws):
        if draw < getattr(rates, name) and name not in cannot:
            return name
    return None


class FaultyCamera(Camera):
    """A camera that sometimes drops a frame, hands over the one before (`frame_late`), or a black,
    saturated or depth-less one. A fresh frame is taken at every call, faulty or not, so the inner
    camera's noise does not depend on the faults; a late frame needs an earlier one, so the first
    capture is never late."""

    def __init__(self, inner: Camera, rates: FaultsConfig, rng: np.random.Generator, log: FaultLog):
        self.inner, self.rates, self.rng, self.log = inner, rates, rng, log
        self._previous: Observation | None = None

    def capture(self) -> Observation:
        fresh = self.inner.capture()
        previous, self._previous = self._previous, fresh
        fault = _first_fault(
            CAMERA_FAULTS, self.rng.random(len(CAMERA_FAULTS)), self.rates, () if previous is not None else ("frame_late",)
        )
        if fault is None:
            return fresh
        if fault == "frame_drop":
            self.log.add(fault, f"frame at t = {fresh.timestamp_s:.3f} s dropped")
            raise FrameUnavailable(f"the camera delivered no frame (injected drop at t = {fresh.timestamp_s:.3f} s)")
        if fault == "frame_late":
            self.log.add(fault, f"the frame of t = {previous.timestamp_s:.3f} s handed over at t = {fresh.timestamp_s:.3f} s")
            return previous
        self.log.add(fault, f"frame at t = {fresh.timestamp_s:.3f} s")
        if fault == "frame_black":
            return dataclasses.replace(fresh, image=np.zeros_like(fresh.image))
        if fault == "frame_saturated":
            return dataclasses.replace(fresh, image=np.full_like(fresh.image, np.iinfo(fresh.image.dtype).max))
        return dataclasses.replace(fresh, depth_m=np.full_like(fresh.depth_m, np.nan))


class FaultyRobot(BimanualRobot):
    """The simulated robot with a real controller's failures.

    Per move: the controller refuses it (`CommandFailed`), never confirms it (`MotionTimeout`
    after waiting `motion_timeout_s`), stops partway (`ProtectiveStop`, latched: every call but
    `reset` refuses until then), or, while a gripper pinches the cable, the pinch lets go partway
    (`GraspSlipped`). Per grasp: the fingers close on nothing (`GraspMissed`), or, at a move's first
    grasp (no gripper holds the cable yet), the cable shifts first by up to `cable_shift_max_m`.
    """

    def __init__(
        self, inner: SimRobot, world: SimWorld, rates: FaultsConfig, rng: np.random.Generator, log: FaultLog, *, motion_timeout_s: float
    ):
        self.inner, self.world, self.rates, self.rng, self.log = inner, world, rates, rng, log
        self.motion_timeout_s = motion_timeout_s
        self._waited_s = 0.0  # robot time that passed without the inner robot's motion: waiting on a timeout, a missed grasp
        self._stopped = False

    # -- BimanualRobot ------------------------------------------------------------------------
    def move(self, targets: Mapping[Arm, GripperTarget] | GripperTarget) -> None:
        self._refuse_while_stopped("move")
        goals = goals_of(targets)
        draws = self.rng.random(len(MOVE_FAULTS))
        fraction = float(self.rng.random())
        pinching = [arm for arm in ARMS if isinstance(self.world.attachment(arm), PinchAttachment)]
        fault = _first_fault(MOVE_FAULTS, draws, self.rates, () if pinching else ("grasp_slip",))
        if fault is None:
            self.inner.move(targets)
            return
        arms = ", ".join(goals)
        if fault == "command_failure":
            self.log.add(fault, f"move of {arms} refused")
            raise CommandFailed(f"the controller refused the move of {arms} (injected)")
        if fault == "command_timeout":
            self.log.add(fault, f"move of {arms} never confirmed")
            self._wait(self.motion_timeout_s)
            raise MotionTimeout(f"the move of {arms} was not confirmed within {self.motion_timeout_s:.0f} s (injected)")
        for target in goals.values():
            self.inner.workspace.check_target(target)  # a move the robot would refuse is refused, not stopped
        self._part_way(goals, fraction)
        if fault == "protective_stop":
            self._stopped = True
            self.log.add(fault, f"move of {arms} stopped {fraction:.0%} of the way")
            raise ProtectiveStop(f"protective stop {fraction:.0%} of the way through the move of {arms} (injected); reset before moving")
        self.world.detach(pinching[0])
        self.log.add(fault, f"{pinching[0]} pinch let go {fraction:.0%} of the way through the move of {arms}")
        raise GraspSlipped(f"the cable slipped out of the {pinching[0]} pinch {fraction:.0%} of the way through the move (injected)")

    def grasp(self, arm: Arm, mode: GraspMode) -> None:
        self._refuse_while_stopped("grasp")
        draws = self.rng.random(len(GRASP_FAULTS))
        direction, distance = self.rng.random(2)
        holding = any(self.world.attachment(a) is not None for a in ARMS)
        fault = _first_fault(GRASP_FAULTS, draws, self.rates, ("cable_shift",) if holding else ())
        if fault == "grasp_miss":
            self.log.add(fault, f"{arm} {mode.value} grasp")
            self._wait(self.inner.config.grasp_seconds)
            raise GraspMissed(f"{arm} gripper closed on nothing (injected miss)")
        if fault == "cable_shift":
            shift_m = distance * self.rates.cable_shift_max_m * np.array([np.cos(2 * np.pi * direction), np.sin(2 * np.pi * direction)])
            shift_cables(self.world, shift_m)
            self.log.add(fault, f"cable moved ({shift_m[0] * 100:.1f}, {shift_m[1] * 100:.1f}) cm before the {arm} {mode.value} grasp")
        self.inner.grasp(arm, mode)

    def release(self, arm: Arm) -> None:
        self._refuse_while_stopped("release")
        self.inner.release(arm)

    def home(self) -> None:
        self._refuse_while_stopped("home")
        self.inner.home()

    def reset(self) -> None:
        self._stopped = False

    @property
    def robot_seconds(self) -> float:
        return self.inner.robot_seconds + self._waited_s

    def close(self) -> None:
        self.inner.close()

    # -- internals ----------------------------------------------------------------------------
    def _refuse_while_stopped(self, call: str) -> None:
        if self._stopped:
            raise ProtectiveStop(f"{call} refused: a protective stop is latched; reset first")

    def _part_way(self, goals: dict[Arm, GripperTarget], fraction: float) -> None:
        """Move `fraction` of the straight way to `goals`; where that point lies off the workspace
        (a move out from the park position), the arms stop before they moved."""
        partial = {}
        for arm, target in goals.items():
            start, yaw = self.world.gripper_position_m(arm), self.world.gripper_yaw_rad(arm)
            position = start + fraction * (np.asarray(target.position_m, dtype=float) - start)
            turn = float(np.arctan2(np.sin(target.yaw_rad - yaw), np.cos(target.yaw_rad - yaw)))
            partial[arm] = GripperTarget(arm, tuple(float(v) for v in position), yaw + fraction * turn)
        try:
            for target in partial.values():
                self.inner.workspace.check_target(target)
        except HardwareError:
            return
        self.inner.move(partial)

    def _wait(self, seconds: float) -> None:
        """Time passes on the cell as on the robot's clock, so the next frame is newer than the look before."""
        self.world.step(seconds)
        self._waited_s += seconds


def shift_cables(world: SimWorld, shift_m: np.ndarray) -> None:
    """Translate every cable by `shift_m` (x, y) on the table, as a bump would; its shape and velocities are kept."""
    model, data = world.model, world.data
    for cable in range(world.cable_count):
        for vertex in range(len(world.cable_points_m(cable))):
            joint = model.body_jntadr[world.vertex_body_id(cable, vertex)]  # the vertex's x, y, z slide joints, in order
            address = model.jnt_qposadr[joint]
            data.qpos[address : address + 2] += shift_m
    mujoco.mj_forward(model, data)


def with_faults(
    camera: Camera, robot: SimRobot, world: SimWorld, rates: FaultsConfig, seed: int
) -> tuple[FaultyCamera, FaultyRobot, FaultLog]:
    """The simulated `camera` and `robot` behind fault injection at `rates`, seeded by the session's `seed`."""
    log = FaultLog()
    camera_rng, robot_rng = fault_rngs(seed)
    return (
        FaultyCamera(camera, rates, camera_rng, log),
        FaultyRobot(robot, world, rates, robot_rng, log, motion_timeout_s=robot.config.motion_timeout_s),
        log,
    )
