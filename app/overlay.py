"""The picture of one cycle's belief: trace (violet -> red), crossings (over green, under red), grasp points, skipped cable."""

from __future__ import annotations

import cv2
import numpy as np

from perception.tracing.overlay import draw_trace

_OVER_BGR, _UNDER_BGR = (80, 200, 80), (60, 60, 230)
_PINCH_BGR, _CAGE_BGR = (0, 220, 255), (255, 200, 0)
_SKIPPED_BGR = (255, 0, 255)


def draw_state(image: np.ndarray, state) -> np.ndarray:
    picture = draw_trace(image, state.trace.points)
    for crossing in state.crossings:
        centre = tuple(int(round(v)) for v in crossing.xy)
        colour = _OVER_BGR if crossing.over else _UNDER_BGR
        cv2.circle(picture, centre, 7 if crossing.over else 4, colour, 2, cv2.LINE_AA)
    grasp = getattr(state, "grasp", None)
    if grasp is not None:
        for label, xy, colour in (("P", grasp.pinch_px, _PINCH_BGR), ("C", grasp.cage_px, _CAGE_BGR)):
            centre = tuple(int(round(v)) for v in xy)
            cv2.drawMarker(picture, centre, colour, cv2.MARKER_CROSS, 18, 2)
            cv2.putText(picture, label, (centre[0] + 8, centre[1] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.6, colour, 2)
    coverage = getattr(state, "coverage", None)
    if coverage is not None and coverage.skipped_xy is not None:
        centre = tuple(int(round(v)) for v in coverage.skipped_xy)
        cv2.drawMarker(picture, centre, _SKIPPED_BGR, cv2.MARKER_DIAMOND, 18, 2)
    topology = state.topology
    end = f"{state.trace.end.name} (by length)" if getattr(state, "end_by_length", False) else state.trace.end.name
    caption = f"end {end} | {state.crossing_count} crossings | {topology.status}"
    if topology.name:
        caption += f" ({topology.name})"
    if coverage is not None and coverage.untraced_px:
        caption += f" | {coverage.untraced_px:.0f} px untraced"
    if coverage is not None and coverage.length_fraction is not None:
        caption += f" | {coverage.length_fraction:.0%} of the cable's length"
    cv2.putText(picture, caption, (10, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 255, 255), 2, cv2.LINE_AA)
    return picture
