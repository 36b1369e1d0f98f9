"""Typed failure reasons, so a session log says why a branch failed instead of a bare FAILURE."""

from __future__ import annotations

import enum
from dataclasses import asdict, dataclass

from behaviours import keys


class FailureKind(enum.Enum):
    PRECONDITION = "precondition"  # what the action needs is not there (no endpoint, no knot points)
    PERCEPTION = "perception"  # the image could not be read as a cable state
    PLANNING = "planning"  # no valid plan (unreachable, outside the workspace, arm collision)
    EXECUTION = "execution"  # the robot failed while moving or grasping
    POSTCONDITION = "postcondition"  # the action ran but the world is not as intended
    CANCELLED = "cancelled"  # pre-empted by the tree
    TIME_LIMIT = "time_limit"  # the session ran out of time
    CYCLE_LIMIT = "cycle_limit"  # the session used all its cycles (session.max_cycles)
    RECORD = "record"  # the session record could not be written (a full disk): the session stopped


# no cycle can help: no cable in view (no move can bring it back), or the real controller stopped (emergency or
# guard stop, motors off, manual mode: a person must clear it; `hardware.yumi.errors.ControllerStopped`)
SESSION_ENDING_CODES = frozenset({"no_cable", "controller_stopped"})
ARMS_STOPPED_CODES = frozenset({"protective_stop"})  # the controller latched a stop: the arms move again only after a reset


@dataclass(frozen=True)
class FailureReason:
    kind: FailureKind
    code: str  # short machine-readable tag, e.g. "grasp_missed", "no_endpoints"
    message: str
    behaviour: str

    @property
    def ends_session(self) -> bool:
        return self.code in SESSION_ENDING_CODES

    def to_json(self) -> dict:
        return {**asdict(self), "kind": self.kind.value}

    def __str__(self) -> str:
        return f"{self.kind.value}/{self.code} in '{self.behaviour}': {self.message}"


def report_failure(behaviour, blackboard, record, kind: FailureKind, code: str, message: str) -> None:
    """Put a typed reason where a session looks for it: the blackboard's FAILURE key, the record, the tree's feedback."""
    reason = FailureReason(kind, code, message, behaviour.name)
    blackboard.set(keys.FAILURE, reason)
    record.event("failure", **reason.to_json())
    behaviour.feedback_message = str(reason)
