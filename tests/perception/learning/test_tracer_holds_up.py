"""The committed tracer on a held-out scene of every family, and its confidence where the way on is truly ambiguous.

Families: a held-out sim scene (benchmarks/tracing.py's seeds >= 1000), a scene of the randomised
synthetic distribution from a seed no data set uses (benchmarks/tracer_families.py's 5000 range),
and the held-out photo family (benchmarks/photo_cables.py), one cable and several. The ambiguous
pictures are drawn by the sim's renderer: two touching strands that end together look exactly like
a hairpin, and two strands crossing at a shallow angle leave two ways on that both look straight.
"""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.photo_cables import photo_scene
from benchmarks.tracer_families import SYNTH_FIRST_SEED, VARIATIONS, Trial, run_trial
from benchmarks.tracing import TOLERANCE_MARGIN_PX, held_out_case
from config import load_config
from hardware.sim.rendering import CableDrawing, render_cables
from perception.learning.inference import load_tracer
from perception.learning.synth import synth_image
from perception.tracing import UNSURE_BELOW, trace

SHAPE_HW = (480, 640)
RADIUS_PX = 4.0
SYNTHETIC_CASES = (("braided", 1), ("shadows at crossings", 2))  # (variation, scene): held-out seeds [5000, scene]
PHOTO_CASES = (("single", 1), ("multi", 2))  # (kind, seed); multi: its first cable


def _render(lines, heights=None) -> np.ndarray:
    heights = heights or [np.full(len(line), 0.004) for line in lines]
    cables = [CableDrawing(line, h, RADIUS_PX) for line, h in zip(lines, heights)]
    appearance = load_config().appearance
    return render_cables(cables, SHAPE_HW, appearance, px_per_m=1032.0, camera_height_m=1.0, rng=np.random.default_rng(0)).image


def _follows(trial: Trial) -> bool:
    return run_trial(trial, "learned", load_tracer()).success


@pytest.mark.slow
def test_the_committed_tracer_follows_a_held_out_sim_scene():
    case = held_out_case("D2", 1001)
    trial = Trial("sim", case.tier, case.image, case.start_xy, case.endpoints, case.centreline_px, case.others_px, case.tolerance_px)
    assert _follows(trial)


@pytest.mark.parametrize(("variation", "scene"), SYNTHETIC_CASES)
def test_the_committed_tracer_follows_held_out_randomised_synthetic_scenes(variation, scene):
    image = synth_image(np.random.default_rng([SYNTH_FIRST_SEED, scene]), VARIATIONS[variation])
    line = image.traces[0].astype(np.float64)
    others = tuple(t.astype(np.float64) for t in image.traces[1:])
    assert _follows(Trial("synthetic", variation, image.image, line[0], None, line, others, image.radii_px[0] + TOLERANCE_MARGIN_PX))


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "seed"), PHOTO_CASES)
def test_the_committed_tracer_follows_held_out_photo_scenes(kind, seed):
    scene = photo_scene(seed, kind)
    line = scene.centrelines_px[0]
    trial = Trial("photo", kind, scene.image, line[0], None, line, scene.centrelines_px[1:], scene.radii_px[0] + TOLERANCE_MARGIN_PX)
    assert _follows(trial)


def test_confidence_is_low_where_touching_strands_end_together():
    """Two touching strands ending side by side are a hairpin or two ends: no picture tells which."""
    x = np.linspace(100.0, 460.0, 200)
    strand = np.column_stack([x, np.full_like(x, 240.0)])
    beside = np.column_stack([x, np.full_like(x, 240.0 + 2 * RADIUS_PX)])
    result = trace(_render([strand, beside]), strand[0], endpoints=[strand[0], beside[0]])
    assert result.min_confidence < UNSURE_BELOW
    assert len(result.unsure_points) and result.points[result.unsure_points[0], 0] > 400  # where they end, not before
    assert np.all(result.confidence[: len(result.points) // 2] > 0.9)


@pytest.mark.parametrize(("angle_deg", "ambiguous"), [(12.0, True), (90.0, False)])
def test_confidence_is_low_at_a_shallow_crossing_and_high_at_a_square_one(angle_deg, ambiguous):
    s = np.linspace(-220.0, 220.0, 300)
    under = np.column_stack([320 + s, np.full_like(s, 240.0)])
    t = np.radians(angle_deg)
    over = np.column_stack([320 + s * np.cos(t), 240 + s * np.sin(t)])
    lifted = 0.004 + 0.008 * np.exp(-0.5 * (s / 14.0) ** 2)
    image = _render([under, over], [np.full(len(s), 0.004), lifted])
    result = trace(image, under[0], endpoints=[under[0], under[-1], over[0], over[-1]])
    assert (result.min_confidence < UNSURE_BELOW) == ambiguous
    if not ambiguous:
        assert result.min_confidence > 0.9


def test_confidence_is_high_all_along_a_clear_cable():
    x = np.linspace(100.0, 460.0, 200)
    line = np.column_stack([x, 240 + 50 * np.sin(x / 80.0)])
    result = trace(_render([line]), line[0])
    assert result.min_confidence > 0.9 and len(result.unsure_points) == 0
