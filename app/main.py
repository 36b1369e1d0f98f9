"""Run one session: `python app/main.py [--tree untangle] [--backend sim|yumi] [--scene D1 --seed 0] ...`.

Exit code 0 only when the session ends untangled (or, for other trees, succeeds), 1 otherwise, 2 on bad
input, 74 when the session record could not be written (a full disk: the session stops), 130 / 143
when stopped by SIGINT / SIGTERM (`app.stopping`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from config import ConfigError, load_config  # noqa: E402

EXIT_RECORD_FAILED = 74  # EX_IOERR of sysexits.h


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description="Run a cable untangling session (simulation by default).")
    parser.add_argument(
        "--tree",
        help="tree to run: untangle (ours, the default), handloom (the paper's flowchart alone), inspect, tie-knot, or a tree file path.xml",
    )
    parser.add_argument("--backend", choices=("sim", "yumi"), help="hardware backend (default: sim)")
    parser.add_argument("--scene", help="simulated scene tier, e.g. D1, D2, D3, C1, A2 (sim only)")
    parser.add_argument("--seed", type=int, help="scene and action seed")
    parser.add_argument("--config", type=Path, help="YAML file overriding config/defaults.yaml")
    parser.add_argument("--out", help="folder for session records (default: runs)")
    parser.add_argument("--max-minutes", type=float, help="session time limit on the session clock")
    parser.add_argument("--demonstration", help="demonstration file for the tie-knot tree (config/demonstrations/*.yaml)")
    parser.add_argument("--snapshots", choices=("every", "changes", "none"), help="when to print the tree")
    parser.add_argument("--step", action="store_true", help="tick once per key press")
    return parser.parse_args(argv)


def config_from_args(args: argparse.Namespace):
    session = {
        key: value
        for key, value in {
            "tree": args.tree,
            "backend": args.backend,
            "scene": args.scene,
            "seed": args.seed,
            "out_dir": args.out,
            "max_minutes": args.max_minutes,
            "snapshots": args.snapshots,
            "demonstration": args.demonstration,
        }.items()
        if value is not None
    }
    return load_config(args.config, overrides={"session": session} if session else None)


UNTANGLING_TREES = ("untangle", "handloom")  # trees whose success means "untangled"; another tree's means its own job is done


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        config = config_from_args(args)
    except ConfigError as error:
        print(f"configuration error: {error}", file=sys.stderr)
        return 2
    if args.scene is not None and config.session.backend != "sim":
        print(
            f"--scene {args.scene} picks a simulated scene; the {config.session.backend} cell's scene is what its camera sees",
            file=sys.stderr,
        )
        return 2
    from app.backends import SessionSetupError
    from app.session import RECORD_FAILED, run_session
    from app.stopping import StopRequests
    from behaviours.services import RecordWriteError
    from behaviours.trees import TREE_FACTORIES, create_tree, is_tree_file
    from behaviours.trees.from_xml import TreeFileError
    from manipulation.demonstration import DemonstrationError

    if not is_tree_file(config.session.tree) and config.session.tree not in TREE_FACTORIES:
        print(
            f"unknown tree {config.session.tree!r}: choose one of {', '.join(sorted(TREE_FACTORIES))}, or a tree file (.xml)",
            file=sys.stderr,
        )
        return 2
    try:
        create_tree(config.session.tree, config)  # a bad tree or demonstration file stops here, before any record or motion
    except TreeFileError as error:
        print(f"tree file error: {error}", file=sys.stderr)
        return 2
    except DemonstrationError as error:
        print(f"demonstration file error: {error}", file=sys.stderr)
        return 2

    stops = StopRequests()
    stops.install()
    try:
        summary = run_session(config, step_mode=args.step)
    except SessionSetupError as error:
        print(f"session could not start: {error}", file=sys.stderr)
        return 2
    except RecordWriteError as error:  # the record could not even be opened: nothing moved
        print(f"session could not start: its record could not be written: {error}", file=sys.stderr)
        return EXIT_RECORD_FAILED
    except KeyboardInterrupt:  # before the session's record was open: nothing to finish
        return stops.exit_code or 130
    untangling = config.session.tree in UNTANGLING_TREES
    print(
        f"\nresult: {summary.result} | {'untangled' if untangling else 'tree succeeded'}: {summary.tree_succeeded} | "
        f"{_ground_truth(summary, untangling)} | actions: {len(summary.actions)} | robot {summary.robot_seconds / 60:.1f} min "
        f"| wall {summary.wall_seconds:.0f} s\nrecord: {summary.folder}"
    )
    if summary.result == RECORD_FAILED:
        print(f"session stopped: its record could not be written: {summary.failure_message}", file=sys.stderr)
        return EXIT_RECORD_FAILED
    if stops.exit_code is not None:
        return stops.exit_code
    return 0 if summary.tree_succeeded else 1


def _ground_truth(summary, untangling: bool) -> str:
    """What the simulator says is there: unknotted or not for an untangling tree, each cable's knot for the others."""
    if summary.ground_truth_closures is None:
        return "ground truth: none (a real cell)"
    if untangling:
        return f"ground truth unknotted: {summary.ground_truth_unknotted}"
    return "ground truth knots: " + ", ".join(knot or "unnamed" for knot in summary.ground_truth_closures)


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    sys.exit(main())
