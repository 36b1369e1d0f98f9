"""Untangling benchmark: whole sessions of the untangling tree in simulation, per tier.

    .venv/bin/python benchmarks/untangling.py --set test --tiers D1 D2 D3 --workers 2

Each episode is one `app.session.run_session` on a held-out scene, once per system on the same
scenes. The scenes are a seed set of `benchmarks/seed_sets.yaml`: `development` (rules are chosen
on it) or `test` (never used to choose anything). A system is a preset name
(`benchmarks/presets.py`): `untangle` is the shipped defaults (ours), any other name N is
`config/presets/N.yaml` (`baseline`: the paper's flowchart and knot rule, the analytic tracer).
`--presets` picks them (default: untangle baseline). Success = the ground truth is unknotted and
the tree said so; a false termination = the tree said untangled but the cable is knotted.

Episodes run as Ray tasks (`benchmarks/sweep.py`): on a local Ray of `--workers` CPUs, or on a
cluster with `--address`. Each finished episode is appended to the set's episodes file (JSON
lines) at once, and a rerun skips the episodes already there, so an interrupted run loses
nothing; an episode whose run failed twice is recorded as an error, and a rerun tries it again
(the latest row of an episode is the one reported). Session records go to `--out/<preset>/`, so
each record says by its folder which system ran it (`--recover` and `benchmarks/session_waste.py`
read it from there).

Repeatability: sessions run on the modelled compute clock (`session.compute_clock`), so an
episode takes the same course however busy the machine is, and the knot invariants' budget is CPU
time, not wall time. What remains: the physics' last digits differ between CPUs (D2 seed 2000:
0.4796 robot minutes on one machine, 0.4776 on another), and then the course drifts, so each
episode records its `machine`; and a session cut by its time limit in the middle of a move stops
that move at a point that depends on thread timing (the action list up to it is the same).

Carry-over: an episode that ended on its own under a lower cap (any result but the time limit),
on this machine, is that session at every higher cap too; it is copied to the higher cap, marked
with `carried_from_minutes`, instead of being run again. `--no-carry-over` runs everything.
"""

import argparse
import json
import platform
import subprocess
import sys
from collections import Counter
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import presets, report  # noqa: E402
from benchmarks.sweep import JobError, run_sweep  # noqa: E402
from config import arguments  # noqa: E402
from config.numerics import numpy_simd  # noqa: E402
from hardware.sim.scenes.tiers import TIERS  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
SEED_SETS = Path(__file__).resolve().parent / "seed_sets.yaml"
DEFAULT_PRESETS = [presets.DEFAULT, "baseline"]
# HANDLOOM's real-robot untangling success per tier. On D3 the paper's headline 93 % (14/15) is the
# first knot untied; both knots, which is what "success" counts here, were 6/15.
PAPER = {"D1": "80 %", "D2": "73 %", "D3": "40 % (first knot 93 %)"}

OUTCOMES = {
    "success": "untied, and the tree said so",
    "false_termination": "the tree said untangled, the cable is knotted",
    "unverified": "untied, but the session ended before the tree said so",
    "not_untied": "still knotted when the session ended",
    "error": "the episode's run failed twice (its worker raised or died); `result` says why",
}


@dataclass(frozen=True)
class Episode:
    system: str
    tier: str
    seed: int
    max_minutes: float
    outcome: str  # a key of OUTCOMES
    result: str  # the session's own result: "success" or the last typed failure reason
    actions: int
    knots: int  # prime knots tied in the scene (a D3 cable has two in series)
    robot_minutes: float
    wall_seconds: float
    failures: dict  # "kind/code" -> how often the session met it
    carried_from_minutes: float | None = None  # copied from the run under this lower cap (see Carry-over)
    knots_left: int | None = None  # prime knots in the ground truth at the end (None: unnamed, or not recorded)
    machine: str | None = None  # the CPU it ran on (None: not recorded); sessions repeat exactly only on the same one
    session_minutes: float | None = None  # on the session clock at the end (None: not recorded)
    code: str | None = None  # the commit the episode ran at, "+" after it where the tree had changes (None: not recorded)

    @property
    def success(self) -> bool:
        return self.outcome == "success"


