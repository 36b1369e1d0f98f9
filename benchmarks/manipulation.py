"""Manipulation primitives in simulation, judged by the simulator's ground truth.

- untangle: on loose knots (tier C1, and D1 by knot type) a cage-pinch dilation at the paper's
  pinch/cage points (chosen from ground truth: the first knot's overcrossing / undercrossing
  stretch, most graspable point) followed by an endpoint separation (after up to MAX_EXPOSURES
  exposure moves while an end is out of view); does the cable end unknotted?
- partial: on dense knots (tier C2) a partial dilation; does the knot's crossings' spread grow?
- exposure: on scenes whose cable leaves the image, an exposure move at the ground-truth exit;
  does the visible cable length grow?
- perturbation: near a visible endpoint; does the grasped point land on the planned random offset
  and the endpoint inside its 10 cm square?

Robot time (`robot_seconds` delta) and wall time are reported per primitive.

Reproduce (as a module: run as a script, this file would shadow the `manipulation` package):
    .venv/bin/python -m benchmarks.manipulation --trials 10
Writes benchmarks/results/manipulation.md and prints the same markdown.
"""

from __future__ import annotations

import argparse
import os
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from app.wiring import grasp_requirements
from config import AppConfig, RobotConfig, arguments, load_config
from hardware.sim.backend import SimBackend, make_sim_backend
from hardware.sim.scenes import SceneRejected, generate_valid_world, scene_config
from manipulation import (
    ExecutionResult,
    PlanFailure,
    execute,
    plan_cage_pinch_dilation,
    plan_endpoint_separation,
    plan_exposure,
    plan_perturbation,
)
from manipulation.primitives import PERTURBATION_HALF_SIDE_M
from perception.endpoints.mask import cable_mask
from perception.state.cable_state import Crossing
from perception.state.grasp_points import grasp_points
from perception.topology import analyze, gauss_code_from_polyline

RESULTS = Path(__file__).with_name("results") / "manipulation.md"
MAX_EXPOSURES = 4  # exposure moves tried before an endpoint separation that still lacks an end
EXIT_INSET_PX = 30.0  # the exposure grasp sits this far inside the image border along the cable
TRUTH_TIME_LIMIT_S = 20.0


@dataclass
class Timing:
    """Robot and wall seconds of every execution of one primitive."""

    robot_s: list[float] = field(default_factory=list)
    wall_s: list[float] = field(default_factory=list)
    outcomes: dict = field(default_factory=lambda: defaultdict(int))

    def add(self, result: ExecutionResult | PlanFailure) -> bool:
        if isinstance(result, PlanFailure):
            self.outcomes[f"no plan: {result.reason}"] += 1
            return False
        self.outcomes["ok" if result.ok else result.reason] += 1
        self.robot_s.append(result.robot_seconds)
        self.wall_s.append(result.wall_seconds)
        return result.ok


def run_plan(sim: SimBackend, plan, timing: Timing) -> bool:
    """Execute (if planned), record the outcome, let the cable settle."""
    if isinstance(plan, PlanFailure):
        return timing.add(plan)
    ok = timing.add(execute(plan, sim.robot))
    sim.world.settle()
    return ok


def chain_px(sim: SimBackend) -> tuple[np.ndarray, np.ndarray]:
    points = sim.world.cable_points_m(0)
    return sim.workspace.table_to_pixel(points), points[:, 2].copy()


def knot_state(sim: SimBackend):
    """(topology report, traced Gauss code) of the cable's ground-truth diagram."""
    points, heights = chain_px(sim)
    code = gauss_code_from_polyline(points, heights)
    return analyze(code, time_limit_s=TRUTH_TIME_LIMIT_S), code


def paper_grasp_points(sim: SimBackend, observation, robot_config: RobotConfig):
    """Pinch/cage pixels for the first knot, by the paper's rule (perception's) on the ground-truth code.

    The points meet the robot's grasp requirements (`app.wiring.grasp_requirements`: the grippers'
    distance and room), as in a session, so the comparison measures the primitives rather than
    a mismatch between the paper's 30 px and this robot.
    """
    report, code = knot_state(sim)
    if not report.knots:
        return None
    crossings = [
        Crossing(
            xy=v.xy,
            trace_index=v.segment_index,
            t=v.t,
            over=v.over,
            confidence=1.0,
            crossing_id=v.crossing_id,
            sign=v.sign,
            probability_over=float(v.over),
            raw_probability_over=float(v.over),
            flipped=False,
        )
        for v in code.visits
    ]
    points, _ = chain_px(sim)
    return grasp_points(
        points,
        crossings,
        report.knots[0],
        cable_mask(observation.image),
        kept=[v.index for v in report.cancelled],
        requirements=grasp_requirements(robot_config, sim.workspace),
    )


