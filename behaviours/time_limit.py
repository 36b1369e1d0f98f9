"""A session time limit on the session clock (robot time plus compute), not on wall time.

py_trees' own Timeout uses wall time; in simulation the robot's time is what the paper's
15-minute limit means.
"""
from __future__ import annotations

import py_trees
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.failures import FailureKind, FailureReason


class SessionTimeLimit(py_trees.decorators.Decorator):
    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, limit_s: float):
        super().__init__(name=name, child=child)
        self.limit_s = limit_s
        self.blackboard = self.attach_blackboard_client(name=name)
        self.blackboard.register_key(keys.FAILURE, access=Access.WRITE)
        self.services = None

    def setup(self, **kwargs) -> None:
        self.services = kwargs["services"]

    def update(self) -> Status:
        elapsed = self.services.clock.seconds
        if elapsed >= self.limit_s and self.decorated.status == Status.RUNNING:
            self.decorated.stop(Status.INVALID)
            reason = FailureReason(FailureKind.TIME_LIMIT, "time_limit", f"{elapsed:.0f} s >= {self.limit_s:.0f} s", self.name)
            self.blackboard.set(keys.FAILURE, reason)
            self.services.record.event("failure", **reason.to_json())
            self.feedback_message = str(reason)
            return Status.FAILURE
        self.feedback_message = f"{elapsed:.0f} / {self.limit_s:.0f} s"
        return self.decorated.status
