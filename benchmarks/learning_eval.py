"""Held-out accuracy and speed of the committed tracer and over/under models.

    .venv/bin/python benchmarks/learning_eval.py            # writes benchmarks/results/learning_eval.md

Held-out data: synthetic images from seed 2 (training used seed 0, validation seed 1), cut with
the training sampler, augmented like training; plus simulated scenes of the scene library
(settled MuJoCo cables drawn by the sim camera's renderer with its sensor noise, labels from the
render), cut the same way and not augmented.
Tracer step hit = heatmap argmax within 5 px of the next ground-truth point (the paper's test).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from config import arguments
from perception.learning.curves import arc_length
from perception.learning.generate import shard_images
from perception.learning.inference import load_overunder, load_tracer
from perception.learning.models import CLASSIFIER_CONFIGS, TRACER_CONFIGS, OverUnderNet, TracerUNet, parameter_count
from perception.learning.samples import (
    CrossingSamples,
    SampleSpec,
    TracerSamples,
    concat_crossings,
    concat_tracer,
    crossing_samples,
    tracer_samples,
)
from perception.learning.synth import SynthImage, augment, find_all_crossings, label_crossing
from perception.learning.train_tracer import HIT_RADIUS_PX, argmax_xy

RESULTS = Path(__file__).with_name("results") / "learning_eval.md"
HELD_OUT_SEED = 2
SIM_SCENES = (("D1", 0), ("D2", 0), ("D3", 0), ("C1", 0), ("C2", 0), ("A1", 0))


def tracer_figures(samples: TracerSamples, rng: np.random.Generator | None) -> dict:
    """Step accuracy of the model and of a straight-ahead guess (one step along the heading)."""
    model = load_tracer()
    x = samples.inputs.astype(np.float32) / 255
    if rng is not None:
        x[:, 1] = augment(x[:, 1], rng)
    heat = np.concatenate([model.predict_batch(x[k : k + 256]) for k in range(0, len(x), 256)])
    error = np.linalg.norm(argmax_xy(torch.from_numpy(heat)[:, None]).numpy() - samples.targets_xy, axis=1)
    centre = model.crop_px // 2
    straight = np.linalg.norm(samples.targets_xy - [centre + model.step_px, centre], axis=1)
    return {
        "n": len(samples),
        "hit": float(np.mean(error <= HIT_RADIUS_PX)),
        "median_px": float(np.median(error)),
        "straight_hit": float(np.mean(straight <= HIT_RADIUS_PX)),
    }


def classifier_figures(samples: CrossingSamples, rng: np.random.Generator | None) -> dict:
    """Accuracy per visit at the stored threshold and at 0.5, and after the paper's pair correction."""
    model = load_overunder()
    x = samples.inputs.astype(np.float32) / 255
    if rng is not None:
        x[:, 2] = augment(x[:, 2], rng)
    p = model.probability_over(x)
    label = model.is_over(p)
    corrected = label.copy()
    confidence = model.confidence(p)
    for crossing in np.unique(samples.crossing_index):
        pair = np.flatnonzero(samples.crossing_index == crossing)
        if len(pair) == 2 and label[pair[0]] == label[pair[1]]:
            weaker = pair[np.argmin(confidence[pair])]
            corrected[weaker] = not corrected[weaker]
    return {
        "n": len(samples),
        "accuracy": float(np.mean(label == samples.over)),
        "accuracy_0.5": float(np.mean((p >= 0.5) == samples.over)),
        "pair_corrected": float(np.mean(corrected == samples.over)),
        "threshold": model.threshold,
    }


def synthetic(images: int) -> tuple[dict, dict, dict]:
    data = shard_images(HELD_OUT_SEED, 0, images)
    at_crossings, anywhere = replace(SampleSpec(), near_crossing_fraction=1.0), replace(SampleSpec(), near_crossing_fraction=0.0)
    near = concat_tracer(
        [
            tracer_samples(s, 8, np.random.default_rng([HELD_OUT_SEED, k]), at_crossings)
            for k, s in enumerate(tqdm(data, desc="tracer crops (crossings)"))
        ]
    )
    far = concat_tracer(
        [
            tracer_samples(s, 8, np.random.default_rng([HELD_OUT_SEED, k, 1]), anywhere)
            for k, s in enumerate(tqdm(data, desc="tracer crops (anywhere)"))
        ]
    )
    visits = concat_crossings(
        [crossing_samples(s, np.random.default_rng([HELD_OUT_SEED, k, 2])) for k, s in enumerate(tqdm(data, desc="crossing crops"))]
    )
    rng = np.random.default_rng(HELD_OUT_SEED)
    return tracer_figures(near, rng), tracer_figures(far, rng), classifier_figures(visits, rng)