def visible_endpoints_px(sim: SimBackend) -> np.ndarray:
    points, _ = chain_px(sim)
    ends = points[[0, -1]]
    return ends[sim.workspace.in_image(ends, margin_px=5.0)]


class NoScene(RuntimeError):
    """The scene library could not make a valid scene for this tier and seed."""


def scene_backend(config: AppConfig, tier: str, seed: int) -> tuple[SimBackend, AppConfig, str]:
    """A settled, validated scene of the tier, its config (the scene's segment count) and its knot's name."""
    try:
        valid = generate_valid_world(tier, seed, config)
    except (SceneRejected, ValueError) as error:
        raise NoScene(f"{tier} seed {seed}: {error}") from error
    scene_cfg = scene_config(valid.scene, config)
    knot = valid.scene.knot_names[0].split(",")[0] if valid.scene.knot_names else "none"
    return make_sim_backend(scene_cfg, valid.world, seed=seed), scene_cfg, knot


def untangle_trial(config: AppConfig, tier: str, seed: int, timings: dict) -> dict:
    sim, config, knot = scene_backend(config, tier, seed)
    before = knot_state(sim)[0]
    row = {"knot": knot, "closure_before": before.name or before.status}
    observation = sim.camera.capture()
    grasp = paper_grasp_points(sim, observation, config.robot)
    if grasp is None:
        timings["dilation"].outcomes["no grasp points"] += 1
    else:
        plan = plan_cage_pinch_dilation(
            observation, sim.workspace, pinch_px=grasp.pinch_px, cage_px=grasp.cage_px, trace_px=chain_px(sim)[0], robot_config=config.robot
        )
        row["dilated"] = run_plan(sim, plan, timings["dilation"])
    ends = reveal_endpoints(sim, config, timings)
    if len(ends) == 2:
        plan = plan_endpoint_separation(
            sim.camera.capture(), sim.workspace, endpoints_px=ends, robot_config=config.robot, cable_length_m=sim.world.cable_length_m(0)
        )
        row["separated"] = run_plan(sim, plan, timings["separation"])
    else:
        timings["separation"].outcomes["an endpoint out of view"] += 1
    after = knot_state(sim)[0]
    row.update(knot_after=after.name or after.status, unknotted=after.status == "unknot")
    return row


def reveal_endpoints(sim: SimBackend, config: AppConfig, timings: dict) -> np.ndarray:
    """Exposure moves at the cable's exit, as the paper's loop does, until both ends are in view."""
    for _ in range(MAX_EXPOSURES):
        ends = visible_endpoints_px(sim)
        where = exit_px(sim)
        if len(ends) == 2 or where is None:
            return ends
        plan = plan_exposure(sim.camera.capture(), sim.workspace, exit_px=where, robot_config=config.robot, trace_px=chain_px(sim)[0])
        run_plan(sim, plan, timings["exposure"])
    return visible_endpoints_px(sim)


def knot_spread_m(sim: SimBackend) -> float | None:
    """Mean distance between the crossings of the first knot (all crossings if none is left); None if < 2."""
    report, code = knot_state(sim)
    visits = code.visits
    if report.knots:
        span = report.knots[0]
        ids = {v.crossing_id for v in visits[span.start : span.end + 1]}
        visits = [v for v in visits if v.crossing_id in ids]
    xy = np.unique(np.array([v.xy for v in visits]).reshape(-1, 2), axis=0) / sim.workspace.px_per_m
    if len(xy) < 2:
        return None
    return float(np.mean([np.linalg.norm(a - b) for i, a in enumerate(xy) for b in xy[i + 1 :]]))


