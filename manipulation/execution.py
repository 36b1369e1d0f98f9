"""Run a validated plan through any `BimanualRobot` and say, in a typed result, how it went.

The executor never hangs (each robot call has the robot's own timeout), can be cancelled between
steps by the behaviour tree, and leaves the robot safe after a failure: grippers open, arms home.
A protective stop is the exception: the controller refuses every command until a reset, so the
arms are left where they stopped, for the tree's reset (`behaviours.manipulation_actions.RecoverArms`).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

from hardware.interfaces import ARMS, BimanualRobot, HardwareError, ProtectiveStop
from manipulation.plans import Grasp, Home, Plan, Release, Step, Waypoint, step_label
from manipulation.validation import validate


@dataclass(frozen=True)
class ExecutionResult:
    """`reason` is None on success, else a plan-failure or hardware reason ("grasp_missed", "timeout", "cancelled", ...)."""

    ok: bool
    reason: str | None
    message: str
    robot_seconds: float
    wall_seconds: float
    steps_done: int
    parameters: dict  # the plan's own (`Plan.parameters`: where it grasped, how far it pulled), for the record


def execute(plan: Plan, robot: BimanualRobot, cancel: threading.Event | None = None) -> ExecutionResult:
    """Validate `plan` (refusing it before any motion if invalid), then run its steps in order.

    `cancel` is checked before every step; a set event stops the plan, opens the grippers and
    homes. A `HardwareError` stops it the same way, its `reason` becoming the result's.
    """
    wall_start, robot_start = time.monotonic(), robot.robot_seconds

    def result(reason: str | None, message: str, steps_done: int) -> ExecutionResult:
        return ExecutionResult(
            reason is None,
            reason,
            message,
            robot.robot_seconds - robot_start,
            time.monotonic() - wall_start,
            steps_done,
            dict(plan.parameters),
        )

    failure = validate(plan, plan.workspace, plan.robot_config)
    if failure is not None:
        return result(failure.reason, f"refused before motion: {failure.message}", 0)
    for index, step in enumerate(plan.steps):
        if cancel is not None and cancel.is_set():
            return result("cancelled", f"{plan.primitive} cancelled before step {index}{_recover(robot)}", index)
        try:
            _run(step, robot)
        except HardwareError as error:
            after = "; arms left for a reset" if isinstance(error, ProtectiveStop) else _recover(robot)
            return result(error.reason, f"{plan.primitive} step {index} ({step_label(step)}): {error}{after}", index)
        except BaseException:
            _recover(robot)
            raise
    return result(None, f"{plan.primitive} done", len(plan.steps))


def _run(step: Step, robot: BimanualRobot) -> None:
    if isinstance(step, Waypoint):
        robot.move(step.targets[0] if len(step.targets) == 1 else {t.arm: t for t in step.targets})
    elif isinstance(step, Grasp):
        robot.grasp(step.arm, step.mode)
    elif isinstance(step, Release):
        robot.release(step.arm)
    elif isinstance(step, Home):
        robot.home()
    else:
        raise TypeError(f"unknown plan step {step!r}")


def _recover(robot: BimanualRobot) -> str:
    """Open both grippers and home; returns "" or a note on what failed while recovering."""
    problems = []
    for arm in ARMS:
        try:
            robot.release(arm)
        except HardwareError as error:
            problems.append(f"release {arm}: {error}")
    try:
        robot.home()
    except HardwareError as error:
        problems.append(f"home: {error}")
    return f" (recovery failed: {'; '.join(problems)})" if problems else ""
