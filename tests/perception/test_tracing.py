"""Cable tracing: both tracers follow rendered cables and stop for the right reason; bad input is named."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from config import load_config
from hardware.sim.rendering import CableDrawing, render_cables
from perception.tracing import EDGE, ENDPOINT, FINISHED, RETRACE, StopRules, trace
from perception.tracing.crops import crop_to_image, image_to_crop
from perception.tracing.evaluation import score_trace
from perception.tracing.image_input import CableImage
from perception.tracing.overlay import draw_trace
from perception.tracing.stopping import follow, is_retrace

SHAPE_HW = (480, 640)
PX_PER_M = 1032.0
RADIUS_PX = 4.0
CHECKPOINT = Path(__file__).resolve().parents[2] / "perception" / "models" / "tracer.pt"


def _render(*centrelines: np.ndarray, lifted_at=None, seed: int = 0) -> np.ndarray:
    """Noisy greyscale render; `lifted_at` (per cable, arc fractions or None) raises a strand over a crossing."""
    cables = []
    for k, line in enumerate(centrelines):
        height = np.full(len(line), 0.004)
        if lifted_at is not None and lifted_at[k] is not None:
            u = np.linspace(0.0, 1.0, len(line))
            height += 0.008 * np.exp(-(((u - lifted_at[k]) / 0.03) ** 2))
        cables.append(CableDrawing(line, height, RADIUS_PX))
    appearance, rng = load_config().appearance, np.random.default_rng(seed)
    view = render_cables(cables, SHAPE_HW, appearance, px_per_m=PX_PER_M, camera_height_m=1.0, rng=rng)
    return view.image


def _looped_s_curve() -> np.ndarray:
    """A smooth cable ~1 m long with one loop (one self-crossing, at arc fraction ~0.7)."""
    t = np.linspace(-5.0, 5.0, 600)
    return np.column_stack([320 + 40 * t - 90 * np.sin(t), 240 + 90 * np.cos(t)])


@pytest.fixture(scope="module")
def looped():
    line = _looped_s_curve()
    return line, _render(line, lifted_at=[0.7])


class GroundTruthHeatmap:
    """Stand-in tracer model: a Gaussian one step ahead along the true centreline, in the crop's frame."""

    crop_px = 64
    history_points = 3

    def __init__(self, centreline: np.ndarray, step_px: float = 12.0):
        self._line = centreline
        self._arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(centreline, axis=0), axis=1))])
        self._step_px = step_px
        self._s = None  # arc length reached so far: the next point is looked for just beyond it
        self.calls = 0

    def predict(self, crop) -> np.ndarray:
        self.calls += 1
        newest = crop_to_image(crop, np.full(2, float(crop.crop_px // 2)))
        near = (self._arc >= self._s - 5) & (self._arc <= self._s + 3 * self._step_px) if self._s is not None else True
        window = np.flatnonzero(near & np.ones(len(self._arc), bool))
        self._s = self._arc[window[np.argmin(np.linalg.norm(self._line[window] - newest, axis=1))]]
        ahead = [np.interp(self._s + self._step_px, self._arc, self._line[:, k]) for k in (0, 1)]
        x, y = image_to_crop(crop, np.array(ahead))
        rows, cols = np.mgrid[0 : crop.crop_px, 0 : crop.crop_px]
        return np.exp(-((cols - x) ** 2 + (rows - y) ** 2) / (2 * 2.0**2))


@pytest.mark.parametrize("from_end", [0, -1])
def test_analytic_tracer_follows_a_looped_cable_through_its_crossing_to_the_other_end(looped, from_end):
    line, image = looped
    truth = line if from_end == 0 else line[::-1]
    result = trace(image, truth[0] + [3.0, -2.0], method="analytic")
    assert result.end is ENDPOINT
    score = score_trace(result.points, truth, tolerance_px=6.0)
    assert score.success, score
    assert np.linalg.norm(result.points[-1] - truth[-1]) < 8.0
    assert result.method == "analytic" and result.steps >= len(result.points)


def test_learned_loop_with_a_stand_in_model_follows_the_cable(looped):
    line, image = looped
    model = GroundTruthHeatmap(line)
    result = trace(image, line[0], method="learned", model=model)
    assert result.end is ENDPOINT
    assert score_trace(result.points, line, tolerance_px=6.0).success
    assert model.calls >= len(result.points) - 6  # all but the analytic start came from the model


def _wavy_line(x_end: float = 560.0) -> np.ndarray:
    x = np.linspace(150.0, x_end, 300)
    return np.column_stack([x, 240 + 60 * np.sin(x / 90.0)])


def test_learned_tracer_keeps_to_the_cable_when_the_model_points_off_it():
    """The eroded cable mask, not the raw heatmap peak, decides: a peak beside the cable is ignored."""
    line = _wavy_line()
    image = _render(line)

    class ShiftedModel(GroundTruthHeatmap):
        def predict(self, crop):
            heat = super().predict(crop)
            return heat + 2.0 * np.roll(heat, 10, axis=0)  # a stronger peak 10 px to the side

    result = trace(image, line[0], method="learned", model=ShiftedModel(line))
    assert score_trace(result.points, line, tolerance_px=6.0).success


def test_a_cable_running_into_dimmer_light_is_traced_to_its_end():
    """Uneven light: right of x = 350 the cable gets 45 % of the light, still on the cable mask.

    There its score is under half the brightest cable's; the cable-ahead check, counted as mean score,
    stopped both tracers where the light fell (20 points of 39). It counts the share on the mask.
    """
    line = _wavy_line()
    image = _render(line).astype(float)
    table = np.median(image)
    light = np.where(np.arange(SHAPE_HW[1]) < 350, 1.0, 0.45)[None, :]
    dimmed = np.clip(table + (image - table) * light, 0, 255).astype(np.uint8)
    for method, model in (("analytic", None), ("learned", GroundTruthHeatmap(line))):
        result = trace(dimmed, line[0], method=method, model=model)
        assert result.end is ENDPOINT, method
        assert score_trace(result.points, line, tolerance_px=6.0).success, method


def test_a_cable_leaving_the_image_stops_at_the_edge():
    line = _wavy_line(x_end=720.0)
    for method, model in (("analytic", None), ("learned", GroundTruthHeatmap(line))):
        result = trace(_render(line), line[0], method=method, model=model)
        assert result.end is EDGE, method
        rules = StopRules(step_px=load_config().perception.step_px, max_steps=load_config().perception.max_steps)
        assert result.points[-1, 0] >= SHAPE_HW[1] - 1 - rules.edge_buffer_x_px - rules.step_px
        margin = rules.edge_buffer_x_px
        score = score_trace(result.points, line, tolerance_px=6.0, image_shape_hw=SHAPE_HW, edge_margin_px=margin)
        assert score.success, (method, score)


def test_a_cable_starting_in_the_border_buffer_is_traced_inward_to_its_end():
    line = np.column_stack([np.linspace(5.0, 400.0, 200), np.full(200, 240.0)])
    result = trace(_render(line), line[0], method="analytic")
    assert result.end is ENDPOINT
    assert score_trace(result.points, line, tolerance_px=6.0).success


def test_a_known_endpoint_ends_the_trace_there(looped):
    line, image = looped
    stop_at = line[200]
    result = trace(image, line[0], method="analytic", endpoints=[line[0], stop_at])
    assert result.end is ENDPOINT
    assert np.linalg.norm(result.points[-1] - stop_at) <= 15.0
    arc_to_stop = np.linalg.norm(np.diff(line[:201], axis=0), axis=1).sum()
    assert result.length_px < arc_to_stop + 15.0


def test_the_step_budget_finishes_the_trace(looped):
    line, image = looped
    rules = StopRules(step_px=12.0, max_steps=20)
    result = trace(image, line[0], method="analytic", rules=rules)
    assert result.end is FINISHED and len(result.points) == 20


def _circle(turns: float, radius: float = 40.0, step: float = 12.0) -> np.ndarray:
    angles = np.arange(0.0, turns * 2 * np.pi, step / radius)
    return np.column_stack([300 + radius * np.cos(angles), 200 + radius * np.sin(angles)])


def test_retrace_is_detected_when_the_trace_runs_along_itself_either_way():
    rules = StopRules(step_px=12.0, max_steps=500)
    once, twice = _circle(1.0), _circle(1.6)
    assert not is_retrace(once, rules)
    assert is_retrace(twice, rules)
    straight = np.column_stack([np.arange(30) * 12.0 + 50, np.full(30, 100.0)])
    back = np.vstack([straight, straight[17:29][::-1] + [0.0, 4.0]])  # turns round and runs back beside itself
    assert is_retrace(back, rules)
    assert not is_retrace(np.vstack([straight, straight[17:29][::-1] + [0.0, 16.0]]), rules)  # a parallel strand
    figure_eight = np.vstack([_circle(1.0)[:-1], _circle(1.0)[::-1] + [80.0, 0.0]])  # one crossing, no retrace
    assert not is_retrace(figure_eight, rules)


def test_follow_drops_the_looping_points_on_a_retrace():
    path = _circle(3.0)

    class Walker:
        def next_point(self, points):
            return path[len(points)]

    everywhere = np.ones(SHAPE_HW, bool)
    grey, score = np.full(SHAPE_HW, 200, np.uint8), everywhere.astype(np.float32)
    cable = CableImage(grey, 0.0, 200.0, score, everywhere, everywhere)
    rules = StopRules(step_px=12.0, max_steps=500)
    points, end, steps = follow(Walker(), path[:1], cable, rules)
    assert end is RETRACE
    assert len(points) == steps - rules.retrace_points
    assert not is_retrace(points, rules) and len(points) < len(_circle(1.3))


def test_score_names_the_papers_failure_modes(looped):
    line, _ = looped
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
    along = np.column_stack([np.interp(np.arange(0, arc[-1], 12.0), arc, line[:, k]) for k in (0, 1)])
    assert score_trace(along, line, tolerance_px=6.0).success
    assert score_trace(along[::-1], line, tolerance_px=6.0).success  # either direction of the truth
    early = score_trace(along[:40], line, tolerance_px=6.0)
    assert early.failure == "stopped_early" and 0.4 < early.coverage < 0.6
    assert score_trace(along[:40], line, tolerance_px=6.0, end=RETRACE).failure == "retrace"
    assert score_trace(np.vstack([along[:30], along[22:26]]), line, tolerance_px=6.0).failure == "retrace"
    skipped = score_trace(np.vstack([along[:20], along[40:]]), line, tolerance_px=6.0)
    assert skipped.failure == "skipped_loop" and skipped.failure_index == 20
    other_cable = np.column_stack([np.linspace(20.0, 400.0, 30), np.full(30, 460.0)])
    off = np.vstack([along[:50], other_cable])
    assert score_trace(off, line, tolerance_px=6.0).failure == "off_cable"
    assert score_trace(off, line, tolerance_px=6.0, other_centrelines_px=[other_cable]).failure == "misstep"


@pytest.mark.parametrize(
    ("image", "message"),
    [
        (np.zeros((48, 64), np.float32), "dtype must be uint8"),
        (np.zeros((48, 64, 4), np.uint8), "shape must be H x W"),
        (np.zeros((48,), np.uint8), "shape must be H x W"),
        (np.zeros((0, 64), np.uint8), "empty"),
        (np.dstack([np.zeros((48, 64), np.uint8)] * 2 + [np.full((48, 64), 9, np.uint8)]), "unequal channels"),
        (np.full((48, 64), 18, np.uint8), "no cable visible"),
    ],
)
def test_bad_images_are_rejected_by_name(image, message):
    with pytest.raises(ValueError, match=message):
        trace(image, (10, 10), method="analytic")


def test_a_start_far_from_the_cable_says_how_far(looped):
    line, image = looped
    message = r"no cable near the start .* nearest cable pixel is (\d+\.\d) px away"
    with pytest.raises(ValueError, match=message) as error:
        trace(image, (600.0, 20.0), method="analytic")
    reported = float(error.value.args[0].split("pixel is ")[1].split(" px")[0])
    assert abs(reported - np.min(np.linalg.norm(line - [600.0, 20.0], axis=1))) < RADIUS_PX + 2


def test_three_equal_channels_trace_like_greyscale_and_a_bad_method_lists_the_methods(looped):
    line, image = looped
    grey = trace(image, line[0], method="analytic")
    colour = trace(np.dstack([image] * 3), line[0], method="analytic")
    np.testing.assert_array_equal(grey.points, colour.points)
    with pytest.raises(ValueError, match="learned, analytic"):
        trace(image, line[0], method="magic")


def test_overlay_runs_violet_to_red_along_the_trace(looped):
    line, image = looped
    points = line[::40]
    drawn = draw_trace(image, points)
    assert drawn.shape == (*SHAPE_HW, 3) and drawn.dtype == np.uint8
    first_b, first_g, first_r = drawn[int(round(points[0, 1])), int(round(points[0, 0]))].astype(int)
    last_b, last_g, last_r = drawn[int(round(points[-1, 1])), int(round(points[-1, 0]))].astype(int)
    assert first_b > 200 and first_b > first_g  # violet: blue and red, little green
    assert last_r > 200 and last_b < 60 and last_g < 60  # red


@pytest.mark.slow
@pytest.mark.skipif(not CHECKPOINT.is_file(), reason="perception/models/tracer.pt not trained yet")
def test_committed_checkpoint_traces_a_held_out_simulated_scene():
    from benchmarks.tracing import held_out_case

    case = held_out_case("C1", seed=1000)
    result = trace(case.image, case.start_xy, method="learned")
    score = score_trace(result.points, case.centreline_px, tolerance_px=case.tolerance_px, **case.score_kwargs)
    assert score.success, score
