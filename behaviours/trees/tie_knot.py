"""The knot-tying tree: replay a demonstration's pick-and-place actions on the cable as it lies now (HANDLOOM's knot tying).

    Start Over Where The Loop Was Pulled Out (until the session's time limit):
      Put The Cable Back Unless This Is The First Replay: First Replay Of The Demonstration?,
        else Retry Putting Back After A Robot Fault: Recover Arms -> Look -> Map The Adapter's End Back
          -> Put The Adapter's End Back -> Look -> Map The Free End Back -> Put The Free End Back
      -> Replay Each Demonstration Action (once per action of the file),
           Retry Action After A Robot Fault (until the session's time limit):
             Recover Arms
             -> Look (Capture, Find Adapters, Detect Endpoints,
                   Find Target Cable: From A Free End, else (No Free End's Cable At An Adapter?
                   -> Trace Ends Against Strands To The Adapter), else (No End's Cable At An Adapter?
                   -> Trace Back From The Adapter And Forward Again), Trace Target Cable)
             -> Take The Action Unless An Interrupted Try Finished It:
                  (Robot Fault Interrupted This Action? -> Cable As Demonstrated After This Action?),
                  else (Matches Demonstration Before Action? -> Remember The Cable As The Replay Began -> Map Action
                        -> Place Where The First Try Aimed -> Carry Aside To Hold Where Demonstrated
                        -> Carry Around The Hold Where The Arms Would Meet -> Pick And Place)
      -> Look After The Last Action -> Matches Demonstration After The Last Action? -> Shows The Demonstrated Knot?

The cable to tie is the one whose trace from a free end reaches an adapter (distractor cables lie
loose beside it), traced from that free end as the demonstration was. An end that runs into another
strand is no free end to the detector, so where no free end's trace reaches an adapter, the ends
against strands are traced instead; where none of those does either (a move a fault broke off can lay
the end along a strand, where the detector sees neither), the adapter's cable is traced back to where it
stops and forward again from there, and the cable both ways agree on is the target (`Find Target Cable`
tries each in turn). Each action is found on the
new trace by where it lay relative to the crossings (`manipulation.demonstration_mapping`). Before
each action the cable must show the crossings the demonstration saw at that point; where it does
not, the replay stops at once (`postcondition/demonstration_diverged`, naming the action and what
differs): the action's place among the crossings would be meaningless. An action the robot's fault
interrupted (a missed or slipped grasp, a command that failed, a protective stop) is taken again
from a new look, after the arms are recovered; the look's check then tells whether the cable is
still where the demonstration had it. A fault late in a move (a stop as the end is lowered, a slip
as the held strand is laid back) may come after the move has done its work: where the new look
shows the crossings the demonstration had after the action, and not those it had before, the
action counts as taken. Where it does not, the action is mapped again for the new trace, but its place
stays where the first try aimed: the place is a displacement from the pick, so a move that had carried
the pick partway would otherwise be carried that far again. Where the arms' room would move a held
strand 7-15 mm along the cable, the carry's line moves 2 cm aside instead, if the strand can then be
held where the demonstration held it; where no plan carries the pick straight past the held strand at all,
the carry bends round the hold, 6.2-10.2 cm from it, with pick, place and hold where they were mapped. A replay that diverged after an action with the cable showing the
crossings the demonstration began with (most often a pass under that pulled its loop out, dragging the
adapter along) starts over: the adapter's end, then the free end, are put back where they lay before the
first action, and the replay begins again from it. The tree's shape does not
depend on the demonstration (the file is a parameter of `Replay Each Demonstration Action`), so the
tree ships as a file too (`xml/tie-knot.xml`); the file is read when the tree is built, so a bad one
stops the session before any motion.
"""

from __future__ import annotations

import dataclasses
import threading

import numpy as np
import py_trees
from py_trees.common import Access, Status
from py_trees.composites import Selector, Sequence
from py_trees.decorators import Repeat

from behaviours import keys
from behaviours.conditions import Condition
from behaviours.failures import FailureKind, FailureReason, RetryAfterRobotFault, RetryOnFailure, report_failure
from behaviours.jobs import JobBehaviour, JobFailed
from behaviours.manipulation_actions import ManipulationAction, RecoverArms
from behaviours.perception_actions import DetectEndpoints, timed_compute
from behaviours.session_limits import SessionTimeLimit
from behaviours.trees.inspect import FindAdapters, InspectionJob, inspect_charged
from behaviours.trees.subtrees import capture
from config import AppConfig
from manipulation.demonstration import DemonstrationError, load_demonstration
from manipulation.demonstration_mapping import CABLE_ENDS
from perception.inspection import agreeing_with_back_traces, ends_not_traced, free_ends, starts_behind_touching_ends

