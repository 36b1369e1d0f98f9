"""How fast the simulated workcell runs: physics while settling and dragging, rendering, ground truth.

Two tables: the tiers' own scenes (D1-D3 at the segment counts their scenes use), under the
defaults and, interleaved round by round so machine load reaches both alike, under a compared
config (`--compare`, e.g. the physics settings before a change); and a trefoil at fixed segment
counts (physics, rendering, ground truth). Speeds are simulated seconds per CPU second of this
process (what load on a shared machine changes least) and per wall second.

Run on one core:  taskset -c 0 .venv/bin/python benchmarks/sim_speed.py \
    --compare benchmarks/results/sim_speed_before.yaml
Writes benchmarks/results/sim_speed.md and prints the same markdown.
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from config import arguments, load_config
from hardware.interfaces import GraspMode, GripperTarget
from hardware.sim.backend import make_sim_backend
from hardware.sim.ground_truth import ground_truth
from hardware.sim.scenes import generate_scene, scene_config, settled_problems
from hardware.sim.scenes.scene import Scene
from hardware.sim.world import SimWorld
from hardware.workspace import Workspace

RESULTS = Path(__file__).with_name("results") / "sim_speed.md"
SEGMENT_COUNTS = (50, 100, 150)
SETTLE_S = 1.5
DRAG_M = 0.3
FRAMES = 10
TRUTHS = 5
TIER_SEEDS = {"D1": (0,), "D2": (0,), "D3": (0,)}  # scenes at the tiers' usual segment counts
ROUNDS = 3


def knotted_cable_m(length_m: float, radius_m: float) -> np.ndarray:
    """A trefoil of the given length lying in the workspace, strands 2.5 radii apart at crossings."""
    t = np.linspace(-0.6, 2 * np.pi - 1.2, 800)
    curve = np.column_stack([np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t)])
    curve *= length_m / np.linalg.norm(np.diff(curve, axis=0), axis=1).sum()
    return np.column_stack([curve, radius_m * (1 + 1.25 * (1 - np.sin(3 * t)))])


def measure(segments: int) -> dict:
    config = load_config(overrides={"cable": {"segments": segments}})
    world = SimWorld.from_polylines(config, [knotted_cable_m(config.cable.length_m, config.cable.radius_m)])
    sim = make_sim_backend(config, world)
    start = time.perf_counter()
    world.step(SETTLE_S)
    settle_wall = time.perf_counter() - start
    contacts = int(world.data.ncon)

    end = world.cable_points_m(0)[0]
    inward = -end[:2] / np.linalg.norm(end[:2])  # toward the workspace centre, so the path stays inside
    sim.robot.move(GripperTarget("left", (end[0], end[1], 0.0)))
    sim.robot.grasp("left", GraspMode.PINCH)
    goal = end[:2] + DRAG_M * inward
    sim_before, start = world.sim_time_s, time.perf_counter()
    sim.robot.move(GripperTarget("left", (goal[0], goal[1], 0.0)))
    drag_wall, drag_sim = time.perf_counter() - start, world.sim_time_s - sim_before
    sim.robot.home()

    start = time.perf_counter()
    for _ in range(FRAMES):
        sim.camera.capture()
    render_ms = 1000 * (time.perf_counter() - start) / FRAMES
    start = time.perf_counter()
    for _ in range(TRUTHS):
        truth = ground_truth(world, sim.workspace)
    truth_ms = 1000 * (time.perf_counter() - start) / TRUTHS
    return {
        "segments": segments,
        "settle": SETTLE_S / settle_wall,
        "contacts": contacts,
        "drag": drag_sim / drag_wall,
        "render_ms": render_ms,
        "truth_ms": truth_ms,
        "crossings": len(truth.crossings),
        "knot": truth.cables[0].knot_name,
    }


@dataclass(frozen=True)
class TierRun:
    """One scene settled and dragged under one config: speeds per CPU and per wall second."""

    settle_per_cpu: float
    settle_per_wall: float
    drag_per_cpu: float
    drag_per_wall: float
    contacts: int
    stretch: float  # longest edge after settling over its rest length, minus 1
    knot_kept: bool  # the scene's promises (knot type, crossing count) hold after settling


def measure_tier_scene(scene: Scene, config) -> TierRun:
    """Settle the scene as validation does, then drag its most central vertex DRAG_M along +x."""
    world = SimWorld.from_polylines(scene_config(scene, config), list(scene.cables_m), seed=scene.seed)
    sim = make_sim_backend(config, world)
    cpu, wall = time.process_time(), time.perf_counter()
    settled_s = world.settle()
    settle_cpu, settle_wall = time.process_time() - cpu, time.perf_counter() - wall
    contacts = int(world.data.ncon)
    points = world.cable_points_m(0)
    edges = np.linalg.norm(np.diff(points, axis=0), axis=1)
    stretch = float(edges.max() / (world.cable_length_m(0) / scene.segments) - 1)
    knot_kept = not settled_problems(scene, world, Workspace.from_config(config))

    centre = points[np.argmin(np.linalg.norm(points[:, :2], axis=1))]
    sim.robot.move(GripperTarget("left", (centre[0], centre[1], 0.0)))
    sim.robot.grasp("left", GraspMode.PINCH)
    sim_before, cpu, wall = world.sim_time_s, time.process_time(), time.perf_counter()
    sim.robot.move(GripperTarget("left", (centre[0] + DRAG_M, centre[1], 0.0)))
    drag_cpu, drag_wall, drag_sim = time.process_time() - cpu, time.perf_counter() - wall, world.sim_time_s - sim_before
    return TierRun(settled_s / settle_cpu, settled_s / settle_wall, drag_sim / drag_cpu, drag_sim / drag_wall, contacts, stretch, knot_kept)


def measure_tiers(configs: dict, rounds: int) -> list[dict]:
    """Per tier scene and config: medians over `rounds`, the configs alternating within each round."""
    rows = []
    base = next(iter(configs.values()))
    scenes = [generate_scene(tier, seed, base) for tier, seeds in TIER_SEEDS.items() for seed in seeds]
    for scene in tqdm(scenes, desc="tier scenes"):
        runs = {name: [] for name in configs}
        for _ in range(rounds):
            for name, config in configs.items():
                runs[name].append(measure_tier_scene(scene, config))
        for name, measured in runs.items():
            rows.append({"tier": scene.tier, "seed": scene.seed, "segments": scene.segments, "config": name, "runs": measured})
    return rows


def tier_table(rows: list[dict]) -> str:
    lines = [
        "| tier | seed | segments | physics | settling: sim s / CPU s | settling: sim s / wall s "
        f"| drag {DRAG_M} m: sim s / CPU s | drag: sim s / wall s | contacts | edge stretch % | knot kept |",
        "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        runs = r["runs"]
        median = {field: float(np.median([getattr(run, field) for run in runs])) for field in TierRun.__dataclass_fields__}
        kept = sum(run.knot_kept for run in runs)
        lines.append(
            f"| {r['tier']} | {r['seed']} | {r['segments']} | {r['config']} | {median['settle_per_cpu']:.2f} | "
            f"{median['settle_per_wall']:.2f} | {median['drag_per_cpu']:.2f} | {median['drag_per_wall']:.2f} | "
            f"{runs[0].contacts} | {100 * median['stretch']:.1f} | {kept}/{len(runs)} |"
        )
    return "\n".join(lines)


def table(rows: list[dict]) -> str:
    lines = [
        "| segments | settling: sim s / wall s | contacts | drag 0.3 m/s: sim s / wall s "
        "| render gray+depth 1032x772 (ms) | ground truth (ms) | crossings | knot |",
        "|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['segments']} | {r['settle']:.2f} | {r['contacts']} | {r['drag']:.2f} | {r['render_ms']:.1f} | "
            f"{r['truth_ms']:.1f} | {r['crossings']} | {r['knot']} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--segments", type=arguments.count, nargs="+", default=list(SEGMENT_COUNTS))
    parser.add_argument("--compare", type=Path, help="a config file to measure the tier scenes under as well, interleaved")
    parser.add_argument("--rounds", type=arguments.count, default=ROUNDS, help="runs per tier scene and config (medians reported)")
    args = parser.parse_args()
    configs = {"defaults": load_config()}
    if args.compare is not None:
        configs[args.compare.stem] = load_config(args.compare)
    tier_rows = measure_tiers(configs, args.rounds)
    rows = [measure(n) for n in tqdm(args.segments, desc="segment counts")]
    cores = len(os.sched_getaffinity(0))
    load = os.getloadavg()[0]
    sim = configs["defaults"].sim
    compared = f" and `{args.compare}`" if args.compare is not None else ""
    report = (
        "# Simulation speed\n\n"
        f"Defaults: dt {sim.timestep_s * 1000:g} ms, edge impedance {list(sim.edge_impedance)}; "
        f"{cores} core(s) allowed, load average {load:.1f} at the end (other processes share the cores).\n"
        "Reproduce: `taskset -c 0 .venv/bin/python benchmarks/sim_speed.py"
        + (f" --compare {args.compare}" if args.compare is not None else "")
        + "`\n\n"
        f"## The tiers' own scenes\n\nEach scene settled as validation settles it (up to {sim.settle_s} s), then its most central "
        f"vertex pinched and dragged {DRAG_M} m at the robot's speed; medians of {args.rounds} runs per physics "
        f"(defaults{compared}, alternating within each round). Real time is 1.00.\n\n" + tier_table(tier_rows) + "\n\n"
        "## A trefoil at fixed segment counts\n\n"
        f"3 m cable (trefoil, contacts and self-collision on), defaults; settling {SETTLE_S} s, drag of one end by {DRAG_M} m.\n\n"
        + table(rows)
        + "\n"
    )
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(report)
    print(report)


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
