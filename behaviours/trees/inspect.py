"""The inspection tree: which adapter each cable in view plugs into (HANDLOOM's multi-cable inspection).

    Capture -> Find Adapters -> Detect Endpoints -> Inspect Cables
      -> Every Adapter Traced To: Every Adapter Reached?, else Inspect Ends Against Strands
      -> Traces Agree: Traces Agree?, else Retrace Disputed Cables With The Other Tracer
      -> Every Adapter Reached Once: Each Adapter Reached Once?, else Trace Back From Adapters Not Reached Once
      -> Every Adapter Reached Once After Back Traces: Each Adapter Reached Once?, else Trace Back With The
         Other Tracer
      -> Report Inspection
      -> Inspection Verdict: Every Trace At An Adapter? and Each Adapter Reached Once?, else the
         session fails naming the cables that ended elsewhere and the adapters not reached once.

One look, no motion: every free end in view is traced (an end at an adapter is the adapter's own,
not a start). A cable whose end lies against another strand has no free end the detector finds, so
an adapter no trace reached has the ends against strands traced too, and a trace that reaches an
adapter nothing reached is that cable. A trace that ended elsewhere, or that shares its adapter
with another, is traced once more by the other tracer (the learned and the analytic tracer go wrong
in different places). An adapter still not reached exactly once has its cable traced back from the
adapter's own end; where that back trace comes to a disputed start, or to an end no trace started
from whose forward trace reaches the same adapter, both ways agree and the cable is settled (such an
end may lie beside an adapter: the detector took it for the adapter's own). An adapter still not
reached once after that is settled once more by the other tracer alone, both ways, on the same rule of
agreement. What then still ends
elsewhere is reported by where it ended, never matched to an adapter, and two traces still at one
adapter mean one of them is wrong, so neither passes as success.
"""

from __future__ import annotations

import threading

import py_trees
from py_trees.common import Access, Status
from py_trees.composites import Selector, Sequence

from behaviours import keys
from behaviours.conditions import Condition
from behaviours.failures import FailureKind, report_failure
from behaviours.jobs import JobBehaviour
from behaviours.perception_actions import Capture, DetectEndpoints, timed_compute
from config import AppConfig
from perception.inspection import (
    adapters_not_reached_once,
    agreeing_with_back_traces,
    disputed,
    draw_inspection,
    ended_elsewhere,
    ends_not_traced,
    free_ends,
    reaching_unreached,
    revised_indices,
    starts_behind_touching_ends,
    unreached_adapters,
    with_second_opinions,
)

ADAPTERS = "/adapters"  # tuple of (x, y) adapter pixels, as the perception service gives them
INSPECTION = "/inspection"  # tuple of perception.inspection.InspectionResult, one per free end traced
INCOMPLETE = "cable_not_at_adapter"  # the failure code of an inspection that did not trace every cable to its own adapter


def inspect_charged(services, observation, ends, adapters, *, other_tracer: bool = False) -> tuple:
    """The perception service's inspection, charged to the session clock as one estimate by its traces' steps.

    An estimate is the nearest row of the clock's cost table: tracing dominates both. No ends, no
    traces: nothing is asked or charged.
    """
    if not ends:
        return ()
    return timed_compute(
        services,
        "estimate",
        lambda: tuple(services.perception.inspect(observation, ends, adapters, other_tracer=other_tracer)),
        trace_steps=lambda results: sum(r.steps for r in results),
    )


def create_inspect_tree(config: AppConfig) -> py_trees.behaviour.Behaviour:
    """One look: trace every free end in view to an adapter, and succeed only when each adapter was reached once."""
    verdict = Selector(
        "Inspection Verdict",
        memory=True,
        children=[
            Sequence(
                "Every Cable At An Adapter",
                memory=True,
                children=[EveryTraceAtAnAdapter("Every Trace At An Adapter?"), EachAdapterReachedOnce("Each Adapter Reached Once?")],
            ),
            ReportIncomplete("Report Cables Not At An Adapter"),
        ],
    )
    return Sequence(
        "Inspection",
        memory=True,
        children=[
            Capture("Capture"),
            FindAdapters("Find Adapters"),
            DetectEndpoints("Detect Endpoints"),
            InspectCables("Inspect Cables"),
            Selector(
                "Every Adapter Traced To",
                memory=True,
                children=[EveryAdapterReached("Every Adapter Reached?"), InspectEndsAgainstStrands("Inspect Ends Against Strands")],
            ),
            Selector(
                "Traces Agree",
                memory=True,
                children=[TracesAgree("Traces Agree?"), RetraceDisputed("Retrace Disputed Cables With The Other Tracer")],
            ),
            Selector(
                "Every Adapter Reached Once",
                memory=True,
                children=[EachAdapterReachedOnce("Each Adapter Reached Once?"), TraceBack("Trace Back From Adapters Not Reached Once")],
            ),
            Selector(
                "Every Adapter Reached Once After Back Traces",
                memory=True,
                children=[
                    EachAdapterReachedOnce("Each Adapter Reached Once?"),
                    TraceBack("Trace Back With The Other Tracer", other_tracer=True),
                ],
            ),
            ReportInspection("Report Inspection"),
            verdict,
        ],
    )