TARGET_END = "/target_end"  # (x, y) of the free end of the cable that reaches an adapter: where its trace starts
TARGET_ADAPTER = "/target_adapter"  # (x, y) of the adapter that cable reaches: where its trace ends
TARGET_CANDIDATES = "/target_candidates"  # perception.inspection.InspectionResults the latest search for the target traced
DEMONSTRATION = "/demonstration"  # manipulation.demonstration.Demonstration being replayed
STEP = "/demonstration_step"  # index of the action about to run (len(actions) once the last has run)
MAPPED_ACTION = "/mapped_action"  # manipulation.demonstration_mapping.MappedAction of the action about to run
FIRST_TRY_PLACE = "/first_try_place"  # (step, (x, y)): where the first mapped try of action `step` put its pick down
STARTS_OVER = "/demonstration_starts_over"  # int: times the replay started over from its first action
FIRST_STATE = "/cable_as_replay_began"  # perception.state.CableState of the look before the first replay's first action
DIVERGED = "demonstration_diverged"  # the failure code of a cable no longer in the demonstration's state
KNOT_NOT_SEEN = "knot_not_seen"  # the failure code of a last look whose knot is not the demonstrated one


def create_tie_knot_tree(config: AppConfig) -> py_trees.behaviour.Behaviour:
    """The demonstration named by `session.demonstration`, replayed within the session's time limit."""
    each_action = Sequence(
        "Demonstration Action",
        memory=True,
        children=[
            RecoverArms("Recover Arms"),
            look("Look", ""),
            Selector(
                "Take The Action Unless An Interrupted Try Finished It",
                memory=True,
                children=[
                    Sequence(
                        "Interrupted Try Finished The Action",
                        memory=True,
                        children=[
                            RobotFaultInterruptedAction("Robot Fault Interrupted This Action?"),
                            ShowsCrossingsAfterAction("Cable As Demonstrated After This Action?"),
                        ],
                    ),
                    Sequence(
                        "Take The Action",
                        memory=True,
                        children=[
                            MatchesDemonstration("Matches Demonstration Before Action?"),
                            RememberTheCableAsTheReplayBegan("Remember The Cable As The Replay Began"),
                            MapAction("Map Action"),
                            PlaceAsOnTheFirstLook("Place The First Action As On The First Look After Starting Over"),
                            PlaceWhereTheFirstTryAimed("Place Where The First Try Aimed"),
                            CarryAsideForTheHold(
                                "Carry Aside To Hold Where Demonstrated", hold_within_m=0.007, slide_up_to_m=0.015, carry_aside_m=0.02
                            ),
                            CarryAroundTheHold(
                                "Carry Around The Hold Where The Arms Would Meet", clearance_m=0.062, up_to_m=0.102, step_m=0.01
                            ),
                            PickAndPlace("Pick And Place"),
                        ],
                    ),
                ],
            ),
        ],
    )
    retried = RetryAfterRobotFault("Retry Action After A Robot Fault", each_action)
    put_back = Sequence(
        "Put The Cable Back As The Replay Began",
        memory=True,
        children=[
            RecoverArms("Recover Arms Before Putting Back"),
            *_put_back("The Adapter's End", end="adapter", arc_m=0.04, lift_m=0.03),
            *_put_back("The Free End", end="free", arc_m=0.011, lift_m=0.05),
        ],
    )
    replay = Sequence(
        "Tie Knot From Demonstration",
        memory=True,
        children=[
            Selector(
                "Put The Cable Back Unless This Is The First Replay",
                memory=True,
                children=[
                    FirstReplay("First Replay Of The Demonstration?"),
                    RetryAfterRobotFault("Retry Putting Back After A Robot Fault", put_back),
                ],
            ),
            ReplayDemonstration("Replay Each Demonstration Action", retried, config.session.demonstration),
            look("Look After The Last Action", " After The Last Action"),
            MatchesDemonstration("Matches Demonstration After The Last Action?"),
            ShowsDemonstratedKnot("Shows The Demonstrated Knot?"),
        ],
    )
    again = StartOverWhereTheLoopWasPulledOut("Start Over Where The Loop Was Pulled Out", replay)
    return SessionTimeLimit("Knot Tying Session", again, limit_s=60.0 * config.session.max_minutes)


