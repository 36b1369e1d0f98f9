"""Untangling benchmark: whole sessions of the untangling tree in simulation, per tier.

    .venv/bin/python benchmarks/untangling.py --tiers D1 D2 D3 --episodes 15 --workers 2

Each episode is one `app.session.run_session` on a held-out scene (seeds from 2000), with ours
(learned tracer, knot decisions from invariants, a retraced trace retried from the other end),
`ours_escalating` (ours, escalating dilations repeated from looks the tree cannot tell apart),
the default (`ours_far_end`: ours_escalating and four rules of ours on top, see SYSTEMS), ours
without the retry (`ours_one_end`, the paper's single trace per look), and the
baseline (analytic tracer, the paper's heuristic knot rule) on the same scenes. Success = the
ground truth is unknotted and the tree said so; a false termination = the tree said untangled but
the cable is knotted. Each finished episode is appended to --episodes (JSON lines) at once, and a rerun skips
the episodes already there, so an interrupted run loses nothing; the table in --results is
built from that file. Session records go to --out.

Carry-over: the cap only stops a session, it changes no decision before that, and sessions are
deterministic under the pinned versions (constraints.txt) on one machine. Not across machines:
the same session on another CPU drifts in the last digits of the physics and then takes other
decisions (D2 seed 2000: 0.4796 robot minutes on one machine, 0.4776 on another), so each episode
records its `machine`. Nor under load: the session clock counts compute as wall time, and the
knot invariants have a wall-clock limit (a look whose analysis runs out reads "unknown"), so run
nothing heavy beside a benchmark; --workers up to the core count. An episode that ended on its own
under a lower cap (any result but the time limit), on this machine, is that session at every
higher cap too; it is copied to the higher cap, marked with `carried_from_minutes`, instead of
being run again. `--no-carry-over` runs everything.

An episode whose run raises is reported by name and left out of the episodes file (a rerun tries
it again); the others go on, and the run exits non-zero.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

RESULTS = Path(__file__).resolve().parent / "results"
FIRST_SEED = 2000
OURS_PERCEPTION = {
    "tracer": "learned",
    "knot_rule": "invariants",
    "retry_from_other_end": True,
    "verify_whole_trace": True,
    "retrace_spanning_cable_is_end": False,
}
SESSION_CHOICES = (
    "escalate_repeated_dilations",
    "seek_hidden_endpoints",
    "partial_dilation_near_knot",
    "separate_on_repeated_skip",
    "loosen_retraced_second_look",
    "escalate_partial_dilation_runs",
)
SPREADING_CHOICES = ("escalate_repeated_dilations", "seek_hidden_endpoints", "partial_dilation_near_knot", "separate_on_repeated_skip")
FAR_END_CHOICES = ("escalate_repeated_dilations", "seek_hidden_endpoints", "partial_dilation_near_knot", "loosen_retraced_second_look")
FAR_END_PERCEPTION = {**OURS_PERCEPTION, "retrace_spanning_cable_is_end": True}


def _session(*on: str) -> dict:
    """Every session choice the systems differ in, set: those named on, the rest off."""
    if not set(on) <= set(SESSION_CHOICES):
        raise ValueError(f"unknown session choices {sorted(set(on) - set(SESSION_CHOICES))}")
    return {choice: choice in on for choice in SESSION_CHOICES}


SYSTEMS = {  # name: (config overrides, what the report says it is)
    "ours": (
        {"perception": OURS_PERCEPTION, "session": _session()},
        "learned tracer, knot decisions from invariants, a retraced or incomplete trace traced again from the other end, untangled only on a whole trace; no escalation (the default until the escalation was measured on D1-D3)",
    ),
    "ours_escalating": (
        {"perception": OURS_PERCEPTION, "session": _session("escalate_repeated_dilations")},
        "ours, and a dilation planned from the same look as the one before wiggles (a partial one also pulls twice as far per repeat); the default until ours_far_end was measured on D1-D3",
    ),
    "ours_seeking": (
        {"perception": OURS_PERCEPTION, "session": _session("escalate_repeated_dilations", "seek_hidden_endpoints")},
        "ours_escalating, and a look with no free endpoint seeks a hidden one: drags cable that leaves the view back in, else pulls an end that runs into another strand back along its own cable, else nudges the cable anywhere (as before)",
    ),
    "ours_near_partial": (
        {"perception": OURS_PERCEPTION, "session": _session("escalate_repeated_dilations", "seek_hidden_endpoints", "partial_dilation_near_knot")},
        "ours_seeking, and a partial dilation grasps within two gripper separations of the knot, not at the most graspable point of the whole stretch (which can lie out on a free loop)",
    ),
    "ours_spreading": (
        {"perception": OURS_PERCEPTION, "session": _session(*SPREADING_CHOICES)},
        "ours_near_partial, and a trace that skipped cable on the look the last nudge of skipped cable left as it was gets verification's endpoint separation and second look instead of another nudge",
    ),
    "ours_loosened_verify": (
        {"perception": OURS_PERCEPTION, "session": _session(*SPREADING_CHOICES, "loosen_retraced_second_look")},
        "ours_spreading, and verification's second look, if it retraced without showing a knot, gets a partial dilation and a third look that verifies in its place",
    ),
    "ours_end_by_length": (
        {"perception": FAR_END_PERCEPTION, "session": _session(*SPREADING_CHOICES, "loosen_retraced_second_look")},
        "ours_loosened_verify, and a trace that retraced after following all the cable in view, about its length, reached the far end (which lies against another strand)",
    ),
    "ours_far_end": (
        {"perception": FAR_END_PERCEPTION, "session": _session(*FAR_END_CHOICES)},
        "the default: ours_escalating, with a hidden end sought, partial dilations next to the knot, the loosened second look and the far end found by length (ours_end_by_length without separate_on_repeated_skip, whose separation tightened a knot hidden in skipped cable in D3 2004)",
    ),
    "ours_far_end_runs": (
        {"perception": FAR_END_PERCEPTION, "session": _session(*FAR_END_CHOICES, "escalate_partial_dilation_runs")},
        "ours_far_end, and a partial dilation after others in a row escalates as a repeat of them, whatever the looks between (not only from the same look)",
    ),
    "ours_one_end": (
        {"perception": {**OURS_PERCEPTION, "retry_from_other_end": False}, "session": _session()},
        "ours without tracing again from the other end (one trace per look, as the paper)",
    ),
    "baseline": (
        {
            "perception": {
                "tracer": "analytic",
                "knot_rule": "heuristic",
                "retry_from_other_end": False,
                "verify_whole_trace": False,
                "retrace_spanning_cable_is_end": False,
            },
            "session": _session(),
        },
        "analytic tracer, the paper's heuristic knot rule, one trace per look, untangled on any trace that reaches an end",
    ),
}

OUTCOMES = {
    "success": "untied, and the tree said so",
    "false_termination": "the tree said untangled, the cable is knotted",
    "unverified": "untied, but the session ended before the tree said so",
    "not_untied": "still knotted when the session ended",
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

    @property
    def success(self) -> bool:
        return self.outcome == "success"


def run_episode(system: str, tier: str, seed: int, out_dir: str, max_minutes: float) -> Episode:
    import torch

    torch.set_num_threads(1)
    from app.session import run_session
    from config import load_config

    system_overrides = SYSTEMS[system][0]
    overrides = {
        **system_overrides,
        "session": {
            **system_overrides.get("session", {}),
            "scene": tier, "seed": seed, "out_dir": out_dir, "snapshots": "none", "max_minutes": max_minutes,
        },
    }
    config = load_config(overrides=overrides)
    knots = _scene_knots(config)
    summary = run_session(config, printer=lambda *_: None)
    return episode_of(system, max_minutes, knots, asdict(summary), this_machine())


def recovered_episode(folder: Path, machine: str) -> Episode:
    """The episode a finished session folder is, for a run whose row was never written (`--recover`)."""
    from benchmarks.session_waste import system_of
    from config import load_config

    saved = json.loads((folder / "config.json").read_text())
    summary = json.loads((folder / "summary.json").read_text())
    config = load_config(overrides=saved)
    return episode_of(system_of(saved), config.session.max_minutes, _scene_knots(config), summary, machine)


def episode_of(system: str, max_minutes: float, knots: int, summary: dict, machine: str) -> Episode:
    """An episode from a session's summary (`app.session.SessionSummary` as a dict)."""
    closures = summary["ground_truth_closures"]
    if summary["untangled"]:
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
    )


