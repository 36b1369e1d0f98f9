"""Instant checks on the blackboard that steer the flowchart; they never fail with a reason."""
from __future__ import annotations

import py_trees
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.manipulation_actions import PerturbSkippedCable, planned_move
from perception.topology import knots_by_rule


class _Check(py_trees.behaviour.Behaviour):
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


class TraceEndedBy(_Check):
    """The latest trace stopped for `end` (EDGE: it left the workspace; RETRACE: it looped in a knot)."""

    def __init__(self, name: str, end: str):
        super().__init__(name)
        self.end = end

    def check(self):
        got = self.blackboard.get(keys.STATE).trace.end.name
        return got == self.end, f"trace ended by {got}"


class KnotFound(_Check):
    def __init__(self, name: str, rule: str):
        super().__init__(name)
        self.rule = rule

    def check(self):
        topology = self.blackboard.get(keys.STATE).topology
        found = knots_by_rule(topology, self.rule)
        return bool(found), f"{len(found)} knot(s) by {self.rule}, closure {topology.status}"


class TraceSkippedCable(_Check):
    """The trace reached an end but left visible cable untraced: a knot may lie in what it skipped."""

    def check(self):
        state = self.blackboard.get(keys.STATE)
        skipped = state.trace.end.name == "ENDPOINT" and not state.coverage.whole
        return skipped, f"{state.coverage.untraced_px:.0f} px of cable untraced"


class SkippedCableAgain(TraceSkippedCable):
    """The trace skipped cable on the look the last nudge of skipped cable was planned from.

    Another nudge there would likely change nothing again (that nudge moved cable the tracer
    never reached); separating the endpoints rearranges the whole cable.
    """

    reads = (keys.STATE, keys.LAST_MOVE)

    def check(self):
        skipped, because = super().check()
        again = planned_move(PerturbSkippedCable.move, self.blackboard.get(keys.STATE), self.blackboard.get(keys.LAST_MOVE)).repeats > 0
        return skipped and again, f"{because}, {'the same look as' if again else 'not the look of'} the last nudge of skipped cable"


class NoKnotOnCompleteTrace(_Check):
    """Untangled only when the cable was traced end to end and no knot is seen on it (`no_knot_seen`).

    With `whole_trace`, the
    trace must also have left no visible cable untraced; without it (the paper), reaching an end
    is enough.
    """

    def __init__(self, name: str, rule: str, whole_trace: bool):
        super().__init__(name)
        self.rule, self.whole_trace = rule, whole_trace

    def check(self):
        state = self.blackboard.get(keys.STATE)
        complete = state.trace.end.name == "ENDPOINT" and (state.coverage.whole or not self.whole_trace)
        untraced = f", {state.coverage.untraced_px:.0f} px untraced" if self.whole_trace else ""
        return complete and no_knot_seen(state.topology, self.rule), f"complete trace: {complete}{untraced}, closure {state.topology.status}"


class RetracedWithoutKnot(_Check):
    """The trace retraced, and what it traced before that shows no knot: loosening may let it through."""

    def __init__(self, name: str, rule: str):
        super().__init__(name)
        self.rule = rule

    def check(self):
        state = self.blackboard.get(keys.STATE)
        retraced = state.trace.end.name == "RETRACE"
        return retraced and no_knot_seen(state.topology, self.rule), f"trace ended by {state.trace.end.name}, closure {state.topology.status}"


def no_knot_seen(topology, rule: str) -> bool:
    """With invariants, the closure is exactly the unknot (an "unknown" verdict is not enough); else the rule finds none."""
    if rule == "invariants":
        return topology.knotted is False
    return not topology.heuristic_knots


class MovesStalled(_Check):
    """The last `limit` moves left the cable as it was: the next look would lead to the same move."""

    reads = (keys.STALLED,)

    def __init__(self, name: str, limit: int):
        super().__init__(name)
        self.limit = limit

    def check(self):
        stalled = self.blackboard.get(keys.STALLED)
        return stalled >= self.limit, f"{stalled} stalled moves in a row (limit {self.limit})"


class IsUntangled(_Check):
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
        for key in (keys.CYCLE, keys.UNTANGLED, keys.STATE, keys.ENDPOINTS):
            self.blackboard.register_key(key, access=Access.WRITE)
        self.services = None

    def setup(self, **kwargs) -> None:
        self.services = kwargs["services"]

    def update(self) -> Status:
        cycle = self.blackboard.get(keys.CYCLE) + 1
        self.blackboard.set(keys.CYCLE, cycle)
        self.blackboard.set(keys.UNTANGLED, False)
        self.blackboard.unset(keys.STATE)
        self.blackboard.unset(keys.ENDPOINTS)
        self.services.record.event("cycle", cycle=cycle, session_seconds=self.services.clock.seconds)
        self.feedback_message = f"cycle {cycle}"
        return Status.SUCCESS