def look(name: str, suffix: str) -> py_trees.behaviour.Behaviour:
    """A picture, and the target cable in it traced from its free end."""
    return Sequence(
        name,
        memory=True,
        children=[
            capture(f"Capture{suffix}"),
            FindAdapters(f"Find Adapters{suffix}"),
            DetectEndpoints(f"Detect Endpoints{suffix}"),
            Selector(
                f"Find Target Cable{suffix}",
                memory=True,
                children=[
                    FindTargetCable(f"Target Cable From A Free End{suffix}"),
                    _unless_found(
                        f"Target Cable From An End Against A Strand{suffix}",
                        f"No Free End's Cable At An Adapter{suffix}?",
                        FindTargetCableFromEndAgainstStrand(f"Trace Ends Against Strands To The Adapter{suffix}"),
                    ),
                    _unless_found(
                        f"Target Cable Traced Back From Its Adapter{suffix}",
                        f"No End's Cable At An Adapter{suffix}?",
                        FindTargetCableFromItsAdapter(f"Trace Back From The Adapter And Forward Again{suffix}"),
                    ),
                ],
            ),
            TraceTargetCable(f"Trace Target Cable{suffix}"),
        ],
    )


def _put_back(what: str, *, end: str, arc_m: float, lift_m: float) -> list[py_trees.behaviour.Behaviour]:
    """A look, then the point `arc_m` from the target cable's `end` put back where it lay as the replay began."""
    return [
        look(f"Look Before Putting {what} Back", f" Before Putting {what} Back"),
        PutBackWhereItBegan(f"Map {what} Back", end=end, arc_m=arc_m, lift_m=lift_m),
        PickAndPlace(f"Put {what} Back"),
    ]


def _unless_found(name: str, condition: str, search: py_trees.behaviour.Behaviour) -> Sequence:
    """A search for the target that runs only where the searches before it found no cable at an adapter."""
    return Sequence(name, memory=True, children=[NoCandidateAtAnAdapter(condition), search])


class ReplayDemonstration(Repeat):
    """Its child once per action of the demonstration file, in order; the demonstration and the action's index go on the blackboard.

    The file is read here, when the tree is built, so a missing or bad one stops the session before
    any motion. A failed action fails the replay: the next action's place would be meaningless.
    """

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, demonstration: str):
        if not demonstration:
            raise DemonstrationError(
                "session.demonstration",
                "<file>",
                "a demonstration file for the tie-knot tree (config session.demonstration)",
                demonstration,
            )
        self.demonstration = load_demonstration(demonstration)
        super().__init__(name, child, num_success=len(self.demonstration.actions))
        self.demonstration_file = demonstration
        self.blackboard = self.attach_blackboard_client(name=name)
        for key in (DEMONSTRATION, STEP, FIRST_TRY_PLACE):
            self.blackboard.register_key(key, access=Access.WRITE)

    def initialise(self) -> None:
        super().initialise()
        self.blackboard.set(DEMONSTRATION, self.demonstration)
        self.blackboard.unset(FIRST_TRY_PLACE)  # a replay begun again has no earlier tries of its actions
        self._publish_step()

    def update(self) -> Status:
        status = super().update()
        self._publish_step()
        return status

    def _publish_step(self) -> None:
        self.blackboard.set(STEP, self.success)
        count = self.num_success
        done = f"action {self.success + 1} of {count}" if self.success < count else f"all {count} actions replayed"
        self.feedback_message = f"{self.demonstration.knot}: {done}"


class StartOverWhereTheLoopWasPulledOut(RetryOnFailure):
    """The replay again from its first action where it diverged after an action with the cable showing the crossings
    the demonstration began with: a pass under that pulled its loop out, or a fault that undid a loop, leaves a
    cable with no knot begun, which the replay can put back as it began and tie again. A cable that diverged
    any other way is in no state the demonstration knows."""

    tries_key = STARTS_OVER
    again_from = "the cable put back as the replay began"

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour):
        super().__init__(name, child)
        for key in (keys.STATE, DEMONSTRATION, STEP):
            self.blackboard.register_key(key, access=Access.READ)

    def retries(self, failure: FailureReason) -> bool:
        if failure.code != DIVERGED or not self.blackboard.exists(STEP) or self.blackboard.get(STEP) == 0:
            return False
        return self.blackboard.get(keys.STATE).crossing_count == self.blackboard.get(DEMONSTRATION).crossings_before(0)


class FirstReplay(Condition):
    """The replay has not started over: the cable lies as the scene began, so the first action starts on it as it is."""

    reads = (STARTS_OVER,)

    def check(self):
        starts = self.blackboard.get(STARTS_OVER)
        return starts == 0, "the first replay" if starts == 0 else f"started over {starts} time(s)"


