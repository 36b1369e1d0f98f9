"""Synthetic data, shards, training and the committed models.

Held-out rule: training used data seeds 0 (train) and 1 (validation); these tests draw images
from seed 777, which no training run used.
"""

import json

import numpy as np
import pytest
import torch

from perception.learning.curves import FAMILIES, CurveSpec, arc_length, max_step_turn_deg, random_curve
from perception.learning.dataset import DatasetFormatError, SynthDataset, write_manifest, write_shard
from perception.learning.inference import CheckpointError, load_overunder, load_tracer
from perception.learning.models import CLASSIFIER_CONFIGS, TRACER_CONFIGS, OverUnderNet, TracerUNet
from perception.learning.samples import crossing_samples, tracer_samples
from perception.learning.synth import SynthSpec, augment, label_crossing, synth_image, synth_scene
from perception.learning.train_classifier import choose_threshold
from perception.learning.train_tracer import argmax_xy, heatmap_targets
from perception.learning.training import one_cycle_optimiser, train_epoch
from perception.topology import find_self_crossings

HELD_OUT_SEED = 777


def _held_out_images(count: int):
    rng = np.random.default_rng([HELD_OUT_SEED, count])
    return [synth_image(rng) for _ in range(count)]


@pytest.mark.parametrize("family", FAMILIES)
def test_curve_families_give_smooth_evenly_spaced_curves_on_the_canvas(family):
    spec = CurveSpec()
    for seed in range(15):
        curve = random_curve(family, np.random.default_rng(seed), spec, radius_px=4.0)
        assert curve.ndim == 2 and curve.shape[1] == 2 and np.all(np.isfinite(curve))
        step = np.linalg.norm(np.diff(curve, axis=0), axis=1)
        assert arc_length(curve)[-1] > 150 and np.all(step > 1.0) and np.all(step < 2.1)
        assert max_step_turn_deg(curve) <= spec.max_step_turn_deg
        assert np.all(curve > -30) and np.all(curve < np.array(spec.canvas_hw[::-1]) + 30)


def test_dense_family_crosses_itself_more_than_the_wandering_one():
    spec = CurveSpec()
    count = {
        f: np.mean([len(find_self_crossings(random_curve(f, np.random.default_rng(s), spec, 4.0))) for s in range(30)])
        for f in ("bezier", "dense")
    }
    assert count["dense"] > 2 * count["bezier"]


def test_parallel_family_runs_beside_itself_a_few_px_apart():
    spec = CurveSpec()
    for seed in range(10):
        curve = random_curve("parallel", np.random.default_rng(seed), spec, radius_px=4.0)
        arc = arc_length(curve)
        tangent = np.gradient(curve, axis=0)
        tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
        dist = np.linalg.norm(curve[:, None] - curve[None], axis=2)
        far_along = np.abs(arc[:, None] - arc[None]) > 60
        aligned = np.abs(tangent @ tangent.T) > 0.95
        beside = far_along & aligned & (dist > 8.0) & (dist < 8.0 + spec.parallel_gap_px[1] + 2)
        assert beside.sum() > 20, seed


def test_synthetic_crossings_sit_on_both_strands_and_are_labelled_both_ways():
    images = _held_out_images(12)
    crossings = [c for s in images for c in s.crossings]
    assert len(crossings) > 10
    assert 0.25 < np.mean([c.a_over for c in crossings]) < 0.75
    assert np.mean([c.ambiguous(SynthSpec()) for c in crossings]) < 0.15  # mostly triple points
    for s in images:
        assert s.image.dtype == np.uint8 and s.image.shape == SynthSpec().curves.canvas_hw
        for c in s.crossings:
            a = s.traces[c.cable_a][c.index_a : c.index_a + 2]
            b = s.traces[c.cable_b][c.index_b : c.index_b + 2]
            np.testing.assert_allclose(a[0] + c.t_a * (a[1] - a[0]), c.xy, atol=1e-3)
            np.testing.assert_allclose(b[0] + c.t_b * (b[1] - b[0]), c.xy, atol=1e-3)


def test_the_lifted_strand_is_the_one_the_camera_sees():
    """The planned over strand, raised in height, is what the render shows at the crossing."""
    rng = np.random.default_rng([HELD_OUT_SEED, 1])
    agree, total = 0, 0
    for _ in range(15):
        scene = synth_scene(rng)
        view = scene.render(SynthSpec().curves.canvas_hw)
        arcs = [arc_length(t) for t in scene.traces]
        for intersection, planned in zip(scene.intersections, scene.planned_a_over):
            label = label_crossing(view, arcs, scene.radii_px, intersection)
            if not label.ambiguous(SynthSpec()):
                agree += label.a_over == planned
                total += 1
    assert total > 30 and agree / total > 0.93