def sim_image(tier: str, seed: int) -> SynthImage:
    """A settled scene of the library as the sim camera draws it, with render-based crossing labels."""
    from config import load_config
    from hardware.sim.camera import SimCamera
    from hardware.sim.rendering import densify_centreline, render_cables
    from hardware.sim.scenes import generate_valid_world, scene_config
    from hardware.workspace import Workspace

    base = load_config()
    valid = generate_valid_world(tier, seed, base)
    config = scene_config(valid.scene, base)
    workspace = Workspace.from_config(config)
    camera = SimCamera(valid.world, workspace, config.appearance, config.camera, seed=seed)
    drawings = camera.drawings()
    view = render_cables(
        drawings,
        (config.camera.height_px, config.camera.width_px),
        config.appearance,
        px_per_m=workspace.px_per_m,
        camera_height_m=workspace.camera_height_m,
        rng=np.random.default_rng(seed),
    )
    traces = [densify_centreline(np.asarray(d.points_px, np.float64)) for d in drawings]
    radii = tuple(float(np.max(d.radius_px)) for d in drawings)
    arcs = [arc_length(t) for t in traces]
    crossings = tuple(label_crossing(view, arcs, radii, c) for c in find_all_crossings(traces))
    return SynthImage(view.image, tuple(t.astype(np.float32) for t in traces), crossings)


def simulated(scenes) -> tuple[dict, dict] | None:
    try:
        images = [sim_image(tier, seed) for tier, seed in tqdm(scenes, desc="sim scenes")]
    except ImportError as error:
        print(f"sim scenes skipped: {error}")
        return None
    near = concat_tracer([tracer_samples(s, 150, np.random.default_rng([HELD_OUT_SEED, k]), SampleSpec()) for k, s in enumerate(images)])
    visits = concat_crossings([crossing_samples(s, np.random.default_rng([HELD_OUT_SEED, k])) for k, s in enumerate(images)])
    return tracer_figures(near, None), classifier_figures(visits, None)


def forward_ms(model: torch.nn.Module, shape: tuple[int, ...], repeats: int = 40) -> float:
    model.eval()
    x = torch.zeros(1, *shape)
    with torch.inference_mode():
        for _ in range(5):
            model(x)
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            model(x)
            times.append(time.perf_counter() - start)
    return 1000 * float(np.median(times))


def speed_rows() -> list[str]:
    torch.set_num_threads(1)
    rows = []
    for name, net, shape in (
        ("tracer small (committed)", load_tracer().network, (2, 64, 64)),
        ("tracer paper (ResNet-34 UNet, untrained)", TracerUNet(TRACER_CONFIGS["paper"]), (2, 64, 64)),
        ("over/under small (committed)", load_overunder().network, (3, 20, 20)),
        ("over/under paper (ResNet-34, untrained)", OverUnderNet(CLASSIFIER_CONFIGS["paper"]), (3, 20, 20)),
    ):
        rows.append(f"| {name} | {parameter_count(net):,} | {forward_ms(net, shape):.2f} |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--images", type=arguments.count, default=300, help="held-out synthetic images")
    parser.add_argument("--no-sim", action="store_true", help="skip the simulated scenes")
    args = parser.parse_args()
    torch.set_num_threads(2)
    near, far, visits = synthetic(args.images)
    sim = None if args.no_sim else simulated(SIM_SCENES)
    lines = [
        "# Learned tracer and over/under classifier: held-out evaluation",
        "",
        f"Command: `.venv/bin/python benchmarks/learning_eval.py --images {args.images}`" + (" --no-sim" if args.no_sim else ""),
        "",
        "## Tracer step accuracy (argmax within 5 px of the next point, 12 px ahead x U(0.8, 1.2))",
        "",
        "| data | crops | step hit | median error px | straight-ahead guess |",
        "| --- | --- | --- | --- | --- |",
        f"| synthetic held-out (seed 2), at crossings | {near['n']} | {near['hit']:.3f} | {near['median_px']:.2f} | "
        f"{near['straight_hit']:.3f} |",
        f"| synthetic held-out (seed 2), anywhere on the cable | {far['n']} | {far['hit']:.3f} | {far['median_px']:.2f} | "
        f"{far['straight_hit']:.3f} |",
    ]
    if sim:
        t, _ = sim
        lines.append(
            f"| simulated scenes {', '.join(f'{a}/{b}' for a, b in SIM_SCENES)} (85 % at crossings) | {t['n']} | "
            f"{t['hit']:.3f} | {t['median_px']:.2f} | {t['straight_hit']:.3f} |"
        )
    lines += [
        "",
        "## Over/under accuracy per crossing visit",
        "",
        "| data | visits | at stored threshold | at 0.5 | with the paper's pair correction |",
        "| --- | --- | --- | --- | --- |",
        f"| synthetic held-out (seed 2) | {visits['n']} | {visits['accuracy']:.3f} (t = {visits['threshold']:.2f}) | "
        f"{visits['accuracy_0.5']:.3f} | {visits['pair_corrected']:.3f} |",
    ]
    if sim:
        _, c = sim
        lines.append(f"| simulated scenes | {c['n']} | {c['accuracy']:.3f} | {c['accuracy_0.5']:.3f} | {c['pair_corrected']:.3f} |")
    lines += [
        "",
        "## Size and CPU time per forward (batch 1, 1 thread, median of 40)",
        "",
        "| model | parameters | ms |",
        "| --- | --- | --- |",
        *speed_rows(),
        "",
    ]
    text = "\n".join(lines)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(text)
    print(text)


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