class FindAdapters(JobBehaviour):
    """Where the adapters are, as the perception service knows them (in simulation, from the backend)."""

    reads = (keys.OBSERVATION,)
    writes = (ADAPTERS,)
    unexpected_error_kind = FailureKind.PERCEPTION

    def inputs(self):
        return self.blackboard.get(keys.OBSERVATION)

    def work(self, observation, cancel: threading.Event):
        return tuple(tuple(float(v) for v in xy) for xy in self.services.perception.adapters(observation))

    def finish(self, adapters) -> Status:
        self.blackboard.set(ADAPTERS, adapters)
        self.services.record.event("adapters", behaviour=self.name, adapters_px=[list(xy) for xy in adapters])
        if not adapters:
            return self.fail(FailureKind.PRECONDITION, "no_adapters", "no adapter positions are known for this workcell")
        self.feedback_message = f"{len(adapters)} adapter(s)"
        return Status.SUCCESS


class InspectionJob(JobBehaviour):
    """A job over the inspection of the latest look: each free end's trace to the adapters (`inspect_charged`)."""

    reads = (keys.OBSERVATION, keys.ENDPOINTS, ADAPTERS)
    unexpected_error_kind = FailureKind.PERCEPTION

    def inputs(self):
        return self.blackboard.get(keys.OBSERVATION), self.blackboard.get(keys.ENDPOINTS), self.blackboard.get(ADAPTERS)


class InspectCables(InspectionJob):
    """Trace the cable at each free end to an adapter, on the worker thread, with a picture of each trace."""

    writes = (INSPECTION,)

    def work(self, inputs, cancel: threading.Event):
        observation, ends, adapters = inputs
        results = inspect_charged(self.services, observation, free_ends(ends, adapters), adapters)
        return results, [draw_inspection(observation.image, r, adapters) for r in results]

    def finish(self, traced) -> Status:
        results, pictures = traced
        self.blackboard.set(INSPECTION, results)
        _record_traces(self.services, results, pictures, first_index=0)
        if not results:
            return self.fail(FailureKind.PRECONDITION, "no_free_end", "every end in view is an adapter's own: no cable to trace from")
        at_adapter = sum(r.adapter_index is not None for r in results)
        self.feedback_message = f"{len(results)} cable(s) traced, {at_adapter} to an adapter"
        return Status.SUCCESS


class EveryAdapterReached(Condition):
    """Some trace reached every adapter: no cable is left whose free end the detector may have missed."""

    reads = (INSPECTION, ADAPTERS)

    def check(self):
        unreached = unreached_adapters(self.blackboard.get(INSPECTION), len(self.blackboard.get(ADAPTERS)))
        return not unreached, "every adapter reached" if not unreached else f"adapter(s) {list(unreached)} not reached"


class InspectionRevision(InspectionJob):
    """A job that revises the inspection so far (`/inspection`): its work gets the look, the ends, the adapters and the traces."""

    reads = (*InspectionJob.reads, INSPECTION)
    writes = (INSPECTION,)

    def inputs(self):
        return (*super().inputs(), self.blackboard.get(INSPECTION))


