"""The cable state on held-out simulated scenes: over/under, knot detection, endpoints, time.

For every episode (tiers C1 loose knots, C2 dense knots, C3 fake knots; seeds from 1000, never
used for training) one settled scene is rendered and measured against the simulator's truth:

- over/under accuracy per crossing visit, before and after the two-visit correction, on a
  ground-truth trace (the true centreline from the start end to where it leaves the view,
  resampled to the tracer's 12 px step) and on the tracer's own trace;
- knot detection the paper's way: with a knot, success when the first reported knot starts at the
  true first knot's first undercrossing (same place, same strand); without one, success when no
  knot is reported. Three rules on the same estimate: (a) the paper's rule after cancellation
  (heuristic_knots), (b) the rule on the raw code (no cancellation), (c) the rule gated by knot
  invariants (analyze().knots). The same three on the true code show what perfect perception
  would give;
- endpoint detection precision and recall against the true endpoints at least BORDER_PX inside
  the image, matched one-to-one within 15 px, on these scenes and on endpoint-only scenes of the
  D tiers (untangling knots) and A tiers (several cables);
- time per state estimate (trace, crossings, classifier, topology, grasp points).

Reproduce (about 11 minutes on 2 shared CPU cores; 30 episodes per tier, as the paper):
    .venv/bin/python benchmarks/perception_state.py
Writes benchmarks/results/perception_state.md and prints the same markdown.
"""

from __future__ import annotations

import argparse
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from config import arguments, load_config
from hardware.sim.camera import SimCamera
from hardware.sim.ground_truth import CableTruth, GroundTruth, TruthCrossing, ground_truth
from hardware.sim.scenes import SceneRejected, generate_valid_world
from hardware.workspace import Workspace
from perception.endpoints import detect_endpoints
from perception.endpoints.detect import BORDER_PX
from perception.learning.curves import resample
from perception.state import default_classifier, estimate
from perception.state.overunder import classify_crossings
from perception.topology import TopologyReport, TracedCode, analyze, find_self_crossings, gauss_code_from_polyline, paper_knot_rule

RESULTS = Path(__file__).with_name("results") / "perception_state.md"
TIERS = ("C1", "C2", "C3")
ENDPOINT_TIERS = ("D1", "D2", "D3", "A1", "A2", "A3")  # more endpoint situations: dense knots, several cables
FIRST_SEED = 1000
STEP_PX = 12.0  # the tracer's step: the ground-truth trace is resampled to it
ENDPOINT_MATCH_PX = 15.0
CROSSING_MATCH_PX = 8.0  # a trace crossing this close to a true one (strands matched by direction) is that crossing
KNOT_START_MATCH_PX = 12.0
SAME_STRAND_COS = 0.7  # |cos| between a visit's segment and the true strand: the same strand
CROP_MARGIN_PX = 10.0  # crossings nearer the border than this have cut crops and are not scored
RULES = ("after cancellation (a)", "no cancellation (b)", "with invariants (c)")


@dataclass
class Episode:
    tier: str
    seed: int
    knotted: bool
    gt_visits: list[tuple[bool, bool]] = field(default_factory=list)  # (raw correct, corrected correct)
    traced_visits: list[tuple[bool, bool]] = field(default_factory=list)
    traced_unmatched: int = 0
    estimate_success: tuple[bool, bool, bool] = (False, False, False)
    truth_success: tuple[bool, bool, bool] = (False, False, False)
    grasp_found: bool = False
    unreferenced: bool = False  # knotted, but the paper's rule finds no knot even in the true code
    in_view: bool = True  # the knot (or fake knot) lies before the cable first leaves the view
    endpoints: dict[bool, tuple[int, int, int]] = field(default_factory=dict)  # touching ends on/off -> (tp, found, true)
    estimate_s: float = 0.0
    trace_s: float = 0.0
    trace_end: str = ""
    reported_knots: int = 0  # by the estimate, with invariants (c)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=arguments.count, default=30, help="scenes per tier")
    parser.add_argument("--endpoint-episodes", type=arguments.count_or_none, default=5, help="endpoint-only scenes per D and A tier")
    parser.add_argument("--method", default="learned", choices=("learned", "analytic"), help="tracer")
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = load_config()
    workspace = Workspace.from_config(config)
    classifier = default_classifier()
    episodes, rejected = [], []
    jobs = [(tier, FIRST_SEED + k) for tier in TIERS for k in range(args.episodes)]
    for tier, seed, world in _worlds(jobs, "episodes", rejected, config):
        try:
            episodes.append(run_episode(tier, seed, world, config, workspace, classifier, args.method))
        except _NoEndInView:
            tqdm.write(f"{tier} seed {seed}: neither cable end is in view")
            rejected.append((tier, seed))
    endpoint_rows = [(e.tier, e.endpoints) for e in episodes]
    extra = [(tier, FIRST_SEED + k) for tier in ENDPOINT_TIERS for k in range(args.endpoint_episodes)]
    for tier, seed, world in _worlds(extra, "endpoint-only episodes", rejected, config):
        observation = SimCamera(world, workspace, config.appearance, config.camera, seed=seed).capture()
        endpoint_rows.append((tier, endpoint_counts(observation.image, ground_truth(world, workspace), workspace)))
    report = render(episodes, endpoint_rows, len(rejected), args)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(report)
    print(report)


