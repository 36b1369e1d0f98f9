"""One session: build the backend and services, tick the chosen tree, record everything, summarise."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import py_trees
from py_trees.common import Status

from app.backends import Backend, make_backend
from app.record import SessionRecord
from app.wiring import make_services
from behaviours import keys
from behaviours.display import ascii_snapshot, render_tree_picture
from behaviours.failures import FailureKind, FailureReason
from behaviours.services import RecordWriteError
from behaviours.ticking import tick_until_done
from behaviours.trees import create_tree, is_tree_file
from config import AppConfig

RECORD_FAILED = "record/write_failed"  # the result of a session whose record could not be written


@dataclass(frozen=True)
class SessionSummary:
    tree_succeeded: bool  # what the tree concluded (untangling trees: untangled; tie-knot: the demonstrated knot named; inspect: every cable at its adapter)
    ground_truth_unknotted: bool | None  # from the simulator's 3D state; None on the real robot
    ground_truth_closures: list | None  # each cable's knot type at the end ("0_1", "6_3", "3_1#6_3"; None if unnamed)
    result: str  # "success" or the typed failure reason "kind/code"
    failure_message: str | None
    actions: list
    cycles: int
    robot_seconds: float
    session_seconds: float  # robot seconds plus compute as the session clock charged it
    compute_clock: str  # "modelled" (a fixed cost per call, config compute_costs) or "measured" (wall time)
    charged_compute_seconds: float
    measured_compute_seconds: float  # what the same calls took here, whichever clock charged them
    wall_seconds: float
    tree: str
    backend: str
    scene: str | None
    seed: int
    folder: str


def run_session(config: AppConfig, *, step_mode: bool = False, printer=print, backend: Backend | None = None) -> SessionSummary:
    """Run `config.session`'s tree to its end; `backend` replaces the one the config names (a prepared world)."""
    session = config.session
    tree_label = Path(session.tree).stem if is_tree_file(session.tree) else session.tree  # a tree file by its name, not its path
    label = f"{tree_label}_{session.backend}_{session.scene}_s{session.seed}"
    started = time.monotonic()
    backend = backend or make_backend(config, printer=printer)  # a SessionSetupError here leaves no record behind
    keys.reset_blackboard()
    root = create_tree(session.tree, config)  # so does a tree or demonstration file that cannot be built
    record = SessionRecord.create(session.out_dir, label)
    record.write_json("config.json", asdict(config))
    printer(f"session record: {record.folder}")
    services = make_services(config, backend, record)
    tree = py_trees.trees.BehaviourTree(root)
    snapshots = _Snapshots(session.snapshots, record, printer)
    tree.visitors.append(snapshots.visitor)
    record.event("session_start", tree=session.tree, backend=session.backend, scene=session.scene, seed=session.seed)
    try:
        tree.setup(services=services)
        status = tick_until_done(
            tree,
            period_s=0.02,
            after_tick=snapshots.after_tick,
            before_tick=_wait_for_key if step_mode else None,
        )
    except KeyboardInterrupt as stop:  # the tree was stopped on the way out: the running move is cancelled
        status = Status.FAILURE
        reason = FailureReason(FailureKind.CANCELLED, "interrupted", str(stop) or "stopped by the user", "session")
        py_trees.blackboard.Blackboard.set(keys.FAILURE, reason)
        record.event("failure", **reason.to_json())
    except RecordWriteError as error:  # stopped as for Ctrl-C; whatever of the record can still be written is
        status = Status.FAILURE
        py_trees.blackboard.Blackboard.set(keys.FAILURE, FailureReason(FailureKind.RECORD, "write_failed", str(error), "session"))
        printer(f"session stopped: {error}")
    finally:
        services.close()
    summary = _summarise(config, backend, services, record, status, started)
    try:
        record.save_picture("tree.png", render_tree_picture(tree.root))
        record.write_json("summary.json", asdict(summary))
        record.event("session_end", **{k: v for k, v in asdict(summary).items() if k != "actions"})
        record.close()
    except RecordWriteError as error:
        if summary.result != RECORD_FAILED:  # a session whose end is not on disk failed to record, whatever it did
            printer(f"the session's end could not be recorded: {error}")
            summary = dataclasses.replace(summary, tree_succeeded=False, result=RECORD_FAILED, failure_message=str(error))
    finally:
        backend.close()
    return summary


class _Snapshots:
    """Prints the tree when it changes (or every tick), always keeping it in the record."""

    def __init__(self, mode: str, record: SessionRecord, printer):
        self.mode, self.record, self.printer = mode, record, printer
        self.visitor = py_trees.visitors.SnapshotVisitor()
        self.ticks = 0
        self.last_progress = ""

    def after_tick(self, tree: py_trees.trees.BehaviourTree) -> None:
        self.ticks += 1
        if not (self.visitor.changed or self.ticks == 1 or self.mode == "every"):
            return
        text = ascii_snapshot(tree, self.visitor)
        self.record.snapshot(text, self.ticks)
        if self.mode != "none":
            self.printer(f"\n--- tick {self.ticks} ---\n{text}")
        progress = _progress_line()
        if progress != self.last_progress:
            self.printer(progress)
            self.last_progress = progress


def _progress_line() -> str:
    board = py_trees.blackboard.Blackboard
    actions = board.get(keys.ACTIONS)
    last = f"{actions[-1]['primitive']} ({'ok' if actions[-1]['ok'] else actions[-1]['reason']})" if actions else "none"
    seen = str(board.get(keys.STATE).crossing_count) if board.exists(keys.STATE) else "-"
    return f"[cycle {board.get(keys.CYCLE)}] last action: {last} | crossings seen: {seen}"


def _wait_for_key() -> None:
    try:
        answer = input("press Enter to tick, q then Enter to stop: ")
    except EOFError:  # Ctrl-D, or piped input that ran out: no key will come, so stop as for q
        raise KeyboardInterrupt("the step-mode input ended") from None
    if answer.strip().lower() == "q":
        raise KeyboardInterrupt


def _summarise(config, backend: Backend, services, record, status, started) -> SessionSummary:
    board = py_trees.blackboard.Blackboard
    succeeded = status == Status.SUCCESS  # an untangling tree succeeds only once `Untangled?` holds
    failure = board.get(keys.FAILURE) if board.exists(keys.FAILURE) else None
    if succeeded:
        result, message = "success", None
    elif failure is not None:
        result, message = f"{failure.kind.value}/{failure.code}", failure.message
    else:
        result, message = "failure/unknown", "the tree ended without a recorded reason"
    truth = backend.ground_truth()
    return SessionSummary(
        tree_succeeded=succeeded,
        ground_truth_unknotted=None if truth is None else truth.unknotted,
        ground_truth_closures=None if truth is None else list(truth.closures),
        result=result,
        failure_message=message,
        actions=list(board.get(keys.ACTIONS)),
        cycles=int(board.get(keys.CYCLE)),
        robot_seconds=float(services.robot.robot_seconds),
        session_seconds=float(services.clock.seconds),
        compute_clock=config.session.compute_clock,
        charged_compute_seconds=float(services.clock.compute_seconds),
        measured_compute_seconds=float(services.clock.measured_compute_seconds),
        wall_seconds=float(time.monotonic() - started),
        tree=config.session.tree,
        backend=config.session.backend,
        scene=config.session.scene if config.session.backend == "sim" else None,
        seed=int(config.session.seed),
        folder=str(record.folder),
    )
