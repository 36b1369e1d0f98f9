"""Inspection benchmark: every cable of the multi-cable tiers traced from its free end to an adapter.

    .venv/bin/python benchmarks/inspection.py --scenes 30

Scenes A1-A3 from the scene library (held-out seeds, as `benchmarks/tracing.py`, whose scene cases
and trace scoring this reuses), settled and photographed by the simulated camera. Each cable is
traced from its true free end with every adapter given (`perception.inspection.inspect_cables`);
a scene succeeds when every cable reaches its own adapter. The same image is inspected again the
way the `inspect` tree does it (free ends as the endpoint detector finds them; with an adapter left
unreached, the ends against other strands too, keeping a trace that reaches an adapter nothing
reached; then the disputed traces again with the other tracer; then each adapter still not reached
once traced back, keeping what both ways agree on, by the same tracer and then both ways by the other) and judged
by the tree's rule, to count how often the tree would end a session with success, and how often wrongly.
Each scene is appended to a JSONL file as it finishes, so a rerun skips the scenes done;
benchmarks/results/inspection.md is written from that file.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.tracing import FIRST_SEED, MULTI_TIERS, Case, scene_cases  # noqa: E402
from benchmarks.untangling import this_machine  # noqa: E402
from config import AppConfig, arguments, load_config  # noqa: E402
from hardware.sim.scenes import SceneRejected  # noqa: E402
from perception.endpoints import detect_endpoints, detect_touching_ends  # noqa: E402
from perception.inspection import (  # noqa: E402
    InspectionEnd,
    adapters_not_reached_once,
    agreeing_with_back_traces,
    disputed,
    ends_not_traced,
    every_cable_at_an_adapter,
    free_ends,
    inspect_cables,
    reaching_unreached,
    revised_indices,
    starts_behind_touching_ends,
    trace_back,
    unreached_adapters,
    with_second_opinions,
)
from perception.tracing import METHODS, other_method  # noqa: E402
from perception.tracing.evaluation import FAILURES, score_trace  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
SCENES_FILE = RESULTS / "inspection_scenes.jsonl"
WRONG_ADAPTER = "wrong_adapter"
ENDINGS = (WRONG_ADAPTER,) + tuple(e.value for e in InspectionEnd if e is not InspectionEnd.ADAPTER)
DEVELOPMENT_SEED = 1100  # A1-A3 seeds from 1100 (1100-1159 so far): where the tree's rules are chosen, never reported as its figure
PAPER = {"A1": "26/30", "A2": "23/30", "A3": "23/30"}  # HANDLOOM on the real robot (80 %); its analytic baseline: 3, 2, 1 /30
PAPER_ANALYTIC = {"A1": "3/30", "A2": "2/30", "A3": "1/30"}


def inspect_scene(cases: list[Case], method: str) -> dict:
    """One scene by one tracer: each cable from its true free end, then the tree's way from detected ends."""
    image, adapters = cases[0].image, cases[0].endpoints  # adapters in cable order: cable k's is adapter k
    length_px = cases[0].longest_cable_px

    def inspect(starts, by: str = method):
        return inspect_cables(image, starts, adapters, method=by, cable_length_px=length_px)

    started = time.perf_counter()
    results = inspect([c.start_xy for c in cases])
    cables = [_cable_row(case, result) for case, result in zip(cases, results)]
    ends = [e.xy for e in detect_endpoints(image)]
    detected = inspect(free_ends(ends, adapters))
    from_free_ends = len(detected)
    if unreached_adapters(detected, len(adapters)):  # the tree's Every Adapter Reached?
        starts = starts_behind_touching_ends(detect_touching_ends(image), [r.start_px for r in detected])
        detected += reaching_unreached(detected, inspect(free_ends(starts, adapters)) if starts else ())
    retraced = disputed(detected)
    if retraced:  # the tree's Traces Agree?, else Retrace Disputed Cables With The Other Tracer
        again = inspect([detected[k].start_px for k in retraced], other_method(method))
        detected = with_second_opinions(detected, retraced, again)
    before_back_traces = detected
    traced_back = adapters_not_reached_once(detected, len(adapters))
    # the tree's Each Adapter Reached Once?, else Trace Back From Adapters Not Reached Once; then both ways by the other tracer
    for back_method in (method, other_method(method)):
        missed = adapters_not_reached_once(detected, len(adapters))
        if not missed:
            break
        starts = [r.start_px for r in detected]
        backs = trace_back(image, ends, adapters, missed, starts, method=back_method, cable_length_px=length_px)
        new_ends = ends_not_traced(backs)
        detected = agreeing_with_back_traces(detected, backs, inspect(new_ends, back_method) if new_ends else ())
    verdict = every_cable_at_an_adapter(detected, len(adapters))
    return {
        "tier": cases[0].tier,
        "seed": cases[0].seed,
        "method": method,
        "cables": cables,
        "success": all(c["own_adapter"] for c in cables),
        "detected_free_ends": from_free_ends,
        "from_touching_ends": len(detected) - from_free_ends,
        "second_opinions": len(retraced),
        "back_traces": len(traced_back),
        "settled_both_ways": len(revised_indices(before_back_traces, detected)),
        "tree_success": verdict,
        "tree_correct": verdict and all(_cable_at(r.start_px, cases) == r.adapter_index for r in detected),
        "elapsed_s": round(time.perf_counter() - started, 2),
    }