def _worlds(jobs, desc: str, rejected: list, config):
    """(tier, seed, settled world) per job the scene library can build; the others go to `rejected`."""
    for tier, seed in tqdm(jobs, desc=desc):
        try:
            world = generate_valid_world(tier, seed, config).world
        except (SceneRejected, ValueError) as error:
            tqdm.write(f"{tier} seed {seed}: no scene ({error})")
            rejected.append((tier, seed))
            continue
        yield tier, seed, world


def run_episode(tier, seed, world, config, workspace, classifier, method) -> Episode:
    observation = SimCamera(world, workspace, config.appearance, config.camera, seed=seed).capture()
    truth = ground_truth(world, workspace)
    cable = truth.cables[0]
    episode = Episode(tier, seed, bool(cable.knotted))
    episode.endpoints = endpoint_counts(observation.image, truth, workspace)
    detected = detect_endpoints(observation.image)

    view = _view_from_best_end(cable, workspace)
    crossings = truth.crossings_within(0)
    gt_trace = _visible_prefix(resample(_dense_oriented(cable, view.chain), STEP_PX), workspace)
    episode.gt_visits = _score_visits(observation.image, gt_trace, crossings, cable, classifier)[0]

    state = estimate(
        observation.image,
        view.chain[0],
        method=method,
        depth_m=observation.depth_m,
        workspace=workspace,
        endpoints=[e.xy for e in detected] or None,
        classifier=classifier,
    )
    episode.estimate_s, episode.trace_s, episode.trace_end = state.elapsed_s, state.trace.elapsed_s, state.trace.end.value
    episode.traced_visits, episode.traced_unmatched = _score_state_visits(
        state, crossings, cable, classifier.threshold, observation.image.shape
    )
    episode.grasp_found = state.grasp is not None
    episode.reported_knots = len(state.topology.knots)
    episode.in_view = view.keeps_knot_type
    if not episode.in_view:
        return episode

    reference = _reference_start(view) if episode.knotted else None
    episode.unreferenced = episode.knotted and reference is None
    truth_spans = (view.report.heuristic_knots, paper_knot_rule(view.code), view.report.knots)
    truth_places = [(v.xy, v.segment_index) for v in view.code.visits]
    episode.truth_success = tuple(_detected(s, truth_places, view.prefix, reference, episode.knotted) for s in truth_spans)
    spans = (state.topology.heuristic_knots, paper_knot_rule(state.crossings), state.topology.knots)
    places = [(c.xy, c.trace_index) for c in state.crossings]
    episode.estimate_success = tuple(_detected(s, places, state.trace.points, reference, episode.knotted) for s in spans)
    return episode


# --- ground truth geometry -------------------------------------------------------------------


class _NoEndInView(Exception):
    """The scene broke its tier's promise of a visible end; the episode cannot start a trace."""


@dataclass(frozen=True)
class _View:
    """The cable read from one visible end: its whole chain, and the stretch up to where it leaves the view."""

    chain: np.ndarray  # (N+1, 2) vertex chain from this end
    prefix: np.ndarray  # the vertices before the cable first leaves the view
    code: TracedCode  # true Gauss code of the prefix
    report: TopologyReport
    keeps_knot_type: bool  # the prefix alone is knotted exactly when the whole cable is