def run_episode(system: str, tier: str, seed: int, out_dir: str, max_minutes: float) -> Episode:
    """One session of the preset `system`, its record under `out_dir/<system>/`."""
    from app.session import run_session

    session = {"scene": tier, "seed": seed, "out_dir": str(Path(out_dir) / system), "snapshots": "none", "max_minutes": max_minutes}
    config = presets.load(system, overrides={"session": session})
    knots = _scene_knots(config)
    summary = run_session(config, printer=lambda *_: None)
    return episode_of(system, max_minutes, knots, asdict(summary), this_machine(), this_code())


def recovered_episode(folder: Path, machine: str) -> Episode:
    """The episode a finished session folder is, for a run whose row was never written (`--recover`).

    The system is the preset folder the record lies in (`--out/<preset>/`); ValueError for a record
    in no preset's folder, or one whose settings are not that preset's.
    """
    from config import load_config

    system = presets.preset_of(folder)
    if system == presets.OTHER:
        raise ValueError(
            f"{folder} lies in no preset's folder (the benchmark writes {Path('OUT', 'PRESET', folder.name)}; known: {', '.join(presets.names())})"
        )
    saved = json.loads((folder / "config.json").read_text())
    differ = presets.differing_settings(system, saved)
    if differ:
        raise ValueError(f"{folder} lies in {system}'s folder but was not run as {system}: {'; '.join(differ)}")
    summary = json.loads((folder / "summary.json").read_text())
    config = load_config(overrides=saved)
    return episode_of(system, config.session.max_minutes, _scene_knots(config), summary, machine)


def episode_of(system: str, max_minutes: float, knots: int, summary: dict, machine: str, code: str | None = None) -> Episode:
    """An episode from a session's summary (`app.session.SessionSummary` as a dict)."""
    closures = summary["ground_truth_closures"]
    if summary["result"] == "success":  # the tree said untangled (as in records written before `tree_succeeded` was named so)
        outcome = "success" if summary["ground_truth_unknotted"] else "false_termination"
    else:
        outcome = "unverified" if summary["ground_truth_unknotted"] else "not_untied"
    return Episode(
        system=system,
        tier=summary["scene"],
        seed=summary["seed"],
        max_minutes=max_minutes,
        outcome=outcome,
        result=summary["result"],
        actions=len(summary["actions"]),
        knots=knots,
        robot_minutes=summary["robot_seconds"] / 60.0,
        wall_seconds=summary["wall_seconds"],
        failures=_failure_counts(Path(summary["folder"]) / "events.jsonl"),
        knots_left=None if closures is None or None in closures else sum(summand_count(name) for name in closures),
        machine=machine,
        session_minutes=summary["session_seconds"] / 60.0 if "session_seconds" in summary else None,
        code=code,
    )


def error_episode(system: str, tier: str, seed: int, max_minutes: float, error: JobError) -> Episode:
    """The row of an episode whose run failed twice, so the failure is reported, not dropped."""
    return Episode(system, tier, seed, max_minutes, "error", error.message, 0, 0, 0.0, 0.0, {}, machine=this_machine())


def seed_set(name: str, count: int | None = None) -> list[int]:
    """The first `count` (default: all) seeds of a set in seed_sets.yaml; ValueError for an unknown set."""
    sets = yaml.safe_load(SEED_SETS.read_text())
    if name not in sets:
        raise ValueError(f"no seed set {name!r} in {SEED_SETS.name}; sets: {', '.join(sets)}")
    first, size = int(sets[name]["first"]), int(sets[name]["count"])
    return list(range(first, first + min(size, count if count is not None else size)))


def _scene_knots(config) -> int:
    """Prime knots tied in the session's scene (a D3 cable has two in series)."""
    from hardware.sim.scenes import generate_valid_scene

    return sum(summand_count(name) for name in generate_valid_scene(config.session.scene, config.session.seed, config).expected)


