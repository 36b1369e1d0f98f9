"""Soak: many consecutive sessions in one process, to show nothing piles up between them.

    .venv/bin/python benchmarks/soak.py --sessions 50 --max-minutes 0.5

Each session is a whole `app.session.run_session` (scene built, tree ticked, record written and
closed) on the next seed of a tier. Resident memory, open file descriptors, threads and child
processes are read from /proc before the first session and after each, so a leak shows as a
climb; the results file keeps the first and last figures and the largest.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.untangling import this_machine  # noqa: E402
from config import arguments  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


@dataclass(frozen=True)
class Resources:
    rss_mib: float
    open_files: int
    threads: int
    children: int


def resources() -> Resources:
    """This process's resident memory, open descriptors, threads and live child processes."""
    status = Path("/proc/self/status").read_text().splitlines()
    rss_kib = next(int(line.split()[1]) for line in status if line.startswith("VmRSS:"))
    return Resources(rss_kib / 1024.0, len(os.listdir("/proc/self/fd")), threading.active_count(), len(multiprocessing.active_children()))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=arguments.count, default=50)
    parser.add_argument("--tier", default="D1")
    parser.add_argument("--first-seed", type=arguments.seed, default=0)
    parser.add_argument("--max-minutes", type=arguments.minutes, default=0.5, help="session clock cap of each session")
    parser.add_argument("--out", type=arguments.output_folder, default="runs/benchmark-soak")
    parser.add_argument("--results", type=arguments.output_file, default=str(RESULTS / "soak.md"))
    args = parser.parse_args(argv)
    from app.session import run_session
    from config import load_config

    before = resources()
    samples, results, started = [], [], time.monotonic()
    for i in tqdm(range(args.sessions), desc="sessions", unit="session"):
        session = {
            "scene": args.tier,
            "seed": args.first_seed + i,
            "max_minutes": args.max_minutes,
            "snapshots": "none",
            "out_dir": str(args.out),
        }
        summary = run_session(load_config(overrides={"session": session}), printer=lambda *_: None)
        results.append(summary.result)
        samples.append(resources())
    after = samples[-1]
    rows = [("before the first session", before), ("after the first", samples[0]), ("after the last", after)]
    peak = Resources(*(max(getattr(s, f) for s in samples) for f in ("rss_mib", "open_files", "threads", "children")))
    table = "\n".join(
        f"| {label} | {r.rss_mib:.0f} | {r.open_files} | {r.threads} | {r.children} |" for label, r in [*rows, ("largest after any", peak)]
    )
    ended = ", ".join(f"{result}: {results.count(result)}" for result in sorted(set(results)))
    command = "python benchmarks/soak.py " + " ".join(sys.argv[1:] if argv is None else argv)
    text = (
        f"# Soak: {args.sessions} consecutive sessions in one process\n\n"
        f"Command: `{command}`; {args.tier} seeds {args.first_seed}-{args.first_seed + args.sessions - 1}, "
        f"{args.max_minutes:g} session minutes each; {time.monotonic() - started:.0f} s wall; machine: {this_machine()}.\n"
        f"Sessions ended: {ended}. Every session ran to its end in this one process.\n\n"
        "| when | resident memory (MiB) | open files | threads | child processes |\n|---|---|---|---|---|\n"
        f"{table}\n"
    )
    Path(args.results).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    sys.exit(main())
