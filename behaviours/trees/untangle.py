"""The untangling flowchart of HANDLOOM as a py_trees tree.

    detect endpoints -> (none: perturb, look again) -> trace
      -> (trace leaves the workspace: exposure move)
      -> (trace retraces in a knot: partial cage-pinch dilation)
      -> (knot: cage-pinch dilation)
      -> (no knot: endpoint separation, second look, no knot on a complete trace: untangled)

Two branches are ours, not the paper's. A move that leaves the cable as it was (refused for want
of room, reach or grasp points, or whose grasp missed) would only be chosen again from the next
look; after `session.stalled_moves_before_perturbing` of them in a row the cycle perturbs the
cable where the move was aimed instead, for a different look. And with
`perception.verify_whole_trace`, a trace that reached an end but skipped visible cable (jumped
across a crossing past a loop) shows no knot it never saw: instead of verifying, the cycle
perturbs the skipped cable, and verification needs a whole trace. With
`session.separate_on_repeated_skip`, a look the last such nudge left as it was gets the verify
branch instead (its endpoint separation rearranges all the cable). With
`session.loosen_retraced_second_look`, a second look that retraced without showing a knot gets a
partial dilation and a third look, which verifies instead of the cycle ending unverified (a
separation often leaves strands that the tracer retraces along, and the next separation does so
again). With `session.escalate_partial_dilation_runs`, the partial dilations after a retrace
escalate over a run of them, whatever the looks between. Perception may trace a look
twice (`perception.retry_from_other_end`, see `perception.state.other_end`); the tree sees one trace.

Each cycle ends by asking `Untangled?`; until it holds, `CycleLimit` (py_trees' Retry) runs a
fresh cycle, unless the cycle failed because no cable is in view (no cycle can mend that). An
action branch that fails records its typed reason and still ends the cycle (never
falls through to the next branch), so a failed dilation is retried from a new look rather than
mistaken for "no knot".
"""
from __future__ import annotations

import py_trees
from py_trees.composites import Selector, Sequence
from py_trees.decorators import FailureIsSuccess

from behaviours.conditions import (
    IsUntangled,
    KnotFound,
    MarkUntangled,
    MovesStalled,
    NoKnotOnCompleteTrace,
    RetracedWithoutKnot,
    SkippedCableAgain,
    StartCycle,
    TraceEndedBy,
    TraceSkippedCable,
)
from behaviours.manipulation_actions import Dilate, Expose, Perturb, PerturbSkippedCable, PerturbTangle, SeparateEndpoints
from behaviours.perception_actions import Capture, DetectEndpoints, EstimateState
from behaviours.session_limits import CycleLimit, SessionTimeLimit
from config import AppConfig, SessionConfig


def create_untangle_tree(config: AppConfig) -> py_trees.behaviour.Behaviour:
    rule, whole_trace = config.perception.knot_rule, config.perception.verify_whole_trace
    cycle = Sequence(
        "Untangling Cycle",
        memory=True,
        children=[
            StartCycle(),
            Capture("Capture"),
            _find_endpoints(),
            EstimateState("Trace"),
            _respond_to_state(rule, whole_trace, config.session),
            IsUntangled("Untangled?"),
        ],
    )
    repeat = CycleLimit("Until Untangled", cycle, max_cycles=config.session.max_cycles)
    return SessionTimeLimit("Untangling Session", repeat, limit_s=60.0 * config.session.max_minutes)


def _find_endpoints() -> py_trees.behaviour.Behaviour:
    perturb_and_look_again = Sequence(
        "Perturb And Look Again",
        memory=True,
        children=[Perturb("Perturbation Move"), py_trees.behaviours.Failure("Look Again")],
    )
    return Selector("Find Endpoints", memory=True, children=[DetectEndpoints("Detect Endpoints"), perturb_and_look_again])


def _verify(name: str, rule: str, whole_trace: bool, loosen_retraced_second_look: bool) -> py_trees.behaviour.Behaviour:
    """Endpoint separation, second look, untangled on no knot on a complete trace; done its own way, it ends the cycle.

    With `loosen_retraced_second_look`, a second look that retraced without a knot gets a partial
    dilation and a third look, which verifies in its place.
    """
    verified = NoKnotOnCompleteTrace("No Knot On Complete Trace?", rule, whole_trace)
    if loosen_retraced_second_look:
        loosen_and_look_again = Sequence(
            "Loosen And Look Again",
            memory=True,
            children=[
                RetracedWithoutKnot("Retraced Without Knot?", rule),
                Dilate("Partial Dilation", partial=True),
                Capture("Third Look"),
                DetectEndpoints("Detect Endpoints Once More"),
                EstimateState("Trace Once More"),
                NoKnotOnCompleteTrace("No Knot On Complete Trace Now?", rule, whole_trace),
            ],
        )
        verified = Selector("Verified?", memory=True, children=[verified, loosen_and_look_again])
    verify = Sequence(
        name,
        memory=True,
        children=[
            SeparateEndpoints("Endpoint Separation"),
            Capture("Second Look"),
            DetectEndpoints("Detect Endpoints Again"),
            EstimateState("Trace Again"),
            verified,
            MarkUntangled(),
        ],
    )
    return FailureIsSuccess(f"{name} Done", verify)


def _respond_to_state(rule: str, whole_trace: bool, session: SessionConfig) -> py_trees.behaviour.Behaviour:
    def branch(name, condition, action):
        return Sequence(name, memory=True, children=[condition, FailureIsSuccess(f"{action.name} Done", action)])

    look_at_skipped = [branch("Look At Skipped", TraceSkippedCable("Trace Skipped Cable?"), PerturbSkippedCable("Perturb Skipped Cable"))]
    loosen = session.loosen_retraced_second_look
    if session.separate_on_repeated_skip:
        spread = Sequence("Spread Skipped", memory=True, children=[SkippedCableAgain("Skipped Again?"), _verify("Separate And Verify", rule, whole_trace, loosen)])
        look_at_skipped.insert(0, spread)
    return Selector(
        "Respond To Trace",
        memory=True,
        children=[
            branch("Unstick", MovesStalled("Moves Stalled?", session.stalled_moves_before_perturbing), PerturbTangle("Unsticking Perturbation")),
            branch("Expose", TraceEndedBy("Trace Left Workspace?", "EDGE"), Expose("Exposure Move")),
            branch("Loosen", TraceEndedBy("Trace Retraced?", "RETRACE"), Dilate("Partial Dilation", partial=True, count_any_look=session.escalate_partial_dilation_runs)),
            branch("Untie", KnotFound("Knot Found?", rule), Dilate("Cage-Pinch Dilation", partial=False)),
            *(look_at_skipped if whole_trace else []),
            _verify("Verify", rule, whole_trace, loosen),
        ],
    )