class RememberTheCableAsTheReplayBegan(py_trees.behaviour.Behaviour):
    """The cable's state before the first action of the first replay, kept for putting its ends back there
    if the replay starts over; later looks leave it as it was."""

    def __init__(self, name: str):
        super().__init__(name)
        self.blackboard = self.attach_blackboard_client(name=name)
        for key in (keys.STATE, STEP):
            self.blackboard.register_key(key, access=Access.READ)
        self.blackboard.register_key(FIRST_STATE, access=Access.WRITE)

    def update(self) -> Status:
        if self.blackboard.exists(FIRST_STATE):
            self.feedback_message = "kept from the look before the first action"
        elif self.blackboard.get(STEP) != 0:
            self.feedback_message = "the replay began before this look"
        else:
            self.blackboard.set(FIRST_STATE, self.blackboard.get(keys.STATE))
            self.feedback_message = "this look's cable, as the replay began"
        return Status.SUCCESS


class PutBackWhereItBegan(JobBehaviour):
    """The move that puts the point `arc_m` from one `end` of the target cable ("free" or "adapter") back where it lay
    as the replay began, `lift_m` up: after a pulled-out loop, the adapter's end, then the free end, lay the cable out
    as the scene did, the state the demonstration starts from (`manipulation.demonstration_mapping.put_back_where_it_began`)."""

    reads = (keys.STATE, FIRST_STATE)
    writes = (MAPPED_ACTION,)
    unexpected_error_kind = FailureKind.PLANNING

    def __init__(self, name: str, end: str, arc_m: float, lift_m: float):
        super().__init__(name)
        if end not in CABLE_ENDS:
            raise ValueError(f"end must be one of {CABLE_ENDS}, got {end!r}")
        if not (arc_m >= 0 and lift_m > 0):
            raise ValueError(f"arc_m must be >= 0 and lift_m > 0, got {arc_m} and {lift_m}")
        self.end, self.arc_m, self.lift_m = end, arc_m, lift_m

    def inputs(self):
        return self.blackboard.get(keys.STATE), self.blackboard.get(FIRST_STATE)

    def work(self, inputs, cancel: threading.Event):
        state, first = inputs
        return self.services.manipulation.put_back_where_it_began(state, first, end=self.end, arc_m=self.arc_m, lift_m=self.lift_m)

    def finish(self, mapped) -> Status:
        self.blackboard.set(MAPPED_ACTION, mapped)
        self.services.record.event(
            "put_back", behaviour=self.name, end=self.end, pick_px=list(mapped.pick_px), place_px=list(mapped.place_px)
        )
        (px, py), (qx, qy) = mapped.pick_px, mapped.place_px
        self.feedback_message = (
            f"the {self.end} end's point {100 * self.arc_m:.1f} cm in: ({px:.0f}, {py:.0f}) back to ({qx:.0f}, {qy:.0f})"
        )
        return Status.SUCCESS


class FindTargetCable(InspectionJob):
    """The free end whose cable reaches an adapter: exactly one must, or which cable to tie is unknown."""

    writes = (TARGET_END, TARGET_ADAPTER, TARGET_CANDIDATES)
    starts_from = "a free end"

    def starts(self, observation, ends, adapters) -> tuple:
        return free_ends(ends, adapters)

    def work(self, inputs, cancel: threading.Event):
        observation, ends, adapters = inputs
        return inspect_charged(self.services, observation, self.starts(observation, ends, adapters), adapters), adapters

    def finish(self, traced) -> Status:
        results, adapters = traced
        self.blackboard.set(TARGET_CANDIDATES, results)
        reaching = [r for r in results if r.adapter_index is not None]
        if len(reaching) != 1:
            return self.fail(
                FailureKind.PERCEPTION,
                "no_target_cable",
                f"{len(reaching)} of {len(results)} traces from {self.starts_from} reached an adapter; the cable to tie is the one that does",
            )
        start, adapter = reaching[0].start_px, tuple(float(v) for v in adapters[reaching[0].adapter_index])
        self.blackboard.set(TARGET_END, start)
        self.blackboard.set(TARGET_ADAPTER, adapter)
        self.feedback_message = f"from ({start[0]:.0f}, {start[1]:.0f}) to the adapter at ({adapter[0]:.0f}, {adapter[1]:.0f})"
        return Status.SUCCESS


class NoCandidateAtAnAdapter(Condition):
    """No trace from a free end reached an adapter: the target's end may lie against a strand. Where two reached one, an end
    against a strand would only add a third claimant, so the target stays unknown."""

    reads = (TARGET_CANDIDATES,)

    def check(self):
        reaching = sum(r.adapter_index is not None for r in self.blackboard.get(TARGET_CANDIDATES))
        return reaching == 0, f"{reaching} trace(s) from a free end reached an adapter"