def test_augment_keeps_range_and_adds_the_papers_noise():
    grey = np.full((200, 20, 20), 0.5, np.float32)
    out = augment(grey, np.random.default_rng(0), sharpen_probability=0.0, brightness_sd=0.0)
    assert out.shape == grey.shape and out.min() >= 0 and out.max() <= 1
    assert abs(np.std(out - grey) * 255 - 6.0) < 0.3
    shifted = augment(grey, np.random.default_rng(1), noise_sd=0.0, sharpen_probability=0.0)
    assert abs(np.std(shifted.mean(axis=(1, 2))) * 255 - 5.0) < 1.0


def test_shards_round_trip(tmp_path):
    images = _held_out_images(3)
    write_shard(tmp_path / "shard-00000.npz", images)
    write_manifest(tmp_path, [{"file": "shard-00000.npz", "images": 3, "seed": [HELD_OUT_SEED, 0]}], {}, "test", "now")
    data = SynthDataset(tmp_path)
    assert len(data) == 3
    for k, original in enumerate(images):
        back = data[k]
        assert np.array_equal(back.image, original.image)
        assert len(back.traces) == len(original.traces)
        for a, b in zip(back.traces, original.traces):
            np.testing.assert_allclose(a, b, atol=1e-4)
        assert [(c.cable_a, c.index_a, c.cable_b, c.index_b, c.a_over) for c in back.crossings] == [
            (c.cable_a, c.index_a, c.cable_b, c.index_b, c.a_over) for c in original.crossings
        ]
    with pytest.raises(IndexError):
        data[3]


def test_a_wrong_format_version_is_refused_with_a_clear_message(tmp_path):
    write_shard(tmp_path / "shard-00000.npz", _held_out_images(1))
    write_manifest(tmp_path, [{"file": "shard-00000.npz", "images": 1, "seed": [0, 0]}], {}, "test", "now")
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    manifest["format_version"] = 0
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(DatasetFormatError, match=r"version 0.*reads 'handloom-synth' version 1.*Regenerate"):
        SynthDataset(tmp_path)
    with pytest.raises(DatasetFormatError, match="manifest.json is missing"):
        SynthDataset(tmp_path / "nowhere")


def test_a_shard_of_another_version_is_refused(tmp_path):
    write_shard(tmp_path / "shard-00000.npz", _held_out_images(1))
    write_manifest(tmp_path, [{"file": "shard-00000.npz", "images": 1, "seed": [0, 0]}], {}, "test", "now")
    arrays = dict(np.load(tmp_path / "shard-00000.npz"))
    arrays["format_version"] = np.int64(2)
    np.savez(tmp_path / "shard-00000.npz", **arrays)
    with pytest.raises(DatasetFormatError, match="shard-00000.npz.*version 2"):
        SynthDataset(tmp_path)[0]


def test_samples_put_the_label_one_step_ahead_and_mostly_near_crossings():
    rng = np.random.default_rng(0)
    images = [s for s in _held_out_images(8) if s.crossings]
    parts = [tracer_samples(s, 16, rng) for s in images]
    targets = np.concatenate([p.targets_xy for p in parts])
    reach = np.linalg.norm(targets - 32.0, axis=1)
    assert len(targets) > 50 and np.all(reach > 12 * 0.8 - 4) and np.all(reach < 12 * 1.2 + 4)
    assert np.median(targets[:, 0]) > 38  # ahead: the crop is rotated so the trace runs +x
    inputs = np.concatenate([p.inputs for p in parts])
    assert inputs.dtype == np.uint8 and inputs.shape[1:] == (2, 64, 64)
    visits = [crossing_samples(s, rng) for s in images]
    assert sum(len(v) for v in visits) >= 1.8 * sum(len(s.crossings) for s in images)
    assert np.mean(np.concatenate([v.over for v in visits])) == pytest.approx(0.5, abs=0.05)


def _loss_drops(model, inputs, loss_fn, steps=15):
    """The trainers' own epoch, over `steps` copies of one batch."""
    torch.manual_seed(0)
    optimiser, schedule = one_cycle_optimiser(model, 3e-3, steps)
    batches = iter([(np.arange(len(inputs)), inputs)] * steps)
    losses = train_epoch(model, batches, lambda _, x: loss_fn(model(x)), optimiser, schedule, total=steps, desc="tiny")
    return losses[0], losses[-1]