def this_code(root: Path = RESULTS.parents[1]) -> str | None:
    """The commit of the code running now ("+" where tracked files differ from it); None outside a git checkout.

    The results folder is not code: a sweep appends to its episode file there as it runs.
    """
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True)
        changes = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)benchmarks/results"],
            capture_output=True,
            text=True,
            check=True,
        )
    except (OSError, subprocess.CalledProcessError):
        return None
    return commit.stdout.strip() + ("+" if changes.stdout.strip() else "")


def this_machine() -> str:
    """The CPU's model name and numpy's vector kernels, which together decide a session's last digits (config/numerics.py)."""
    return f"{_cpu_model()}, numpy {numpy_simd()}"


def _cpu_model() -> str:
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def summand_count(closure: str) -> int:
    """Prime knots in a knot type named as the topology module names them ("0_1", "6_3", "3_1#6_3")."""
    return 0 if closure == "0_1" else len(closure.split("#"))


def carried_over(episodes: list[Episode], jobs: set[tuple[str, str, int]], max_minutes: float, machine: str) -> list[Episode]:
    """The `jobs` (system, tier, seed) that an episode under a lower cap, run on `machine`, already answers for `max_minutes`."""
    carried = {}
    for e in sorted(episodes, key=lambda e: e.max_minutes):
        key = (e.system, e.tier, e.seed)
        if key in jobs and e.machine == machine and e.max_minutes < max_minutes and not e.result.startswith("time_limit/"):
            carried[key] = replace(e, max_minutes=max_minutes, carried_from_minutes=e.carried_from_minutes or e.max_minutes)
    return list(carried.values())


def _failure_counts(events_path: Path) -> dict:
    counts: Counter = Counter()
    for line in events_path.read_text().splitlines():
        event = json.loads(line)
        if event["type"] == "failure":
            counts[f"{event['kind']}/{event['code']}"] += 1
    return dict(counts)


def _groups(episodes: list[Episode], tiers: list[str]):
    """(tier, system, its episodes) for each pair that ran, in report order."""
    for tier in tiers:
        for system in presets.order(e.system for e in episodes):
            runs = [e for e in episodes if e.tier == tier and e.system == system]
            if runs:
                yield tier, system, runs