class FindTargetCableFromEndAgainstStrand(FindTargetCable):
    """The end against another strand whose cable reaches an adapter, traced from just behind it: such an end is no free end to the detector."""

    starts_from = "an end against a strand"

    def starts(self, observation, ends, adapters) -> tuple:
        touching = self.services.perception.touching_ends(observation)
        return free_ends(starts_behind_touching_ends(touching, ends), adapters)


class FindTargetCableFromItsAdapter(FindTargetCable):
    """Each adapter's cable traced back to where it stops, then forward from there: the cable whose forward trace comes to the
    adapter it was traced back from. Where a move the robot's fault broke off laid the free end along a strand, the end is
    neither free nor a junction the detector sees, and only the two ways agreeing (as inspection settles a cable) name it."""

    starts_from = "where a back trace from an adapter stopped"

    def work(self, inputs, cancel: threading.Event):
        observation, ends, adapters = inputs
        perception = self.services.perception
        backs = timed_compute(
            self.services,
            "estimate",
            lambda: tuple(perception.trace_back(observation, ends, adapters, range(len(adapters)), ())),
            trace_steps=lambda traced: sum(b.steps for b in traced),
        )
        forwards = inspect_charged(self.services, observation, ends_not_traced(backs), adapters)
        return agreeing_with_back_traces((), backs, forwards), adapters, backs

    def finish(self, traced) -> Status:
        agreeing, adapters, backs = traced
        for back in backs:
            self.services.record.event(
                "target_back_trace",
                adapter_index=back.adapter_index,
                end_px=[float(v) for v in back.trace_px[-1]],
                trace_points=len(back.trace_px),
                forward_agrees=any(r.adapter_index == back.adapter_index for r in agreeing),
            )
        return super().finish((agreeing, adapters))


class TraceTargetCable(JobBehaviour):
    """The target cable's state (trace and crossings), traced from its free end to its adapter."""

    reads = (keys.OBSERVATION, TARGET_END, TARGET_ADAPTER)
    writes = (keys.STATE,)
    unexpected_error_kind = FailureKind.PERCEPTION

    def inputs(self):
        return self.blackboard.get(keys.OBSERVATION), self.blackboard.get(TARGET_END), self.blackboard.get(TARGET_ADAPTER)

    def work(self, inputs, cancel: threading.Event):
        observation, start, adapter = inputs
        perception = self.services.perception
        try:
            return timed_compute(
                self.services,
                "estimate",
                lambda: perception.estimate(observation, start, [start, adapter], knot_rule="invariants", retry_from_other_end=False),
                trace_steps=lambda state: state.trace.steps,
            )
        except ValueError as error:
            raise JobFailed(FailureKind.PERCEPTION, "trace_failed", f"from {tuple(round(v) for v in start)}: {error}") from None

    def finish(self, state) -> Status:
        self.blackboard.set(keys.STATE, state)
        self.services.record.save_state(self.blackboard.get(keys.OBSERVATION), state)
        self.feedback_message = f"trace {len(state.trace.points)} pts, end {state.trace.end.name}, {state.crossing_count} crossing(s)"
        return Status.SUCCESS


class ReplayCheck(py_trees.behaviour.Behaviour):
    """A check of the target cable against the demonstration; where it fails, the replay stops with a typed failure saying what differs."""

    reads = (keys.STATE, DEMONSTRATION)

    def __init__(self, name: str):
        super().__init__(name)
        self.blackboard = self.attach_blackboard_client(name=name)
        for key in self.reads:
            self.blackboard.register_key(key, access=Access.READ)
        self.blackboard.register_key(keys.FAILURE, access=Access.WRITE)
        self.services = None

    def setup(self, **kwargs) -> None:
        self.services = kwargs["services"]


class MatchesDemonstration(ReplayCheck):
    """The target cable shows the crossings the demonstration saw at this step."""

    reads = (keys.STATE, DEMONSTRATION, STEP)

    def update(self) -> Status:
        demonstration, step = self.blackboard.get(DEMONSTRATION), self.blackboard.get(STEP)
        expected = demonstration.crossings_before(step)
        count = len(demonstration.actions)
        when = f"before action {step + 1} of {count}" if step < count else f"after the last action ({count})"
        seen = self.blackboard.get(keys.STATE).crossing_count
        if seen == expected:
            self.feedback_message = f"{when}: {seen} crossing(s), as demonstrated"
            return Status.SUCCESS
        message = f"{when}: the cable shows {seen} crossing(s), the demonstration {expected}"
        report_failure(self, self.blackboard, self.services.record, FailureKind.POSTCONDITION, DIVERGED, message)
        return Status.FAILURE


class RobotFaultInterruptedAction(Condition):
    """An earlier try of this action ended on a robot fault, so the cable may lie where the move left it partway."""

    reads = (keys.ROBOT_FAULT_RETRIES,)

    def check(self):
        retries = self.blackboard.get(keys.ROBOT_FAULT_RETRIES)
        return retries > 0, f"{retries} earlier tr{'y' if retries == 1 else 'ies'} of this action ended on a robot fault"


