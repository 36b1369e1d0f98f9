"""One call from a cable's Gauss code to a topology verdict: the paper's rule, gated by invariants."""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from perception.topology.cancellation import KnotSpan, cancel_crossings, paper_knot_rule
from perception.topology.gauss_code import IndexedVisit, as_code
from perception.topology.invariants import compute_invariants, invariants_within
from perception.topology.pd import pd_code
from perception.topology.planar import close_over


@dataclass(frozen=True)
class TopologyReport:
    """Verdict on an open cable closed by an arc above everything.

    status is "unknot", "knotted" or "unknown" (time limit hit; invariant fields are then None).
    knots is the paper's rule on the cancelled code, kept only if the closure is knotted (and
    kept as-is when unknown, since the robot should still try); heuristic_knots is the rule
    without that gate. Spans index the code passed in.
    """

    status: str
    knotted: bool | None
    genus: int | None
    name: str | None
    fibered: bool | None
    alexander: tuple[int, ...] | None
    knots: tuple[KnotSpan, ...]
    heuristic_knots: tuple[KnotSpan, ...]
    cancelled: tuple[IndexedVisit, ...]
    crossing_count: int
    closing_arc_crossings: int
    crossing_count_simplified: int | None
    elapsed_s: float

    @property
    def kept_visits(self) -> list[int]:
        """Indices, into the code passed in, of the visits that cancellation kept."""
        return [visit.index for visit in self.cancelled]


def analyze(code: Iterable[Any], *, time_limit_s: float = 2.0) -> TopologyReport:
    """Analyse an open cable's extended Gauss code, read from one end to the other.

    Raises ValueError for a malformed code (naming the crossing id) or a non-planar one.
    """
    started = time.perf_counter()
    items = list(code)
    visits = as_code(items)
    closed = close_over(visits)
    cancelled = cancel_crossings(items)
    heuristic = paper_knot_rule(cancelled)
    if cancelled:
        invariants = invariants_within(pd_code(closed), time_limit_s)
    else:
        invariants = compute_invariants([])
    common = dict(
        heuristic_knots=heuristic,
        cancelled=cancelled,
        crossing_count=len(visits) // 2,
        closing_arc_crossings=(len(closed) - len(visits)) // 2,
    )
    if invariants is None:
        return TopologyReport(
            status="unknown",
            knotted=None,
            genus=None,
            name=None,
            fibered=None,
            alexander=None,
            knots=heuristic,
            crossing_count_simplified=None,
            elapsed_s=time.perf_counter() - started,
            **common,
        )
    knotted = invariants.genus > 0
    return TopologyReport(
        status="knotted" if knotted else "unknot",
        knotted=knotted,
        genus=invariants.genus,
        name=invariants.name,
        fibered=invariants.fibered,
        alexander=invariants.alexander,
        knots=heuristic if knotted else (),
        crossing_count_simplified=invariants.crossings_simplified,
        elapsed_s=time.perf_counter() - started,
        **common,
    )


KNOT_RULES = ("invariants", "heuristic")


def knots_by_rule(report: TopologyReport, rule: str) -> tuple:
    """The knots a rule sees: invariant-gated spans, or the paper's heuristic rule alone (the baseline)."""
    if rule not in KNOT_RULES:
        raise ValueError(f"unknown knot rule {rule!r}; rules: {', '.join(KNOT_RULES)}")
    return report.knots if rule == "invariants" else report.heuristic_knots
