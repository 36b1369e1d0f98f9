"""Fault benchmark: untangling sessions with one injected fault type at a time, beside fault-free ones.

    .venv/bin/python benchmarks/faults.py --tiers D1 D2 --seeds 2000 2001 2002 --workers 2
    .venv/bin/python benchmarks/faults.py ... --address auto     # on a running Ray cluster

A fault type F runs as the preset `config/presets/faults/F.yaml`, which sets that one rate (a
realistic one; the report lists each); `none` runs the shipped defaults, fault-free. Episodes run as
Ray tasks (`benchmarks/sweep.py`: a local Ray of --workers CPUs, or a cluster with --address); each
task runs `benchmarks/untangling.py`'s `run_episode` in a process of its own, so an episode that
raises or dies counts as crashed, and one still running after --hang-minutes of wall time is killed and
counts as hung; neither stops the others. Each episode is appended to --results-dir's
faults_episodes.jsonl as it ends (with the faults the session record says were injected), and a
rerun skips those already there; faults.md (the table, the command and the machines) is rebuilt
from that file, and `--report` rebuilds it without running anything (after a sweep was stopped).
Session records go to --out/<fault>/<tier>_s<seed>/.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import presets  # noqa: E402
from benchmarks.report import paired_counts, rate_with_interval  # noqa: E402
from benchmarks.sweep import JobError, run_sweep  # noqa: E402
from benchmarks.untangling import run_episode, this_machine  # noqa: E402
from config import arguments  # noqa: E402
from hardware.sim.scenes.tiers import TIERS  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
FAULT_PRESETS = presets.PRESETS / "faults"
FAULT_FREE = "none"


@dataclass(frozen=True)
class FaultEpisode:
    fault: str  # a fault type (its preset's name) or "none"
    rate: float | None  # the injected rate, None for fault-free
    tier: str
    seed: int
    max_minutes: float
    status: str  # "ended", "crashed" (raised or died) or "hung" (killed after --hang-minutes)
    episode: dict | None  # benchmarks.untangling.Episode as a dict, for an ended episode
    injected: dict  # fault type -> times the session record says it was injected
    error: str | None
    wall_seconds: float
    machine: str

    @property
    def key(self) -> tuple:
        return (self.fault, self.tier, self.seed, self.max_minutes)


def fault_types() -> list[str]:
    return sorted(path.stem for path in FAULT_PRESETS.glob("*.yaml"))


def system(fault: str) -> str:
    """The preset name `untangling.run_episode` runs for `fault`."""
    return presets.DEFAULT if fault == FAULT_FREE else f"faults/{fault}"


def rate(fault: str) -> float | None:
    if fault == FAULT_FREE:
        return None
    return float(yaml.safe_load((FAULT_PRESETS / f"{fault}.yaml").read_text())["faults"][fault])


def episode_folder(out: Path, fault: str, tier: str, seed: int) -> Path:
    return out / fault / f"{tier}_s{seed}"


def run_one(fault: str, tier: str, seed: int, out: Path, max_minutes: float) -> dict:
    """In the episode's own process: the session, and the faults its record shows injected."""
    folder = episode_folder(out, fault, tier, seed)
    episode = run_episode(system(fault), tier, seed, str(folder), max_minutes)
    record = max((folder / system(fault)).iterdir(), key=lambda path: path.stat().st_mtime)
    injected = Counter()
    for line in (record / "events.jsonl").read_text().splitlines():
        event = json.loads(line)
        if event["type"] == "fault_injected":
            injected[event["fault"]] += 1
    return {"episode": asdict(episode), "injected": dict(injected)}


def run_in_process(fault: str, tier: str, seed: int, out: Path, max_minutes: float, hang_s: float) -> FaultEpisode:
    command = [
        sys.executable,
        str(Path(__file__).resolve()),
        "--one",
        fault,
        tier,
        str(seed),
        "--out",
        str(out),
        "--max-minutes",
        str(max_minutes),
    ]
    started = time.monotonic()
    status, episode, injected, error = "ended", None, {}, None
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=hang_s)
    except subprocess.TimeoutExpired:
        status, error = "hung", f"still running after {hang_s / 60:g} minutes of wall time; killed"
    else:
        if done.returncode != 0:
            status, error = "crashed", f"exit {done.returncode}: {done.stderr.strip()[-2000:]}"
        else:
            result = json.loads(done.stdout.strip().splitlines()[-1])
            episode, injected = result["episode"], result["injected"]
    return FaultEpisode(
        fault, rate(fault), tier, seed, max_minutes, status, episode, injected, error, time.monotonic() - started, this_machine()
    )