def test_a_tiny_training_run_reduces_both_losses():
    torch.set_num_threads(1)
    torch.manual_seed(0)
    images = [s for s in _held_out_images(4) if s.crossings]
    rng = np.random.default_rng(0)
    tracer = [tracer_samples(s, 4, rng) for s in images]
    x = torch.from_numpy(np.concatenate([t.inputs for t in tracer]).astype(np.float32) / 255)[:12]
    target = heatmap_targets(torch.from_numpy(np.concatenate([t.targets_xy for t in tracer]))[:12], 64, 2.0)
    first, last = _loss_drops(
        TracerUNet(TRACER_CONFIGS["small"]), x, lambda out: torch.nn.functional.binary_cross_entropy_with_logits(out, target)
    )
    assert last < 0.5 * first
    visits = [crossing_samples(s, rng) for s in images]
    xc = torch.from_numpy(np.concatenate([v.inputs for v in visits]).astype(np.float32) / 255)
    yc = torch.from_numpy(np.concatenate([v.over for v in visits]).astype(np.float32))
    first, last = _loss_drops(
        OverUnderNet(CLASSIFIER_CONFIGS["small"]), xc, lambda out: torch.nn.functional.binary_cross_entropy_with_logits(out, yc)
    )
    assert last < 0.7 * first


def test_argmax_xy_reads_column_then_row():
    heat = torch.zeros(1, 1, 64, 64)
    heat[0, 0, 20, 45] = 1.0
    assert argmax_xy(heat).tolist() == [[45.0, 20.0]]


def test_threshold_sweep_finds_the_separating_threshold():
    p = np.array([0.1, 0.2, 0.25, 0.3, 0.6, 0.9])
    over = np.array([False, False, False, True, True, True])
    threshold, accuracy = choose_threshold(p, over)
    assert accuracy == 1.0 and 0.25 < threshold <= 0.3


def test_committed_tracer_finds_the_next_point_on_held_out_crops():
    model = load_tracer()
    rng = np.random.default_rng(HELD_OUT_SEED)
    parts = [tracer_samples(s, 8, rng) for s in _held_out_images(10)]
    inputs = np.concatenate([p.inputs for p in parts]).astype(np.float32) / 255
    inputs[:, 1] = augment(inputs[:, 1], rng)
    targets = np.concatenate([p.targets_xy for p in parts])
    peaks = argmax_xy(torch.from_numpy(model.predict_batch(inputs))[:, None]).numpy()
    hits = np.linalg.norm(peaks - targets, axis=1) <= 5.0
    assert len(hits) >= 60 and hits.mean() >= 0.85


def test_committed_classifier_beats_90_percent_on_held_out_crossings():
    model = load_overunder()
    rng = np.random.default_rng(HELD_OUT_SEED)
    visits = [crossing_samples(s, rng) for s in _held_out_images(40)]
    inputs = np.concatenate([v.inputs for v in visits]).astype(np.float32) / 255
    inputs[:, 2] = augment(inputs[:, 2], rng)
    over = np.concatenate([v.over for v in visits])
    p = model.probability_over(inputs)
    assert len(over) >= 100 and np.mean(model.is_over(p) == over) > 0.9
    confidence = model.confidence(p)
    assert np.all((confidence >= 0.5) & (confidence <= 1.0))


def test_missing_or_corrupt_checkpoints_give_errors_naming_the_file(tmp_path):
    missing = tmp_path / "none.pt"
    with pytest.raises(CheckpointError, match="none.pt"):
        load_tracer(missing)
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="corrupt.pt"):
        load_overunder(corrupt)
    with pytest.raises(CheckpointError, match="holds a 'tracer' checkpoint, not 'overunder'"):
        load_overunder(load_tracer().path)


def test_a_truncated_or_replaced_checkpoint_fails_its_recorded_checksum_by_name(tmp_path):
    import json
    import shutil

    from perception.learning.inference import DEFAULT_TRACER, MODELS_DIR

    recorded = json.loads((MODELS_DIR / "checksums.json").read_text())
    assert set(recorded) == {"tracer.pt", "overunder.pt"}  # the committed models are covered
    shutil.copy(DEFAULT_TRACER, tmp_path / "tracer.pt")
    shutil.copy(MODELS_DIR / "checksums.json", tmp_path / "checksums.json")
    assert load_tracer(tmp_path / "tracer.pt").path == tmp_path / "tracer.pt"  # a faithful copy loads
    damaged = tmp_path / "damaged"  # another folder: loaded models are cached by path
    damaged.mkdir()
    shutil.copy(MODELS_DIR / "checksums.json", damaged / "checksums.json")
    data = DEFAULT_TRACER.read_bytes()
    (damaged / "tracer.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="tracer.pt does not match the checksum recorded"):
        load_tracer(damaged / "tracer.pt")


def test_models_refuse_inputs_of_the_wrong_shape():
    with pytest.raises(ValueError, match="tracer input"):
        load_tracer().predict_batch(np.zeros((1, 3, 64, 64), np.float32))
    with pytest.raises(ValueError, match="classifier input"):
        load_overunder().probability_over(np.zeros((2, 3, 16, 16), np.float32))
