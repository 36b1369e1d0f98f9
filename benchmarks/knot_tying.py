"""Knot tying from one demonstration: the tie-knot tree replays a demonstration file on new B-tier cables.

    .venv/bin/python benchmarks/knot_tying.py --tiers B1 B2 B3 --seeds $(seq 1000 1014) --workers 2

Each trial is one `tie-knot` session (`config/presets/tasks/tie-knot.yaml`) on a B scene: B1 the cable
alone, B2 and B3 with one and two distractor cables. A trial succeeds when the simulator's ground
truth shows the demonstrated knot on the cable at the end, whatever the tree concluded; a tree
that says it replayed the demonstration while the knot is not there is a false success. Trials
run as Ray tasks (`benchmarks/sweep.py`); each row is appended to knot_tying_trials.jsonl as it
ends, a rerun skips the rows recorded, and `--report` rebuilds knot_tying.md from them.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.report import rate_with_interval  # noqa: E402
from benchmarks.sweep import JobError, run_sweep  # noqa: E402
from benchmarks.untangling import this_code, this_machine  # noqa: E402
from config import arguments  # noqa: E402
from manipulation.demonstration import DemonstrationError, load_demonstration  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
ROOT = Path(__file__).resolve().parents[1]
PRESET = ROOT / "config" / "presets" / "tasks" / "tie-knot.yaml"
TIERS = ("B1", "B2", "B3")
PAPER = {"B1": "5/5", "B2": "4/5", "B3": "3/5"}  # HANDLOOM on the real YuMi, 0-2 distractors


@dataclass(frozen=True)
class Trial:
    demonstration: str
    tier: str
    seed: int
    knot: str | None  # the demonstration's knot
    closure: str | None  # the target cable's knot type at the end, by ground truth
    tree_succeeded: bool
    result: str  # "success" or the tree's typed failure "kind/code"
    failure_message: str | None
    actions: int
    robot_seconds: float
    session_seconds: float
    wall_seconds: float
    machine: str
    code: str | None
    error: str | None = None  # the trial could not run (a crash): what it raised

    @property
    def key(self) -> tuple[str, str, int]:
        return self.demonstration, self.tier, self.seed

    @property
    def tied(self) -> bool:
        return self.error is None and self.closure == self.knot


def run_trial(demonstration: str, tier: str, seed: int, out_dir: str, max_minutes: float) -> Trial:
    """One tie-knot session on `tier` `seed`, its record under `out_dir`."""
    from app.session import run_session
    from config import load_config
    from manipulation.demonstration import load_demonstration

    session = {
        "scene": tier,
        "seed": seed,
        "out_dir": out_dir,
        "snapshots": "none",
        "max_minutes": max_minutes,
        "demonstration": str(ROOT / demonstration),  # a worker's working directory need not be the repository's
    }
    config = load_config(PRESET, overrides={"session": session})
    summary = run_session(config, printer=lambda *_: None)
    closures = summary.ground_truth_closures or [None]
    return Trial(
        demonstration,
        tier,
        seed,
        load_demonstration(demonstration).knot,
        closures[0],
        summary.tree_succeeded,
        summary.result,
        summary.failure_message,
        len(summary.actions),
        summary.robot_seconds,
        summary.session_seconds,
        summary.wall_seconds,
        this_machine(),
        this_code(),
    )


def load(path: Path) -> list[Trial]:
    if not path.exists():
        return []
    return [Trial(**json.loads(line)) for line in path.read_text().splitlines() if line.strip()]


def table(trials: list[Trial]) -> str:
    """One row per demonstration and tier: tied with its interval, false successes, the tree's failures, actions and robot time."""
    rows = [
        "| demonstration | tier | tied (ground truth) | tree said done, knot not there | tree stopped (why) | actions / trial | robot min / trial | HANDLOOM (real YuMi) |",
        "|---|---|---:|---:|---|---:|---:|---:|",
    ]
    for demonstration in sorted({t.demonstration for t in trials}):
        for tier in TIERS:
            runs = [t for t in trials if t.demonstration == demonstration and t.tier == tier]
            if not runs:
                continue
            false_success = sum(t.tree_succeeded and not t.tied for t in runs)
            stopped = Counter(t.result if t.error is None else "crashed" for t in runs if not t.tree_succeeded)
            why = ", ".join(f"{reason} {n}" for reason, n in stopped.most_common()) or "-"
            ran = [t for t in runs if t.error is None]
            actions = sum(t.actions for t in ran) / max(len(ran), 1)
            robot = sum(t.robot_seconds for t in ran) / 60 / max(len(ran), 1)
            rows.append(
                f"| {Path(demonstration).stem} | {tier} | {rate_with_interval(sum(t.tied for t in runs), len(runs))} | {false_success} | "
                f"{why} | {actions:.1f} | {robot:.2f} | {PAPER[tier]} |"
            )
    return "\n".join(rows) + "\n"


