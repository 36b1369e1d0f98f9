"""What a trace is: ordered pixel points from the start along one cable, why it stopped, how sure each step was."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

# A learned step whose heatmap puts less than this share of its mass at the chosen point had another
# plausible way on. Clear steps of the committed model measure 0.94-0.98, a T-junction 0.50-0.83.
UNSURE_BELOW = 0.85


class TraceEnd(enum.Enum):
    """Why a trace stopped; the untangling loop picks its next move from this."""

    ENDPOINT = "endpoint"  # reached the cable's other end (a known endpoint, or no cable ahead)
    EDGE = "edge"  # reached the image border buffer: the cable leaves the view (exposure move)
    RETRACE = "retrace"  # the trace ran back along itself; the looping points were dropped
    FINISHED = "finished"  # the step budget ran out


@dataclass(frozen=True)
class TraceResult:
    """`confidence[i]` is how sure step i was (points[i]; a retrace's dropped points follow the kept ones).

    It is the learned tracer's share of heatmap mass at the point it chose, and 1.0 for analytic
    steps: their beam search has no calibrated alternative to compare with. A trace made by hand
    (ground truth, tests) may leave it out: every step then counts as sure.
    """

    points: np.ndarray  # (N, 2) float (x = column, y = row), in order from the start
    end: TraceEnd
    method: str  # "learned" or "analytic"
    steps: int  # tracer steps taken (points proposed, including any dropped on a retrace)
    elapsed_s: float
    confidence: np.ndarray | None = None  # (steps,) float in [0, 1]

    def __post_init__(self):
        confidence = np.ones(self.steps) if self.confidence is None else np.asarray(self.confidence, dtype=float)
        if confidence.shape != (self.steps,):
            raise ValueError(f"TraceResult confidence must have shape ({self.steps},) (one per step), got {confidence.shape}")
        object.__setattr__(self, "confidence", confidence)

    @property
    def length_px(self) -> float:
        """Polyline length of the trace."""
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum()) if len(self.points) > 1 else 0.0

    @property
    def min_confidence(self) -> float:
        """The least sure kept step: one guessed step is enough to doubt a trace."""
        kept = self.confidence[: len(self.points)]
        return float(kept.min()) if len(kept) else 1.0

    @property
    def unsure_points(self) -> np.ndarray:
        """Indices into `points` of the kept steps below UNSURE_BELOW, in trace order."""
        return np.flatnonzero(self.confidence[: len(self.points)] < UNSURE_BELOW)
