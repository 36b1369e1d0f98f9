"""The learned tracer: autoregressive next-point heatmaps, masked to the cable, greedy argmax.

As in HANDLOOM: the analytic tracer gives the first points, then each step cuts the crop around the
newest point (`crops.tracer_input`), asks the model for the next point's heatmap, multiplies it by
the eroded cable mask (so the peak lies on cable) and takes the argmax, mapped back to the image.

Each learned step also says how sure it was: the share of the masked heatmap's mass within half a
step of the chosen point. The committed model's peak is about the same height at every step
(~0.42), so the peak alone tells nothing; where two ways on are plausible (a strand ending against
the side of another, a jump between touching strands) the model puts part of its mass on the other
way, and the share falls (on our synthetic scenes: 0.94-0.98 on clear steps, 0.50-0.83 at a
T-junction; tests/perception/test_trace_confidence.py).
"""

from __future__ import annotations

import dataclasses
from typing import Protocol

import cv2
import numpy as np

from perception.tracing.analytic import trace_analytic
from perception.tracing.crops import TracerCrop, crop_to_image, tracer_input
from perception.tracing.image_input import CableImage
from perception.tracing.result import TraceEnd
from perception.tracing.stopping import StopRules, follow

INIT_POINTS = 5  # points from the analytic tracer (the paper: 4-6); the model needs 3 of them
MIN_STEP_FRACTION = 0.4  # heatmap pixels closer than this share of a step to the newest point are ignored
MIN_HEAT = 1e-3  # a masked heatmap peak below this: the model sees no cable to continue on
CONFIDENCE_RADIUS_FRACTION = 0.5  # heatmap mass this share of a step around the chosen point counts for it


class HeatmapModel(Protocol):
    """What the loop needs of a tracer model (`perception.learning.inference.TracerModel` is one)."""

    crop_px: int  # side of the square crop it reads and of the heatmap it returns
    history_points: int  # trace points (newest last) the crop is cut from

    def predict(self, crop: TracerCrop) -> np.ndarray:
        """(crop_px, crop_px) next-point probabilities; pixel (r, c) is crop point (x=c, y=r)."""


class LearnedStepper:
    """Proposes the next point from the model's heatmap times the eroded cable mask.

    `confidence` maps the trace index each proposed point takes to how sure the step was.
    """

    def __init__(self, cable: CableImage, model: HeatmapModel, step_px: float):
        self._grey = cable.grey
        self._on_cable = cable.eroded.astype(np.uint8)
        self._model = model
        size = model.crop_px
        rows, cols = np.mgrid[0:size, 0:size]
        self._grid_xy = np.column_stack([cols.ravel(), rows.ravel()]).astype(float)
        centre = size // 2
        self._far_enough = np.hypot(cols.ravel() - centre, rows.ravel() - centre) >= MIN_STEP_FRACTION * step_px
        self._confidence_radius_px = CONFIDENCE_RADIUS_FRACTION * step_px
        self.confidence: dict[int, float] = {}

    def next_point(self, points: np.ndarray) -> np.ndarray | None:
        size = self._model.crop_px
        crop = tracer_input(self._grey, points[-self._model.history_points :], crop_px=size)
        heat = np.asarray(self._model.predict(crop), dtype=np.float32)
        if heat.shape != (size, size):
            raise ValueError(f"tracer model returned a heatmap of shape {heat.shape}, expected {(size, size)}")
        weighted = heat.ravel() * self._on_cable_in(crop) * self._far_enough
        best = int(np.argmax(weighted))
        if not weighted[best] >= MIN_HEAT:
            return None
        offset = self._grid_xy - self._grid_xy[best]
        near = offset[:, 0] ** 2 + offset[:, 1] ** 2 <= self._confidence_radius_px**2
        self.confidence[len(points)] = float(weighted[near].sum() / weighted.sum())
        return crop_to_image(crop, self._grid_xy[best])

    def _on_cable_in(self, crop: TracerCrop) -> np.ndarray:
        """The eroded mask in the crop's frame, each crop pixel taking its nearest image pixel (0 off the image).

        The same values as looking up every crop pixel's image point (stopping.sample), in a tenth of the time.
        """
        size = self._model.crop_px
        warped = cv2.warpAffine(self._on_cable, crop.image_to_crop_matrix, (size, size), flags=cv2.INTER_NEAREST, borderValue=0)
        return warped.ravel()


def trace_learned(
    cable: CableImage,
    start_xy: np.ndarray,
    rules: StopRules,
    endpoints: np.ndarray | None = None,
    model: HeatmapModel | None = None,
) -> tuple[np.ndarray, TraceEnd, int, np.ndarray]:
    """Analytic start, then learned steps until a stop rule fires: (points, end, steps, confidence).

    `confidence` has one value per step (points[i] is step i; a retrace's dropped points follow):
    the learned steps' share of heatmap mass, 1.0 for the analytic start and the tip a trace may end on.
    `model` defaults to the committed checkpoint (`perception/models/tracer.pt`).
    """
    init_rules = dataclasses.replace(rules, max_steps=min(INIT_POINTS, rules.max_steps))
    points, end, steps = trace_analytic(cable, start_xy, init_rules, endpoints)
    if end is not TraceEnd.FINISHED or steps >= rules.max_steps:
        return points, end, steps, np.ones(steps)
    if model is None:
        from perception.learning.inference import load_tracer  # torch loads only when the model is needed

        model = load_tracer()
    stepper = LearnedStepper(cable, model, rules.step_px)
    points, end, steps = follow(stepper, points, cable, rules, endpoints)
    confidence = np.ones(steps)
    for index, value in stepper.confidence.items():  # every proposal was kept (it lies on the eroded mask)
        confidence[index] = value
    return points, end, steps, confidence
