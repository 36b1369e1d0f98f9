"""A session's record on disk: everything the robot saw, believed and did, written as it happens.

Layout of one session folder:
  events.jsonl      one JSON object per line, flushed at once (a crash keeps every earlier event)
  config.json       the configuration the session ran with
  observations/     NNN.png (greyscale) and NNN_depth_mm.png (16-bit depth) per capture
  overlays/         NNN.png: the trace of that cycle over the image, violet -> red, crossings marked
  snapshots.txt     the tree's ASCII snapshots
  tree.png          a picture of the tree with the final statuses
  summary.json      what the session concluded (see `app.session.SessionSummary`)
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import errno
import json
import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from behaviours.services import RecordWriteError
from hardware.interfaces import Observation


class SessionRecord:
    """Every write either lands or raises `RecordWriteError` naming the file and why (a full disk is never ignored)."""

    def __init__(self, folder: Path):
        self.folder = folder
        with _writing(folder):
            for sub in ("observations", "overlays"):
                (folder / sub).mkdir(parents=True, exist_ok=True)
            self._events = open(folder / "events.jsonl", "a", buffering=1)
            self._snapshots = open(folder / "snapshots.txt", "a", buffering=1)
        self._started = time.monotonic()
        self._captures = 0
        self._overlays = 0

    @classmethod
    def create(cls, out_dir: str | Path, label: str) -> SessionRecord:
        """A new folder `<out_dir>/<UTC time>_<label>`, never reusing one that exists."""
        stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
        base = Path(out_dir) / f"{stamp}_{label}"
        folder, n = base, 1
        while folder.exists():
            folder, n = base.with_name(f"{base.name}-{n}"), n + 1
        return cls(folder)

    def event(self, event_type: str, **fields) -> None:
        entry = {"t_wall_s": round(time.monotonic() - self._started, 4), "type": event_type, **fields}
        with _writing(self.folder / "events.jsonl"):
            self._events.write(json.dumps(entry, default=_jsonable) + "\n")

    def snapshot(self, text: str, tick: int) -> None:
        with _writing(self.folder / "snapshots.txt"):
            self._snapshots.write(f"--- tick {tick} ---\n{text}\n")

    def save_observation(self, observation: Observation) -> None:
        self._captures += 1
        name = f"{self._captures:03d}"
        _write_image(self.folder / "observations" / f"{name}.png", observation.image)
        depth_mm = np.clip(np.nan_to_num(observation.depth_m) * 1000.0, 0, 65535).astype(np.uint16)
        _write_image(self.folder / "observations" / f"{name}_depth_mm.png", depth_mm)
        self.event("observation", capture=self._captures, timestamp_s=observation.timestamp_s)

    def save_state(self, observation: Observation, state) -> None:
        from app.overlay import draw_state

        self._overlays += 1
        path = self.folder / "overlays" / f"{self._overlays:03d}.png"
        _write_image(path, draw_state(observation.image, state))
        topology = state.topology
        self.event(
            "state",
            overlay=str(path.relative_to(self.folder)),
            trace_points=len(state.trace.points),
            trace_end=state.trace.end.name,
            trace_min_confidence=round(state.trace.min_confidence, 3),
            end_by_length=bool(state.end_by_length),
            crossings=state.crossing_count,
            crossing_visits=len(state.crossings),  # what the tree's look counts (`behaviours.manipulation_actions.look_of`)
            untraced_px=round(float(state.coverage.untraced_px), 1),
            length_fraction=None if state.coverage.length_fraction is None else round(float(state.coverage.length_fraction), 3),
            topology={"status": topology.status, "genus": topology.genus, "name": topology.name, "knots": len(topology.knots)},
        )

    def save_picture(self, name: str, picture: np.ndarray) -> Path:
        return _write_image(self.folder / name, picture)

    def write_json(self, name: str, data) -> Path:
        return write_json_atomically(self.folder / name, data)

    def close(self) -> None:
        with _writing(self.folder):
            self._events.close()
            self._snapshots.close()


@contextlib.contextmanager
def _writing(path: Path):
    try:
        yield
    except OSError as error:
        if isinstance(error, RecordWriteError):
            raise
        raise RecordWriteError(error.errno, f"cannot write the session record at {path}: {error.strerror or error}") from error


def _write_image(path: Path, image: np.ndarray) -> Path:
    """cv2.imwrite only returns False on a full disk; this raises instead."""
    with _writing(path):
        if not cv2.imwrite(str(path), image):
            raise OSError(errno.EIO, "the image could not be written (is the disk full?)")
    return path


def write_json_atomically(path: Path, data) -> Path:
    """Whole or not at all: a process killed while writing leaves the old file (or none), never half of one."""
    partial = path.with_name(f".{path.name}.partial")
    with _writing(path):
        try:
            partial.write_text(json.dumps(data, indent=2, default=_jsonable) + "\n")
            os.replace(partial, path)
        finally:
            partial.unlink(missing_ok=True)
    return path


def read_events(folder: Path) -> list[dict]:
    """The events of a record, up to the first line that is not a whole event (a kill can cut the last one, or leave junk)."""
    events = []
    for line in (Path(folder) / "events.jsonl").read_text(errors="replace").splitlines():
        try:
            event = json.loads(line)
        except json.JSONDecodeError:
            break
        if not isinstance(event, dict) or "type" not in event:
            break
        events.append(event)
    return events


def summary_from_events(folder: Path) -> dict:
    """What a record's events say the session did, for a record whose process died before `summary.json`."""
    events = read_events(folder)
    start = next((e for e in events if e["type"] == "session_start"), {})
    failures = [e for e in events if e["type"] == "failure"]
    ended = any(e["type"] == "session_end" for e in events)
    actions = [{k: v for k, v in e.items() if k not in ("t_wall_s", "type")} for e in events if e["type"] == "action"]
    last = failures[-1] if failures else None
    return {
        "ended": ended,  # False: the process died mid-session, and this is all it recorded
        "result": "interrupted/killed" if not ended else (f"{last['kind']}/{last['code']}" if last else "success"),
        "last_failure": last,
        "actions": actions,
        "cycles": max((e["cycle"] for e in events if e["type"] == "cycle"), default=0),
        "robot_seconds": sum(a.get("robot_seconds", 0.0) for a in actions),
        "wall_seconds": events[-1]["t_wall_s"] if events else 0.0,
        **{key: start.get(key) for key in ("tree", "backend", "scene", "seed")},
        "folder": str(folder),
    }


def main(argv: list[str] | None = None) -> int:
    """`python -m app.record summarise DIR`: rebuild a summary from an interrupted record."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m app.record", description=main.__doc__)
    parser.add_argument("command", choices=("summarise",))
    parser.add_argument("folder", type=Path, help="a session record folder (runs/<time>_<tree>_...)")
    args = parser.parse_args(argv)
    if not (args.folder / "events.jsonl").is_file():
        parser.error(f"{args.folder} is not a session record: it has no events.jsonl")
    summary = summary_from_events(args.folder)
    target = args.folder / ("summary.json" if not (args.folder / "summary.json").exists() else "summary_rebuilt.json")
    write_json_atomically(target, summary)  # a summary the session wrote itself is never overwritten
    print(f"{summary['result']}: {len(summary['actions'])} actions, {summary['cycles']} cycles -> {target}")
    return 0


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, enum.Enum):
        return value.name
    if dataclasses.is_dataclass(value):
        return dataclasses.asdict(value)
    if isinstance(value, Path):
        return str(value)
    return repr(value)


if __name__ == "__main__":
    sys.exit(main())