def _view_from_best_end(cable: CableTruth, workspace: Workspace) -> _View:
    """Read from the visible end whose in-view stretch keeps the cable's knot type, with most crossings.

    One look cannot see a knot that lies beyond the cable's first exit from the view (a session
    makes an exposure move first), so knot detection is scored only where some end shows it.
    """
    views = []
    for chain, heights in ((cable.centreline_px, cable.heights_m), (cable.centreline_px[::-1], cable.heights_m[::-1])):
        if not workspace.in_image(chain[0])[0]:
            continue
        outside = np.nonzero(~workspace.in_image(chain[1:], BORDER_PX))[0] + 1
        stop = outside[0] if len(outside) else len(chain)
        code = gauss_code_from_polyline(chain[:stop], heights[:stop])
        report = analyze(code)
        views.append(_View(chain.copy(), chain[:stop].copy(), code, report, report.knotted == cable.knotted))
    if not views:
        raise _NoEndInView()
    return max(views, key=lambda v: (v.keeps_knot_type, len(v.code)))


def _dense_oriented(cable: CableTruth, chain: np.ndarray) -> np.ndarray:
    dense = cable.dense_centreline_px
    return dense if np.allclose(chain[0], cable.centreline_px[0]) else dense[::-1].copy()


def _visible_prefix(points: np.ndarray, workspace: Workspace) -> np.ndarray:
    """From the start to where the cable first leaves the view: what a perfect tracer returns."""
    inside = workspace.in_image(points, BORDER_PX)
    leaves = np.nonzero(~inside)[0]
    return points[: leaves[0]] if len(leaves) else points


def _direction(points: np.ndarray, segment: int) -> np.ndarray:
    step = points[segment + 1] - points[segment]
    return step / max(np.linalg.norm(step), 1e-9)


def _match_crossing(xy, dir_first, dir_second, crossings, cable: CableTruth):
    """The true crossing at `xy` and whether the first visit is its strand a, or None."""
    best, best_distance = None, CROSSING_MATCH_PX
    for crossing in crossings:
        distance = float(np.hypot(crossing.xy_px[0] - xy[0], crossing.xy_px[1] - xy[1]))
        if distance > best_distance:
            continue
        dir_a = _direction(cable.centreline_px, crossing.segments[0])
        dir_b = _direction(cable.centreline_px, crossing.segments[1])
        straight = abs(dir_first @ dir_a) + abs(dir_second @ dir_b)
        swapped = abs(dir_first @ dir_b) + abs(dir_second @ dir_a)
        if max(straight, swapped) < 2 * SAME_STRAND_COS:
            continue
        best, best_distance = (crossing, straight >= swapped), distance
    return best


def _truth_over(match: tuple[TruthCrossing, bool]) -> tuple[bool, bool]:
    crossing, first_is_a = match
    return (crossing.a_over, not crossing.a_over) if first_is_a else (not crossing.a_over, crossing.a_over)


def _in_crop_range(xy, shape_hw) -> bool:
    height, width = shape_hw
    return CROP_MARGIN_PX <= xy[0] <= width - 1 - CROP_MARGIN_PX and CROP_MARGIN_PX <= xy[1] <= height - 1 - CROP_MARGIN_PX


# --- over/under --------------------------------------------------------------------------------


def _score_visits(image, trace_xy, crossings, cable, classifier):
    """(raw correct, corrected correct) for both visits of each scored crossing of a given trace."""
    found = [c for c in find_self_crossings(trace_xy) if _in_crop_range(c.xy, image.shape)]
    labels = classify_crossings(image, trace_xy, found, classifier)
    scored, unmatched = [], 0
    for crossing, pair in zip(found, labels):
        match = _match_crossing(crossing.xy, _direction(trace_xy, crossing.i), _direction(trace_xy, crossing.j), crossings, cable)
        if match is None:
            unmatched += 1
            continue
        for label, truth in zip(pair, _truth_over(match)):
            scored.append(((label.raw_probability_over >= classifier.threshold) == truth, label.over == truth))
    return scored, unmatched