def partial_trial(config: AppConfig, seed: int, timings: dict) -> dict:
    sim, config, _ = scene_backend(config, "C2", seed)
    spread_before = knot_spread_m(sim)
    observation = sim.camera.capture()
    grasp = paper_grasp_points(sim, observation, config.robot)
    if grasp is None:
        timings["partial dilation"].outcomes["no grasp points"] += 1
        return {}
    plan = plan_cage_pinch_dilation(
        observation,
        sim.workspace,
        pinch_px=grasp.pinch_px,
        cage_px=grasp.cage_px,
        trace_px=chain_px(sim)[0],
        robot_config=config.robot,
        partial=True,
    )
    if not run_plan(sim, plan, timings["partial dilation"]):
        return {}
    return {"before_m": spread_before, "after_m": knot_spread_m(sim)}


def visible_length_m(sim: SimBackend) -> float:
    points = sim.world.cable_points_m(0)
    inside = sim.workspace.in_image(sim.workspace.table_to_pixel(points))
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1)[inside[:-1] & inside[1:]].sum())


def exit_px(sim: SimBackend) -> np.ndarray | None:
    """Where the cable, followed from an end in view, leaves the image (EXIT_INSET_PX inside the border)."""
    points, _ = chain_px(sim)
    order = points if sim.workspace.in_image(points[:1])[0] else points[::-1]
    inside = sim.workspace.in_image(order, margin_px=EXIT_INSET_PX)
    first_in = int(np.argmax(inside))
    leaves = np.nonzero(~inside[first_in:])[0]
    if not inside[first_in] or len(leaves) == 0:
        return None
    return order[first_in + leaves[0] - 1]


def exposure_trial(config: AppConfig, tier: str, seed: int, timings: dict) -> dict:
    sim, config, _ = scene_backend(config, tier, seed)
    where = exit_px(sim)
    if where is None:
        return {}
    before = visible_length_m(sim)
    plan = plan_exposure(sim.camera.capture(), sim.workspace, exit_px=where, robot_config=config.robot, trace_px=chain_px(sim)[0])
    if not run_plan(sim, plan, timings["exposure"]):
        return {}
    return {"before_m": before, "after_m": visible_length_m(sim)}


def perturbation_trial(config: AppConfig, tier: str, seed: int, timings: dict) -> dict:
    sim, config, _ = scene_backend(config, tier, seed)
    ends = visible_endpoints_px(sim)
    if len(ends) == 0:
        return {}
    plan = plan_perturbation(
        sim.camera.capture(), sim.workspace, endpoint_px=ends[0], rng=np.random.default_rng(seed), robot_config=config.robot
    )
    if isinstance(plan, PlanFailure):
        timings["perturbation"].add(plan)
        return {}
    points = sim.world.cable_points_m(0)
    grasped = int(np.argmin(np.linalg.norm(points[:, :2] - np.array(plan.parameters["grasp_m"][:2]), axis=1)))
    tip = 0 if np.linalg.norm(sim.workspace.table_to_pixel(points[:1])[0] - ends[0]) < 1.0 else len(points) - 1
    before = points[[grasped, tip], :2].copy()
    if not run_plan(sim, plan, timings["perturbation"]):
        return {}
    moved = sim.world.cable_points_m(0)[[grasped, tip], :2] - before
    offset = np.array(plan.parameters["offset_m"])
    half = PERTURBATION_HALF_SIDE_M
    return {
        "error_m": float(np.linalg.norm(moved[0] - offset)),
        "grasp_in_square": bool(np.all(np.abs(moved[0]) <= half)),
        "tip_in_square": bool(np.all(np.abs(moved[1]) <= half)),
    }


def fraction(values) -> str:
    values = list(values)
    return f"{sum(values)}/{len(values)}" if values else "-"


