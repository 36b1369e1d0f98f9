"""A YuMi SmartGripper driven through RAPID I/O signals over RWS.

A RAPID routine on the controller runs SmartGripper commands when the run signal pulses: it
reads the command code and the target gap from two analog signals, and the gripper reports its
measured finger gap on a third. Every command waits until that gap settles, then returns it, so
the robot can tell a pinch on the cable from fingers that closed on nothing.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

from hardware.interfaces import Arm, MotionTimeout
from hardware.yumi.controller import RwsController

MOVE_TO = 3  # SmartGripper command codes (ABB's StateMachine numbering)
GRIP_IN = 4
RUN_SIGNAL = "RUN_SG_ROUTINE"  # digital: pulse to run the command
PULSE_S = 0.05
POLL_S = 0.05
SETTLED_POLLS = 3  # consecutive readings within SETTLED_TOLERANCE_MM
SETTLED_TOLERANCE_MM = 0.1
STROKE_MM = 25.0  # the SmartGripper's finger gap range is 0-25 mm


@dataclass(frozen=True)
class GripperSignals:
    """Names of one gripper's signals on the controller (virtual signals: network Local, unit DRV_1)."""

    command: str  # analog: command code
    target_mm: str  # analog: target gap for MOVE_TO
    actual_mm: str  # analog: measured gap
    network: str = "Local"
    unit: str = "DRV_1"


SIGNALS: dict[Arm, GripperSignals] = {
    "left": GripperSignals("cmd_GripperState_L", "cmd_GripperPos_L", "hand_ActualPosition_L"),
    "right": GripperSignals("cmd_GripperState_R", "cmd_GripperPos_R", "hand_ActualPosition_R"),
}


class SmartGripper:
    def __init__(
        self,
        controller: RwsController,
        arm: Arm,
        *,
        signals: GripperSignals,
        stroke_s: float,
        timeout_s: float,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ):
        """`stroke_s` is the least time a command takes (the gap is only read after it);
        `timeout_s` bounds the wait for the gap to settle."""
        self.controller = controller
        self.arm = arm
        self.signals = signals
        self.stroke_s = stroke_s
        self.timeout_s = timeout_s
        self._clock = clock
        self._sleep = sleep

    def grip_in(self) -> float:
        """Close with the gripping force until the fingers stop; returns the measured gap in mm."""
        return self._run(GRIP_IN)

    def move_to(self, gap_mm: float) -> float:
        """Open or close to `gap_mm`; returns the measured gap in mm."""
        if not 0.0 <= gap_mm <= STROKE_MM:
            raise ValueError(f"{self.arm} gripper gap must be within its 0-{STROKE_MM:g} mm stroke, got {gap_mm} mm")
        self.controller.set_analog(self.signals.target_mm, float(gap_mm), self.signals.network, self.signals.unit)
        return self._run(MOVE_TO)

    def gap_mm(self) -> float:
        return self.controller.get_analog(self.signals.actual_mm, self.signals.network, self.signals.unit)

    def _run(self, command: int) -> float:
        s = self.signals
        self.controller.set_analog(s.command, float(command), s.network, s.unit)
        self.controller.set_digital(RUN_SIGNAL, True, s.network, s.unit)
        self._sleep(PULSE_S)
        self.controller.set_digital(RUN_SIGNAL, False, s.network, s.unit)
        started = self._clock()
        self._sleep(self.stroke_s)
        last, steady = self.gap_mm(), 0
        while steady < SETTLED_POLLS:
            if self._clock() - started > self.timeout_s:
                raise MotionTimeout(f"{self.arm} gripper still moving after {self.timeout_s} s (gap {last:.1f} mm)")
            self._sleep(POLL_S)
            gap = self.gap_mm()
            steady = steady + 1 if abs(gap - last) <= SETTLED_TOLERANCE_MM else 0
            last = gap
        return last
