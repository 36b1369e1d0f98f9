"""Knot-tying demonstrations on disk: a versioned YAML file of pick-and-place actions, checked on load.

Each action is stored relative to the trace it was shown on (HANDLOOM's state-based imitation), not
in pixels, so it can be replayed on a cable lying elsewhere: where along the trace it picked (arc
length, and fraction between the crossing visits around it), where it put the pick down in the
trace's own frame, how high it lifted, which arm, and how many crossings the cable showed before.
A file that does not fit this shape is refused with one `DemonstrationError` naming the file, the
action and the field, before any motion.

Version 2 adds an optional `hold` to an action: a point of the trace that the other arm picks up
and holds at `lift_m` while this action carries its pick underneath, then lays back on top. A
pick-and-place alone lays what it carries over everything it crosses, so no sequence of them can
put a cable end under a strand; the held strand is how a knot's "under" is made. Version 1 files
(no holds) still load.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from config.loader import KIND_NAMES

FORMAT = "handloom-demonstration/2"
READABLE_FORMATS = ("handloom-demonstration/1", FORMAT)
ARMS = ("left", "right")
REPLAY_BY = ("fraction", "arc_length")  # HANDLOOM's two ways of finding a pick on a new trace
MAX_ARC_M = 10.0  # longer than any cable this robot handles
MAX_DISPLACEMENT_M = 2.0  # beyond both arms' reach
LIFT_RANGE_M = (0.01, 0.4)  # the robot's lift heights (config robot.lift_height_m)
MAX_CROSSINGS = 100
_KIND_NAMES = {**KIND_NAMES, dict: "a mapping", list: "a list"}


class DemonstrationError(ValueError):
    """A demonstration file that cannot be used: names the file, the action (if any) and the field."""

    def __init__(self, path: str | Path, field: str, expected: str, got: Any = None, *, action: int | None = None):
        where = f"action {action}, " if action is not None else ""
        got_text = "" if got is None else f", got {got!r}"
        super().__init__(f"{path}: {where}field '{field}': expected {expected}{got_text}")
        self.path, self.field, self.action = str(path), field, action


@dataclass(frozen=True)
class TracePosition:
    """A point on a trace: its arc length from the trace's start, and where it lies between crossing visits."""

    arc_m: float
    interval: int  # crossing visits along the trace before it (0: between the start and the first visit)
    fraction: float  # 0 at the visit before it (or the trace's start), 1 at the visit after it (or the trace's end)


@dataclass(frozen=True)
class HeldStrand:
    """A strand the other arm holds up while the action's pick passes under it."""

    at: TracePosition
    lift_m: float  # held this high above where it lay


@dataclass(frozen=True)
class DemonstrationAction:
    """One pick-and-place, relative to the trace seen before it."""

    pick: TracePosition
    along_m: float  # the place's displacement from the pick along the trace's direction there
    across_m: float  # ... and across it (the direction turned a quarter from along, in the image)
    lift_m: float  # carried this high above the pick
    arm: str
    crossings_before: int  # crossings the trace showed before this action
    hold: HeldStrand | None = None  # held up by the other arm during the carry


@dataclass(frozen=True)
class Demonstration:
    knot: str  # the knot it ties, as the knot tables name it ("3_1" overhand, "4_1" figure-eight)
    replay_by: str  # "fraction" or "arc_length": how a pick is found on a new trace
    final_crossings: int  # crossings the trace shows after the last action
    actions: tuple[DemonstrationAction, ...]
    description: str = ""

    def crossings_before(self, step: int) -> int:
        """The crossing count the trace must show before action `step` (0-based); `step == len(actions)`: after the last."""
        return self.actions[step].crossings_before if step < len(self.actions) else self.final_crossings


