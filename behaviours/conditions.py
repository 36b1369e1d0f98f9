"""Instant checks on the blackboard that steer a tree; they never fail with a reason."""

from __future__ import annotations

import py_trees
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.manipulation_actions import planned_move
from perception.topology import knots_by_rule


class Condition(py_trees.behaviour.Behaviour):
    """A check of the blackboard that answers at once: SUCCESS when `check()` holds, its reason as feedback."""

    reads: tuple[str, ...] = (keys.STATE,)

    def __init__(self, name: str):
        super().__init__(name)
        self.blackboard = self.attach_blackboard_client(name=name)
        for key in self.reads:
            self.blackboard.register_key(key, access=Access.READ)

    def update(self) -> Status:
        holds, because = self.check()
        self.feedback_message = because
        return Status.SUCCESS if holds else Status.FAILURE

    def check(self) -> tuple[bool, str]:
        raise NotImplementedError


class TraceEndedBy(Condition):
    """The latest trace stopped for `end` (EDGE: it left the workspace; RETRACE: it looped in a knot)."""

    def __init__(self, name: str, end: str):
        super().__init__(name)
        self.end = end

    def check(self):
        got = self.blackboard.get(keys.STATE).trace.end.name
        return got == self.end, f"trace ended by {got}"


class FarEndByLength(Condition):
    """The trace retraced after following all the cable in view, about its length (`end_by_length`).

    A far end lying against another strand shows no free end: the tracer runs on along that
    strand and stops for a retrace, though it followed the whole cable. Such a trace is taken as
    one that reached the far end, not as a knot to loosen.
    """

    def check(self):
        state = self.blackboard.get(keys.STATE)
        fraction = state.coverage.length_fraction
        measured = "not measured" if fraction is None else f"{fraction:.2f} of the cable"
        return bool(state.end_by_length), f"trace ended by {state.trace.end.name}, {measured}"


class KnotFound(Condition):
    """A knot by `rule`: "invariants" (the closure's knot invariants) or "heuristic" (the paper's crossing cancellation)."""

    def __init__(self, name: str, rule: str):
        super().__init__(name)
        self.rule = rule

    def check(self):
        topology = self.blackboard.get(keys.STATE).topology
        found = knots_by_rule(topology, self.rule)
        return bool(found), f"{len(found)} knot(s) by {self.rule}, closure {topology.status}"


class TraceSkippedCable(Condition):
    """The trace reached an end but left visible cable untraced: a knot may lie in what it skipped."""

    def check(self):
        state = self.blackboard.get(keys.STATE)
        skipped = state.trace.end.name == "ENDPOINT" and not state.coverage.whole
        return skipped, f"{state.coverage.untraced_px:.0f} px of cable untraced"


class UntracedCableInView(Condition):
    """What the trace skipped lies in view; else the trace measured short of the cable, a coil hidden among its strands."""

    def check(self):
        untraced_px = self.blackboard.get(keys.STATE).coverage.untraced_px
        return untraced_px > 0, f"{untraced_px:.0f} px of cable untraced"


class NoKnotOnCompleteTrace(Condition):
    """Untangled only when the cable was traced end to end and no knot is seen on it (`no_knot_seen`).

    With `whole_trace`, the trace must also have left no visible cable untraced; without it (the
    paper), reaching an end is enough. With `far_end_by_length`, a trace that followed all the
    cable to a far end against another strand (`FarEndByLength`) counts as end to end.
    """

    def __init__(self, name: str, rule: str, whole_trace: bool, far_end_by_length: bool = False):
        super().__init__(name)
        self.rule, self.whole_trace, self.far_end_by_length = rule, whole_trace, far_end_by_length

    def check(self):
        state = self.blackboard.get(keys.STATE)
        at_far_end = state.trace.end.name == "ENDPOINT" or (self.far_end_by_length and state.end_by_length)
        complete = at_far_end and (state.coverage.whole or not self.whole_trace)
        untraced = f", {state.coverage.untraced_px:.0f} px untraced" if self.whole_trace else ""
        return complete and no_knot_seen(
            state.topology, self.rule
        ), f"complete trace: {complete}{untraced}, closure {state.topology.status}"


class RetracedWithoutKnot(Condition):
    """The trace retraced, and what it traced before that shows no knot: loosening may let it through."""

    def __init__(self, name: str, rule: str):
        super().__init__(name)
        self.rule = rule

    def check(self):
        state = self.blackboard.get(keys.STATE)
        retraced = state.trace.end.name == "RETRACE"
        return retraced and no_knot_seen(
            state.topology, self.rule
        ), f"trace ended by {state.trace.end.name}, closure {state.topology.status}"


def no_knot_seen(topology, rule: str) -> bool:
    """With invariants, the closure is exactly the unknot (an "unknown" verdict is not enough); else the rule finds none."""
    if rule == "invariants":
        return topology.knotted is False
    return not topology.heuristic_knots


class SameLookAsLast(Condition):
    """The last move was `move`, planned from a look the tree cannot tell from this one.

    The same move again would likely change nothing again; the tree escalates it instead.
    """

    reads = (keys.STATE, keys.LAST_MOVE)

    def __init__(self, name: str, move: str):
        super().__init__(name)
        self.move = move

    def check(self):
        repeats = planned_move(self.move, self.blackboard.get(keys.STATE), self.blackboard.get(keys.LAST_MOVE)).repeats
        return repeats > 0, f"{repeats} {self.move}(s) in a row from this look"


class MovesStalled(Condition):
    """The last `limit` moves left the cable as it was: the next look would lead to the same move."""

    reads = (keys.STALLED,)

    def __init__(self, name: str, limit: int):
        super().__init__(name)
        self.limit = limit

    def check(self):
        stalled = self.blackboard.get(keys.STALLED)
        return stalled >= self.limit, f"{stalled} stalled moves in a row (limit {self.limit})"


class IsUntangled(Condition):
    reads = (keys.UNTANGLED,)

    def check(self):
        done = bool(self.blackboard.get(keys.UNTANGLED))
        return done, "untangled" if done else "not yet"


class MarkUntangled(py_trees.behaviour.Behaviour):
    def __init__(self, name: str = "Mark Untangled"):
        super().__init__(name)
        self.blackboard = self.attach_blackboard_client(name=name)
        self.blackboard.register_key(keys.UNTANGLED, access=Access.WRITE)

    def update(self) -> Status:
        self.blackboard.set(keys.UNTANGLED, True)
        return Status.SUCCESS


class StartCycle(py_trees.behaviour.Behaviour):
    """Counts cycles and clears last cycle's conclusions, so nothing stale steers this one."""

    def __init__(self, name: str = "Start Cycle"):
        super().__init__(name)
        self.blackboard = self.attach_blackboard_client(name=name)
        for key in (keys.CYCLE, keys.UNTANGLED, keys.STATE, keys.ENDPOINTS, keys.HIDDEN_ENDS):
            self.blackboard.register_key(key, access=Access.WRITE)
        self.services = None

    def setup(self, **kwargs) -> None:
        self.services = kwargs["services"]

    def update(self) -> Status:
        cycle = self.blackboard.get(keys.CYCLE) + 1
        self.blackboard.set(keys.CYCLE, cycle)
        self.blackboard.set(keys.UNTANGLED, False)
        for key in (keys.STATE, keys.ENDPOINTS, keys.HIDDEN_ENDS):
            self.blackboard.unset(key)
        self.services.record.event("cycle", cycle=cycle, session_seconds=self.services.clock.seconds)
        self.feedback_message = f"cycle {cycle}"
        return Status.SUCCESS
