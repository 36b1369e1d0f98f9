"""Each trace step says how sure it was: high along a clear cable, clearly lower where the way on is ambiguous."""

from __future__ import annotations

import json

import numpy as np
import pytest

from config import load_config
from hardware.sim.rendering import CableDrawing, render_cables
from perception.tracing import UNSURE_BELOW, TraceEnd, TraceResult, trace
from perception.tracing.crops import crop_to_image, image_to_crop

SHAPE_HW = (480, 640)
RADIUS_PX = 4.0


def _render(*centrelines: np.ndarray, seed: int = 0) -> np.ndarray:
    cables = [CableDrawing(line, np.full(len(line), 0.004), RADIUS_PX) for line in centrelines]
    view = render_cables(cables, SHAPE_HW, load_config().appearance, px_per_m=1032.0, camera_height_m=1.0, rng=np.random.default_rng(seed))
    return view.image


def _wavy() -> np.ndarray:
    x = np.linspace(100.0, 560.0, 300)
    return np.column_stack([x, 240 + 60 * np.sin(x / 90.0)])


def _t_junction(offset_y_px: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A cable ending square against the side of another: turning up or down is equally plausible."""
    stem = np.column_stack([np.linspace(100.0, 334.0, 200), np.full(200, 240.0 + offset_y_px)])
    bar = np.column_stack([np.full(300, 334.0), np.linspace(60.0, 420.0, 300)])
    return stem, bar, np.array([334.0, 240.0 + offset_y_px])


@pytest.fixture(scope="module")
def clear_trace():
    line = _wavy()
    return line, trace(_render(line), line[0], method="learned")


def test_a_clear_single_strand_is_traced_with_high_confidence_at_every_step(clear_trace):
    line, result = clear_trace
    assert result.end is TraceEnd.ENDPOINT and result.length_px > 0.9 * np.linalg.norm(np.diff(line, axis=0), axis=1).sum()
    assert result.confidence.shape == (result.steps,)
    assert result.min_confidence >= UNSURE_BELOW
    assert np.median(result.confidence) >= 0.9
    assert len(result.unsure_points) == 0


@pytest.mark.parametrize("offset_y_px", [0.0, -4.0])
def test_confidence_drops_clearly_at_a_t_junction(clear_trace, offset_y_px):
    stem, bar, junction = _t_junction(offset_y_px)
    result = trace(_render(stem, bar), stem[0], method="learned")
    kept = result.confidence[: len(result.points)]
    near = np.linalg.norm(result.points - junction, axis=1) <= 14.0  # the step or two that decide the way on
    away = np.linalg.norm(result.points - junction, axis=1) >= 40.0
    at_junction = kept[near].min()
    assert at_junction < UNSURE_BELOW
    assert at_junction < np.median(kept[away]) - 0.1
    assert at_junction < np.median(clear_trace[1].confidence) - 0.1
    unsure = result.unsure_points
    assert len(unsure) >= 1 and np.all(np.linalg.norm(result.points[unsure] - junction, axis=1) <= 14.0)
    assert result.min_confidence == pytest.approx(at_junction)


class TwoPeaks:
    """Stand-in model: equal Gaussians one and two steps ahead on a straight cable (both on the cable)."""

    crop_px = 64
    history_points = 3

    def __init__(self, second_weight: float):
        self.second_weight = second_weight

    def predict(self, crop) -> np.ndarray:
        newest = crop_to_image(crop, np.full(2, float(crop.crop_px // 2)))
        rows, cols = np.mgrid[0 : crop.crop_px, 0 : crop.crop_px]
        heat = np.zeros((crop.crop_px, crop.crop_px))
        for ahead_px, weight in ((12.0, 1.0), (26.0, self.second_weight)):
            x, y = image_to_crop(crop, newest + [ahead_px, 0.0])
            heat += weight * np.exp(-((cols - x) ** 2 + (rows - y) ** 2) / (2 * 1.5**2))
        return heat


@pytest.mark.parametrize(("second_weight", "expected"), [(0.0, 1.0), (1.0, 0.5), (1 / 3, 0.75)])
def test_confidence_is_the_share_of_heatmap_mass_at_the_chosen_point(second_weight, expected):
    line = np.column_stack([np.linspace(100.0, 500.0, 200), np.full(200, 240.0)])
    result = trace(_render(line), line[0], method="learned", model=TwoPeaks(second_weight))
    kept = result.confidence[: len(result.points)]
    learned = kept[5:][result.points[5:, 0] < 460.0]  # after the analytic start, while both peaks lie on the cable
    assert len(learned) > 20
    np.testing.assert_allclose(learned, expected, atol=0.02)
    np.testing.assert_array_equal(result.confidence[:5], 1.0)


def test_analytic_steps_and_hand_made_traces_count_as_sure(clear_trace):
    line, _ = clear_trace
    analytic = trace(_render(line), line[0], method="analytic")
    assert analytic.confidence.shape == (analytic.steps,) and np.all(analytic.confidence == 1.0)
    by_hand = TraceResult(line[::20], TraceEnd.ENDPOINT, "analytic", len(line[::20]), 0.0)
    assert by_hand.min_confidence == 1.0 and len(by_hand.unsure_points) == 0
    with pytest.raises(ValueError, match=r"confidence must have shape \(15,\) \(one per step\), got \(3,\)"):
        TraceResult(line[::20], TraceEnd.ENDPOINT, "learned", 15, 0.0, confidence=np.ones(3))


def test_a_retraces_dropped_steps_keep_their_confidence_but_do_not_count():
    points = np.column_stack([np.arange(6.0) * 12, np.zeros(6)])
    confidence = np.array([1.0, 0.95, 0.9, 0.92, 0.96, 0.93, 0.4, 0.3])  # the last two were dropped by the retrace
    result = TraceResult(points, TraceEnd.RETRACE, "learned", 8, 0.0, confidence=confidence)
    assert result.min_confidence == pytest.approx(0.9)
    assert len(result.unsure_points) == 0


def test_the_session_record_keeps_the_least_sure_step(tmp_path, clear_trace):
    from app.record import SessionRecord
    from hardware.interfaces import Observation
    from hardware.workspace import Workspace
    from perception.state import estimate

    line, _ = clear_trace
    image = _render(line)
    state = estimate(image, line[0], method="learned")
    workspace = Workspace.from_config(load_config())
    observation = Observation(image, np.ones(SHAPE_HW, np.float32), workspace.intrinsics, workspace.table_from_camera, 0.0)
    record = SessionRecord(tmp_path)
    record.save_state(observation, state)
    record.close()
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text().splitlines()]
    saved = [e for e in events if e["type"] == "state"][0]
    assert saved["trace_min_confidence"] == pytest.approx(state.trace.min_confidence, abs=1e-3)
    assert UNSURE_BELOW <= saved["trace_min_confidence"] < 1.0