class InspectEndsAgainstStrands(InspectionRevision):
    """Trace the ends that run into another strand, and keep each trace that reaches an adapter no trace reached.

    Such an end is no free end to the endpoint detector, so its cable was not traced. A trace
    from it that reaches an adapter already reached, or none, adds nothing (it is recorded, not kept).
    """

    def work(self, inputs, cancel: threading.Event):
        observation, _, adapters, results = inputs
        touching = self.services.perception.touching_ends(observation)
        starts = free_ends(starts_behind_touching_ends(touching, [r.start_px for r in results]), adapters)
        more = inspect_charged(self.services, observation, starts, adapters)
        kept = reaching_unreached(results, more)
        return results, more, kept, [draw_inspection(observation.image, r, adapters) for r in kept]

    def finish(self, traced) -> Status:
        results, more, kept, pictures = traced
        for result in more:
            self.services.record.event(
                "touching_end_trace",
                start_px=list(result.start_px),
                adapter_index=result.adapter_index,
                ended_by=result.ended_by.value,
                kept=result in kept,
            )
        self.blackboard.set(INSPECTION, results + kept)
        _record_traces(self.services, kept, pictures, first_index=len(results))
        self.feedback_message = f"{len(more)} end(s) against a strand traced, {len(kept)} to an adapter no trace reached"
        return Status.SUCCESS


class RetraceDisputed(InspectionRevision):
    """Trace again, with the other tracer, each cable whose trace cannot be right: it ended away from every adapter, or
    another trace reached its adapter too. The two tracers fail in different places, so a second opinion often
    settles the dispute; the verdict still judges the result, so a dispute it does not settle fails as before."""

    def work(self, inputs, cancel: threading.Event):
        observation, _, adapters, results = inputs
        indices = disputed(results)
        starts = [results[k].start_px for k in indices]
        again = inspect_charged(self.services, observation, starts, adapters, other_tracer=True)
        return (
            with_second_opinions(results, indices, again),
            indices,
            again,
            [draw_inspection(observation.image, r, adapters) for r in again],
        )

    def finish(self, retraced) -> Status:
        results, indices, again, pictures = retraced
        for index, result, picture in zip(indices, again, pictures):
            name = f"overlays/inspection_{index:02d}_second_opinion.png"
            self.services.record.save_picture(name, picture)
            self.services.record.event(
                "second_opinion_trace",
                cable=index,
                start_px=list(result.start_px),
                adapter_index=result.adapter_index,
                ended_by=result.ended_by.value,
                picture=name,
            )
        self.blackboard.set(INSPECTION, results)
        self.feedback_message = f"{len(indices)} disputed trace(s) retraced: " + ", ".join(_describe(k, results[k]) for k in indices)
        return Status.SUCCESS


class TraceBack(InspectionRevision):
    """Trace the cable of each adapter not reached exactly once back from the adapter, and keep what both ways agree on.

    A back trace crosses the crossings from the other side, so where a forward trace took the
    wrong strand, or the cable's free end was never found, it often gets there; one longer than the
    workcell's longest cable ran past an end lying on another strand, and is cut there. Only agreement
    counts (`perception.inspection.agreeing_with_back_traces`): a back trace to a disputed start, or
    to a new end whose forward trace reaches the same adapter. With `other_tracer`, both ways are the
    other tracer's: where the session's tracer went wrong, it may not.
    """

    def __init__(self, name: str, other_tracer: bool = False):
        super().__init__(name)
        self.other_tracer = other_tracer

    def work(self, inputs, cancel: threading.Event):
        observation, ends, adapters, results = inputs
        missed = adapters_not_reached_once(results, len(adapters))
        starts = [r.start_px for r in results]
        backs = timed_compute(
            self.services,
            "estimate",
            lambda: tuple(self.services.perception.trace_back(observation, ends, adapters, missed, starts, other_tracer=self.other_tracer)),
            trace_steps=lambda traced: sum(b.steps for b in traced),
        )
        new_ends = ends_not_traced(backs)
        forwards = inspect_charged(self.services, observation, new_ends, adapters, other_tracer=self.other_tracer)
        revised = agreeing_with_back_traces(results, backs, forwards)
        changed = revised_indices(results, revised)
        return revised, backs, changed, {k: draw_inspection(observation.image, revised[k], adapters) for k in changed}

    def finish(self, traced) -> Status:
        revised, backs, changed, pictures = traced
        for back in backs:
            self.services.record.event(
                "back_trace",
                adapter_index=back.adapter_index,
                start_index=back.start_index,
                never_left_adapter=back.never_left_adapter,
                came_back=back.came_back,
                end_px=[float(v) for v in back.trace_px[-1]],
                trace_points=len(back.trace_px),
            )
        for index in changed:
            name = f"overlays/inspection_{index:02d}_both_ways.png"
            self.services.record.save_picture(name, pictures[index])
            self.services.record.event("inspection_trace", cable=index, **_trace_fields(revised[index]), picture=name)
        self.blackboard.set(INSPECTION, revised)
        settled = ", ".join(_describe(k, revised[k]) for k in changed) or "none settled"
        self.feedback_message = f"{len(backs)} adapter(s) traced back: {settled}"
        return Status.SUCCESS