def report(trials: list[Trial], command: str) -> str:
    seeds = sorted({t.seed for t in trials})
    closures = Counter(t.closure for t in trials if not t.tied and t.error is None)
    machines = Counter(t.machine for t in trials)
    codes = Counter(t.code or "not recorded" for t in trials)
    return (
        "# Knot tying from one demonstration\n\n"
        f"`{command}`: {len(trials)} trials, seeds {seeds[0] if seeds else '-'}-{seeds[-1] if seeds else '-'} per tier. "
        "Tied: the simulator's ground truth shows the demonstrated knot on the target cable at the end. "
        f"Machines: {', '.join(f'{m} ({n})' for m, n in machines.most_common())}. "
        f"Code: {', '.join(f'{c} ({n})' for c, n in codes.most_common())}.\n\n"
        + table(trials)
        + f"\nWhere a trial did not tie, the cable ended as: {', '.join(f'{c} {n}' for c, n in closures.most_common()) or '-'}.\n"
    )


def demonstration_file(text: str) -> str:
    """An argparse `type`: a demonstration file that loads, checked before any trial runs (a bad one would crash every trial).

    Returned relative to the repository where it lies inside it (as trials name it, whatever the working
    directory), else absolute: Ray's workers do not share the command's working directory.
    """
    try:
        load_demonstration(text)
    except DemonstrationError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    path = Path(text).resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demonstrations", nargs="+", type=demonstration_file, default=["config/demonstrations/overhand.yaml"])
    parser.add_argument("--tiers", nargs="+", choices=TIERS, default=list(TIERS))
    parser.add_argument("--seeds", type=arguments.seed, nargs="+", default=list(range(1000, 1015)), help="the B scenes' seeds")
    parser.add_argument("--workers", type=arguments.count, default=2, help="CPUs of the local Ray (one trial each)")
    parser.add_argument("--address", help="a running Ray cluster to run on instead")
    parser.add_argument("--max-minutes", type=arguments.minutes, default=6.0, help="each session's cap on the session clock")
    parser.add_argument("--out", type=arguments.output_folder, default=Path("runs/benchmark-knot-tying"))
    parser.add_argument("--results-dir", type=arguments.output_folder, default=RESULTS)
    parser.add_argument("--report", action="store_true", help="run nothing; rebuild knot_tying.md from the trials recorded")
    args = parser.parse_args(argv)
    args.results_dir.mkdir(parents=True, exist_ok=True)
    trials_file = args.results_dir / "knot_tying_trials.jsonl"
    wanted = {(d, t, s) for d in args.demonstrations for t in args.tiers for s in args.seeds}
    if not args.report:
        done = {t.key for t in load(trials_file)}
        jobs = [(d, t, s, str(args.out), args.max_minutes) for d, t, s in sorted(wanted - done, key=lambda k: (k[2], k[1], k[0]))]
        print(f"{len(jobs)} trials to run ({len(wanted) - len(jobs)} already in {trials_file})")
        for (demonstration, tier, seed, *_), trial in run_sweep(run_trial, jobs, workers=args.workers, address=args.address, desc="trials"):
            if isinstance(trial, JobError):
                trial = Trial(
                    demonstration,
                    tier,
                    seed,
                    None,
                    None,
                    False,
                    "crashed",
                    None,
                    0,
                    0.0,
                    0.0,
                    0.0,
                    this_machine(),
                    this_code(),
                    trial.message,
                )
            with trials_file.open("a") as out:
                out.write(json.dumps(asdict(trial)) + "\n")
            print(f"{Path(demonstration).stem} {tier} seed {seed}: {trial.closure} ({trial.result})", flush=True)
    trials = [t for t in load(trials_file) if t.key in wanted]
    seeds = " ".join(str(s) for s in sorted(args.seeds))
    command = (
        f".venv/bin/python benchmarks/knot_tying.py --demonstrations {' '.join(args.demonstrations)} "
        f"--tiers {' '.join(args.tiers)} --seeds {seeds} --max-minutes {args.max_minutes:g}"
    )
    text = report(trials, command)
    (args.results_dir / "knot_tying.md").write_text(text)
    print(text)


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