class ShowsCrossingsAfterAction(Condition):
    """The target cable shows the crossings the demonstration had after this action, and not those it had before:
    a count both share says nothing of whether the move was made, so the action is then taken again."""

    reads = (keys.STATE, DEMONSTRATION, STEP)

    def check(self):
        demonstration, step = self.blackboard.get(DEMONSTRATION), self.blackboard.get(STEP)
        before, after = demonstration.crossings_before(step), demonstration.crossings_before(step + 1)
        seen = self.blackboard.get(keys.STATE).crossing_count
        holds = seen == after != before
        verdict = "the action counts as taken" if holds else "the action is still to take"
        return holds, f"action {step + 1}: {seen} crossing(s); the demonstration {before} before it, {after} after: {verdict}"


class ShowsDemonstratedKnot(ReplayCheck):
    """The knot invariants of the last trace name the demonstration's knot: the right crossing count with a strand on the wrong side is no knot."""

    def update(self) -> Status:
        wanted, seen = self.blackboard.get(DEMONSTRATION).knot, self.blackboard.get(keys.STATE).topology.name
        if seen == wanted:
            self.feedback_message = f"the trace's knot invariants name {seen}, as demonstrated"
            return Status.SUCCESS
        reading = "could not name the knot" if seen is None else f"name {seen}"
        message = f"the trace's knot invariants {reading}; the demonstration ties {wanted}"
        report_failure(self, self.blackboard, self.services.record, FailureKind.POSTCONDITION, KNOT_NOT_SEEN, message)
        return Status.FAILURE


class MapAction(JobBehaviour):
    """Where the demonstration's next action picks and places on the trace of now."""

    reads = (keys.STATE, DEMONSTRATION, STEP)
    writes = (MAPPED_ACTION,)
    unexpected_error_kind = FailureKind.PRECONDITION

    def inputs(self):
        demonstration = self.blackboard.get(DEMONSTRATION)
        return self.blackboard.get(keys.STATE), demonstration, self.blackboard.get(STEP)

    def work(self, inputs, cancel: threading.Event):
        state, demonstration, step = inputs
        return (
            step,
            len(demonstration.actions),
            self.services.manipulation.map_action(state, demonstration.actions[step], by=demonstration.replay_by),
        )

    def finish(self, mapped_step) -> Status:
        step, count, mapped = mapped_step
        self.blackboard.set(MAPPED_ACTION, mapped)
        self.services.record.event(
            "mapped_action",
            behaviour=self.name,
            action=step + 1,
            pick_px=list(mapped.pick_px),
            place_px=list(mapped.place_px),
            arm=mapped.arm,
            hold_px=None if mapped.hold_px is None else list(mapped.hold_px),
        )
        pick, place = (f"({x:.0f}, {y:.0f})" for x, y in (mapped.pick_px, mapped.place_px))
        under = "" if mapped.hold_px is None else f" under the strand held up at ({mapped.hold_px[0]:.0f}, {mapped.hold_px[1]:.0f})"
        self.feedback_message = (
            f"action {step + 1} of {count}, {mapped.arm} arm: pick {pick} {mapped.pick_arc_m:.2f} m along, place {place}{under}"
        )
        return Status.SUCCESS


class PlaceAsOnTheFirstLook(JobBehaviour):
    """After the replay started over, its first action places where that action maps on the look the first replay began
    with; its pick is found anew.

    Putting the cable back lays its two ends where that look had them, not the direction the free
    end leaves in, and the demonstration's place is a displacement in the frame along the cable at
    the pick, so it turns with that direction: in B1 2014 under faults the place moved 9.5 cm, and
    the next action's place then lay off the table. Mapped on the first look, the first action
    lays the cable as the first replay did.
    """

    reads = (FIRST_STATE, STARTS_OVER, STEP, DEMONSTRATION, MAPPED_ACTION)
    writes = (MAPPED_ACTION,)
    unexpected_error_kind = FailureKind.PRECONDITION

    def inputs(self):
        starts = self.blackboard.get(STARTS_OVER) if self.blackboard.exists(STARTS_OVER) else 0  # a tree that never starts over
        if starts == 0 or self.blackboard.get(STEP) != 0:
            return None
        return self.blackboard.get(FIRST_STATE), self.blackboard.get(DEMONSTRATION), self.blackboard.get(MAPPED_ACTION)

    def work(self, inputs, cancel: threading.Event):
        if inputs is None:
            return None
        first, demonstration, mapped = inputs
        on_first = self.services.manipulation.map_action(first, demonstration.actions[0], by=demonstration.replay_by)
        return mapped, dataclasses.replace(mapped, place_px=on_first.place_px)

    def finish(self, chosen) -> Status:
        if chosen is None:
            step = self.blackboard.get(STEP)
            self.feedback_message = "the first replay: the place as mapped" if step == 0 else f"action {step + 1}: the place as mapped"
            return Status.SUCCESS
        mapped, placed = chosen
        self.blackboard.set(MAPPED_ACTION, placed)
        self.services.record.event(
            "place_as_first_look", behaviour=self.name, place_px=list(placed.place_px), as_mapped_px=list(mapped.place_px)
        )
        (x, y), (mx, my) = placed.place_px, mapped.place_px
        self.feedback_message = f"started over: place at ({x:.0f}, {y:.0f}), as on the first look (mapped now, ({mx:.0f}, {my:.0f}))"
        return Status.SUCCESS