def _scene_knots(config) -> int:
    """Prime knots tied in the session's scene (a D3 cable has two in series)."""
    from hardware.sim.scenes import generate_valid_scene

    return sum(summand_count(name) for name in generate_valid_scene(config.session.scene, config.session.seed, config).expected)


def this_machine() -> str:
    """The CPU's model name, which decides the physics' last digits."""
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


def table(episodes: list[Episode], tiers: list[str]) -> str:
    lines = [
        "| tier | system | success | false terminations | untied, not verified | still knotted | a knot untied | actions / episode | robot min / knot (successes) | wall s / episode | machine |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for tier in tiers:
        for system in SYSTEMS:
            runs = [e for e in episodes if e.tier == tier and e.system == system]
            if not runs:
                continue
            wins = [e for e in runs if e.success]
            per_knot = f"{sum(e.robot_minutes for e in wins) / sum(max(e.knots, 1) for e in wins):.1f}" if wins else "-"
            count = Counter(e.outcome for e in runs)
            lines.append(
                f"| {tier} | {system} | {len(wins)}/{len(runs)} | {count['false_termination']} | {count['unverified']} | "
                f"{count['not_untied']} | {_some_knot_untied(runs)} | {sum(e.actions for e in runs) / len(runs):.1f} | {per_knot} | "
                f"{sum(e.wall_seconds for e in runs) / len(runs):.0f} | {_machines(runs)} |"
            )
    return "\n".join(lines)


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
    lines = ["| tier | system | failures met (kind/code: times) | how unsuccessful episodes ended (session result: episodes) |", "| --- | --- | --- | --- |"]
    for tier in tiers:
        for system in SYSTEMS:
            runs = [e for e in episodes if e.tier == tier and e.system == system]
            if not runs:
                continue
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
    if not path.is_file():
        return []
    return [Episode(**json.loads(line)) for line in path.read_text().splitlines() if line.strip()]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tiers", nargs="+", default=["D1", "D2", "D3"])
    parser.add_argument("--episodes", type=int, default=15)
    parser.add_argument("--seeds", type=int, nargs="+", help="run these seeds instead of the first --episodes (to rerun some, or split a run across machines)")
    parser.add_argument("--systems", nargs="+", default=list(SYSTEMS), choices=list(SYSTEMS))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--max-minutes", type=float, default=15.0)
    parser.add_argument("--out", default="runs/benchmark-untangling")
    parser.add_argument("--results", default=str(RESULTS / "untangling.md"))
    parser.add_argument("--episodes-file", default=str(RESULTS / "untangling_episodes.jsonl"))
    parser.add_argument("--no-carry-over", action="store_true", help="run every episode, even one a lower cap already ended on its own")
    parser.add_argument("--report", action="store_true", help="run nothing; tabulate every episode in --episodes-file at this cap")
    parser.add_argument(
        "--recover", nargs="+", type=Path, metavar="SESSION",
        help="run nothing; add the episodes of these finished session folders that the file lacks (a run cut off before "
        "writing them), as run on this machine",
    )
    args = parser.parse_args()
    episodes_file = Path(args.episodes_file)
    if args.recover:
        _recover(args.recover, episodes_file)
        return
    failed = []  # episodes whose run raised, named with the error
    if not args.report:
        seeds = args.seeds or [FIRST_SEED + i for i in range(args.episodes)]
        wanted = {(s, t, seed) for t in args.tiers for seed in seeds for s in args.systems}
        known = _load(episodes_file)
        done = {(e.system, e.tier, e.seed) for e in known if e.max_minutes == args.max_minutes}
        if not args.no_carry_over:
            carried = carried_over(known, wanted - done, args.max_minutes, this_machine())
            _append(episodes_file, carried)
            done |= {(e.system, e.tier, e.seed) for e in carried}
            print(f"{len(carried)} episodes carried over from lower caps")
        # one system at a time, tiers interleaved, so a run cut short still covers every tier
        jobs = sorted(wanted - done, key=lambda job: (list(SYSTEMS).index(job[0]), job[2], job[1]))
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            futures = {pool.submit(run_episode, s, t, seed, args.out, args.max_minutes): (s, t, seed) for s, t, seed in jobs}
            for future in tqdm(as_completed(futures), total=len(futures), desc="episodes"):
                try:
                    episode = future.result()
                except Exception as error:  # one broken episode must not lose the rows of the others
                    system, tier, seed = futures[future]
                    failed.append(f"{system} {tier} seed {seed}: {type(error).__name__}: {error}")
                    tqdm.write(f"episode failed, not recorded: {failed[-1]}")
                    continue
                _append(episodes_file, [episode])
    episodes = sorted(
        (e for e in _load(episodes_file) if e.tier in args.tiers and e.max_minutes == args.max_minutes),
        key=lambda e: (e.tier, e.system, e.seed),
    )
    seeds = sorted({e.seed for e in episodes})
    present = [name for name in SYSTEMS if any(e.system == name for e in episodes)]
    systems = "\n".join(f"- {name}: {SYSTEMS[name][1]}" for name in present)
    legend = "\n".join(f"- {name}: {meaning}" for name, meaning in OUTCOMES.items())
    text = (
        f"Episodes: `{_command(args, present)}` (appends to {episodes_file.name}; "
        f"`--report` rebuilds this table from it). Seeds {seeds[0] if seeds else '-'}-{seeds[-1] if seeds else '-'}; "
        f"sessions capped at {args.max_minutes:g} session minutes (robot time + compute).{_carried_note(episodes)}\n\n"
        f"Systems:\n{systems}\n\n{table(episodes, args.tiers)}\n\nOutcomes:\n{legend}\n\n{failure_table(episodes, args.tiers)}\n"
    )
    Path(args.results).write_text(text)
    print(text)
    if failed:
        raise SystemExit(f"{len(failed)} episode(s) raised and were not recorded:\n" + "\n".join(failed))


def _recover(folders: list[Path], episodes_file: Path) -> None:
    known = {(e.system, e.tier, e.seed, e.max_minutes) for e in _load(episodes_file)}
    machine = this_machine()
    for folder in folders:
        if not (folder / "summary.json").is_file():
            print(f"{folder}: no summary.json (the session did not finish), skipped")
            continue
        episode = recovered_episode(folder, machine)
        key = (episode.system, episode.tier, episode.seed, episode.max_minutes)
        if key in known:
            print(f"{folder}: {episode.system} {episode.tier} seed {episode.seed} is already in {episodes_file.name}, skipped")
            continue
        _append(episodes_file, [episode])
        known.add(key)
        print(f"{folder}: recovered {episode.system} {episode.tier} seed {episode.seed} ({episode.outcome})")


def _carried_note(episodes: list[Episode]) -> str:
    carried = Counter((e.system, e.tier, e.carried_from_minutes) for e in episodes if e.carried_from_minutes is not None)
    if not carried:
        return ""
    parts = ", ".join(f"{system} {tier}: {n} (from {cap:g} min)" for (system, tier, cap), n in sorted(carried.items()))
    return f" Episodes that ended on their own under a lower cap are carried over, not rerun (see the script's docstring): {parts}."


def _command(args: argparse.Namespace, systems: list[str]) -> str:
    """The command that reproduces a report of `systems`, naming only what differs from the defaults."""
    words = [".venv/bin/python benchmarks/untangling.py", "--tiers", *args.tiers, "--episodes N"]
    if systems != list(SYSTEMS):
        words += ["--systems", *systems]
    words.append(f"--max-minutes {args.max_minutes:g}")
    results, root = Path(args.results).resolve(), RESULTS.parents[1]
    episodes = Path(args.episodes_file).resolve()
    for flag, path, default in (("--episodes-file", episodes, "untangling_episodes.jsonl"), ("--results", results, "untangling.md")):
        if path != RESULTS / default:
            words.append(f"{flag} {path.relative_to(root) if path.is_relative_to(root) else path}")
    return " ".join(words)


if __name__ == "__main__":
    main()