def _cable_row(case: Case, result) -> dict:
    score = score_trace(result.trace_px, case.centreline_px, tolerance_px=case.tolerance_px, **case.score_kwargs)
    own = result.adapter_index == case.cable
    ending = None if own else (WRONG_ADAPTER if result.adapter_index is not None else result.ended_by.value)
    return {
        "cable": case.cable,
        "adapter_index": result.adapter_index,
        "ended_by": result.ended_by.value,
        "own_adapter": own,
        "failure": ending,
        "trace_failure": score.failure,  # where the trace first left its cable (perception.tracing.evaluation)
        "passed_adapters": list(result.passed_adapters),
        "crossings": case.crossings,
        "steps": result.steps,
    }


def _cable_at(start_px, cases: list[Case]) -> int | None:
    """The cable a start lies on (its centreline within the scoring tolerance): a start behind an end against a strand lies
    on its cable a little way from the end itself."""
    distances = [np.linalg.norm(c.centreline_px - np.asarray(start_px), axis=1).min() for c in cases]
    best = int(np.argmin(distances))
    return cases[best].cable if distances[best] <= cases[best].tolerance_px else None


def run(tiers: tuple[str, ...], seeds: range, methods: tuple[str, ...], config: AppConfig, scenes_file: Path) -> None:
    done = {(r["tier"], r["seed"], r.get("method")) for r in load(scenes_file)}
    # seed by seed across the tiers, so a run cut short has covered every tier alike
    jobs = [(t, s) for s in seeds for t in tiers if any((t, s, m) not in done and (t, s, None) not in done for m in methods)]
    for tier, seed in tqdm(jobs, desc="inspection scenes"):
        try:
            cases = scene_cases(tier, seed, config=config)
        except (SceneRejected, ValueError) as error:  # the scene library could not build this seed
            _append(scenes_file, [{"tier": tier, "seed": seed, "method": None, "skipped": str(error)}])
            continue
        _append(scenes_file, [inspect_scene(cases, m) for m in methods if (tier, seed, m) not in done])