class PlaceWhereTheFirstTryAimed(py_trees.behaviour.Behaviour):
    """The place of a retried action is the one its first try aimed at, its pick and held strand found anew.

    The demonstration stores a place as a displacement from the pick. After a fault partway through
    the carry, the pick lies nearer the place, and the displacement from there would overshoot it by
    as far as the interrupted carry had got (a loop laid an action early).
    """

    def __init__(self, name: str):
        super().__init__(name)
        self.blackboard = self.attach_blackboard_client(name=name)
        self.blackboard.register_key(STEP, access=Access.READ)
        for key in (MAPPED_ACTION, FIRST_TRY_PLACE):
            self.blackboard.register_key(key, access=Access.WRITE)

    def update(self) -> Status:
        mapped, step = self.blackboard.get(MAPPED_ACTION), self.blackboard.get(STEP)
        first = self.blackboard.get(FIRST_TRY_PLACE) if self.blackboard.exists(FIRST_TRY_PLACE) else None
        if first is None or first[0] != step:  # this action's first mapping: no earlier try of it aimed anywhere
            self.blackboard.set(FIRST_TRY_PLACE, (step, mapped.place_px))
            self.feedback_message = "first try: the place as mapped"
            return Status.SUCCESS
        place = first[1]
        self.blackboard.set(MAPPED_ACTION, dataclasses.replace(mapped, place_px=place))
        x, y = place
        self.feedback_message = f"a retry: place at ({x:.0f}, {y:.0f}), where the first try aimed, not the new mapping's"
        return Status.SUCCESS


class CarryAsideForTheHold(JobBehaviour):
    """Where the arms' room would move the held strand more than `hold_within_m` but no more than `slide_up_to_m` along
    the cable, the carry's line moves `carry_aside_m` sideways off the strand instead, if the strand can then be held
    within `hold_within_m` of the mapping.

    The planner keeps the grippers 6 cm apart by sliding the held strand along the trace. On a small
    loop that moves the hold a centimetre toward the tail, and held there the loop comes up with the
    carried end (docs/experiments/2026-12-24-overhand-small-loop.md); moving the carry aside widens the
    gap while the strand stays held where the demonstration held it. A hold that must slide farther
    (2-2.5 cm) tied as slid, and lost its knot with the carry aside
    (docs/experiments/2026-12-24-carry-aside-for-the-hold.md).
    """

    reads = (keys.OBSERVATION, keys.STATE, MAPPED_ACTION)
    writes = (MAPPED_ACTION,)
    unexpected_error_kind = FailureKind.PLANNING

    def __init__(self, name: str, hold_within_m: float, slide_up_to_m: float, carry_aside_m: float):
        super().__init__(name)
        if not 0.0 <= hold_within_m < slide_up_to_m:
            raise ValueError(f"hold_within_m must lie in [0, slide_up_to_m), got {hold_within_m} and {slide_up_to_m}")
        self.hold_within_m, self.slide_up_to_m, self.carry_aside_m = hold_within_m, slide_up_to_m, carry_aside_m

    def inputs(self):
        return self.blackboard.get(keys.OBSERVATION), self.blackboard.get(keys.STATE), self.blackboard.get(MAPPED_ACTION)

    def work(self, inputs, cancel: threading.Event):
        observation, state, mapped = inputs
        if mapped.hold_px is None:
            return mapped, None, "no held strand: the carry as mapped"
        manipulation = self.services.manipulation
        slide = manipulation.hold_slide_m(observation, state, mapped)
        if slide is not None and abs(slide) <= self.hold_within_m:
            return mapped, {"slide_as_mapped_m": slide}, f"the carry as mapped: {_hold_moved(slide)}"
        if slide is not None and abs(slide) > self.slide_up_to_m:
            return mapped, {"slide_as_mapped_m": slide}, f"the carry as mapped: {_hold_moved(slide)}, too far to mend by moving it aside"
        aside = manipulation.carry_moved_aside(mapped, self.carry_aside_m)
        aside_slide = manipulation.hold_slide_m(observation, state, aside)
        slides = {"slide_as_mapped_m": slide, "slide_aside_m": aside_slide}
        if aside_slide is not None and abs(aside_slide) <= self.hold_within_m:
            aside_cm = 100 * self.carry_aside_m
            return (
                aside,
                slides | {"moved_aside": True},
                f"the carry {aside_cm:.0f} cm aside: {_hold_moved(aside_slide)} (as mapped, {_hold_moved(slide)})",
            )
        return mapped, slides | {"moved_aside": False}, f"the carry as mapped ({_hold_moved(slide)}); aside, {_hold_moved(aside_slide)}"

    def finish(self, chosen) -> Status:
        mapped, slides, message = chosen
        self.blackboard.set(MAPPED_ACTION, mapped)
        if slides is not None:
            self.services.record.event("hold_room", behaviour=self.name, place_px=list(mapped.place_px), **slides)
        self.feedback_message = message
        return Status.SUCCESS


