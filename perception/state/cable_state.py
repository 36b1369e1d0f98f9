"""What the perception stack knows about the cable after one look: the values handed downstream."""

from __future__ import annotations

from dataclasses import dataclass

from perception.state.coverage import Coverage
from perception.topology import KnotSpan, TopologyReport
from perception.tracing.result import TraceResult


@dataclass(frozen=True)
class Crossing:
    """One visit of the trace through a crossing; a physical crossing has two, sharing crossing_id.

    `trace_index` is i of the trace segment points[i] -> points[i + 1] the visit lies on, at
    fraction `t` along it. `probability_over` is after the two-visit correction (`flipped` when
    the correction changed this visit's label), `raw_probability_over` the classifier's own score.
    `sign` is the knot-theory sign in perception.topology's convention (same at both visits).
    """

    xy: tuple[float, float]
    trace_index: int
    t: float
    over: bool
    confidence: float  # 0.5-1
    crossing_id: int
    sign: int
    probability_over: float
    raw_probability_over: float
    flipped: bool


@dataclass(frozen=True)
class GraspPoints:
    """Where to pinch and where to cage to loosen `knot`; table-frame positions when a workspace was given."""

    pinch_px: tuple[float, float]
    cage_px: tuple[float, float]
    pinch_m: tuple[float, float, float] | None
    cage_m: tuple[float, float, float] | None
    knot: KnotSpan  # start/end index CableState.crossings


@dataclass(frozen=True)
class CableState:
    trace: TraceResult
    crossings: tuple[Crossing, ...]  # in trace order; the Gauss code topology was computed from
    topology: TopologyReport
    grasp: GraspPoints | None  # for the first knot in topology.knots; None when there is none
    coverage: Coverage  # how much visible cable the trace left out
    elapsed_s: float
    end_by_length: bool = False  # the tracer retraced, but had followed all the cable in view, about its length: likely at the far end

    @property
    def crossing_count(self) -> int:
        """Physical crossings: `crossings` lists each one's two visits, which share its crossing_id."""
        return len({c.crossing_id for c in self.crossings})

    @property
    def crossing_positions(self) -> list[float]:
        """Each visit as a fractional index into `trace.points` (`trace_index + t`): the unit demonstrations are recorded and mapped in."""
        return [c.trace_index + c.t for c in self.crossings]
