"""Looking: capture an image, find endpoints, trace the cable into a full state."""
from __future__ import annotations

import threading
import time

from py_trees.common import Status

from behaviours import keys
from behaviours.failures import FailureKind
from behaviours.jobs import JobBehaviour, JobFailed


class Capture(JobBehaviour):
    writes = (keys.OBSERVATION,)
    unexpected_error_kind = FailureKind.PERCEPTION

    def work(self, inputs, cancel: threading.Event):
        return self.services.camera.capture()

    def finish(self, observation) -> Status:
        self.blackboard.set(keys.OBSERVATION, observation)
        self.services.record.save_observation(observation)
        return Status.SUCCESS


class DetectEndpoints(JobBehaviour):
    reads = (keys.OBSERVATION,)
    writes = (keys.ENDPOINTS,)
    unexpected_error_kind = FailureKind.PERCEPTION

    def inputs(self):
        return self.blackboard.get(keys.OBSERVATION)

    def work(self, observation, cancel: threading.Event):
        return _timed(self.services, lambda: tuple(self.services.perception.detect_endpoints(observation)))

    def finish(self, endpoints) -> Status:
        self.blackboard.set(keys.ENDPOINTS, endpoints)
        self.services.record.event("endpoints", behaviour=self.name, endpoints_px=[list(map(float, e)) for e in endpoints])
        if not endpoints:
            return self.fail(FailureKind.PRECONDITION, "no_endpoints", "no usable endpoint in the image")
        self.feedback_message = f"{len(endpoints)} endpoint(s)"
        return Status.SUCCESS


class EstimateState(JobBehaviour):
    """Trace from the best endpoint that yields a trace; a perception error tries the next one."""

    reads = (keys.OBSERVATION, keys.ENDPOINTS)
    writes = (keys.STATE,)
    unexpected_error_kind = FailureKind.PERCEPTION

    def inputs(self):
        return self.blackboard.get(keys.OBSERVATION), self.blackboard.get(keys.ENDPOINTS)

    def work(self, inputs, cancel: threading.Event):
        observation, endpoints = inputs
        errors = []
        for start in endpoints:
            if cancel.is_set():
                raise JobFailed(FailureKind.CANCELLED, "cancelled", "pre-empted before tracing")
            try:
                return _timed(self.services, lambda: self.services.perception.estimate(observation, start, endpoints))
            except ValueError as error:
                errors.append(f"from {tuple(round(float(v)) for v in start)}: {error}")
        raise JobFailed(FailureKind.PERCEPTION, "trace_failed", "; ".join(errors) or "no start point")

    def finish(self, state) -> Status:
        self.blackboard.set(keys.STATE, state)
        self.services.record.save_state(self.blackboard.get(keys.OBSERVATION), state)
        topology = state.topology
        self.feedback_message = (
            f"trace {len(state.trace.points)} pts, end {state.trace.end.name}, "
            f"{len(state.crossings)} crossing visits, {state.coverage.untraced_px:.0f} px untraced, {topology.status}"
        )
        return Status.SUCCESS


def _timed(services, compute):
    started = time.perf_counter()
    try:
        return compute()
    finally:
        services.clock.add_compute(time.perf_counter() - started)