class CarryAroundTheHold(JobBehaviour):
    """Where no plan carries the pick straight to its place past the held strand, the carry bends over a point
    `clearance_m` from the hold (on the side the straight line passes), then `step_m` farther each try up to
    `up_to_m`, and the first bend the arms can make is kept.

    A demonstration mapped onto a new cable can put the held strand within the arms' 6 cm of the
    carry's straight line; the hold can slide 3 cm along its strand, and a line passing 1-5 cm
    from it needs more. Bending the carry leaves pick, place and hold where they were mapped. Where
    the arms cross at the place itself (the carrying arm reaching past the holding gripper), no bend
    helps, and the move fails as planned straight.
    """

    reads = (keys.OBSERVATION, keys.STATE, MAPPED_ACTION)
    writes = (MAPPED_ACTION,)
    unexpected_error_kind = FailureKind.PLANNING

    def __init__(self, name: str, clearance_m: float, up_to_m: float, step_m: float):
        super().__init__(name)
        if not (0.0 < clearance_m <= up_to_m and step_m > 0.0):
            raise ValueError(f"a bend needs 0 < clearance_m <= up_to_m and step_m > 0, got {clearance_m}, {up_to_m} and {step_m}")
        self.clearances_m = tuple(round(float(c), 6) for c in np.arange(clearance_m, up_to_m + 1e-9, step_m))

    def inputs(self):
        return self.blackboard.get(keys.OBSERVATION), self.blackboard.get(keys.STATE), self.blackboard.get(MAPPED_ACTION)

    def work(self, inputs, cancel: threading.Event):
        observation, state, mapped = inputs
        if mapped.hold_px is None:
            return mapped, None, "no held strand: the carry straight"
        manipulation = self.services.manipulation
        if manipulation.hold_slide_m(observation, state, mapped) is not None:
            return mapped, None, "the carry straight: the arms have room"
        for clearance in self.clearances_m:
            around = manipulation.carry_around_the_hold(mapped, clearance)
            if manipulation.hold_slide_m(observation, state, around) is not None:
                return around, clearance, f"the carry bent {100 * clearance:.1f} cm round the hold"
        return mapped, None, f"the carry straight: no bend up to {100 * self.clearances_m[-1]:.1f} cm from the hold gives the arms room"

    def finish(self, chosen) -> Status:
        mapped, clearance, message = chosen
        self.blackboard.set(MAPPED_ACTION, mapped)
        if clearance is not None:
            self.services.record.event("carry_around", behaviour=self.name, via_px=list(mapped.carry_via_px), clearance_m=clearance)
        self.feedback_message = message
        return Status.SUCCESS


def _hold_moved(slide_m: float | None) -> str:
    return "no plan" if slide_m is None else f"the hold moved {1000 * abs(slide_m):.0f} mm"


class PickAndPlace(ManipulationAction):
    """Grasp at the mapped pick, lift, carry, lower at the mapped place, release: what lands there lies on top.

    Where the action holds a strand, the other arm holds it up during the carry and lays it back
    over what passed under it.
    """

    reads = (keys.OBSERVATION, keys.STATE, MAPPED_ACTION)
    primitive = "pick_and_place"

    def inputs(self):
        return self.blackboard.get(keys.OBSERVATION), self.blackboard.get(keys.STATE), self.blackboard.get(MAPPED_ACTION)

    def work(self, inputs, cancel: threading.Event):
        return self.services.manipulation.pick_and_place(*inputs, cancel)