def _score_state_visits(state, crossings, cable, threshold: float, shape_hw):
    """As _score_visits, for the crossings of a state estimate (its own trace and labels)."""
    points = state.trace.points
    by_id: dict[int, list] = {}
    for visit in state.crossings:
        by_id.setdefault(visit.crossing_id, []).append(visit)
    scored, unmatched = [], 0
    for first, second in by_id.values():
        if not _in_crop_range(first.xy, shape_hw):
            continue
        match = _match_crossing(first.xy, _direction(points, first.trace_index), _direction(points, second.trace_index), crossings, cable)
        if match is None:
            unmatched += 1
            continue
        for visit, truth in zip((first, second), _truth_over(match)):
            scored.append(((visit.raw_probability_over >= threshold) == truth, visit.over == truth))
    return scored, unmatched


# --- knot detection ----------------------------------------------------------------------------


def _reference_start(view: _View) -> tuple[np.ndarray, np.ndarray] | None:
    """Where the true first knot starts (its first undercrossing) and the under strand's direction."""
    if not view.report.knots:
        return None
    visit = view.code.visits[view.report.knots[0].start]
    return np.asarray(visit.xy), _direction(view.prefix, visit.segment_index)


def _detected(spans, places, points, reference, knotted: bool) -> bool:
    """The paper's count: a knot found at its first undercrossing, or no knot where there is none.

    `places[k]` is (xy, segment index) of visit k of the code the spans index.
    """
    if not knotted:
        return not spans
    if not spans:
        return False
    if reference is None:
        return True
    (x, y), segment = places[spans[0].start]
    xy, strand = reference
    near = np.hypot(x - xy[0], y - xy[1]) <= KNOT_START_MATCH_PX
    return bool(near and abs(_direction(np.asarray(points), segment) @ strand) >= SAME_STRAND_COS)


def endpoint_counts(image, truth: GroundTruth, workspace: Workspace) -> dict[bool, tuple[int, int, int]]:
    """(matched, detected, true) endpoints, with and without the ends that touch another strand."""
    visible = [e for c in truth.cables for e in c.endpoints_px if workspace.in_image(e, BORDER_PX)[0]]
    counts = {}
    for touching in (False, True):
        found = [e.xy for e in detect_endpoints(image, include_touching=touching)]
        counts[touching] = (_matched_endpoints(found, visible), len(found), len(visible))
    return counts


def _matched_endpoints(found, truth) -> int:
    """One-to-one matches within ENDPOINT_MATCH_PX, closest pairs first."""
    pairs = sorted((float(np.hypot(f[0] - t[0], f[1] - t[1])), a, b) for a, f in enumerate(found) for b, t in enumerate(truth))
    used_found, used_truth, matches = set(), set(), 0
    for distance, a, b in pairs:
        if distance <= ENDPOINT_MATCH_PX and a not in used_found and b not in used_truth:
            used_found.add(a)
            used_truth.add(b)
            matches += 1
    return matches


# --- report ------------------------------------------------------------------------------------


def _share(hits: int, total: int) -> str:
    return f"{hits}/{total} ({100.0 * hits / total:.1f} %)" if total else "-"


def _checkpoint_note(method: str) -> str:
    """Which committed checkpoints produced these numbers (their training epochs and threshold)."""
    from perception.learning.inference import load_overunder, load_tracer

    def epoch(model) -> str:
        checkpoint = model.checkpoint
        return f"epoch {checkpoint['validation']['chosen']['epoch']} of {checkpoint['training']['epochs']}"

    classifier = load_overunder()
    note = f"over/under {classifier.path.name} ({epoch(classifier)}, threshold {classifier.threshold:.3f})"
    if method == "learned":
        tracer = load_tracer()
        note += f", tracer {tracer.path.name} ({epoch(tracer)})"
    return note


def _failures(episodes: list[Episode]) -> str:
    failed = [
        f"{e.tier} seed {e.seed} ({'knot' if e.knotted else 'no knot'}, {e.reported_knots} reported, "
        f"trace {e.trace_end}, {e.traced_unmatched} false crossing(s))"
        for e in episodes
        if not e.estimate_success[2]
    ]
    return ", ".join(failed) or "none"


