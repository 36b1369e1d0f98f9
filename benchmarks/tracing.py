"""Tracing benchmark: the learned and the analytic tracer on held-out simulated scenes.

    .venv/bin/python benchmarks/tracing.py --episodes 10

Scenes come from the scene library (seeds >= 1000; no training data uses sim scenes or these
seeds), are settled in MuJoCo and photographed by the simulated camera. Single-cable tiers (C, D):
trace from a visible endpoint, given the visible endpoints, as the paper's tracing experiment.
The start is an endpoint clear of the border buffer when there is one.
Multi-cable tiers (A): trace every cable from its free end, given all adapters; success means
following that cable to its own adapter. Both tracers run on the same images; a trace succeeds
when `score_trace` says it follows the cable without deviating to its end (or where it leaves the
image). Writes benchmarks/results/tracing.md and a picture per failed trace in
benchmarks/results/tracing_failures/ (--edge-buffers instead sweeps the border buffer: tracing_edge.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import platform
import shutil
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from config import AppConfig, arguments, load_config  # noqa: E402
from hardware.sim.camera import SimCamera  # noqa: E402
from hardware.sim.ground_truth import ground_truth  # noqa: E402
from hardware.sim.scenes import VARIATIONS, SceneRejected, apply_variation, generate_valid_world  # noqa: E402
from hardware.sim.scenes.scene import ADAPTER_LENGTH_M  # noqa: E402
from hardware.workspace import Workspace  # noqa: E402
from perception.tracing import METHODS, StopRules, trace  # noqa: E402
from perception.tracing.evaluation import FAILURES, score_trace  # noqa: E402
from perception.tracing.overlay import draw_trace  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
FAILURE_DIR = RESULTS / "tracing_failures"
FIRST_SEED = 1000  # held out: training uses synthetic curves only, and no sim seed below 1000 is benchmarked
SINGLE_TIERS = ("C1", "C2", "C3", "D1", "D2", "D3")
MULTI_TIERS = ("A1", "A2", "A3")
VARIATION_TIER = "D1"  # the paper's tracing experiment: one knotted cable
TOLERANCE_MARGIN_PX = 2.0  # a point may be this far outside the cable's radius from its centreline
FULL_TRACE_M = 3.0
ERROR = "error"  # the tracer refused the case (a ValueError, e.g. no cable at the start)


@dataclass(frozen=True)
class Case:
    """One trace to make: the image, where to start, what the tracer is told and the truth to score."""

    tier: str
    seed: int
    variation: str | None
    cable: int
    image: np.ndarray
    start_xy: np.ndarray
    endpoints: np.ndarray  # known endpoints / adapters given to the tracer
    centreline_px: np.ndarray  # the traced cable's centreline from the start (to its adapter in A tiers)
    others_px: tuple[np.ndarray, ...]  # the other cables' centrelines
    tolerance_px: float
    crossings: int  # crossings the traced cable takes part in
    edge_margin_px: float
    longest_cable_px: float  # the scene's longest cable, as the workcell knows it (`Backend.longest_cable_m`)

    @property
    def score_kwargs(self) -> dict:
        return {
            "image_shape_hw": self.image.shape,
            "edge_margin_px": self.edge_margin_px,
            "other_centrelines_px": self.others_px,
        }

    @property
    def name(self) -> str:
        parts = [self.tier, str(self.seed)] + ([self.variation] if self.variation else [])
        return "_".join(parts) + (f"_cable{self.cable}" if self.tier in MULTI_TIERS else "")


@dataclass(frozen=True)
class Row:
    case: str
    tier: str
    variation: str | None
    method: str
    success: bool
    failure: str | None
    coverage: float
    end: str
    steps: int
    elapsed_s: float
    crossings: int


def scene_cases(tier: str, seed: int, variation: str | None = None, config: AppConfig | None = None) -> list[Case]:
    """The traces one held-out scene offers (one for single-cable tiers, one per cable for A tiers)."""
    config = config or load_config()
    if variation is not None:
        appearance, cable = apply_variation(config.appearance, config.cable, variation)
        config = dataclasses.replace(config, appearance=appearance, cable=cable)
    workspace = Workspace.from_config(config)
    valid = generate_valid_world(tier, seed, config)
    image = SimCamera(valid.world, workspace, config.appearance, config.camera, seed=seed).capture().image
    truth = ground_truth(valid.world, workspace)
    radius_px = config.cable.radius_m * workspace.px_per_m
    edge = StopRules().edge_buffer_x_px
    lines = [c.dense_centreline_px for c in truth.cables]
    longest_px = max(valid.world.cable_length_m(k) for k in range(valid.world.cable_count)) * workspace.px_per_m
    common = dict(
        tier=tier,
        seed=seed,
        variation=variation,
        image=image,
        tolerance_px=radius_px + TOLERANCE_MARGIN_PX,
        edge_margin_px=edge,
        longest_cable_px=longest_px,
    )
    if tier not in MULTI_TIERS:
        cable = truth.cables[0]
        visible = cable.visible[[0, -1]]
        clear_of_border = workspace.in_image(cable.endpoints_px, margin_px=edge) & visible
        usable = clear_of_border if clear_of_border.any() else visible
        if not usable.any():
            return []
        line = lines[0] if usable[0] else lines[0][::-1]
        endpoints = cable.endpoints_px[visible]
        return [
            Case(
                cable=0,
                start_xy=line[0],
                endpoints=endpoints,
                centreline_px=line,
                others_px=(),
                crossings=len(truth.crossings_within(0)),
                **common,
            )
        ]
    adapter_px = ADAPTER_LENGTH_M * workspace.px_per_m / 2
    to_adapter = [_towards_end(line, at_end=end != 0) for line, end in zip(lines, valid.scene.adapter_ends)]
    adapters = np.array([_cut(line, adapter_px)[-1] for line in to_adapter])
    cases = []
    for k, line in enumerate(to_adapter):
        involved = sum(1 for c in truth.crossings if k in c.cables)
        others = tuple(lines[j] for j in range(len(lines)) if j != k)
        cases.append(
            Case(
                cable=k,
                start_xy=line[0],
                endpoints=adapters,
                centreline_px=_cut(line, adapter_px),
                others_px=others,
                crossings=involved,
                **common,
            )
        )
    return cases


def held_out_case(tier: str, seed: int, variation: str | None = None) -> Case:
    """The first trace of a held-out scene (used by the checkpoint's end-to-end test)."""
    return scene_cases(tier, seed, variation)[0]


def _towards_end(line: np.ndarray, at_end: bool) -> np.ndarray:
    """The centreline ordered so it runs toward the adapter (the adapter at the last vertex if at_end)."""
    return line if at_end else line[::-1]


def _cut(line: np.ndarray, trim_px: float) -> np.ndarray:
    """The centreline without its last `trim_px` of arc length."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
    keep = arc <= arc[-1] - trim_px
    end = np.array([np.interp(arc[-1] - trim_px, arc, line[:, k]) for k in (0, 1)])
    return np.vstack([line[keep], end])


def run_case(case: Case, method: str, rules: StopRules | None = None, picture: bool = True) -> Row:
    try:
        result = trace(case.image, case.start_xy, method=method, endpoints=case.endpoints, rules=rules)
    except ValueError:
        return Row(case.name, case.tier, case.variation, method, False, ERROR, 0.0, "-", 0, 0.0, case.crossings)
    kwargs = case.score_kwargs | ({"edge_margin_px": rules.edge_buffer_x_px} if rules else {})
    score = score_trace(result.points, case.centreline_px, tolerance_px=case.tolerance_px, end=result.end, **kwargs)
    if picture and not score.success:
        FAILURE_DIR.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(FAILURE_DIR / f"{case.name}_{method}.jpg"), _failure_picture(case, result, score), [cv2.IMWRITE_JPEG_QUALITY, 80])
    return Row(
        case.name,
        case.tier,
        case.variation,
        method,
        score.success,
        score.failure,
        score.coverage,
        result.end.name,
        result.steps,
        result.elapsed_s,
        case.crossings,
    )


def _failure_picture(case: Case, result, score) -> np.ndarray:
    """The trace over the image with the true centreline in dark red and a caption saying what failed."""
    image = draw_trace(case.image, result.points)
    truth = np.rint(case.centreline_px).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(image, [truth], False, (40, 40, 170), 1, cv2.LINE_AA)
    if score.failure_index is not None and score.failure_index < len(result.points):
        x, y = np.rint(result.points[score.failure_index]).astype(int)
        cv2.circle(image, (int(x), int(y)), 12, (255, 255, 255), 2, cv2.LINE_AA)
    caption = (
        f"{case.name} {result.method}: {score.failure} at point {score.failure_index}, end {result.end.name}, coverage {score.coverage:.2f}"
    )
    cv2.putText(image, caption, (10, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1, cv2.LINE_AA)
    return image


def _length(line: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum())


def tier_table(rows: list[Row], tiers: tuple[str, ...], methods: tuple[str, ...]) -> str:
    failures = FAILURES + ((ERROR,) if any(r.failure == ERROR for r in rows) else ())
    head = "| tier | method | success | coverage | crossings / trace | " + " | ".join(failures) + " |"
    lines = [head, "|" + " --- |" * (5 + len(failures))]
    for tier in tiers + ("all",):
        for method in methods:
            subset = [r for r in rows if (tier == "all" or r.tier == tier) and r.method == method]
            if not subset:
                continue
            counts = Counter(r.failure for r in subset)
            wins = sum(r.success for r in subset)
            lines.append(
                f"| {tier} | {method} | {wins}/{len(subset)} ({100 * wins / len(subset):.0f} %) "
                f"| {np.mean([r.coverage for r in subset]):.2f} | {np.mean([r.crossings for r in subset]):.1f} | "
                + " | ".join(str(counts.get(f, 0)) for f in failures)
                + " |"
            )
    return "\n".join(lines)


def variation_table(rows: list[Row], methods: tuple[str, ...]) -> str:
    lines = ["| variation | " + " | ".join(methods) + " |", "|" + " --- |" * (1 + len(methods))]
    for name in dict.fromkeys(r.variation for r in rows):
        cells = []
        for method in methods:
            subset = [r for r in rows if r.variation == name and r.method == method]
            wins = sum(r.success for r in subset)
            cells.append(f"{wins}/{len(subset)}" if subset else "-")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def speed_table(rows: list[Row], methods: tuple[str, ...], config: AppConfig) -> str:
    """ms per step over all traces; a full 3 m trace is FULL_TRACE_M of cable at step_px per step."""
    px_per_m = Workspace.from_config(config).px_per_m
    full_steps = FULL_TRACE_M * px_per_m / config.perception.step_px
    lines = [
        f"| method | ms per step | s per full 3 m trace ({full_steps:.0f} steps) | longest trace measured |",
        "| --- | --- | --- | --- |",
    ]
    for method in methods:
        timed = [r for r in rows if r.method == method and r.steps > 0]
        if not timed:
            continue
        ms = 1000 * sum(r.elapsed_s for r in timed) / sum(r.steps for r in timed)
        longest = max(timed, key=lambda r: r.steps)
        lines.append(f"| {method} | {ms:.2f} | {ms * full_steps / 1000:.2f} | {longest.steps} steps in {longest.elapsed_s:.2f} s |")
    return "\n".join(lines)


def edge_table(cases: list[Case], methods: tuple[str, ...], buffers: list[float], config: AppConfig) -> str:
    """Success on traces whose cable leaves the image, by edge buffer (the target moves with it)."""
    leaving = [c for c in cases if _leaves(c)]
    lines = ["| edge buffer (px) | " + " | ".join(methods) + " |", "|" + " --- |" * (1 + len(methods))]
    for buffer in tqdm(buffers, desc="edge buffers"):
        rules = StopRules(
            step_px=config.perception.step_px, max_steps=config.perception.max_steps, edge_buffer_x_px=buffer, edge_buffer_y_px=buffer
        )
        cells = []
        for method in methods:
            rows = [run_case(c, method, rules, picture=False) for c in leaving]
            wins = sum(r.success for r in rows)
            cells.append(f"{wins}/{len(rows)}")
        lines.append(f"| {buffer:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _leaves(case: Case) -> bool:
    full = score_trace(case.centreline_px, case.centreline_px, tolerance_px=case.tolerance_px, **case.score_kwargs)
    return full.target_length_px < _length(case.centreline_px) - 1.0


def collect(tiers: tuple[str, ...], seeds: range, variation: str | None, config: AppConfig, skipped: list[str]) -> list[Case]:
    """Every case of the scenes; scenes the library cannot build are listed in `skipped`."""
    cases = []
    for tier in tiers:
        for seed in tqdm(seeds, desc=f"scenes {tier}" + (f" {variation}" if variation else ""), leave=False):
            label = f"{tier} seed {seed}" + (f" {variation}" if variation else "")
            try:
                found = scene_cases(tier, seed, variation, config)
            except SceneRejected as rejected:
                skipped.append(f"{label}: {rejected.reason}")
                continue
            except ValueError as error:  # the scene library could not build the scene at all
                skipped.append(f"{label}: ValueError: {error}")
                continue
            if not found:
                skipped.append(f"{label}: no endpoint in view")
            cases.extend(found)
    return cases


def model_note(methods: tuple[str, ...]) -> str:
    if "learned" not in methods:
        return "learned tracer not run"
    from perception.learning.inference import load_tracer

    model = load_tracer()
    step_accuracy = model.checkpoint.get("validation", {}).get("chosen", {}).get("step_accuracy")
    accuracy = f", validation step accuracy {step_accuracy:.3f}" if isinstance(step_accuracy, float) else ""
    return f"learned tracer: `{model.path.name}`, model {model.checkpoint.get('model_name')!r}{accuracy}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=arguments.count, default=10, help="scenes per tier (10: ~15-20 min on 2 cores)")
    parser.add_argument(
        "--variation-episodes", type=arguments.count_or_none, default=3, help=f"scenes per cable variation ({VARIATION_TIER})"
    )
    parser.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    parser.add_argument("--tiers", nargs="+", default=list(SINGLE_TIERS + MULTI_TIERS), choices=SINGLE_TIERS + MULTI_TIERS)
    parser.add_argument("--edge-buffers", nargs="+", type=float, help="instead: sweep the edge buffer (px), write tracing_edge.md")
    parser.add_argument("--threads", type=arguments.count, default=1, help="torch threads for the learned tracer")
    args = parser.parse_args()
    import torch

    torch.set_num_threads(args.threads)
    config = load_config()
    methods = tuple(args.methods)
    seeds = range(FIRST_SEED, FIRST_SEED + args.episodes)
    command = f"`.venv/bin/python benchmarks/tracing.py {' '.join(sys.argv[1:])}`".replace(" `", "`")
    started = time.perf_counter()
    skipped: list[str] = []
    tiers = tuple(t for t in SINGLE_TIERS + MULTI_TIERS if t in args.tiers)
    cases = collect(tiers, seeds, None, config, skipped)
    if args.edge_buffers:
        edge = edge_table(cases, methods, args.edge_buffers, config)
        _write(
            "tracing_edge.md",
            f"# Tracing: edge buffer\n\n{command}, {time.perf_counter() - started:.0f} s; "
            f"{model_note(methods)}.\nSuccess on the traces whose cable leaves the image (seeds {seeds.start}-"
            f"{seeds.stop - 1} of {', '.join(tiers)}); the target moves with the buffer.\n\n{edge}\n",
        )
        return
    shutil.rmtree(FAILURE_DIR, ignore_errors=True)
    variation_seeds = range(FIRST_SEED, FIRST_SEED + args.variation_episodes)
    variation_cases = [c for name in VARIATIONS for c in collect((VARIATION_TIER,), variation_seeds, name, config, skipped)]
    rows = [run_case(c, m) for c in tqdm(cases, desc="tracing") for m in methods]
    variation_rows = [run_case(c, m) for c in tqdm(variation_cases, desc="tracing variations") for m in methods]
    report = [
        "# Tracing: learned vs analytic on held-out simulated scenes",
        "",
        f"{command} on {platform.machine()} ({os.cpu_count()} cores, shared), torch threads {args.threads}, "
        f"{datetime.date.today()}, {time.perf_counter() - started:.0f} s; {model_note(methods)}.",
        f"Seeds {seeds.start}-{seeds.stop - 1} per tier. Success: every point within cable radius + "
        f"{TOLERANCE_MARGIN_PX:g} px of the true centreline, advancing about one step per step, reaching the end "
        "(or where the cable leaves the image; A tiers: its own adapter). Failures are counted once per trace, "
        "at the first point that breaks a rule. Coverage: share of the cable traced correctly before that.",
        "",
        "## By tier",
        "",
        tier_table(rows, tiers, methods),
        "",
        f"## Cable variations ({VARIATION_TIER}, seeds {variation_seeds.start}-{variation_seeds.stop - 1})",
        "",
        variation_table(variation_rows, methods) if variation_rows else "(none run)",
        "",
        "## Speed",
        "",
        speed_table(rows + variation_rows, methods, config),
    ]
    if skipped:
        report += ["", "## Scenes skipped", ""] + [f"- {s}" for s in skipped]
    _write("tracing.md", "\n".join(report) + "\n")


def _write(name: str, text: str) -> None:
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / name).write_text(text)
    print(text)


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