def _record_traces(services, results, pictures, first_index: int) -> None:
    """Each cable's trace picture and event, numbered on from `first_index`."""
    for index, (result, picture) in enumerate(zip(results, pictures), start=first_index):
        name = f"overlays/inspection_{index:02d}.png"
        services.record.save_picture(name, picture)
        services.record.event("inspection_trace", cable=index, **_trace_fields(result), picture=name)


def _trace_fields(result) -> dict:
    return {
        "start_px": list(result.start_px),
        "adapter_index": result.adapter_index,
        "ended_by": result.ended_by.value,
        "passed_adapters": list(result.passed_adapters),
        "trace_points": len(result.trace_px),
    }


class ReportInspection(py_trees.behaviour.Behaviour):
    """Record which adapter each cable reached (or where it ended), whatever the verdict."""

    def __init__(self, name: str):
        super().__init__(name)
        self.blackboard = self.attach_blackboard_client(name=name)
        self.blackboard.register_key(INSPECTION, access=Access.READ)
        self.services = None

    def setup(self, **kwargs) -> None:
        self.services = kwargs["services"]

    def update(self) -> Status:
        results = self.blackboard.get(INSPECTION)
        reached = [r.adapter_index for r in results]
        self.services.record.event("inspection", adapters_reached=reached, ended_by=[r.ended_by.value for r in results])
        self.feedback_message = ", ".join(_describe(k, r) for k, r in enumerate(results))
        return Status.SUCCESS


class EveryTraceAtAnAdapter(Condition):
    reads = (INSPECTION,)

    def check(self):
        elsewhere = ended_elsewhere(self.blackboard.get(INSPECTION))
        return not elsewhere, "every trace at an adapter" if not elsewhere else f"{len(elsewhere)} ended elsewhere"


class TracesAgree(Condition):
    """Every trace reached an adapter and no two reached the same one: no trace is in dispute."""

    reads = (INSPECTION,)

    def check(self):
        contested = disputed(self.blackboard.get(INSPECTION))
        return not contested, "no trace in dispute" if not contested else f"{len(contested)} trace(s) in dispute"


class EachAdapterReachedOnce(Condition):
    """No adapter unreached (a cable not traced) or reached twice (one of those traces went wrong)."""

    reads = (INSPECTION, ADAPTERS)

    def check(self):
        missed = adapters_not_reached_once(self.blackboard.get(INSPECTION), len(self.blackboard.get(ADAPTERS)))
        return not missed, "each adapter reached once" if not missed else f"adapter(s) {list(missed)} not reached exactly once"


class ReportIncomplete(py_trees.behaviour.Behaviour):
    """The inspection did not account for every cable: fail the session, saying which traces and adapters."""

    def __init__(self, name: str):
        super().__init__(name)
        self.blackboard = self.attach_blackboard_client(name=name)
        for key in (INSPECTION, ADAPTERS):
            self.blackboard.register_key(key, access=Access.READ)
        self.blackboard.register_key(keys.FAILURE, access=Access.WRITE)
        self.services = None

    def setup(self, **kwargs) -> None:
        self.services = kwargs["services"]

    def update(self) -> Status:
        results = self.blackboard.get(INSPECTION)
        parts = [_describe(k, r) for k, r in enumerate(results) if r in ended_elsewhere(results)]
        missed = adapters_not_reached_once(results, len(self.blackboard.get(ADAPTERS)))
        parts += [f"adapter {k} reached by {sum(r.adapter_index == k for r in results)} traces" for k in missed]
        report_failure(self, self.blackboard, self.services.record, FailureKind.PERCEPTION, INCOMPLETE, "; ".join(parts))
        return Status.FAILURE


def _describe(index: int, result) -> str:
    start = ", ".join(str(round(v)) for v in result.start_px)
    ended = f"adapter {result.adapter_index}" if result.adapter_index is not None else f"ended by {result.ended_by.value}"
    return f"cable {index} from ({start}): {ended}"
