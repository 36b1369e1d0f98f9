"""Acting: each behaviour runs one manipulation primitive through the injected service."""
from __future__ import annotations

import threading
from dataclasses import dataclass

from py_trees.common import Status

from behaviours import keys
from behaviours.failures import FailureKind
from behaviours.jobs import JobBehaviour


REFUSALS = (FailureKind.PLANNING, FailureKind.PRECONDITION)  # the robot never moved: same look, same refusal
MISSES = ("grasp_missed",)  # the robot moved but never held the cable


@dataclass(frozen=True)
class LastMove:
    """An executed move and the look it was planned from, so the next move can tell it repeats it."""

    move: str  # the primitive, or which use of it (a dilation, a nudge of skipped cable)
    look: tuple
    repeats: int  # moves of this kind executed just before it from the same look
    in_a_row: int  # moves of this kind executed just before it, from whatever looks


def look(trace_end: str, crossings: int, status: str, genus: int | None) -> tuple:
    """What the tree decides on: how the trace ended, its crossing count and the knot verdict."""
    return (trace_end, crossings, status, genus)


def look_of(state) -> tuple:
    return look(state.trace.end.name, len(state.crossings), state.topology.status, state.topology.genus)


def planned_move(move: str, state, last: LastMove | None) -> LastMove:
    """A `move` planned from `state`, counting those run just before it: from the same look, and from any."""
    seen = look_of(state)
    same_move = last is not None and last.move == move
    repeats = last.repeats + 1 if same_move and last.look == seen else 0
    return LastMove(move, seen, repeats, last.in_a_row + 1 if same_move else 0)


class ManipulationAction(JobBehaviour):
    """Runs `primitive(observation, state, cancel)`; the outcome is logged to /actions and the record.

    Moves that leave the cable as it was (refused: no valid plan, no grasp points; or run with a
    missed grasp) are counted in /stalled_moves, since the next look would lead to the same move;
    any other outcome resets the count. An executed move sets /last_move (`executed_move()`).
    """

    reads = (keys.OBSERVATION, keys.STATE)
    writes = (keys.ACTIONS, keys.STALLED, keys.LAST_MOVE)
    primitive = ""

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


class Perturb(ManipulationAction):
    """No usable endpoint: nudge the cable near the best guess of one (or anywhere on it)."""

    reads = (keys.OBSERVATION, keys.ENDPOINTS)
    primitive = "perturbation"

    def inputs(self):
        endpoints = self.blackboard.get(keys.ENDPOINTS) if self.blackboard.exists(keys.ENDPOINTS) else ()
        return self.blackboard.get(keys.OBSERVATION), (endpoints[0] if endpoints else None)

    def work(self, inputs, cancel: threading.Event):
        observation, near_px = inputs
        return self.services.manipulation.perturb(observation, near_px, cancel)


class PerturbTangle(Perturb):
    """Moves keep being refused on the same look: nudge the cable where they were aimed, for a new one.

    Where: the knot's cage point if the state has one, else the trace's last point (where it left
    the cable or looped back).
    """

    reads = (keys.OBSERVATION, keys.STATE)

    def inputs(self):
        state = self.blackboard.get(keys.STATE)
        near_px = state.grasp.cage_px if state.grasp is not None else tuple(state.trace.points[-1])
        return self.blackboard.get(keys.OBSERVATION), state, near_px

    def work(self, inputs, cancel: threading.Event):
        return self.services.manipulation.perturb_tangle(*inputs, cancel)


class PerturbSkippedCable(ManipulationAction):
    """The trace skipped visible cable: move that cable, so the next look traces it (or the knot in it).

    Sets /last_move, so the tree can tell when the next look is one this nudge left as it was.
    """

    reads = (keys.OBSERVATION, keys.STATE, keys.LAST_MOVE)
    primitive = "perturbation"
    move = "skipped_cable_perturbation"

    def work(self, inputs, cancel: threading.Event):
        return self.services.manipulation.perturb_skipped(*inputs, cancel)

    def executed_move(self) -> LastMove | None:
        return planned_move(self.move, self.blackboard.get(keys.STATE), self.blackboard.get(keys.LAST_MOVE))


class Expose(ManipulationAction):
    primitive = "exposure"

    def work(self, inputs, cancel: threading.Event):
        return self.services.manipulation.expose(*inputs, cancel)


class Dilate(ManipulationAction):
    """Cage-pinch dilation of the first knot; `partial` separates only a little (a retrace in a knot).

    The service is told how many times in a row this dilation already ran from a look the tree
    cannot tell from this one (`repeats`): the same move again would likely change nothing again.
    With `count_any_look`, it is told how many ran in a row from whatever looks: a run of small
    dilations whose looks differ a little has not loosened the knot either.
    """

    reads = (keys.OBSERVATION, keys.STATE, keys.LAST_MOVE)

    def __init__(self, name: str, partial: bool, count_any_look: bool = False):
        super().__init__(name)
        self.partial = partial
        self.count_any_look = count_any_look
        self.primitive = "partial_dilation" if partial else "cage_pinch_dilation"
        self._move: LastMove | None = None

    def inputs(self):
        observation, state = super().inputs()
        self._move = planned_move(self.primitive, state, self.blackboard.get(keys.LAST_MOVE))
        return observation, state, self._move.in_a_row if self.count_any_look else self._move.repeats

    def work(self, inputs, cancel: threading.Event):
        observation, state, repeats = inputs
        return self.services.manipulation.dilate(observation, state, self.partial, repeats, cancel)

    def executed_move(self) -> LastMove | None:
        return self._move


class SeparateEndpoints(ManipulationAction):
    primitive = "endpoint_separation"

    def work(self, inputs, cancel: threading.Event):
        return self.services.manipulation.separate_endpoints(*inputs, cancel)
