"""Tracers on three families of pictures: our sim tiers, each synthetic appearance variation alone, held-out photos.

    .venv/bin/python benchmarks/tracer_families.py --sim-episodes 3 --synth-scenes 12 --photo-scenes 30 \\
        --tracer perception/models/tracer.pt [/work/scratch/tracer/tracer.pt ...]

Rows, each traced by the analytic tracer and by every learned checkpoint given (`--tracer`):
  (a) the sim tiers on held-out seeds (from 1000), through benchmarks/tracing.py's scene path;
  (b) every appearance or geometry option of the randomised training distribution on its own
      (`VARIATIONS`: a neutral synthetic look with that one option at its range), scenes from
      seeds 5000-5999 (no training data set uses them), tracing cable 0 from an end inside the image;
  (c) the held-out photo family (benchmarks/photo_cables.py, which training never sees), single
      cable (traced from its start) and multi cable (every cable traced from its start).
Sim traces are given the known endpoints / adapters as in benchmarks/tracing.py; synthetic and
photo traces are given none (they end where no cable lies ahead): their far ends often lie against
the cable itself (a hairpin's end beside its start), where a known endpoint would end the trace
early by the ENDPOINT rule, whatever the tracer sees.
A trace is scored by `score_trace` (every point within radius + 2 px of the true centreline,
advancing a step per step, to the end). Failure modes per row: skipped loop (skipped_loop), wrong
strand at a crossing (misstep), stopped early (stopped_early and retrace; how many of them at a
RETRACE stop is in brackets), left the cable (off_cable). Writes benchmarks/results/tracer_families.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import platform
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.photo_cables import photo_scene  # noqa: E402
from benchmarks.tracing import FIRST_SEED, MULTI_TIERS, SINGLE_TIERS, TOLERANCE_MARGIN_PX, collect  # noqa: E402
from config import arguments, load_config  # noqa: E402
from perception.learning.appearance import AppearanceSpec  # noqa: E402
from perception.learning.curves import CurveSpec  # noqa: E402
from perception.learning.synth import RANDOMISED, SynthSpec, synth_image  # noqa: E402
from perception.tracing import StopRules, TraceEnd, trace  # noqa: E402
from perception.tracing.evaluation import MISSTEP, OFF_CABLE, RETRACE, SKIPPED_LOOP, STOPPED_EARLY, score_trace  # noqa: E402

RESULT = Path(__file__).resolve().parent / "results" / "tracer_families.md"
SYNTH_FIRST_SEED = 5000
PHOTO_FIRST_SEED = 0
ANALYTIC = "analytic"
GOALS = "Goals (issue 22): >= 97 % on the sim tiers, >= 93 % single and >= 90 % multi on the held-out photo family."

NEUTRAL = SynthSpec(  # one wandering or folded cable, the sim's width, matte, lit from above, clean sensor
    family_weights=(0.6, 0.4, 0.0),
    cable_count_weights=(1.0, 0.0, 0.0),
    radius_px=(3.5, 4.5),
    appearance=AppearanceSpec(
        plain_share=0.0,
        background_level=(20.0, 30.0),
        cable_contrast=(150.0, 170.0),
        cable_spread=(1.0, 1.0),
        ambient=(0.4, 0.4),
        light_elevation_deg=(90.0, 90.0),
        specular_strength=(0.0, 0.0),
        texture_weights=(1.0, 0.0, 0.0, 0.0, 0.0),
        shadow_probability=0.0,
        uneven_light=(0.0, 0.0),
        vignetting=(0.0, 0.0),
        background_texture_levels=(0.0, 0.0),
        specks=(0, 0),
        exposure_gain=(1.0, 1.0),
        gamma=(1.0, 1.0),
        blur_sigma_px=(0.5, 0.5),
        read_noise_sd=(2.0, 2.0),
        shot_noise_gain=(0.0, 0.0),
    ),
)
_LOOK = RANDOMISED.appearance


def _look(**changes) -> SynthSpec:
    return dataclasses.replace(NEUTRAL, appearance=dataclasses.replace(NEUTRAL.appearance, **changes))


def _texture(name: str) -> SynthSpec:
    weights = tuple(1.0 if t == name else 0.0 for t in ("matte", "braided", "twisted", "striped", "printed"))
    return _look(texture_weights=weights, texture_contrast=(0.3, _LOOK.texture_contrast[1]))


VARIATIONS: dict[str, SynthSpec] = {
    "neutral": NEUTRAL,
    "dense tangles": dataclasses.replace(NEUTRAL, family_weights=(0.0, 0.0, 1.0)),
    "thin (4-5 px)": dataclasses.replace(NEUTRAL, radius_px=(RANDOMISED.radius_px[0], 2.5)),
    "thick (12-14 px)": dataclasses.replace(NEUTRAL, radius_px=(6.0, RANDOMISED.radius_px[1])),
    "tight loops (3-4 widths)": dataclasses.replace(NEUTRAL, curves=CurveSpec(loop_probability=1.0, loop_radius_widths=(3.0, 4.0))),
    "touching strands": dataclasses.replace(NEUTRAL, family_weights=(0.0, 1.0, 0.0), curves=CurveSpec(touching_probability=1.0)),
    "2-3 cables crossing": dataclasses.replace(NEUTRAL, cable_count_weights=(0.0, 0.5, 0.5), cross_other_probability=1.0),
    "side light + specular line": _look(light_elevation_deg=(35.0, 50.0), ambient=(0.15, 0.15), specular_strength=(0.4, 0.6)),
    "braided": _texture("braided"),
    "twisted": _texture("twisted"),
    "striped": _texture("striped"),
    "printed marks": _texture("printed"),
    "shadows at crossings": _look(
        shadow_probability=1.0, shadow_strength=(0.5, 0.65), shadow_offset_px=(3.0, 6.0), background_level=(50.0, 60.0)
    ),
    "uneven light + vignetting": _look(uneven_light=(0.35, 0.45), vignetting=(0.35, 0.45)),
    "faint": _look(background_level=(40.0, 60.0), cable_contrast=(_LOOK.cable_contrast[0], 55.0)),
    "saturated": _look(exposure_gain=(1.55, _LOOK.exposure_gain[1]), cable_contrast=(200.0, 230.0)),
    "gamma 0.6-1.5": _look(gamma=_LOOK.gamma),
    "blurred": _look(blur_sigma_px=(1.2, _LOOK.blur_sigma_px[1])),
    "noisy": _look(read_noise_sd=(6.0, _LOOK.read_noise_sd[1]), shot_noise_gain=(0.2, _LOOK.shot_noise_gain[1])),
    "textured table + specks": _look(
        background_level=(30.0, 60.0), background_texture_levels=(12.0, _LOOK.background_texture_levels[1]), specks=(50, _LOOK.specks[1])
    ),
}


class FlipAveraged:
    """Test-time augmentation: where the heatmap's peak is unsure, average it with the mirrored crop's.

    The crop is rotated so the trace runs +x along its middle row, so mirroring it across that row
    (up for down) is a crop of the same cable; the mirrored crop's heatmap is mirrored back and the
    two are averaged. Sureness is the share of heat within half a step of the peak (the learned
    tracer's confidence, before the cable mask). Measured here; not part of the tracer unless it wins.
    """

    def __init__(self, model, below: float, radius_px: float = 6.0):
        self.model, self.below = model, below
        self.crop_px, self.history_points = model.crop_px, model.history_points
        rows, cols = np.mgrid[0 : self.crop_px, 0 : self.crop_px]
        self._grid = np.stack([rows, cols], -1).reshape(-1, 2)
        self._radius_px = radius_px

    def predict(self, crop) -> np.ndarray:
        heat = self.model.predict(crop)
        if self._peak_share(heat) >= self.below:
            return heat
        mirrored = dataclasses.replace(crop, array=_mirror(crop.array))
        return 0.5 * (heat + _mirror(self.model.predict(mirrored)[None])[0])

    def _peak_share(self, heat: np.ndarray) -> float:
        flat = heat.ravel()
        peak = self._grid[int(np.argmax(flat))]
        near = ((self._grid - peak) ** 2).sum(1) <= self._radius_px**2
        return float(flat[near].sum() / max(flat.sum(), 1e-12))


def _mirror(array: np.ndarray) -> np.ndarray:
    """(C, N, N) mirrored across the crop's centre row N // 2 (for even N, row 0 has no partner and is kept)."""
    size = array.shape[-2]
    if size % 2:
        return array[:, ::-1].copy()
    out = array.copy()
    out[:, 1:] = array[:, :0:-1]
    return out


@dataclass(frozen=True)
class Trial:
    """One trace to make and the truth to score it by."""

    group: str  # "sim", "synthetic" or "photo"
    row: str
    image: np.ndarray
    start_xy: np.ndarray
    endpoints: np.ndarray | None  # known ends given to the tracer (None: it stops where no cable lies ahead)
    centreline_px: np.ndarray
    others_px: tuple[np.ndarray, ...]
    tolerance_px: float


@dataclass(frozen=True)
class Outcome:
    group: str
    row: str
    tracer: str
    success: bool
    failure: str | None
    end: str
    steps: int
    elapsed_s: float


def sim_trials(episodes: int) -> tuple[list[Trial], list[str]]:
    """Held-out sim scenes of every tier (benchmarks/tracing.py's cases)."""
    skipped: list[str] = []
    cases = collect(SINGLE_TIERS + MULTI_TIERS, range(FIRST_SEED, FIRST_SEED + episodes), None, load_config(), skipped)
    trials = [Trial("sim", c.tier, c.image, c.start_xy, c.endpoints, c.centreline_px, c.others_px, c.tolerance_px) for c in cases]
    return trials, skipped


def synthetic_trials(scenes: int) -> tuple[list[Trial], list[str]]:
    """Cable 0 of each scene of each variation, traced from an end inside the tracer's border buffer."""
    margin = StopRules().edge_buffer_x_px + 4
    trials, skipped = [], []
    for name, spec in tqdm(VARIATIONS.items(), desc="synthetic scenes"):
        for k in range(scenes):
            image = synth_image(np.random.default_rng([SYNTH_FIRST_SEED, k]), spec)
            line = image.traces[0].astype(np.float64)
            height, width = image.image.shape
            inside = [bool(margin <= p[0] <= width - 1 - margin and margin <= p[1] <= height - 1 - margin) for p in (line[0], line[-1])]
            if not any(inside):
                skipped.append(f"{name} scene {k}: no end of cable 0 inside the image")
                continue
            line = line if inside[0] else line[::-1]
            others = tuple(t.astype(np.float64) for t in image.traces[1:])
            trials.append(Trial("synthetic", name, image.image, line[0], None, line, others, image.radii_px[0] + TOLERANCE_MARGIN_PX))
    return trials, skipped


def photo_trials(scenes: int) -> list[Trial]:
    trials = []
    for kind in ("single", "multi"):
        for seed in tqdm(range(PHOTO_FIRST_SEED, PHOTO_FIRST_SEED + scenes), desc=f"photo scenes ({kind})"):
            scene = photo_scene(seed, kind)
            for k, line in enumerate(scene.centrelines_px):
                others = tuple(o for j, o in enumerate(scene.centrelines_px) if j != k)
                trials.append(Trial("photo", kind, scene.image, line[0], None, line, others, scene.radii_px[k] + TOLERANCE_MARGIN_PX))
    return trials


def run_trial(trial: Trial, tracer: str, model) -> Outcome:
    method = ANALYTIC if model is None else "learned"
    try:
        result = trace(trial.image, trial.start_xy, method=method, endpoints=trial.endpoints, model=model)
    except ValueError:
        return Outcome(trial.group, trial.row, tracer, False, "error", "-", 0, 0.0)
    score = score_trace(
        result.points,
        trial.centreline_px,
        tolerance_px=trial.tolerance_px,
        image_shape_hw=trial.image.shape,
        edge_margin_px=StopRules().edge_buffer_x_px,
        other_centrelines_px=trial.others_px,
        end=result.end,
    )
    return Outcome(trial.group, trial.row, tracer, score.success, score.failure, result.end.name, result.steps, result.elapsed_s)


def cell(outcomes: list[Outcome]) -> str:
    if not outcomes:
        return "-"
    failures = Counter(o.failure for o in outcomes)
    early = failures[STOPPED_EARLY] + failures[RETRACE]
    at_retrace = sum(1 for o in outcomes if not o.success and o.failure in (STOPPED_EARLY, RETRACE) and o.end == TraceEnd.RETRACE.name)
    wins = sum(o.success for o in outcomes)
    text = (
        f"{wins}/{len(outcomes)} ({100 * wins / len(outcomes):.0f} %) · {failures[SKIPPED_LOOP]} / {failures[MISSTEP]} / "
        f"{early} ({at_retrace}) / {failures[OFF_CABLE]}"
    )
    return text + (f" · {failures['error']} err" if failures["error"] else "")


def table(outcomes: list[Outcome], tracers: list[str]) -> str:
    head = "| family | row | traces | " + " | ".join(tracers) + " |"
    lines = [head, "|" + " --- |" * (3 + len(tracers))]
    groups = dict.fromkeys((o.group, o.row) for o in outcomes)
    for group in dict.fromkeys(g for g, _ in groups):
        rows = [r for g, r in groups if g == group] + ["all"]
        for row in rows:
            chosen = [o for o in outcomes if o.group == group and (row == "all" or o.row == row)]
            count = len([o for o in chosen if o.tracer == tracers[0]])
            name = f"**all {group}**" if row == "all" else row
            cells = [cell([o for o in chosen if o.tracer == t]) for t in tracers]
            lines.append(f"| {group} | {name} | {count} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def speed_line(outcomes: list[Outcome], tracers: list[str]) -> str:
    parts = []
    for tracer in tracers:
        timed = [o for o in outcomes if o.tracer == tracer and o.steps > 0]
        if timed:
            ms = 1000 * sum(o.elapsed_s for o in timed) / sum(o.steps for o in timed)
            parts.append(f"{tracer} {ms:.2f} ms per step")
    return "; ".join(parts)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sim-episodes", type=arguments.count, default=3, help="held-out seeds per sim tier")
    parser.add_argument("--synth-scenes", type=arguments.count, default=12, help="scenes per synthetic variation")
    parser.add_argument("--photo-scenes", type=arguments.count, default=30, help="photo scenes per kind (single, multi)")
    parser.add_argument(
        "--tracer", nargs="+", type=Path, default=[Path("perception/models/tracer.pt")], help="learned checkpoints to compare"
    )
    parser.add_argument("--flip-tta-below", type=float, help="also run each checkpoint with FlipAveraged at this sureness")
    parser.add_argument("--out", type=arguments.output_file, default=RESULT)
    args = parser.parse_args(argv)
    from perception.learning.inference import load_tracer

    started = time.perf_counter()
    models = {ANALYTIC: None} | {f"learned `{p}`": load_tracer(p) for p in args.tracer}
    if args.flip_tta_below is not None:
        models |= {
            f"{name} + flip TTA < {args.flip_tta_below:g}": FlipAveraged(m, args.flip_tta_below) for name, m in list(models.items()) if m
        }
    sim, skipped_sim = sim_trials(args.sim_episodes)
    synthetic, skipped_synth = synthetic_trials(args.synth_scenes)
    trials = sim + synthetic + photo_trials(args.photo_scenes)
    outcomes = [run_trial(t, name, model) for t in tqdm(trials, desc="tracing") for name, model in models.items()]
    tracers = list(models)
    command = "python benchmarks/tracer_families.py " + " ".join(sys.argv[1:] if argv is None else argv)
    report = [
        "# Tracers on our sim tiers, each synthetic variation alone, and held-out photo-style pictures",
        "",
        f"`{command}` on {platform.machine()} ({os.cpu_count()} cores, shared), {datetime.date.today()}, "
        f"{time.perf_counter() - started:.0f} s. {GOALS}",
        "",
        "Each cell: successes / traces (%) · skipped loop / wrong strand at a crossing / stopped early (of which at a "
        "RETRACE stop) / left the cable. Sim: seeds "
        f"{FIRST_SEED}-{FIRST_SEED + args.sim_episodes - 1} per tier (A tiers: every cable to its adapter). Synthetic: "
        f"seeds [{SYNTH_FIRST_SEED}, 0-{args.synth_scenes - 1}] per variation, cable 0. Photo: seeds "
        f"{PHOTO_FIRST_SEED}-{PHOTO_FIRST_SEED + args.photo_scenes - 1} per kind, every cable.",
        "",
        table(outcomes, tracers),
        "",
        f"Speed over all traces: {speed_line(outcomes, tracers)}.",
    ]
    skipped = skipped_sim + skipped_synth
    if skipped:
        report += ["", "Skipped:", ""] + [f"- {s}" for s in skipped]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(report) + "\n")
    print("\n".join(report))


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
