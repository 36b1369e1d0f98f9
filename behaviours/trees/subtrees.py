"""The pieces both untangling trees are built from: the session and its cycle, a branch, verification.

A tree is a flowchart of decisions; these builders keep each decision a named node, so the
snapshot shows what was decided and why (each node's feedback message).
"""

from __future__ import annotations

from collections.abc import Callable

import py_trees
from py_trees.composites import Selector, Sequence
from py_trees.decorators import FailureIsSuccess, Retry

from behaviours.conditions import IsUntangled, MarkUntangled, MovesStalled, StartCycle, TraceEndedBy
from behaviours.manipulation_actions import Expose, PerturbTangle, RecoverArms, SeparateEndpoints
from behaviours.perception_actions import Capture, DetectEndpoints, EstimateState
from behaviours.session_limits import CycleLimit, SessionTimeLimit
from config import SessionConfig

Behaviour = py_trees.behaviour.Behaviour
TraceBuilder = Callable[[str], EstimateState]  # a trace behaviour of the tree's perception settings, by name
CAPTURE_ATTEMPTS = 3  # pictures a look takes before its cycle fails: a dropped or unusable frame rarely comes twice in a row


def untangling_session(session: SessionConfig, find_endpoints: Behaviour, trace: TraceBuilder, respond: Behaviour) -> Behaviour:
    """Cycles of look, trace, respond until `Untangled?` holds, within the session's time and cycle limits.

    A cycle that fails (no endpoint found, a move that failed, no usable picture) is followed by a
    fresh one; a failure that no cycle can mend (no cable in view) ends the session (`CycleLimit`).
    Each cycle first recovers arms a failed move left stopped (`Recover Arms`).
    """
    cycle = Sequence(
        "Untangling Cycle",
        memory=True,
        children=[
            StartCycle(),
            RecoverArms("Recover Arms"),
            capture("Capture"),
            find_endpoints,
            trace("Trace"),
            respond,
            IsUntangled("Untangled?"),
        ],
    )
    repeat = CycleLimit("Until Untangled", cycle, max_cycles=session.max_cycles)
    return SessionTimeLimit("Untangling Session", repeat, limit_s=60.0 * session.max_minutes)


def capture(name: str) -> Behaviour:
    """A look's picture, taken again (up to `CAPTURE_ATTEMPTS` in all) while the camera gives none or an unusable one."""
    return Retry(f"Retry {name}", Capture(name), num_failures=CAPTURE_ATTEMPTS)


def find_endpoints(no_endpoint: Behaviour) -> Behaviour:
    """An endpoint to trace from; with none, `no_endpoint` moves the cable and the cycle looks again."""
    move_and_look_again = Sequence(
        f"{no_endpoint.name} And Look Again", memory=True, children=[no_endpoint, py_trees.behaviours.Failure("Look Again")]
    )
    return Selector("Find Endpoints", memory=True, children=[DetectEndpoints("Detect Endpoints"), move_and_look_again])


def branch(name: str, *conditions: Behaviour, then: Behaviour) -> Behaviour:
    """`then` when every condition holds; a failure of `then` is recorded by it and still ends the branch.

    So a failed move is tried again from a new look, never mistaken for the next branch's case.
    """
    return Sequence(name, memory=True, children=[*conditions, FailureIsSuccess(f"{then.name} Done", then)])


def respond_to_trace(session: SessionConfig, *branches: Behaviour) -> Behaviour:
    """The first branch whose case the trace is: `Unstick`, `Expose`, then the tree's own `branches` in order."""
    expose = branch("Expose", TraceEndedBy("Trace Left Workspace?", "EDGE"), then=Expose("Exposure Move"))
    return Selector("Respond To Trace", memory=True, children=[unstick(session), expose, *branches])


def look_again(trace: TraceBuilder, look: str, again: str) -> list[Behaviour]:
    """Capture `look` (retried as `capture`), find its endpoints and trace it (names "Detect Endpoints {again}", "Trace {again}")."""
    return [capture(look), DetectEndpoints(f"Detect Endpoints {again}"), trace(f"Trace {again}")]


def unstick(session: SessionConfig) -> Behaviour:
    """Moves that left the cable as it was (refused for want of room or reach, a missed grasp) would be chosen again
    from the next look: after `session.stalled_moves_before_perturbing` of them, perturb where they were aimed.

    Not in the paper's flowchart, which has no planner to refuse a move; without it a refused move repeats until the time limit.
    """
    return branch(
        "Unstick", MovesStalled("Moves Stalled?", session.stalled_moves_before_perturbing), then=PerturbTangle("Unsticking Perturbation")
    )


def verify(trace: TraceBuilder, verified: Behaviour) -> Behaviour:
    """Endpoint separation, a second look, and untangled when `verified` holds; done its own way, it ends the cycle."""
    sequence = Sequence(
        "Verify",
        memory=True,
        children=[SeparateEndpoints("Endpoint Separation"), *look_again(trace, "Second Look", "Again"), verified, MarkUntangled()],
    )
    return FailureIsSuccess("Verify Done", sequence)
