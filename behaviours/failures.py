"""Typed failure reasons, so a session log says why a branch failed instead of a bare FAILURE."""

from __future__ import annotations

import enum
from dataclasses import asdict, dataclass

import py_trees
from py_trees.common import Access, Status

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


class RetryOnFailure(py_trees.decorators.Decorator):
    """Its child again from its start after a failure `retries()` accepts, as often as it takes (the session's time
    limit, above, ends one that never gets past); any other failure ends it. The tries so far go to `tries_key`."""

    tries_key: str
    again_from: str  # where the child is taken again from, for the feedback

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour):
        super().__init__(name=name, child=child)
        self.blackboard = self.attach_blackboard_client(name=name)
        self.blackboard.register_key(keys.FAILURE, access=Access.READ)
        self.blackboard.register_key(self.tries_key, access=Access.WRITE)
        self.tries = 0

    def initialise(self) -> None:
        self.tries = 0
        self.blackboard.set(self.tries_key, 0)

    def update(self) -> Status:
        if self.decorated.status != Status.FAILURE:
            return self.decorated.status
        failure = self.blackboard.get(keys.FAILURE) if self.blackboard.exists(keys.FAILURE) else None
        if failure is None or not self.retries(failure):
            self.feedback_message = f"not taken again: {failure or 'no reason recorded'}"
            return Status.FAILURE
        self.tries += 1
        self.blackboard.set(self.tries_key, self.tries)
        self.feedback_message = f"try {self.tries} ended {failure.code}; taken again from {self.again_from}"
        return Status.RUNNING

    def retries(self, failure: FailureReason) -> bool:
        raise NotImplementedError


class RetryAfterRobotFault(RetryOnFailure):
    """One step of a job that the robot's faults may interrupt: after an execution failure the step runs again from
    its start (its own look); any other failure ends it at once.

    A missed or slipped grasp, a command that timed out or failed, a protective stop: the cell's
    transient faults, which a fresh look and the same step usually get past, so none of them ends a
    session. A failure of perception, planning or a postcondition would recur on the same cable, and
    a stopped controller needs a person (`SESSION_ENDING_CODES`).
    """

    tries_key = keys.ROBOT_FAULT_RETRIES
    again_from = "a new look"

    def retries(self, failure: FailureReason) -> bool:
        return failure.kind is FailureKind.EXECUTION and not failure.ends_session