def load(path: Path) -> list[FaultEpisode]:
    if not path.is_file():
        return []
    return [FaultEpisode(**json.loads(line)) for line in path.read_text().splitlines() if line.strip()]


def table(episodes: list[FaultEpisode], tiers: list[str], faults: list[str]) -> str:
    """One row a tier and fault type; a fault's success is set beside the fault-free sessions of its own seeds."""
    lines = [
        "| tier | fault | rate | success (95 % interval) | fault-free, same seeds | points from fault-free | paired: only fault-free / only with fault "
        "| false terminations | crashed | hung | injected / episode | sessions that met it: untangled (fault-free, same seeds) "
        "| failures met (kind/code: times) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for tier in tiers:
        free = {e.seed: e for e in episodes if e.tier == tier and e.fault == FAULT_FREE}
        for fault in faults:
            runs = [e for e in episodes if e.tier == tier and e.fault == fault]
            if not runs:
                continue
            status = Counter(e.status for e in runs)
            met: Counter = Counter()
            for e in runs:
                met.update(e.episode["failures"] if e.episode else {})
            injected = sum(sum(e.injected.values()) for e in runs) / len(runs)
            lines.append(
                f"| {tier} | {fault} | {'-' if runs[0].rate is None else f'{runs[0].rate:g}'} | {_rate(runs)} | "
                f"{_beside_fault_free(runs, free) if fault != FAULT_FREE else '- | - | -'} | {_outcomes(runs, 'false_termination')} | "
                f"{status['crashed']} | {status['hung']} | {injected:.1f} | {_where_met(runs, free) if fault != FAULT_FREE else '-'} | "
                f"{', '.join(f'{k}: {v}' for k, v in met.most_common()) or '-'} |"
            )
    return "\n".join(lines)


def _ended_with(e: FaultEpisode, outcome: str) -> bool:
    return e.status == "ended" and e.episode["outcome"] == outcome


def _succeeded(e: FaultEpisode) -> bool:
    return _ended_with(e, "success")


def _outcomes(runs: list[FaultEpisode], outcome: str) -> int:
    return sum(_ended_with(e, outcome) for e in runs)


def _rate(runs: list[FaultEpisode]) -> str:
    return rate_with_interval(sum(map(_succeeded, runs)), len(runs))


def _where_met(runs: list[FaultEpisode], free: dict[int, FaultEpisode]) -> str:
    """At a realistic rate many sessions never meet their fault; what the fault did shows on those that did."""
    met = [e for e in runs if sum(e.injected.values())]
    if not met:
        return "0"
    beside = [free[e.seed] for e in met if e.seed in free]
    fault_free = f"{sum(map(_succeeded, beside))}/{len(beside)}" if beside else "-"
    return f"{len(met)}: {sum(map(_succeeded, met))}/{len(met)} ({fault_free})"


def _beside_fault_free(runs: list[FaultEpisode], free: dict[int, FaultEpisode]) -> str:
    """Three cells: the fault-free rate on the seeds both ran, the difference in points, and the paired count."""
    with_fault = {e.seed: _succeeded(e) for e in runs if e.seed in free}
    if not with_fault:
        return "- | - | -"
    without = {seed: _succeeded(free[seed]) for seed in with_fault}
    only_free, only_fault, _, _ = paired_counts(without, with_fault)
    points = 100 * (sum(with_fault.values()) - sum(without.values())) / len(with_fault)
    return f"{rate_with_interval(sum(without.values()), len(without))} | {points:+.0f} | {only_free} / {only_fault}"


def how_it_ran(episodes: list[FaultEpisode], command: str) -> str:
    machines = Counter(e.machine for e in episodes)
    codes = Counter((e.episode or {}).get("code") or "not recorded" for e in episodes)
    return (
        f"Command: `{command}`. Machines: {', '.join(f'{m} ({n} episodes)' for m, n in machines.most_common()) or '-'}. "
        f"Code (the commit each episode ran at): {', '.join(f'{c} ({n})' for c, n in codes.most_common()) or '-'}. "
        f"Episodes: {len(episodes)}; the session cap, success and the outcomes are those of `benchmarks/untangling.py`. "
        "A session's course depends on the CPU (README), so compare a fault's row with the fault-free one of the same machine.\n"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tiers", nargs="+", choices=TIERS, default=["D1", "D2"])
    parser.add_argument("--seeds", type=arguments.seed, nargs="+", help="the scenes' seeds (the untangling benchmark's start at 2000)")
    parser.add_argument("--faults", nargs="+", choices=[FAULT_FREE, *fault_types()], default=[FAULT_FREE, *fault_types()])
    parser.add_argument("--workers", type=arguments.count, default=2, help="CPUs of the local Ray (one episode each)")
    parser.add_argument("--address", help="a running Ray cluster to run on instead (e.g. auto, or ray://HEAD:10001)")
    parser.add_argument("--max-minutes", type=arguments.minutes, default=15.0, help="each session's cap on the session clock")
    parser.add_argument(
        "--hang-minutes", type=arguments.wall_minutes, default=60.0, help="wall time after which an episode counts as hung and is killed"
    )
    parser.add_argument("--out", type=arguments.output_folder, default=Path("runs/benchmark-faults"))
    parser.add_argument("--results-dir", type=arguments.output_folder, default=RESULTS, help="where faults_episodes.jsonl and faults.md go")
    parser.add_argument("--report", action="store_true", help="run nothing; rebuild faults.md from the episodes recorded at this cap")
    parser.add_argument("--one", nargs=3, metavar=("FAULT", "TIER", "SEED"), help=argparse.SUPPRESS)  # one episode, in its own process
    args = parser.parse_args(argv)
    if args.one:
        fault, tier, seed = args.one
        print(json.dumps(run_one(fault, tier, int(seed), args.out, args.max_minutes)))
        return
    if not args.seeds and not args.report:
        parser.error("--seeds is required: the scenes to run")
    args.results_dir.mkdir(parents=True, exist_ok=True)
    episodes_file = args.results_dir / "faults_episodes.jsonl"
    if not args.report:
        run(args, episodes_file)
    episodes = [e for e in load(episodes_file) if e.tier in args.tiers and e.max_minutes == args.max_minutes]
    text = report(episodes, args.tiers, args.max_minutes, args.hang_minutes)
    (args.results_dir / "faults.md").write_text(text)
    print(text)


def run(args: argparse.Namespace, episodes_file: Path) -> None:
    """Every episode of the arguments' seeds, tiers and faults not yet in `episodes_file`, appended as each ends."""
    done = {e.key for e in load(episodes_file)}
    jobs = [
        (fault, tier, seed)
        for seed in args.seeds
        for tier in args.tiers
        for fault in args.faults
        if (fault, tier, seed, args.max_minutes) not in done
    ]
    print(f"{len(jobs)} episodes to run ({len(args.seeds) * len(args.tiers) * len(args.faults) - len(jobs)} already in {episodes_file})")
    calls = [(*job, args.out, args.max_minutes, 60.0 * args.hang_minutes) for job in jobs]
    for (fault, tier, seed, *_), episode in run_sweep(run_in_process, calls, workers=args.workers, address=args.address, desc="episodes"):
        if isinstance(episode, JobError):  # the task itself failed twice (its Ray worker died), not the episode's process
            episode = FaultEpisode(
                fault, rate(fault), tier, seed, args.max_minutes, "crashed", None, {}, episode.message, 0.0, this_machine()
            )
        with episodes_file.open("a") as out:
            out.write(json.dumps(asdict(episode)) + "\n")
        outcome = episode.episode["outcome"] if episode.episode else episode.error
        print(f"{episode.fault} {episode.tier} seed {episode.seed}: {episode.status} ({outcome})", flush=True)


def report(episodes: list[FaultEpisode], tiers: list[str], max_minutes: float, hang_minutes: float) -> str:
    """faults.md: the table, and the command that reproduces it (a rerun of it adds any episode not yet recorded)."""
    faults = [f for f in [FAULT_FREE, *fault_types()] if any(e.fault == f for e in episodes)]
    seeds = sorted({e.seed for e in episodes})
    ran = [t for t in tiers if any(e.tier == t for e in episodes)]
    command = f"benchmarks/faults.py --tiers {' '.join(ran)} --seeds {' '.join(map(str, seeds))} --max-minutes {max_minutes:g}"
    missing = len(ran) * len(seeds) * len(faults) - len({e.key for e in episodes})
    return (
        f"Untangling with one injected fault type at a time (`config/presets/faults/<fault>.yaml`, the rate beside it), "
        f"beside fault-free sessions on the same seeds ({', '.join(map(str, seeds))}); sessions capped at {max_minutes:g} "
        f"session minutes. Crashed: the episode raised or its process died; hung: killed after {hang_minutes:g} wall "
        f"minutes. Paired: seeds untangled only without the fault / only with it. At these rates many sessions never meet "
        f"their fault; the sessions that met it (the record shows it injected at least once) are counted apart, with how "
        f"many of them untangled and how many of the fault-free sessions of the same seeds did.\n\n{table(episodes, tiers, faults)}\n\n"
        f"{how_it_ran(episodes, f'.venv/bin/python {command}')}"
        + (
            f"Not yet run: {missing} episode{'s' if missing != 1 else ''} of these tiers, seeds and faults; the command above adds them.\n"
            if missing
            else ""
        )
    )


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