def table(episodes: list[Episode], tiers: list[str]) -> str:
    lines = [
        "| tier | system | success (95 % interval) | the paper | false terminations | untied, not verified | still knotted | run errors "
        "| a knot untied | actions / episode | robot min / knot (successes) | wall s / episode | machine |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for tier, system, runs in _groups(episodes, tiers):
        wins = [e for e in runs if e.success]
        per_knot = f"{sum(e.robot_minutes for e in wins) / sum(max(e.knots, 1) for e in wins):.1f}" if wins else "-"
        count = Counter(e.outcome for e in runs)
        lines.append(
            f"| {tier} | {system} | {report.rate_with_interval(len(wins), len(runs))} | {PAPER.get(tier, '-')} | "
            f"{count['false_termination']} | {count['unverified']} | {count['not_untied']} | {count['error']} | "
            f"{_some_knot_untied(runs)} | {sum(e.actions for e in runs) / len(runs):.1f} | {per_knot} | "
            f"{sum(e.wall_seconds for e in runs) / len(runs):.0f} | {_machines(runs)} |"
        )
    return "\n".join(lines)


def paired_table(episodes: list[Episode], tiers: list[str]) -> str:
    """Each other system against the first (ours) on the seeds both ran: who untangled what the other did not."""
    systems = presets.order(e.system for e in episodes)
    if len(systems) < 2:
        return ""
    lines = [
        f"| tier | {systems[0]} against | seeds both ran | only {systems[0]} untangled | only the other untangled | both | neither |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for tier in tiers:
        ours = {e.seed: e.success for e in episodes if e.tier == tier and e.system == systems[0]}
        for other in systems[1:]:
            theirs = {e.seed: e.success for e in episodes if e.tier == tier and e.system == other}
            if ours and theirs:
                a, b, both, neither = report.paired_counts(ours, theirs)
                lines.append(f"| {tier} | {other} | {a + b + both + neither} | {a} | {b} | {both} | {neither} |")
    return "\n".join(lines)


def plot(episodes: list[Episode], tiers: list[str], max_minutes: float, path: Path) -> Path | None:
    """The share untangled against session minutes, per tier and system (episodes that recorded their minutes)."""
    curves = {}
    for tier, system, runs in _groups(episodes, tiers):
        timed = [e for e in runs if e.session_minutes is not None]
        if timed:
            curves.setdefault(tier, {})[system] = ([e.session_minutes for e in timed if e.success], len(timed))
    return report.plot_untangled_by_minute(curves, max_minutes, path) if curves else None


def _machines(runs: list[Episode]) -> str:
    """Where the runs ran: the physics' last digits, and so each session's course, depend on it."""
    count = Counter(e.machine or "not recorded" for e in runs)
    if len(count) == 1:
        return next(iter(count))
    return ", ".join(f"{machine}: {n}" for machine, n in count.most_common())


def _some_knot_untied(runs: list[Episode]) -> str:
    """Episodes that ended with fewer knots than they began with (the paper's "first knot" on D3).

    An unknotted end answers it, and so does a knotted end of a one-knot scene; a knotted end of a
    two-knot scene needs the knot type the session recorded (`knots_left`). "of N known" says how
    many episodes could be judged when some could not.
    """
    verdicts = [_knot_untied(e) for e in runs]
    known = [v for v in verdicts if v is not None]
    if not known:
        return "-"
    return f"{sum(known)}/{len(runs)}" if len(known) == len(runs) else f"{sum(known)} of {len(known)} known"


def _knot_untied(e: Episode) -> bool | None:
    if e.outcome in ("success", "unverified"):
        return True
    if e.knots_left is not None:
        return e.knots_left < e.knots
    return False if e.knots <= 1 else None


def failure_table(episodes: list[Episode], tiers: list[str]) -> str:
    """How often each typed failure met the sessions, and how the episodes that did not succeed ended."""
    lines = [
        "| tier | system | failures met (kind/code: times) | how unsuccessful episodes ended (session result: episodes) |",
        "| --- | --- | --- | --- |",
    ]
    for tier, system, runs in _groups(episodes, tiers):
        met: Counter = Counter()
        for e in runs:
            met.update(e.failures)
        ended = Counter("said untangled (false termination)" if e.result == "success" else e.result for e in runs if not e.success)
        lines.append(
            f"| {tier} | {system} | {', '.join(f'{k}: {v}' for k, v in met.most_common()) or '-'} | "
            f"{', '.join(f'{k}: {v}' for k, v in ended.most_common()) or '-'} |"
        )
    return "\n".join(lines)


def _append(path: Path, episodes: list[Episode]) -> None:
    """Add rows at once, so a run cut off later keeps them."""
    with path.open("a") as out:
        out.writelines(json.dumps(asdict(e)) + "\n" for e in episodes)


def _load(path: Path) -> list[Episode]:
    """The file's episodes, the latest row of each (a rerun of an errored episode replaces it)."""
    if not path.is_file():
        return []
    latest = {}
    for line in path.read_text().splitlines():
        if line.strip():
            e = Episode(**json.loads(line))
            latest[(e.system, e.tier, e.seed, e.max_minutes)] = e
    return list(latest.values())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", default="development", help="the seed set of seed_sets.yaml: development or test")
    parser.add_argument("--tiers", nargs="+", choices=TIERS, default=["D1", "D2", "D3"])
    parser.add_argument("--episodes", type=arguments.count, help="the first N seeds of the set (default: all of it)")
    parser.add_argument(
        "--seeds",
        type=arguments.seed,
        nargs="+",
        help="run these seeds instead of the set's (to rerun some, or split a run across machines)",
    )
    parser.add_argument(
        "--presets",
        nargs="+",
        type=presets.argument,
        default=DEFAULT_PRESETS,
        metavar="PRESET",
        help=f"the systems to run: {presets.DEFAULT} (the defaults) or NAME for config/presets/NAME.yaml; known: "
        f"{', '.join(presets.names())} (default: {' '.join(DEFAULT_PRESETS)})",
    )
    parser.add_argument("--workers", type=arguments.count, default=2, help="CPUs of the local Ray (one episode each)")
    parser.add_argument("--address", help="a running Ray cluster to run on instead (e.g. auto, or ray://HEAD:10001)")
    parser.add_argument("--max-minutes", type=arguments.minutes, default=15.0)
    parser.add_argument(
        "--out", type=arguments.output_folder, default="runs/benchmark-untangling", help="session records go to OUT/<preset>/"
    )
    parser.add_argument(
        "--results", type=arguments.output_file, help="the table (default: results/untangling.md, or untangling_<set>.md for another set)"
    )
    parser.add_argument(
        "--episodes-file", type=arguments.output_file, help="default: results/untangling_episodes.jsonl, or untangling_<set>_episodes.jsonl"
    )
    parser.add_argument("--no-carry-over", action="store_true", help="run every episode, even one a lower cap already ended on its own")
    parser.add_argument("--report", action="store_true", help="run nothing; tabulate every episode in --episodes-file at this cap")
    parser.add_argument(
        "--recover",
        nargs="+",
        type=Path,
        metavar="SESSION",
        help="run nothing; add the episodes of these finished session folders (under OUT/<preset>/, which names their "
        "system) that the file lacks (a run cut off before writing them), as run on this machine",
    )
    args = parser.parse_args(argv)
    try:
        set_seeds = seed_set(args.set, args.episodes)
    except ValueError as error:
        parser.error(str(error))
    stem = "untangling" if args.set == "development" else f"untangling_{args.set}"
    args.results = args.results or str(RESULTS / f"{stem}.md")
    args.episodes_file = args.episodes_file or str(RESULTS / f"{stem}_episodes.jsonl")
    episodes_file = Path(args.episodes_file)
    if args.recover:
        _recover(args.recover, episodes_file)
        return
    if not args.report:
        seeds = args.seeds or set_seeds
        wanted = {(s, t, seed) for t in args.tiers for seed in seeds for s in args.presets}
        known = _load(episodes_file)
        done = {(e.system, e.tier, e.seed) for e in known if e.max_minutes == args.max_minutes and e.outcome != "error"}
        if not args.no_carry_over:
            carried = carried_over(known, wanted - done, args.max_minutes, this_machine())
            _append(episodes_file, carried)
            done |= {(e.system, e.tier, e.seed) for e in carried}
            print(f"{len(carried)} episodes carried over from lower caps")
        # one system at a time, tiers interleaved, so a run cut short still covers every tier
        jobs = sorted(wanted - done, key=lambda job: (args.presets.index(job[0]), job[2], job[1]))
        calls = [(system, tier, seed, args.out, args.max_minutes) for system, tier, seed in jobs]
        for (system, tier, seed, *_), result in run_sweep(run_episode, calls, workers=args.workers, address=args.address, desc="episodes"):
            if isinstance(result, JobError):
                result = error_episode(system, tier, seed, args.max_minutes, result)
                print(f"episode failed twice, recorded as an error: {system} {tier} seed {seed}: {result.result}")
            _append(episodes_file, [result])
    episodes = sorted(
        (e for e in _load(episodes_file) if e.tier in args.tiers and e.max_minutes == args.max_minutes),
        key=lambda e: (e.tier, e.system, e.seed),
    )
    seeds = sorted({e.seed for e in episodes})
    present = presets.order(e.system for e in episodes)
    systems = "\n".join(f"- {_description(name)}" for name in present)
    legend = "\n".join(f"- {name}: {meaning}" for name, meaning in OUTCOMES.items())
    picture = plot(episodes, args.tiers, args.max_minutes, Path(args.results).with_suffix(".png"))
    root = RESULTS.parents[1]  # BENCHMARKS.md's folder, where the picture's link is read
    where = None if picture is None else (picture.resolve().relative_to(root) if picture.resolve().is_relative_to(root) else picture)
    shown = f"![share untangled against session minutes]({where})\n\n" if picture else ""
    paired = paired_table(episodes, args.tiers)
    text = (
        f"Episodes: `{_command(args, present, seeds)}` (appends to {episodes_file.name}; "
        f"`--report` rebuilds this table from it). Seed set `{args.set}`: seeds {seeds[0] if seeds else '-'}-{seeds[-1] if seeds else '-'}; "
        f"sessions capped at {args.max_minutes:g} session minutes (robot time + compute).{_carried_note(episodes)}{_code_note(episodes)}\n\n"
        f"Systems:\n{systems}\n\n{table(episodes, args.tiers)}\n\n"
        f"{'Paired, on the same seeds:' + chr(10) + chr(10) + paired + chr(10) + chr(10) if paired else ''}{shown}"
        f"Outcomes:\n{legend}\n\n{failure_table(episodes, args.tiers)}\n"
    )
    Path(args.results).write_text(text)
    print(text)
    errors = [e for e in episodes if e.outcome == "error"]
    if errors:
        raise SystemExit(f"{len(errors)} episode(s) failed twice and are recorded as errors; a rerun tries them again")


def _code_note(episodes: list[Episode]) -> str:
    """Which commits the rows ran at: a table is one system's only where every row ran the same code."""
    counts = Counter(e.code or "not recorded" for e in episodes)
    return " Code the rows ran at: " + ", ".join(f"{code} ({count})" for code, count in sorted(counts.items())) + "."


def _recover(folders: list[Path], episodes_file: Path) -> None:
    known = {(e.system, e.tier, e.seed, e.max_minutes) for e in _load(episodes_file)}
    machine = this_machine()
    refused = []
    for folder in folders:
        if not (folder / "summary.json").is_file():
            print(f"{folder}: no summary.json (the session did not finish), skipped")
            continue
        try:
            episode = recovered_episode(folder, machine)
        except ValueError as error:
            refused.append(str(error))
            print(f"not recovered: {error}")
            continue
        key = (episode.system, episode.tier, episode.seed, episode.max_minutes)
        if key in known:
            print(f"{folder}: {episode.system} {episode.tier} seed {episode.seed} is already in {episodes_file.name}, skipped")
            continue
        _append(episodes_file, [episode])
        known.add(key)
        print(f"{folder}: recovered {episode.system} {episode.tier} seed {episode.seed} ({episode.outcome})")
    if refused:
        raise SystemExit(f"{len(refused)} session folder(s) not recovered:\n" + "\n".join(refused))


def _carried_note(episodes: list[Episode]) -> str:
    carried = Counter((e.system, e.tier, e.carried_from_minutes) for e in episodes if e.carried_from_minutes is not None)
    if not carried:
        return ""
    parts = ", ".join(f"{system} {tier}: {n} (from {cap:g} min)" for (system, tier, cap), n in sorted(carried.items()))
    return f" Episodes that ended on their own under a lower cap are carried over, not rerun (see the script's docstring): {parts}."


def _description(system: str) -> str:
    """The report's line for `system`: its name, its preset file, and what that file's comment says it is."""
    if system == presets.DEFAULT:
        return f"{system}: {presets.description(system)}"
    if system in presets.names():
        return f"{system} (`config/presets/{system}.yaml`): {presets.description(system)}"
    return f"{system}: not a preset: an old system's name (docs/experiments/README.md says what it was)"


def _command(args: argparse.Namespace, systems: list[str], seeds: list[int]) -> str:
    """The command that reproduces a report of `systems` on `seeds`, naming only what differs from the defaults."""
    words = [".venv/bin/python benchmarks/untangling.py", "--set", args.set, "--tiers", *args.tiers]
    whole = seed_set(args.set)
    if seeds == whole[: len(seeds)]:
        words += [] if len(seeds) == len(whole) else [f"--episodes {len(seeds)}"]
    else:
        words += ["--seeds", *map(str, seeds)]
    if systems != DEFAULT_PRESETS:
        words += ["--presets", *systems]
    words.append(f"--max-minutes {args.max_minutes:g}")
    results, root = Path(args.results).resolve(), RESULTS.parents[1]
    episodes = Path(args.episodes_file).resolve()
    stem = "untangling" if args.set == "development" else f"untangling_{args.set}"
    for flag, path, default in (("--episodes-file", episodes, f"{stem}_episodes.jsonl"), ("--results", results, f"{stem}.md")):
        if path != RESULTS / default:
            words.append(f"{flag} {path.relative_to(root) if path.is_relative_to(root) else path}")
    return " ".join(words)


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