def timing_table(timings: dict) -> list[str]:
    lines = ["| primitive | executions | outcomes | robot s (mean) | wall s (mean) | wall / robot |", "|---|---:|---|---:|---:|---:|"]
    for name, t in timings.items():
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(t.outcomes.items()))
        if t.robot_s:
            robot, wall = np.mean(t.robot_s), np.mean(t.wall_s)
            lines.append(f"| {name} | {len(t.robot_s)} | {outcomes} | {robot:.1f} | {wall:.1f} | {wall / robot:.2f} |")
        else:
            lines.append(f"| {name} | 0 | {outcomes} | - | - | - |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trials", type=arguments.count, default=10, help="seeded scenes per tier / knot type")
    parser.add_argument("--out", type=arguments.output_file, default=RESULTS)
    args = parser.parse_args()
    config = load_config()
    timings = defaultdict(Timing)
    started = time.perf_counter()

    skipped: dict[str, list[str]] = {}

    def trials(desc: str, make_row) -> list[dict]:
        rows = []
        for seed in tqdm(range(args.trials), desc=desc):
            try:
                row = make_row(seed)
            except NoScene as error:
                skipped.setdefault(desc, []).append(str(error)[:160])
                continue
            if row:
                rows.append(row)
        return rows

    untangle = defaultdict(list)
    for tier in ("C1", "D1"):
        for row in trials(f"untangle {tier}", lambda seed, tier=tier: untangle_trial(config, tier, seed, timings)):
            untangle[(tier, row["knot"])].append(row)
    partial = trials("partial C2", lambda seed: partial_trial(config, seed, timings))
    exposure = trials("exposure D1", lambda seed: exposure_trial(config, "D1", seed, timings))
    perturb = trials("perturbation C1", lambda seed: perturbation_trial(config, "C1", seed, timings))

    lines = [
        "# Manipulation primitives in simulation",
        "",
        f"{config.cable.length_m} m cable (segment count per scene from the scene library), settle up to {config.sim.settle_s} s after each primitive; "
        f"{args.trials} seeded scenes per tier; ground truth from the simulator. {os.cpu_count()} cores shared, "
        f"total wall {time.perf_counter() - started:.0f} s.",
        f"Reproduce: `.venv/bin/python -m benchmarks.manipulation --trials {args.trials}`",
        "",
        "## Cage-pinch dilation then endpoint separation (loose knots)",
        "",
        "| tier | knot | closure before | trials | dilation ok | separation ok | unknotted after |",
        "|---|---|---|---:|---:|---:|---:|",
    ]
    for (tier, knot), rows in sorted(untangle.items()):
        closures = ", ".join(sorted({r["closure_before"] for r in rows}))
        lines.append(
            f"| {tier} | {knot} | {closures} | {len(rows)} | {fraction(r.get('dilated', False) for r in rows)} | "
            f"{fraction(r.get('separated', False) for r in rows)} | {fraction(r['unknotted'] for r in rows)} |"
        )
    lines += ["", "## Partial dilation on dense knots (C2)", ""]
    if partial:
        grown = [r["after_m"] is None or (r["before_m"] is not None and r["after_m"] > r["before_m"]) for r in partial]
        measured = [r for r in partial if r["before_m"] is not None and r["after_m"] is not None]
        lines.append(
            f"Knot crossings' mean pairwise distance grew in {fraction(grown)} executed partial dilations"
            + (
                f"; mean {np.mean([r['before_m'] for r in measured]) * 100:.1f} -> {np.mean([r['after_m'] for r in measured]) * 100:.1f} cm."
                if measured
                else "."
            )
        )
    else:
        lines.append("No partial dilation executed.")
    lines += ["", "## Exposure move (cable leaving the image)", ""]
    if exposure:
        gains = np.array([r["after_m"] - r["before_m"] for r in exposure])
        lines.append(
            f"Visible cable length grew in {fraction(gains > 0)} executed moves; mean gain {gains.mean() * 100:.1f} cm "
            f"(visible {np.mean([r['before_m'] for r in exposure]):.2f} -> {np.mean([r['after_m'] for r in exposure]):.2f} m)."
        )
    else:
        lines.append("No exposure move executed.")
    lines += ["", "## Perturbation", ""]
    if perturb:
        errors = np.array([r["error_m"] for r in perturb]) * 100
        lines.append(
            f"Displacement inside the 10 cm square: grasped point {fraction(r['grasp_in_square'] for r in perturb)}, "
            f"endpoint {fraction(r['tip_in_square'] for r in perturb)}; grasped point vs planned "
            f"offset: mean error {errors.mean():.1f} cm, max {errors.max():.1f} cm, within 2 cm {fraction(errors <= 2.0)}."
        )
    else:
        lines.append("No perturbation executed.")
    lines += ["", "## Time per primitive", "", *timing_table(timings)]
    if skipped:
        lines += [
            "",
            "## Trials without a scene",
            "",
            *(f"- {name}: {len(why)} (first: {why[0]})" for name, why in sorted(skipped.items())),
        ]
    text = "\n".join(lines) + "\n"
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
