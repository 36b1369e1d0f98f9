"""Acting: each behaviour runs one manipulation primitive through the injected service.

A behaviour decides what its move is for (where to grasp: a knot, a hidden end, skipped cable;
how far to pull); the service plans that move, refuses it when no plan exists, and executes it.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from py_trees.common import Status

from behaviours import keys
from behaviours.failures import ARMS_STOPPED_CODES, FailureKind, FailureReason
from behaviours.jobs import JobBehaviour, JobFailed
from hardware.interfaces import HardwareError
from manipulation import escalated_partial_pull_m

REFUSALS = (FailureKind.PLANNING, FailureKind.PRECONDITION)  # the robot never moved: same look, same refusal
MISSES = ("grasp_missed",)  # the robot moved but never held the cable


@dataclass(frozen=True)
class LastMove:
    """An executed move and the look it was planned from, so the next move can tell it repeats it."""

    move: str  # the primitive
    look: tuple
    repeats: int  # moves of this kind executed just before it from the same look


def look(trace_end: str, crossings: int, status: str, genus: int | None) -> tuple:
    """What the tree decides on: how the trace ended, its crossing count and the knot verdict."""
    return (trace_end, crossings, status, genus)


def look_of(state) -> tuple:
    """The look of `state`; a trace that reached the far end by length looks like one that reached an end."""
    end = "ENDPOINT" if state.end_by_length else state.trace.end.name
    return look(end, len(state.crossings), state.topology.status, state.topology.genus)


def planned_move(move: str, state, last: LastMove | None) -> LastMove:
    """A `move` planned from `state`, counting those of its kind run just before it from the same look."""
    seen = look_of(state)
    repeats = last.repeats + 1 if last is not None and last.move == move and last.look == seen else 0
    return LastMove(move, seen, repeats)


class ManipulationAction(JobBehaviour):
    """Runs one primitive through the service; the outcome is logged to /actions and the record.

    Moves that leave the cable as it was (refused: no valid plan, no grasp points; or run with a
    missed grasp) are counted in /stalled_moves, since the next look would lead to the same move;
    any other outcome resets the count. An executed move sets /last_move (`executed_move()`). Each
    entry of /actions keeps the timestamp of the look the move was planned from, so a later frame
    no newer than it is known to show the cable before the move (`perception_actions.unusable_frame`).
    """

    reads = (keys.OBSERVATION, keys.STATE)
    writes = (keys.ACTIONS, keys.STALLED, keys.LAST_MOVE)
    primitive = ""

    def initialise(self) -> None:
        self._look_timestamp_s = float(self.blackboard.get(keys.OBSERVATION).timestamp_s)
        super().initialise()

    def fail(self, kind: FailureKind, code: str, message: str) -> Status:
        if kind in REFUSALS:
            self.blackboard.set(keys.STALLED, self.blackboard.get(keys.STALLED) + 1)
        return super().fail(kind, code, message)

    def inputs(self):
        return self.blackboard.get(keys.OBSERVATION), self.blackboard.get(keys.STATE)

    def finish(self, outcome) -> Status:
        entry = {
            "primitive": self.primitive,
            "behaviour": self.name,
            "ok": bool(outcome.ok),
            "reason": outcome.reason,
            "message": outcome.message,
            "robot_seconds": float(outcome.robot_seconds),
            "plan": outcome.parameters,
            "look_timestamp_s": self._look_timestamp_s,
        }
        actions = list(self.blackboard.get(keys.ACTIONS))
        actions.append(entry)
        self.blackboard.set(keys.ACTIONS, actions)
        missed = not outcome.ok and outcome.reason in MISSES
        self.blackboard.set(keys.STALLED, self.blackboard.get(keys.STALLED) + 1 if missed else 0)
        self.services.record.event("action", **entry)
        if outcome.ok:
            self.blackboard.set(keys.LAST_MOVE, self.executed_move())
            self.feedback_message = f"{self.primitive} done in {outcome.robot_seconds:.1f} robot s"
            return Status.SUCCESS
        kind = FailureKind.CANCELLED if outcome.reason == "cancelled" else FailureKind.EXECUTION
        return self.fail(kind, outcome.reason or "failed", outcome.message)

    def executed_move(self) -> LastMove | None:
        """What /last_move becomes once this move has run; None where no later move asks whether it repeats it."""
        return None


class PerturbAnywhere(ManipulationAction):
    """No usable endpoint: nudge the cable at a random cable pixel, for a different look."""

    reads = (keys.OBSERVATION,)
    primitive = "perturbation"

    def inputs(self):
        return self.blackboard.get(keys.OBSERVATION)

    def work(self, observation, cancel: threading.Event):
        return self.services.manipulation.perturb_anywhere(observation, cancel)


class SeekingMove(ManipulationAction):
    """One way of bringing a hidden end into view, tried on each candidate in /hidden_ends in turn.

    Where no candidate gives a plan, it declines: FAILURE, with no stall counted or failure
    reported, so the tree tries its next way. Once it has moved it has done its part, whatever the
    outcome (which the record and /failure keep): SUCCESS, and the look after it tells.
    """

    reads = (keys.OBSERVATION, keys.HIDDEN_ENDS)
    candidates_key = ""  # the HiddenEnds field this move tries

    def inputs(self):
        return self.blackboard.get(keys.OBSERVATION), getattr(self.blackboard.get(keys.HIDDEN_ENDS), self.candidates_key)

    def work(self, inputs, cancel: threading.Event):
        observation, candidates = inputs
        reasons = []
        for candidate in candidates:
            try:
                return self.move(observation, candidate, cancel)
            except JobFailed as refusal:
                if refusal.kind is not FailureKind.PLANNING:
                    raise
                reasons.append(str(refusal))
        raise JobFailed(FailureKind.PLANNING, "declined", "; ".join(reasons) or f"no {self.candidates_key.replace('_', ' ')} in view")

    def move(self, observation, candidate, cancel: threading.Event):
        raise NotImplementedError

    def fail(self, kind: FailureKind, code: str, message: str) -> Status:
        if code == "declined":
            self.feedback_message = f"declined: {message}"
            self.services.record.event("declined", behaviour=self.name, message=message)
            return Status.FAILURE
        return super().fail(kind, code, message)

    def finish(self, outcome) -> Status:
        super().finish(outcome)
        return Status.SUCCESS


class BringExitingCableIn(SeekingMove):
    """Drag cable that leaves the view back in (an exposure move): an end lies out there."""

    primitive = "exposure"
    candidates_key = "exits_px"

    def move(self, observation, exit_px, cancel: threading.Event):
        return self.services.manipulation.expose(observation, exit_px, None, cancel)


class PullEndOffStrand(SeekingMove):
    """Pull an end that runs into another strand back along its own cable, off that strand (a perturbation aimed so)."""

    primitive = "perturbation"
    candidates_key = "touching_ends"

    def move(self, observation, end, cancel: threading.Event):
        return self.services.manipulation.pull_end_off_strand(observation, end, cancel)


class PerturbNearTrace(ManipulationAction):
    """Nudge the cable at the graspable trace point nearest to where `aim()` says."""

    primitive = "perturbation"

    def inputs(self):
        state = self.blackboard.get(keys.STATE)
        return self.blackboard.get(keys.OBSERVATION), state, self.aim(state)

    def aim(self, state) -> tuple[float, float]:
        raise NotImplementedError

    def work(self, inputs, cancel: threading.Event):
        return self.services.manipulation.perturb_near_trace(*inputs, cancel)


class PerturbTangle(PerturbNearTrace):
    """Moves keep being refused on the same look: nudge the cable where they were aimed, for a new one.

    Where: the knot's cage point if the state has one, else the trace's last point (where it left
    the cable or looped back).
    """

    def aim(self, state):
        return state.grasp.cage_px if state.grasp is not None else tuple(state.trace.points[-1])


class PerturbCrowdedStrands(PerturbNearTrace):
    """A trace short of the cable with nothing untraced in view: nudge beside where its strands crowd, a coil hides there."""

    def aim(self, state):
        return state.coverage.skipped_xy


class PerturbUntracedCable(ManipulationAction):
    """The trace skipped visible cable: move that cable, so the next look traces it (or the knot in it)."""

    primitive = "perturbation"

    def inputs(self):
        return self.blackboard.get(keys.OBSERVATION), self.blackboard.get(keys.STATE).coverage.skipped_xy

    def work(self, inputs, cancel: threading.Event):
        observation, grasp_px = inputs
        return self.services.manipulation.perturb_at(observation, grasp_px, cancel)


class Expose(ManipulationAction):
    """The trace left the workspace: drag the cable back in where it left."""

    primitive = "exposure"

    def work(self, inputs, cancel: threading.Event):
        observation, state = inputs
        return self.services.manipulation.expose(observation, state.trace.points[-1], state.trace.points, cancel)


class Dilate(ManipulationAction):
    """Cage-pinch dilation of the first knot; `partial` separates only a little (a retrace in a knot).

    `near_knot`: a partial dilation grasps within two gripper separations of the knot, not at the
    most graspable point of the whole stretch, which can lie out on a free loop. `escalate`: this
    dilation repeats one from a look the tree cannot tell from this one (`SameLookAsLast`), so it
    wiggles on its way, and a partial one pulls twice as far per repeat (5, 10, 20 cm ...).
    """

    reads = (keys.OBSERVATION, keys.STATE, keys.LAST_MOVE)

    def __init__(self, name: str, partial: bool, near_knot: bool = False, escalate: bool = False):
        super().__init__(name)
        self.partial, self.near_knot, self.escalate = partial, near_knot, escalate
        self.primitive = "partial_dilation" if partial else "cage_pinch_dilation"
        self._move: LastMove | None = None

    def inputs(self):
        observation, state = super().inputs()
        self._move = planned_move(self.primitive, state, self.blackboard.get(keys.LAST_MOVE))
        pull_m = escalated_partial_pull_m(self._move.repeats if self.escalate else 0)
        return observation, state, pull_m

    def work(self, inputs, cancel: threading.Event):
        observation, state, pull_m = inputs
        return self.services.manipulation.dilate(
            observation, state, partial=self.partial, near_knot=self.near_knot, partial_pull_m=pull_m, wiggle=self.escalate, cancel=cancel
        )

    def executed_move(self) -> LastMove | None:
        return self._move


class SeparateEndpoints(ManipulationAction):
    """Pull the two ends apart: a cable with no knot left lies open, and a hidden knot shows."""

    primitive = "endpoint_separation"

    def work(self, inputs, cancel: threading.Event):
        return self.services.manipulation.separate_endpoints(*inputs, cancel)


class RecoverArms(JobBehaviour):
    """Arms the last failure left stopped (`ARMS_STOPPED_CODES`: a latched protective stop) are reset and homed.

    A failed move opens the grippers and homes where it can (`manipulation.execute`); a latched stop
    refuses that, and the arms stay where they stopped, in the camera's view. Placed before a
    cycle's look; each such failure is recovered from once, and with none this succeeds at once.
    """

    def __init__(self, name: str):
        super().__init__(name)
        self._recovered_from: FailureReason | None = None

    def inputs(self) -> FailureReason | None:
        failure = self.blackboard.get(keys.FAILURE) if self.blackboard.exists(keys.FAILURE) else None
        stopped = failure is not None and failure.code in ARMS_STOPPED_CODES and failure is not self._recovered_from
        return failure if stopped else None

    def work(self, stopped_by: FailureReason | None, cancel: threading.Event) -> FailureReason | None:
        if stopped_by is not None:
            try:
                self.services.robot.reset()
                self.services.robot.home()
            except HardwareError as error:
                raise JobFailed(FailureKind.EXECUTION, error.reason, f"recovering from {stopped_by.code}: {error}") from None
        return stopped_by

    def finish(self, stopped_by: FailureReason | None) -> Status:
        if stopped_by is None:
            self.feedback_message = "arms ready"
            return Status.SUCCESS
        self._recovered_from = stopped_by
        self.services.record.event("arms_recovered", behaviour=self.name, after=stopped_by.code, failed_in=stopped_by.behaviour)
        self.feedback_message = f"reset and homed after {stopped_by.code} in '{stopped_by.behaviour}'"
        return Status.SUCCESS
