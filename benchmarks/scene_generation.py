"""Scene library cost and yield per tier: generation, settling and validation time, tries per valid
scene, crossing counts, and (tier C3) how often the paper's rule still calls the fake knot a knot.

Run:  .venv/bin/python benchmarks/scene_generation.py [--seeds 5]
Writes benchmarks/results/scene_generation.md (the printed markdown table) and
benchmarks/results/scenes.png (one settled scene per tier, as the simulated camera sees it).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from config import arguments, load_config
from hardware.sim.camera import SimCamera
from hardware.sim.ground_truth import ground_truth
from hardware.sim.scenes import TIERS, SceneRejected, build_scene_world, generate_scene, settled_problems
from hardware.sim.scenes.curves import chain_crossings
from hardware.sim.scenes.validation import MAX_TRIES, sub_seed
from hardware.workspace import Workspace
from perception.topology import analyze, gauss_code_from_polyline

RESULTS = Path(__file__).with_name("results")


@dataclass
class TierStats:
    generate_s: list[float] = field(default_factory=list)
    build_s: list[float] = field(default_factory=list)  # world + settle + check
    check_s: list[float] = field(default_factory=list)
    tries: list[int] = field(default_factory=list)
    crossings: list[int] = field(default_factory=list)  # settled, all cables
    spacing_cm: list[float] = field(default_factory=list)  # closest two crossings, as laid out
    segments: list[int] = field(default_factory=list)
    flagged: list[bool] = field(default_factory=list)  # C3: heuristic_knots non-empty after settling
    failed: int = 0
    reasons: list[str] = field(default_factory=list)


def run_tier(tier: str, seeds: range, config, workspace: Workspace) -> tuple[TierStats, object]:
    stats, shown = TierStats(), None
    for seed in tqdm(seeds, desc=tier, leave=False):
        for attempt in range(MAX_TRIES):
            started = time.perf_counter()
            try:
                scene = generate_scene(tier, sub_seed(seed, attempt), config)
            except SceneRejected as rejected:
                stats.reasons.append(rejected.reason)
                continue
            stats.generate_s.append(time.perf_counter() - started)
            started = time.perf_counter()
            try:
                world = build_scene_world(scene, config)
            except SceneRejected as rejected:
                stats.build_s.append(time.perf_counter() - started)
                stats.reasons.append(rejected.reason)
                continue
            stats.build_s.append(time.perf_counter() - started)
            started = time.perf_counter()
            settled_problems(scene, world, workspace)
            stats.check_s.append(time.perf_counter() - started)
            stats.tries.append(attempt + 1)
            stats.segments.append(scene.segments)
            stats.crossings.append(len(ground_truth(world, workspace).crossings))
            laid = chain_crossings([c[:, :2] for c in scene.cables_m])
            xy = np.array([c.xy for c in laid])
            if len(xy) > 1:
                stats.spacing_cm.append(
                    100 * float(np.min([np.linalg.norm(np.delete(xy, k, 0) - p, axis=1).min() for k, p in enumerate(xy)]))
                )
            if tier == "C3":
                points = world.cable_points_m(0)
                report = analyze(gauss_code_from_polyline(workspace.table_to_pixel(points), points[:, 2]))
                stats.flagged.append(bool(report.heuristic_knots))
            if shown is None:
                shown = (scene, world)
            break
        else:
            stats.failed += 1
    return stats, shown


def contact_sheet(shown: dict, config, workspace: Workspace, path: Path) -> None:
    tiles = []
    for tier in TIERS:
        if shown.get(tier) is None:
            tile = np.zeros((config.camera.height_px, config.camera.width_px), np.uint8)
        else:
            scene, world = shown[tier]
            tile = SimCamera(world, workspace, config.appearance, config.camera, seed=0).capture().image.copy()
            cv2.putText(
                tile,
                f"{tier} seed {scene.seed}: {', '.join(scene.knot_names) or 'no knots'}",
                (20, 40),
                cv2.FONT_HERSHEY_SIMPLEX,
                1.0,
                255,
                2,
            )
            cv2.putText(tile, "expected " + " ".join(scene.expected), (20, 80), cv2.FONT_HERSHEY_SIMPLEX, 1.0, 255, 2)
        tiles.append(cv2.resize(tile, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA))
    rows = [np.hstack(tiles[k : k + 3]) for k in range(0, len(tiles), 3)]
    cv2.imwrite(str(path), np.vstack(rows))


def table(all_stats: dict[str, TierStats], seeds: int) -> str:
    def mean(values, digits=2):
        return f"{np.mean(values):.{digits}f}" if values else "-"

    lines = [
        f"Scene generation per tier ({seeds} seeds each, default config, settle {load_config().sim.settle_s} s):",
        "",
        "| tier | valid | tries / valid | generate s | build+settle+check s | check s | segments | settled crossings (min-max) | closest crossings cm | C3 heuristic says knot |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for tier, s in all_stats.items():
        crossing = f"{min(s.crossings)}-{max(s.crossings)} (mean {np.mean(s.crossings):.1f})" if s.crossings else "-"
        flagged = f"{sum(s.flagged)}/{len(s.flagged)}" if tier == "C3" else ""
        lines.append(
            f"| {tier} | {len(s.tries)}/{seeds} | {mean(s.tries)} | {mean(s.generate_s)} | {mean(s.build_s)} | {mean(s.check_s, 3)} "
            f"| {mean(s.segments, 0)} | {crossing} | {mean(s.spacing_cm, 1)} | {flagged} |"
        )
    rejected = [f"- {tier}: " + "; ".join(sorted(set(r[:90] for r in s.reasons))) for tier, s in all_stats.items() if s.reasons]
    if rejected:
        lines += ["", "Rejected tries (reasons, deduplicated):", *rejected]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=arguments.count, default=5)
    parser.add_argument("--tiers", default=",".join(TIERS))
    args = parser.parse_args()
    unknown = sorted(set(args.tiers.split(",")) - set(TIERS))
    if unknown:
        parser.error(f"--tiers: unknown tier(s) {', '.join(unknown)}; known: {', '.join(TIERS)}")
    config = load_config()
    workspace = Workspace.from_config(config)
    all_stats, shown = {}, {}
    for tier in tqdm(args.tiers.split(","), desc="tiers"):
        all_stats[tier], shown[tier] = run_tier(tier, range(args.seeds), config, workspace)
    markdown = table(all_stats, args.seeds)
    print(markdown)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "scene_generation.md").write_text(
        f"{markdown}\n\nReproduce: `.venv/bin/python benchmarks/scene_generation.py --seeds {args.seeds}`\n"
    )
    contact_sheet(shown, config, workspace, RESULTS / "scenes.png")


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
