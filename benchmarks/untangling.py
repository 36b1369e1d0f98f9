"""Untangling benchmark: whole sessions of the untangling tree in simulation, per tier.

    .venv/bin/python benchmarks/untangling.py --tiers D1 D2 D3 --episodes 15 --workers 2

Each episode is one `app.session.run_session` on a held-out scene (seeds from 2000), with the
default system (learned tracer, knot decisions from invariants) and the baseline (analytic
tracer, the paper's heuristic knot rule) on the same scenes. Success = the ground truth is
unknotted and the tree said so; a false termination = the tree said untangled but the cable is
knotted. Writes benchmarks/results/untangling.md; session records go to --out.
"""
from __future__ import annotations

import argparse
import sys
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

RESULTS = Path(__file__).resolve().parent / "results"
FIRST_SEED = 2000
SYSTEMS = {
    "ours": {"perception": {"tracer": "learned", "knot_rule": "invariants"}},
    "baseline": {"perception": {"tracer": "analytic", "knot_rule": "heuristic"}},
}


@dataclass(frozen=True)
class Episode:
    system: str
    tier: str
    seed: int
    success: bool
    false_termination: bool
    result: str
    actions: int
    knots: int
    robot_minutes: float
    wall_seconds: float


def run_episode(system: str, tier: str, seed: int, out_dir: str, max_minutes: float) -> Episode:
    import torch

    torch.set_num_threads(1)
    from app.session import run_session
    from config import load_config
    from hardware.sim.scenes import generate_valid_scene

    overrides = {
        **SYSTEMS[system],
        "session": {"scene": tier, "seed": seed, "out_dir": out_dir, "snapshots": "none", "max_minutes": max_minutes},
    }
    config = load_config(overrides=overrides)
    knots = sum(name != "0_1" for name in generate_valid_scene(tier, seed, config).expected)
    summary = run_session(config, printer=lambda *_: None)
    return Episode(
        system=system,
        tier=tier,
        seed=seed,
        success=bool(summary.untangled and summary.ground_truth_unknotted),
        false_termination=bool(summary.untangled and not summary.ground_truth_unknotted),
        result=summary.result,
        actions=len(summary.actions),
        knots=knots,
        robot_minutes=summary.robot_seconds / 60.0,
        wall_seconds=summary.wall_seconds,
    )


def table(episodes: list[Episode], tiers: list[str]) -> str:
    lines = [
        "| tier | system | success | false terminations | actions / episode | robot min / knot (successes) | wall s / episode | what the tree concluded |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for tier in tiers:
        for system in SYSTEMS:
            runs = [e for e in episodes if e.tier == tier and e.system == system]
            if not runs:
                continue
            wins = [e for e in runs if e.success]
            per_knot = sum(e.robot_minutes for e in wins) / max(1, sum(max(e.knots, 1) for e in wins))
            outcomes = ", ".join(f"{k}: {v}" for k, v in Counter(e.result for e in runs).most_common())
            lines.append(
                f"| {tier} | {system} | {len(wins)}/{len(runs)} | {sum(e.false_termination for e in runs)} | "
                f"{sum(e.actions for e in runs) / len(runs):.1f} | {per_knot:.1f} | "
                f"{sum(e.wall_seconds for e in runs) / len(runs):.0f} | {outcomes} |"
            )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tiers", nargs="+", default=["D1", "D2", "D3"])
    parser.add_argument("--episodes", type=int, default=15)
    parser.add_argument("--systems", nargs="+", default=list(SYSTEMS), choices=list(SYSTEMS))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--max-minutes", type=float, default=15.0)
    parser.add_argument("--out", default="runs/benchmark-untangling")
    parser.add_argument("--results", default=str(RESULTS / "untangling.md"))
    args = parser.parse_args()
    jobs = [(s, t, FIRST_SEED + i) for t in args.tiers for i in range(args.episodes) for s in args.systems]
    episodes: list[Episode] = []
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = [pool.submit(run_episode, s, t, seed, args.out, args.max_minutes) for s, t, seed in jobs]
        for future in tqdm(as_completed(futures), total=len(futures), desc="episodes"):
            episodes.append(future.result())
    episodes.sort(key=lambda e: (e.tier, e.system, e.seed))
    command = "benchmarks/untangling.py " + " ".join(sys.argv[1:])
    text = f"Command: `.venv/bin/python {command}`\n\n{table(episodes, args.tiers)}\n"
    Path(args.results).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
