"""The YuMi's SmartGrippers: commands that RAPID runs, and what the fingers report back.

A gripper command is a step of a program (`motion.GripperCommand`), run in its arm's task by
HandloomExec.mod through ABB's SmartGripper routines (`g_MoveTo`, `g_GripIn`) while RAPID runs;
they return when the fingers stop. The module then reports, in the task's completion event,
whether the gripper is calibrated and the raw value of its position signal,
`hand_ActualPosition_L` / `hand_ActualPosition_R`. That signal counts tenths of a millimetre
(250 is the full 25 mm stroke); `gap_mm_from_signal` is the one place it becomes millimetres.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from hardware.interfaces import Arm
from hardware.yumi.errors import GripperFault, ProgramFailed

STROKE_MM = 25.0  # the SmartGripper's finger gap range is 0-25 mm
SIGNAL_UNITS_PER_MM = 10.0  # hand_ActualPosition_<L|R> is in tenths of a millimetre


def gap_mm_from_signal(raw: float) -> float:
    """The finger gap in mm from the SmartGripper position signal's value (tenths of a mm)."""
    return float(raw) / SIGNAL_UNITS_PER_MM


@dataclass(frozen=True)
class GripperState:
    arm: Arm
    calibrated: bool
    gap_mm: float


def gripper_state(arm: Arm, completion: Mapping[str, str]) -> GripperState:
    """What an arm's completion event says of its gripper (`calibrated=TRUE position=72.0`)."""
    try:
        calibrated = completion["calibrated"].upper() == "TRUE"
        raw = float(completion["position"])
    except (KeyError, ValueError):
        raise ProgramFailed(
            f"the {arm} task's completion event carries no gripper state ({dict(completion)}); is HandloomExec.mod the version shipped with this backend?"
        ) from None
    if raw < 0:
        raise GripperFault(f"the {arm} SmartGripper reports no position (signal value {raw:g}): is its position signal configured?")
    return GripperState(arm, calibrated, gap_mm_from_signal(raw))


def check_reached(state: GripperState, target_mm: float, tolerance_mm: float) -> None:
    """A move-to must leave the fingers at the target: else they were blocked or did not move."""
    if abs(state.gap_mm - target_mm) > tolerance_mm:
        raise GripperFault(
            f"the {state.arm} SmartGripper was sent to {target_mm:.1f} mm and reports {state.gap_mm:.1f} mm "
            f"(tolerance {tolerance_mm:.1f} mm): blocked, or its fingers did not move"
        )


def check_gap(arm: Arm, gap_mm: float) -> float:
    if not 0.0 <= gap_mm <= STROKE_MM:
        raise ValueError(f"{arm} gripper gap must be within its 0-{STROKE_MM:g} mm stroke, got {gap_mm} mm")
    return float(gap_mm)
