"""Looking: capture an image, find endpoints (or where a hidden one may be), trace the cable into a full state."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np
from py_trees.common import Status

from behaviours import keys
from behaviours.failures import FailureKind
from behaviours.jobs import JobBehaviour, JobFailed
from hardware.interfaces import HardwareError, Observation

DARK_GREY = 8  # a frame with no pixel brighter than this saw nothing: no exposure, a covered lens
SATURATED_SHARE = 0.5  # more pixels than this at full scale: overexposed, the cable drowns in it
DEPTH_HOLES_SHARE = 0.5  # more depth than this not finite: no heights to grasp at (a few holes are normal)


def unusable_frame(observation: Observation, last_move: dict | None) -> tuple[str, str] | None:
    """(code, message) of what makes `observation` unusable, None for a usable one.

    A frame taken no later than the look the last move was planned from (`look_timestamp_s` of an
    entry of /actions) shows the cable before that move, if the move spent any robot time.
    """
    image, depth = observation.image, observation.depth_m
    if int(image.max()) <= DARK_GREY:
        return "frame_black", f"no pixel brighter than {DARK_GREY}: the camera saw nothing"
    saturated = float(np.mean(image >= np.iinfo(image.dtype).max))
    if saturated > SATURATED_SHARE:
        return "frame_saturated", f"{saturated:.0%} of the pixels at full scale: overexposed"
    holes = float(np.mean(~np.isfinite(depth)))
    if holes > DEPTH_HOLES_SHARE:
        return "depth_nan", f"{holes:.0%} of the depth is not finite"
    if last_move is not None and last_move["robot_seconds"] > 0 and observation.timestamp_s <= last_move["look_timestamp_s"]:
        return "frame_stale", (
            f"taken at t = {observation.timestamp_s:.3f} s, no later than the look of the last move "
            f"(t = {last_move['look_timestamp_s']:.3f} s): it shows the cable before that move"
        )
    return None


class Capture(JobBehaviour):
    """Take a picture, refusing one no look can use (`unusable_frame`) or none at all (a camera error).

    Each refusal is a typed perception failure (`frame_black`, `frame_stale`, the camera error's
    reason ...), so a `Retry` above it takes another picture and the record keeps every attempt.
    """

    reads = (keys.ACTIONS,)
    writes = (keys.OBSERVATION,)
    unexpected_error_kind = FailureKind.PERCEPTION

    def inputs(self):
        actions = self.blackboard.get(keys.ACTIONS)
        return actions[-1] if actions else None

    def work(self, last_move, cancel: threading.Event):
        try:
            observation = self.services.camera.capture()
        except HardwareError as error:
            raise JobFailed(FailureKind.PERCEPTION, error.reason, str(error)) from None
        problem = unusable_frame(observation, last_move)
        if problem is not None:
            raise JobFailed(FailureKind.PERCEPTION, *problem)
        return observation

    def finish(self, observation) -> Status:
        self.blackboard.set(keys.OBSERVATION, observation)
        self.services.record.save_observation(observation)
        height, width = observation.image.shape[:2]
        self.feedback_message = f"{width}x{height} image"
        return Status.SUCCESS


class DetectEndpoints(JobBehaviour):
    reads = (keys.OBSERVATION,)
    writes = (keys.ENDPOINTS,)
    unexpected_error_kind = FailureKind.PERCEPTION

    def inputs(self):
        return self.blackboard.get(keys.OBSERVATION)

    def work(self, observation, cancel: threading.Event):
        return timed_compute(self.services, "detect_endpoints", lambda: tuple(self.services.perception.detect_endpoints(observation)))

    def finish(self, endpoints) -> Status:
        self.blackboard.set(keys.ENDPOINTS, endpoints)
        self.services.record.event("endpoints", behaviour=self.name, endpoints_px=[list(map(float, e)) for e in endpoints])
        if not endpoints:
            return self.fail(FailureKind.PRECONDITION, "no_endpoints", "no usable endpoint in the image")
        self.feedback_message = f"{len(endpoints)} endpoint(s)"
        return Status.SUCCESS


@dataclass(frozen=True)
class HiddenEnds:
    """Where a look with no free endpoint may find one: cable leaving the view, ends against other strands."""

    exits_px: tuple  # (x, y) on each strand that leaves the view
    touching_ends: tuple  # perception.endpoints.TouchingEnd, in the random order they are tried


class FindHiddenEnds(JobBehaviour):
    """No free endpoint in view: find where one may hide, for the seeking moves to try.

    Ends against other strands are tried in a random order (services.rng), so that none is
    favoured look after look.
    """

    reads = (keys.OBSERVATION,)
    writes = (keys.HIDDEN_ENDS,)
    unexpected_error_kind = FailureKind.PERCEPTION

    def inputs(self):
        return self.blackboard.get(keys.OBSERVATION)

    def work(self, observation, cancel: threading.Event):
        def find():
            touching = self.services.perception.touching_ends(observation)
            order = self.services.rng.permutation(len(touching))
            return HiddenEnds(tuple(self.services.perception.cable_exits(observation)), tuple(touching[i] for i in order))

        return timed_compute(self.services, "find_hidden_ends", find)

    def finish(self, hidden: HiddenEnds) -> Status:
        self.blackboard.set(keys.HIDDEN_ENDS, hidden)
        self.feedback_message = f"{len(hidden.exits_px)} exit(s), {len(hidden.touching_ends)} end(s) against a strand"
        return Status.SUCCESS


class EstimateState(JobBehaviour):
    """Trace from the best endpoint that yields a trace; a perception error tries the next one.

    `knot_rule` is the knot the grasp points are chosen for ("invariants" or "heuristic", as the
    tree's `KnotFound`); `retry_from_other_end`: a trace that runs back on itself, or reaches an end
    far short of the cable or leaving visible cable untraced, is traced again from the cable's
    other visible end (`perception.state.other_end`); the tree sees one trace.
    """

    reads = (keys.OBSERVATION, keys.ENDPOINTS)
    writes = (keys.STATE,)
    unexpected_error_kind = FailureKind.PERCEPTION

    def __init__(self, name: str, knot_rule: str, retry_from_other_end: bool):
        super().__init__(name)
        self.knot_rule, self.retry_from_other_end = knot_rule, retry_from_other_end

    def inputs(self):
        return self.blackboard.get(keys.OBSERVATION), self.blackboard.get(keys.ENDPOINTS)

    def work(self, inputs, cancel: threading.Event):
        observation, endpoints = inputs
        errors = []
        perception = self.services.perception
        for start in endpoints:
            if cancel.is_set():
                raise JobFailed(FailureKind.CANCELLED, "cancelled", "pre-empted before tracing")
            try:
                return timed_compute(
                    self.services,
                    "estimate",
                    lambda start=start: perception.estimate(
                        observation, start, endpoints, knot_rule=self.knot_rule, retry_from_other_end=self.retry_from_other_end
                    ),
                    trace_steps=lambda state: state.trace.steps,
                )
            except ValueError as error:
                errors.append(f"from {tuple(round(float(v)) for v in start)}: {error}")
        raise JobFailed(FailureKind.PERCEPTION, "trace_failed", "; ".join(errors) or "no start point")

    def finish(self, state) -> Status:
        self.blackboard.set(keys.STATE, state)
        self.services.record.save_state(self.blackboard.get(keys.OBSERVATION), state)
        topology = state.topology
        self.feedback_message = (
            f"trace {len(state.trace.points)} pts, end {state.trace.end.name}{' (far end by length)' if state.end_by_length else ''}, "
            f"{len(state.crossings)} crossing visits, {state.coverage.untraced_px:.0f} px untraced, {topology.status}"
        )
        return Status.SUCCESS


def timed_compute(services, call: str, compute, trace_steps=lambda result: 0):
    """Run `compute` and charge it to the session clock as `call` (an estimate also by its trace's steps)."""
    started, started_cpu = time.perf_counter(), time.thread_time()
    result = None
    try:
        result = compute()
        return result
    finally:
        steps = 0 if result is None else trace_steps(result)
        services.clock.add_compute(call, time.perf_counter() - started, cpu_s=time.thread_time() - started_cpu, trace_steps=steps)