def load(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []


def _append(path: Path, rows: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as handle:
        for row in rows:
            handle.write(json.dumps(row) + "\n")


def scene_table(rows: list[dict], tiers: tuple[str, ...], methods: tuple[str, ...]) -> str:
    head = (
        "| tier | method | scenes: every cable to its own adapter | cables to their own adapter | paper (cables) | "
        + " | ".join(ENDINGS)
        + " | tree: success (wrong) from detected ends | of those, with ends against strands | ... with a second opinion "
        "| ... settled both ways |"
    )
    lines = [head, "|" + " --- |" * (9 + len(ENDINGS))]
    for tier in tiers + ("all",):
        for method in methods:
            subset = [r for r in rows if (tier == "all" or r["tier"] == tier) and r["method"] == method]
            if not subset:
                continue
            cables = [c for r in subset for c in r["cables"]]
            endings = Counter(c["failure"] for c in cables)
            tree = sum(r["tree_success"] for r in subset)
            wrong = sum(r["tree_success"] and not r["tree_correct"] for r in subset)
            touching = sum(r["tree_success"] and r.get("from_touching_ends", 0) > 0 for r in subset)
            second = sum(r["tree_success"] and r.get("second_opinions", 0) > 0 for r in subset)
            both_ways = sum(r["tree_success"] and r.get("settled_both_ways", 0) > 0 for r in subset)
            paper = (PAPER if method == "learned" else PAPER_ANALYTIC).get(tier, "80 %" if method == "learned" else "6/90")
            lines.append(
                f"| {tier} | {method} | {_rate(sum(r['success'] for r in subset), len(subset))} "
                f"| {_rate(sum(c['own_adapter'] for c in cables), len(cables))} | {paper} | "
                + " | ".join(str(endings.get(e, 0)) for e in ENDINGS)
                + f" | {tree}/{len(subset)} ({wrong}) | {touching} | {second} | {both_ways} |"
            )
    return "\n".join(lines)


def trace_failure_table(rows: list[dict], tiers: tuple[str, ...], methods: tuple[str, ...]) -> str:
    """Where the traces that missed their own adapter first left their cable, by the tracing benchmark's scoring."""
    lines = ["| tier | method | missed | " + " | ".join(FAILURES) + " | none |", "|" + " --- |" * (4 + len(FAILURES))]
    for tier in tiers:
        for method in methods:
            missed = [c for r in rows if r["tier"] == tier and r["method"] == method for c in r["cables"] if not c["own_adapter"]]
            counts = Counter(c["trace_failure"] for c in missed)
            lines.append(f"| {tier} | {method} | {len(missed)} | " + " | ".join(str(counts.get(f, 0)) for f in FAILURES + (None,)) + " |")
    return "\n".join(lines)


def _rate(wins: int, total: int) -> str:
    return f"{wins}/{total} ({100 * wins / total:.0f} %)" if total else "-"


def report(rows: list[dict], tiers: tuple[str, ...], seeds: range, methods: tuple[str, ...], command: str, elapsed_s: float) -> str:
    scored = [r for r in rows if r.get("method") in methods and r["tier"] in tiers and r["seed"] in seeds]
    skipped = [r for r in rows if r.get("method") is None and r["tier"] in tiers and r["seed"] in seeds]
    failed = sorted(f"{r['tier']} {r['seed']} {r['method']}" for r in scored if not r["success"])
    text = [
        "# Multi-cable inspection: each cable to its adapter",
        "",
        f"{command} on {this_machine()} ({os.cpu_count()} cores, shared), {datetime.date.today()}, {elapsed_s:.0f} s this run; "
        f"{len(scored)} scene runs scored (seeds {seeds.start}-{seeds.stop - 1} per tier), {len(skipped)} seeds the scene library could not build.",
        "Each cable is traced from its true free end with all three adapters given; it succeeds when the trace stops at its own "
        "adapter (a trace that stops elsewhere is counted by where it stopped, never matched to an adapter). A scene succeeds when "
        "all three do. The paper's figures (real robot, one cable per trial) compare with the per-cable rate; the goal is >= 95 %. "
        "Last columns: the `inspect` tree's verdict on the same image from the free ends the endpoint detector finds, and, "
        "with an adapter left unreached, the ends against other strands (every trace at an adapter, each adapter reached once); "
        "in brackets how many of those successes named a wrong adapter for the cable its start lies on; then how many of "
        "the successes needed an end against a strand, how many a second opinion (disputed traces traced again by the other tracer), "
        "and how many a cable settled both ways (traced back from an adapter not reached once, to a disputed start, or to a new "
        "end whose own trace reaches that adapter).",
        "",
        "## By tier",
        "",
        scene_table(scored, tiers, methods),
        "",
        "## Where the missed traces first left their cable",
        "",
        trace_failure_table(scored, tiers, methods),
        "",
        "## Scenes that failed",
        "",
        ", ".join(failed) if failed else "none",
    ]
    if skipped:
        text += ["", "## Seeds skipped", ""] + [f"- {r['tier']} seed {r['seed']}: {r['skipped']}" for r in skipped]
    return "\n".join(text) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenes", type=arguments.count, default=30, help="scenes per tier (30: ~20 min on 2 cores)")
    parser.add_argument(
        "--first-seed",
        type=arguments.seed,
        default=FIRST_SEED,
        help=f"the scenes' first seed: {FIRST_SEED} the reported (held-out) scenes, {DEVELOPMENT_SEED} the development ones rules are chosen on",
    )
    parser.add_argument("--results", type=arguments.output_file, default=RESULTS / "inspection.md", help="the table written")
    parser.add_argument("--tiers", nargs="+", default=list(MULTI_TIERS), choices=MULTI_TIERS)
    parser.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    parser.add_argument(
        "--scenes-file", type=arguments.output_file, default=SCENES_FILE, help="JSONL of finished scenes (a rerun skips them)"
    )
    parser.add_argument("--report-only", action="store_true", help="run no scene: write inspection.md from the scenes file as it is")
    args = parser.parse_args()
    tiers, methods = tuple(t for t in MULTI_TIERS if t in args.tiers), tuple(args.methods)
    seeds = range(args.first_seed, args.first_seed + args.scenes)
    command = f"`.venv/bin/python benchmarks/inspection.py {' '.join(sys.argv[1:])}`".replace(" `", "`")
    started = time.perf_counter()
    if not args.report_only:
        run(tiers, seeds, methods, load_config(), args.scenes_file)
    text = report(load(args.scenes_file), tiers, seeds, methods, command, time.perf_counter() - started)
    args.results.write_text(text)
    print(text)


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