def load_demonstration(path: str | Path) -> Demonstration:
    """Read and check a demonstration file; any problem raises one `DemonstrationError`."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise DemonstrationError(path, "<file>", "a readable demonstration file", error.strerror) from None
    except UnicodeDecodeError:
        raise DemonstrationError(path, "<file>", "a UTF-8 text file") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise DemonstrationError(path, "<file>", f"valid YAML ({' '.join(str(error).split())})") from None
    return _parse(data, path)


def save_demonstration(demonstration: Demonstration, path: str | Path) -> None:
    """Write `demonstration` in the current format (it loads back equal)."""
    data = {
        "format": FORMAT,
        "knot": demonstration.knot,
        "description": demonstration.description,
        "replay_by": demonstration.replay_by,
        "final_crossings": demonstration.final_crossings,
        "actions": [_action_fields(a) for a in demonstration.actions],
    }
    _parse(data, Path(path))  # never write a file that would not load
    Path(path).write_text(yaml.safe_dump(data, sort_keys=False))


def _action_fields(action: DemonstrationAction) -> dict:
    fields = {
        "arm": action.arm,
        "crossings_before": action.crossings_before,
        "pick": _position_fields(action.pick),
        "displacement": {"along_m": action.along_m, "across_m": action.across_m},
        "lift_m": action.lift_m,
    }
    if action.hold is not None:
        fields["hold"] = {**_position_fields(action.hold.at), "lift_m": action.hold.lift_m}
    return fields


def _position_fields(position: TracePosition) -> dict:
    return {"arc_m": position.arc_m, "interval": position.interval, "fraction": position.fraction}


def _parse(data: Any, path: Path) -> Demonstration:
    top = _Fields(data, path, None, "", {"format", "knot", "description", "replay_by", "final_crossings", "actions"})
    version = top.get("format", str)
    if version not in READABLE_FORMATS:
        raise DemonstrationError(path, "format", f"one of {list(READABLE_FORMATS)}", version)
    actions = top.get("actions", list)
    if not actions:
        raise DemonstrationError(path, "actions", "at least one action", actions)
    return Demonstration(
        knot=top.get("knot", str),
        replay_by=top.choice("replay_by", REPLAY_BY),
        final_crossings=top.number("final_crossings", int, 0, MAX_CROSSINGS),
        actions=tuple(_action(item, path, index, version) for index, item in enumerate(actions)),
        description=top.get("description", str, optional=True) or "",
    )


def _action(data: Any, path: Path, index: int, version: str) -> DemonstrationAction:
    known = {"arm", "crossings_before", "pick", "displacement", "lift_m"} | ({"hold"} if version == FORMAT else set())
    fields = _Fields(data, path, index, "", known)
    crossings = fields.number("crossings_before", int, 0, MAX_CROSSINGS)
    moved = _Fields(fields.get("displacement", dict), path, index, "displacement.", {"along_m", "across_m"})
    hold = fields.get("hold", dict, optional=True)
    return DemonstrationAction(
        pick=_position(_Fields(fields.get("pick", dict), path, index, "pick.", {"arc_m", "interval", "fraction"}), crossings),
        along_m=moved.number("along_m", float, -MAX_DISPLACEMENT_M, MAX_DISPLACEMENT_M),
        across_m=moved.number("across_m", float, -MAX_DISPLACEMENT_M, MAX_DISPLACEMENT_M),
        lift_m=fields.number("lift_m", float, *LIFT_RANGE_M),
        arm=fields.choice("arm", ARMS),
        crossings_before=crossings,
        hold=None if hold is None else _held(_Fields(hold, path, index, "hold.", {"arc_m", "interval", "fraction", "lift_m"}), crossings),
    )


def _position(fields: _Fields, crossings: int) -> TracePosition:
    # a trace with n crossings visits each twice, so it has 2n visits and 2n + 1 intervals between them
    return TracePosition(
        fields.number("arc_m", float, 0.0, MAX_ARC_M),
        fields.number("interval", int, 0, 2 * crossings),
        fields.number("fraction", float, 0.0, 1.0),
    )


def _held(fields: _Fields, crossings: int) -> HeldStrand:
    return HeldStrand(_position(fields, crossings), fields.number("lift_m", float, *LIFT_RANGE_M))


class _Fields:
    """One mapping of the file, whose fields are read with checks that name the file, action and field."""

    def __init__(self, data: Any, path: Path, action: int | None, prefix: str, known: set[str]):
        self.path, self.action, self.prefix = path, action, prefix
        if not isinstance(data, dict):
            raise DemonstrationError(path, prefix.rstrip(".") or "<root>", "a mapping", type(data).__name__, action=action)
        unknown = sorted(set(map(str, data)) - known)
        if unknown:
            raise DemonstrationError(path, prefix + unknown[0], f"a known field ({', '.join(sorted(known))})", action=action)
        self.data = data

    def _error(self, name: str, expected: str, got: Any = None) -> DemonstrationError:
        return DemonstrationError(self.path, self.prefix + name, expected, got, action=self.action)

    def get(self, name: str, kind: type, optional: bool = False):
        if name not in self.data:
            if optional:
                return None
            raise self._error(name, f"{_KIND_NAMES[kind]} (missing)")
        value = self.data[name]
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if type(value) is not kind:
            raise self._error(name, _KIND_NAMES[kind], value)
        return value

    def number(self, name: str, kind: type, lo: float, hi: float):
        value = self.get(name, kind)
        if not lo <= value <= hi:
            raise self._error(name, f"a value in [{lo}, {hi}]", value)
        return value

    def choice(self, name: str, options: tuple[str, ...]) -> str:
        value = self.get(name, str)
        if value not in options:
            raise self._error(name, f"one of {list(options)}", value)
        return value
