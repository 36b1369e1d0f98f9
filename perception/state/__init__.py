"""The cable's state from one image: trace, crossings with over/under and signs, topology, grasp points.

`estimate(image, start_xy)` traces the cable, finds where non-adjacent trace segments cross,
classifies both visits of every crossing and corrects them against each other, builds the Gauss
code with perception.topology (which also fixes the signs), analyses it, picks cage and pinch
points for the first knot, and measures how much visible cable the trace left out.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from hardware.workspace import Workspace
from perception.endpoints.mask import cable_mask
from perception.state.cable_state import CableState, Crossing, GraspPoints
from perception.state.coverage import Coverage, trace_coverage
from perception.state.grasp_points import PAPER_REQUIREMENTS, GraspRequirements, grasp_points
from perception.state.other_end import OtherEndRetry, trace_with_retry
from perception.state.overunder import OverUnderClassifier, VisitLabel, classify_crossings, correct_pair
from perception.topology import analyze, find_self_crossings, gauss_code_from_crossings, knots_by_rule
from perception.tracing import TraceEnd, TraceResult, check_trace_inputs
from perception.tracing.stopping import MAX_STEPS, STEP_PX

TOPOLOGY_TIME_LIMIT_S = 1.0  # analyze()'s budget here keeps one estimate near 1.5 s; sessions pass their config's


def estimate(
    image: np.ndarray,
    start_xy,
    *,
    method: str = "learned",
    depth_m: np.ndarray | None = None,
    workspace: Workspace | None = None,
    endpoints=None,
    classifier: OverUnderClassifier | None = None,
    topology_time_limit_s: float = TOPOLOGY_TIME_LIMIT_S,
    knot_rule: str = "invariants",
    grasp_requirements: GraspRequirements = PAPER_REQUIREMENTS,
    other_end_retry: OtherEndRetry | None = None,
    cable_length_px: float | None = None,
    step_px: float = STEP_PX,
    max_steps: int = MAX_STEPS,
) -> CableState:
    """Trace from `start_xy` ((x, y) px near an endpoint) and estimate the cable's state.

    `depth_m` ((H, W), along the optical axis) and `workspace` give the grasp points' table-frame
    positions; `classifier` defaults to the committed over/under model. `knot_rule` picks the knot
    the grasp points loosen: "invariants" (spans gated by the closure's invariants) or "heuristic"
    (the paper's rule alone, for the baseline); `grasp_requirements` what the robot's grippers need
    of them (default: the paper's 30 px apart, no clearance check); `other_end_retry` when to
    trace again from another endpoint (default: never, as the paper); `cable_length_px` the
    cable's length, which a trace from end to end must about measure to count as whole (default:
    unknown, not compared; with it, a retrace that followed all the cable in view, about its length,
    is reported as `end_by_length`); `step_px` and `max_steps` the tracer's.
    """
    started = time.perf_counter()
    check_trace_inputs(image, start_xy, method=method, endpoints=endpoints)  # a TraceInputError names a bad argument
    _check_depth(image, depth_m, workspace)  # before the trace, the slow part
    traced = trace_with_retry(
        image, start_xy, method=method, endpoints=endpoints, retry=other_end_retry, step_px=step_px, max_steps=max_steps
    )
    state = estimate_from_trace(
        image,
        traced,
        depth_m=depth_m,
        workspace=workspace,
        classifier=classifier,
        topology_time_limit_s=topology_time_limit_s,
        knot_rule=knot_rule,
        grasp_requirements=grasp_requirements,
        cable_length_px=cable_length_px,
    )
    return dataclasses.replace(state, elapsed_s=time.perf_counter() - started)


def estimate_from_trace(
    image: np.ndarray,
    traced: TraceResult,
    *,
    depth_m: np.ndarray | None = None,
    workspace: Workspace | None = None,
    classifier: OverUnderClassifier | None = None,
    topology_time_limit_s: float = TOPOLOGY_TIME_LIMIT_S,
    knot_rule: str = "invariants",
    grasp_requirements: GraspRequirements = PAPER_REQUIREMENTS,
    cable_length_px: float | None = None,
) -> CableState:
    """The state given a trace (a tracer's, or a ground-truth one for measuring the rest alone).

    A far end that lies against another strand shows no free end, so the tracer runs on along
    that strand and stops for a retrace; with `cable_length_px`, such a trace is told by its
    coverage and length and reported as `end_by_length` (the trace's own end stays RETRACE: what
    to make of it is the tree's decision).
    """
    started = time.perf_counter()
    _check_depth(image, depth_m, workspace)
    points = np.asarray(traced.points, np.float64)
    intersections = find_self_crossings(points)
    labels = classify_crossings(image, points, intersections, classifier or default_classifier()) if intersections else []
    code = gauss_code_from_crossings(points, intersections, [first.over for first, _ in labels])
    crossings = tuple(_crossing(visit, intersections, labels) for visit in code.visits)
    report = analyze(code, time_limit_s=topology_time_limit_s)
    mask = cable_mask(image)
    grasp = None
    knots = knots_by_rule(report, knot_rule)
    if knots:
        grasp = grasp_points(
            points,
            crossings,
            knots[0],
            mask,
            kept=report.kept_visits,
            depth_m=depth_m,
            workspace=workspace,
            requirements=grasp_requirements,
        )
    measured = traced.end in (TraceEnd.ENDPOINT, TraceEnd.RETRACE)
    coverage = trace_coverage(mask, points, cable_length_px=cable_length_px if measured else None)
    end_by_length = traced.end is TraceEnd.RETRACE and coverage.spans_cable
    return CableState(traced, crossings, report, grasp, coverage, time.perf_counter() - started, end_by_length)


def default_classifier() -> OverUnderClassifier:
    """The committed over/under checkpoint (perception.learning caches it per process)."""
    from perception.learning.inference import load_overunder

    return load_overunder()


def _crossing(visit, intersections, labels: list[tuple[VisitLabel, VisitLabel]]) -> Crossing:
    first, second = labels[visit.crossing_id]
    label = first if visit.segment_index == intersections[visit.crossing_id].i else second
    return Crossing(
        xy=(float(visit.xy[0]), float(visit.xy[1])),
        trace_index=int(visit.segment_index),
        t=float(visit.t),
        over=bool(visit.over),
        confidence=label.confidence,
        crossing_id=int(visit.crossing_id),
        sign=int(visit.sign),
        probability_over=label.probability_over,
        raw_probability_over=label.raw_probability_over,
        flipped=label.flipped,
    )


def _check_depth(image: np.ndarray, depth_m: np.ndarray | None, workspace: Workspace | None) -> None:
    if depth_m is None:
        return
    if workspace is None:
        raise ValueError("depth_m was given without a workspace to turn grasp pixels into table positions")
    if np.shape(depth_m) != np.shape(image):
        raise ValueError(f"depth_m has shape {np.shape(depth_m)} but the image has shape {np.shape(image)}; they must match")


__all__ = [
    "CableState",
    "Coverage",
    "Crossing",
    "GraspPoints",
    "GraspRequirements",
    "OtherEndRetry",
    "correct_pair",
    "default_classifier",
    "estimate",
    "estimate_from_trace",
]
