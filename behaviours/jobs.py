"""Behaviours whose work runs in a worker thread, so `update()` only polls and never blocks.

`initialise()` reads its inputs (on the ticking thread) and submits `work`; `update()` returns
RUNNING with a feedback message until the job is done; `terminate(INVALID)` (pre-emption) sets the
job's cancel event, which plans and long computations check between steps.
"""

from __future__ import annotations

import threading
from concurrent.futures import Future
from typing import Any

import py_trees
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.failures import FailureKind, report_failure
from behaviours.services import RecordWriteError


class JobFailed(Exception):
    """Raised inside a job to end it with a typed reason."""

    def __init__(self, kind: FailureKind, code: str, message: str):
        super().__init__(message)
        self.kind, self.code = kind, code


class JobBehaviour(py_trees.behaviour.Behaviour):
    """Base of every long action; subclasses define `inputs()`, `work(inputs, cancel)` and `finish(result)`."""

    reads: tuple[str, ...] = ()
    writes: tuple[str, ...] = ()

    def __init__(self, name: str):
        super().__init__(name)
        self.blackboard = self.attach_blackboard_client(name=name)
        for key in self.reads:
            self.blackboard.register_key(key, access=Access.READ)
        for key in (*self.writes, keys.FAILURE):
            self.blackboard.register_key(key, access=Access.WRITE)
        self.services = None
        self._future: Future | None = None
        self._cancel = threading.Event()

    def setup(self, **kwargs: Any) -> None:
        self.services = kwargs["services"]

    def initialise(self) -> None:
        self._cancel = threading.Event()
        self.feedback_message = "started"
        try:
            inputs = self.inputs()
        except JobFailed as failure:
            self._future = _failed_future(failure)
            return
        self._future = self.services.worker.submit(self.work, inputs, self._cancel)

    def update(self) -> Status:
        if not self._future.done():
            return Status.RUNNING
        error = self._future.exception()
        if error is None:
            return self.finish(self._future.result())
        if isinstance(error, JobFailed):
            return self.fail(error.kind, error.code, str(error))
        if isinstance(error, RecordWriteError):  # no branch can mend it: the session ends (app.session)
            raise error
        return self.fail(self.unexpected_error_kind, type(error).__name__, str(error))

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self._future is not None and not self._future.done():
            self._cancel.set()
            self.feedback_message = "cancelled"

    def fail(self, kind: FailureKind, code: str, message: str) -> Status:
        report_failure(self, self.blackboard, self.services.record, kind, code, message)
        return Status.FAILURE

    # what an exception that is not a JobFailed counts as (perception errors for perception jobs)
    unexpected_error_kind = FailureKind.EXECUTION

    def inputs(self) -> Any:
        """Read what the job needs from the blackboard, on the ticking thread."""
        return None

    def work(self, inputs: Any, cancel: threading.Event) -> Any:
        raise NotImplementedError

    def finish(self, result: Any) -> Status:
        """Write the result to the blackboard, on the ticking thread."""
        return Status.SUCCESS


def _failed_future(failure: JobFailed) -> Future:
    future: Future = Future()
    future.set_exception(failure)
    return future
