"""Does a change leave the robot's decisions as they were? Seeded sessions of two code trees, action by action.

    git worktree add /tmp/before <commit>
    .venv/bin/python benchmarks/same_decisions.py run --repo /tmp/before --out before.jsonl --jobs D1:2000 D2:2000 ...
    .venv/bin/python benchmarks/same_decisions.py run --repo . --config config/presets/baseline.yaml --out after.jsonl ...
    .venv/bin/python benchmarks/same_decisions.py compare before.jsonl after.jsonl

`run` records, per episode (tier:seed), every action's primitive, outcome and plan parameters
(where it grasped, how far it pulled). `compare` walks two such files episode by episode: the
same plans in the same order, up to the shorter of the two sessions (a session capped on the
session clock stops after as many actions as its compute time allows, which load changes). `--set`
takes config overrides as JSON, for settings the two trees spell differently (an old commit's
flags). A session's course depends on the CPU, so run both sides on one machine; the knot
invariants' wall-clock limit is the other way load reaches a course, so raise it for both
(`{"perception": {"topology_time_limit_s": 60}}`).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from tqdm import tqdm

PLAN_TOLERANCE = 1e-9  # plan parameters are floats from the same arithmetic: equal, not close


def run_episode(repo: str, config_file: str | None, overrides: dict, tier: str, seed: int, out_dir: str) -> dict:
    """One seeded session of the code tree at `repo`, in this process (a fresh one per episode)."""
    sys.path.insert(0, repo)
    os.chdir(repo)
    import torch

    torch.set_num_threads(1)
    from app.session import run_session
    from config import load_config

    session = {**overrides.get("session", {}), "scene": tier, "seed": seed, "out_dir": out_dir, "snapshots": "none"}
    config = load_config(Path(config_file).resolve() if config_file else None, overrides={**overrides, "session": session})
    summary = run_session(config, printer=lambda *_: None)
    actions = [{key: action.get(key) for key in ("primitive", "behaviour", "ok", "reason", "plan")} for action in summary.actions]
    return {"tier": tier, "seed": seed, "result": summary.result, "session_seconds": summary.session_seconds, "actions": actions}


def same_plan(a, b) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same_plan(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(same_plan(x, y) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return isinstance(a, int | float) and isinstance(b, int | float) and abs(a - b) <= PLAN_TOLERANCE
    return a == b


def compare(before: dict, after: dict) -> tuple[int, int | None, list[str]]:
    """(actions compared, index of the first that differs or None, renames): same outcome and plan.

    A record may name the same move otherwise after a change (an old tree recorded its seeking
    exposure as a perturbation); such renames are listed, not counted as different.
    """
    shared = min(len(before["actions"]), len(after["actions"]))
    renames = []
    for index in range(shared):
        a, b = before["actions"][index], after["actions"][index]
        if (a["ok"], a["reason"]) != (b["ok"], b["reason"]) or not same_plan(a["plan"], b["plan"]):
            return shared, index, renames
        if a["primitive"] != b["primitive"]:
            renames.append(f"{a['primitive']} -> {b['primitive']} ({b['behaviour']})")
    return shared, None, renames


def _load(path: Path) -> dict:
    return {(e["tier"], e["seed"]): e for e in map(json.loads, path.read_text().splitlines()) if "actions" in e} if path.is_file() else {}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="run seeded sessions of one code tree")
    run.add_argument("--repo", type=Path, default=Path(__file__).resolve().parents[1])
    run.add_argument("--config", help="a config file (a preset) for every session")
    run.add_argument("--set", default="{}", help="config overrides as JSON")
    run.add_argument("--jobs", nargs="+", required=True, help="episodes as TIER:SEED")
    run.add_argument("--out", type=Path, required=True, help="JSON lines, one per episode, appended as each ends")
    run.add_argument("--records", default="runs/same-decisions", help="session records")
    run.add_argument("--workers", type=int, default=1)
    both = commands.add_parser("compare", help="compare two files of `run`")
    both.add_argument("before", type=Path)
    both.add_argument("after", type=Path, nargs="+", help="one or more files of one code tree's episodes")
    args = parser.parse_args()
    if args.command == "compare":
        before, after = _load(args.before), {key: e for path in args.after for key, e in _load(path).items()}
        print("| episode | actions before | after | compared | first different action | renamed | result before | after |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- |")
        for key in sorted(before.keys() & after.keys()):
            shared, differs, renames = compare(before[key], after[key])
            first = "-" if differs is None else differs + 1
            renamed = ", ".join(f"{name}: {n}" for name, n in Counter(renames).items()) or "-"
            counts = f"{len(before[key]['actions'])} | {len(after[key]['actions'])}"
            results = f"{before[key]['result']} | {after[key]['result']}"
            print(f"| {key[0]} {key[1]} | {counts} | {shared} | {first} | {renamed} | {results} |")
        return
    try:
        overrides = json.loads(args.set)
    except json.JSONDecodeError as error:
        parser.error(f"--set is not JSON: {error}")
    jobs = [(tier, int(seed)) for tier, seed in (job.split(":") for job in args.jobs)]
    jobs = [job for job in jobs if job not in _load(args.out)]
    records = str(Path(args.records).resolve())
    with ProcessPoolExecutor(args.workers, max_tasks_per_child=1) as pool:
        futures = {pool.submit(run_episode, str(args.repo.resolve()), args.config, overrides, *job, records): job for job in jobs}
        for future in tqdm(as_completed(futures), total=len(futures), desc="episodes"):
            tier, seed = futures[future]
            try:
                row = future.result()
            except Exception as error:  # recorded, so a rerun knows it and the others go on
                row = {"tier": tier, "seed": seed, "error": repr(error)}
            with args.out.open("a") as out:
                out.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