def render(episodes: list[Episode], endpoint_rows: list, rejected: int, args) -> str:
    lines = [
        "# Cable state on held-out simulated scenes",
        "",
        f"`.venv/bin/python benchmarks/perception_state.py --episodes {args.episodes} --method {args.method}`: "
        f"{len(episodes)} episodes, tiers {', '.join(TIERS)}, seeds {FIRST_SEED}-{FIRST_SEED + args.episodes - 1} "
        f"per tier ({rejected} scene(s) left out: rejected by the scene library's checks or no cable end in view), {args.method} tracer.",
        "",
        f"Models: {_checkpoint_note(args.method)}.",
        "",
        "## Over/under accuracy per crossing visit",
        "",
        "| trace | visits | classifier alone | after correction | trace crossings with no true crossing |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, key in (("ground truth (12 px)", "gt_visits"), (f"{args.method} tracer", "traced_visits")):
        visits = [v for e in episodes for v in getattr(e, key)]
        unmatched = sum(e.traced_unmatched for e in episodes) if key == "traced_visits" else "-"
        lines.append(
            f"| {name} | {len(visits)} | {_share(sum(v[0] for v in visits), len(visits))} | "
            f"{_share(sum(v[1] for v in visits), len(visits))} | {unmatched} |"
        )
    lines += [
        "",
        "## Knot detection (the paper's count)",
        "",
        "Scored where the knot (C3: the fake knot) lies before the cable first leaves the view from the "
        "start end; 'out of view' episodes would need an exposure move first. 'true code' rows run the "
        "same rules on the true Gauss code of that in-view stretch (perfect trace and over/under).",
        "",
        "| tier | scored | out of view | "
        + " | ".join(f"estimate: {r}" for r in RULES)
        + " | "
        + " | ".join(f"true code: {r}" for r in RULES)
        + " |",
        "| --- | --- | --- | " + " | ".join("---" for _ in range(2 * len(RULES))) + " |",
    ]
    scored = [e for e in episodes if e.in_view]
    for tier in TIERS:
        group = [e for e in scored if e.tier == tier]
        hidden = sum(1 for e in episodes if e.tier == tier and not e.in_view)
        estimate_cells = [_share(sum(e.estimate_success[k] for e in group), len(group)) for k in range(len(RULES))]
        truth_cells = [_share(sum(e.truth_success[k] for e in group), len(group)) for k in range(len(RULES))]
        lines.append(f"| {tier} | {len(group)} | {hidden} | " + " | ".join(estimate_cells + truth_cells) + " |")
    knotted = [e for e in scored if e.estimate_success[2] and e.knotted]
    lines += [
        "",
        f"Knotted scenes where the rule finds no knot even in the true code (any reported knot then counts): "
        f"{sum(e.unreferenced for e in scored)}.",
        f"Grasp points found for {_share(sum(e.grasp_found for e in knotted), len(knotted))} of the correctly detected knots.",
        "",
        f"Scored estimates that failed with invariants (c): {_failures(scored)}.",
        "",
        "## Endpoint detection (match within 15 px)",
        "",
        f"True endpoints: cable ends at least {BORDER_PX:.0f} px inside the image. Tiers beyond C: endpoint-only "
        f"episodes ({args.endpoint_episodes} per tier). 'free ends' counts only skeleton ends; '+ touching' adds "
        "T junctions (ends that run into another strand).",
        "",
        "| tier | true endpoints | free ends: precision | free ends: recall | + touching: precision | + touching: recall |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    tiers = sorted({tier for tier, _ in endpoint_rows}, key=lambda t: (t[0] != "C", t))
    for tier in (*tiers, "all"):
        rows = [counts for t, counts in endpoint_rows if tier in (t, "all")]
        cells = []
        for touching in (False, True):
            tp = sum(r[touching][0] for r in rows)
            found, true = sum(r[touching][1] for r in rows), sum(r[touching][2] for r in rows)
            cells += [_share(tp, found), _share(tp, true)]
        lines.append(f"| {tier} | {sum(r[False][2] for r in rows)} | " + " | ".join(cells) + " |")
    estimate_s = np.array([e.estimate_s for e in episodes])
    trace_s = np.array([e.trace_s for e in episodes])
    ends = Counter(e.trace_end for e in episodes)
    lines += [
        "",
        "## Time per state estimate (this machine, 1 torch thread)",
        "",
        "| part | mean s | median s | p90 s | max s |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, values in (("whole estimate", estimate_s), ("of which trace", trace_s), ("the rest", estimate_s - trace_s)):
        lines.append(f"| {name} | {values.mean():.3f} | {np.median(values):.3f} | {np.percentile(values, 90):.3f} | {values.max():.3f} |")
    lines += ["", "Trace ends: " + ", ".join(f"{k} {v}" for k, v in sorted(ends.items())), ""]
    return "\n".join(lines)


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
