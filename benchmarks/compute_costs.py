"""The modelled clock's cost table: what each perception and planning call takes, measured.

    .venv/bin/python benchmarks/compute_costs.py --tiers D1 D2 D3 --seeds 2000 2001 --max-minutes 4

Runs untangling sessions on the measured clock (`session.compute_clock: measured`), reads every
"compute" event of their records, and fits the table `config/defaults.yaml` keeps under
`compute_costs`: the median of each call, and for an estimate a fixed part plus a part per traced
step (least squares). Run it on an otherwise idle machine, one session at a time: the table is
what an idle core takes, and the results file records the load average seen beside each session.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.record import read_events  # noqa: E402
from behaviours.services import COMPUTE_CALLS  # noqa: E402
from benchmarks import presets  # noqa: E402
from benchmarks.untangling import this_machine  # noqa: E402
from config import arguments  # noqa: E402
from hardware.sim.scenes.tiers import TIERS  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def measure_session(tier: str, seed: int, out_dir: Path, max_minutes: float) -> tuple[list[dict], float]:
    """The compute events of one measured session, and the 1-minute load average at its end."""
    from app.session import run_session

    session = {
        "scene": tier,
        "seed": seed,
        "out_dir": str(out_dir),
        "snapshots": "none",
        "max_minutes": max_minutes,
        "compute_clock": "measured",
    }
    summary = run_session(presets.load(presets.DEFAULT, overrides={"session": session}), printer=lambda *_: None)
    events = [e for e in read_events(Path(summary.folder)) if e["type"] == "compute"]
    return events, os.getloadavg()[0]


def fit_costs(events: list[dict], measure: str = "measured_s") -> dict[str, float]:
    """The `compute_costs` table from measured calls by `measure` (wall "measured_s" or the thread's "cpu_s").

    ValueError when a call was never seen.
    """
    by_call = {call: [e for e in events if e["call"] == call] for call in COMPUTE_CALLS}
    missing = [call for call, seen in by_call.items() if not seen]
    if missing:
        raise ValueError(f"no measured {', '.join(missing)} call: run more or longer sessions")
    table = {f"{call}_s": float(np.median([e[measure] for e in by_call[call]])) for call in COMPUTE_CALLS if call != "estimate"}
    steps = np.array([e["trace_steps"] for e in by_call["estimate"]], float)
    seconds = np.array([e[measure] for e in by_call["estimate"]], float)
    design = np.column_stack([np.ones_like(steps), steps])
    (fixed_s, per_step_s), *_ = np.linalg.lstsq(design, seconds, rcond=None)
    table["estimate_s"] = max(float(fixed_s), 0.0)
    table["estimate_per_trace_step_s"] = max(float(per_step_s), 0.0)
    return table


def report(wall: dict[str, float], cpu: dict[str, float], events: list[dict], loads: list[float] | None, command: str) -> str:
    """Both fits: wall time is the table on an idle machine; the compute thread's CPU time is near it on a busy one."""
    counts = {call: sum(e["call"] == call for e in events) for call in COMPUTE_CALLS}
    rows = "\n".join(f"| `{key}` | {wall[key]:.4f} | {cpu[key]:.4f} |" for key in wall)
    idle = loads is not None and max(loads) <= (os.cpu_count() or 1)
    seen = "not recorded (fitted from existing records)" if loads is None else ", ".join(f"{load:.1f}" for load in loads)
    return (
        "# Compute cost table of the modelled clock\n\n"
        f"Command: `{command}`\n\nMachine: {this_machine()} ({os.cpu_count()} cores); 1-minute load average at the end of each "
        f"session: {seen}. Calls measured: "
        f"{', '.join(f'{call} {count}' for call, count in counts.items())}.\n\n"
        "Wall: the calls' wall time. CPU: the compute thread's CPU time, which load inflates far less but which leaves "
        "out the knot invariants' worker processes. `config/defaults.yaml` takes the "
        f"{'wall' if idle else 'CPU'} column: the load average {'stayed within' if idle else 'went above'} the core count.\n\n"
        "| cost | wall s | CPU s |\n|---|---|---|\n"
        f"{rows}\n"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tiers", nargs="+", choices=TIERS, default=["D1", "D2", "D3"])
    parser.add_argument("--seeds", nargs="+", type=arguments.seed, default=[2000, 2001])
    parser.add_argument("--max-minutes", type=arguments.minutes, default=4.0, help="session clock cap of each measured session")
    parser.add_argument("--out", type=arguments.output_folder, default="runs/benchmark-compute-costs")
    parser.add_argument("--results", type=arguments.output_file, default=str(RESULTS / "compute_costs.md"))
    parser.add_argument("--report", action="store_true", help="run nothing; fit the records already under --out")
    args = parser.parse_args(argv)
    events, loads = [], None if args.report else []
    if args.report:
        events = [e for folder in sorted(Path(args.out).iterdir()) for e in read_events(folder) if e["type"] == "compute"]
    jobs = [] if args.report else [(tier, seed) for tier in args.tiers for seed in args.seeds]
    for tier, seed in tqdm(jobs, desc="measured sessions", unit="session"):
        session_events, load = measure_session(tier, seed, Path(args.out), args.max_minutes)
        events += session_events
        loads.append(load)
    try:
        wall, cpu = fit_costs(events, "measured_s"), fit_costs(events, "cpu_s")
    except ValueError as error:
        print(f"compute_costs: {error}", file=sys.stderr)
        return 1
    command = "python benchmarks/compute_costs.py " + " ".join(sys.argv[1:] if argv is None else argv)
    Path(args.results).write_text(report(wall, cpu, events, loads, command))
    print("compute_costs (wall / CPU):\n" + "\n".join(f"  {key}: {wall[key]:.4f} / {cpu[key]:.4f}" for key in wall))
    return 0


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    sys.exit(main())
