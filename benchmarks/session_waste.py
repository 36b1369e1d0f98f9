"""Where untangling sessions spent their moves, read back from their records: the next levers.

    .venv/bin/python benchmarks/session_waste.py runs/benchmark-untangling --results FILE

Reads session folders (as `app.session` writes them; the untangling benchmark's `--out`) and
counts, per tier and system (the preset whose folder, `<--out>/<preset>/`, holds the record;
"other" for a record in no preset's folder), split by whether the session succeeded:
- repeats on an unchanged look: an executed dilation (full or partial) planned from a look that
  the tree could not tell from the look of the previous executed move, when that move was a
  dilation of the same kind. The look is compared by what the tree decides on: how the trace
  ended, its crossing count and the knot verdict (status and genus). Such a move repeats one
  that changed nothing the tree can see. Beside it, how often the next look did differ, after
  a first dilation and after a repeat: whether repeating a move that changed nothing pays.
- looks with no usable endpoint, and what the image offered instead: an end that runs into
  another strand (`detect_endpoints(include_touching=True)`, off in sessions), and cable that
  leaves the image. Beside it, after the move such a look led to, how often the next look found an
  endpoint, split by the move (read from its plan's parameters): a perturbation anywhere on the
  cable (the paper's move), or, in the `untangle` tree, cable dragged back into view (an
  exposure's `pull_m`) or a touching end pulled free (`touching_end_px`).
- how far apart a partial dilation's pinch and cage were (the median over its plans): the paper's
  points can lie far apart along a free loop, the `untangle` tree keeps them next to the knot.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import cv2
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import presets  # noqa: E402
from config import arguments  # noqa: E402

DILATIONS = ("cage_pinch_dilation", "partial_dilation")
BORDER_PX = 3  # cable this close to the image's edge leaves the view


@dataclass
class Waste:
    sessions: int = 0
    executed: Counter = field(default_factory=Counter)  # primitive -> executed moves
    repeats: Counter = field(default_factory=Counter)  # primitive -> executed on an unchanged look
    changed: Counter = field(default_factory=Counter)  # (primitive, repeat?) -> the next look differed
    judged: Counter = field(default_factory=Counter)  # (primitive, repeat?) -> a next look came
    no_endpoint_looks: int = 0
    touching_end: int = 0
    cable_at_border: int = 0
    blind_perturbed: Counter = field(default_factory=Counter)  # aim -> perturbations after a look with no endpoint, a next look came
    blind_found: Counter = field(default_factory=Counter)  # aim -> of them, the next look found an endpoint
    partial_apart_px: list = field(default_factory=list)  # pinch-to-cage distance of each executed partial dilation

    def add(self, other: Waste) -> None:
        self.sessions += other.sessions
        self.executed.update(other.executed)
        self.repeats.update(other.repeats)
        self.changed.update(other.changed)
        self.judged.update(other.judged)
        self.no_endpoint_looks += other.no_endpoint_looks
        self.touching_end += other.touching_end
        self.cable_at_border += other.cable_at_border
        self.blind_perturbed.update(other.blind_perturbed)
        self.blind_found.update(other.blind_found)
        self.partial_apart_px += other.partial_apart_px


def session_waste(folder: Path) -> Waste:
    """The counts of one session folder."""
    from behaviours.manipulation_actions import look as tree_look
    from perception.endpoints import cable_mask, detect_endpoints

    waste = Waste(sessions=1)
    look, previous = None, None  # previous: (look, primitive) of the last executed move
    pending = None  # (look, primitive, repeat?) of a dilation whose next look has not come yet
    blind = False  # the last look found no endpoint and no move came since
    blind_aim = None  # where the perturbation after such a look took hold, until the next look's endpoints
    capture = 0
    for line in (folder / "events.jsonl").read_text().splitlines():
        event = json.loads(line)
        kind = event["type"]
        if kind == "cycle":
            look = None
        elif kind == "observation":
            capture = event["capture"]
        elif kind == "endpoints":
            found = bool(event["endpoints_px"])
            if blind_aim is not None:
                waste.blind_perturbed[blind_aim] += 1
                waste.blind_found[blind_aim] += found
                blind_aim = None
            blind = not found
            if not found:
                waste.no_endpoint_looks += 1
                image = cv2.imread(str(folder / "observations" / f"{capture:03d}.png"), cv2.IMREAD_GRAYSCALE)
                waste.touching_end += bool(detect_endpoints(image, include_touching=True))
                mask = cable_mask(image)
                b = BORDER_PX
                waste.cable_at_border += bool(mask[:b].any() or mask[-b:].any() or mask[:, :b].any() or mask[:, -b:].any())
        elif kind == "state":
            topology = event["topology"]
            look = tree_look(event["trace_end"], event["crossing_visits"], topology["status"], topology.get("genus"))
            if pending is not None:
                waste.judged[pending[1:]] += 1
                waste.changed[pending[1:]] += look != pending[0]
                pending = None
        elif kind == "action" and event["ok"]:
            primitive = event["primitive"]
            if blind and primitive == "perturbation":
                plan = event.get("plan") or {}
                blind_aim = "touching end" if "touching_end_px" in plan else "dragged in" if "pull_m" in plan else "anywhere"
            blind = False
            waste.executed[primitive] += 1
            plan = event.get("plan") or {}
            if primitive == "partial_dilation" and "pinch_px" in plan:
                waste.partial_apart_px.append(math.dist(plan["pinch_px"], plan["cage_px"]))
            if primitive in DILATIONS and look is not None:
                repeat = previous == (look, primitive)
                waste.repeats[primitive] += repeat
                pending = (look, primitive, repeat)
            previous = (look, primitive)
    return waste


def report(sessions: list[tuple[Path, str]]) -> str:
    """The table over `sessions`: (folder, system name) pairs."""
    groups: dict[tuple[str, str, bool], Waste] = {}
    for folder, system in tqdm(sessions, desc="sessions"):
        summary = json.loads((folder / "summary.json").read_text())
        key = (summary["scene"], system, bool(summary["result"] == "success" and summary["ground_truth_unknotted"]))
        groups.setdefault(key, Waste()).add(session_waste(folder))
    lines = [
        "| tier | system | sessions | dilations executed | of them on an unchanged look | next look differed: first / repeat | looks with no usable endpoint | with an end touching a strand | with cable leaving the image | after its move the next look found an endpoint: nudged anywhere / dragged into view / touching end pulled | partial dilations: pinch to cage, median px |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for (tier, system, succeeded), w in sorted(groups.items()):
        executed = sum(w.executed[p] for p in DILATIONS)
        repeats = sum(w.repeats[p] for p in DILATIONS)
        parts = ", ".join(f"{p.replace('_', ' ')} {w.repeats[p]}/{w.executed[p]}" for p in DILATIONS)
        lines.append(
            f"| {tier} | {system} | {w.sessions} {'succeeded' if succeeded else 'did not succeed'} | {executed} | {repeats} ({parts}) | "
            f"{_share(w, False)} / {_share(w, True)} | "
            f"{w.no_endpoint_looks} | {w.touching_end} | {w.cable_at_border} | "
            f"{_found(w, 'anywhere')} / {_found(w, 'dragged in')} / {_found(w, 'touching end')} | "
            f"{f'{statistics.median(w.partial_apart_px):.0f} ({len(w.partial_apart_px)})' if w.partial_apart_px else '-'} |"
        )
    return "\n".join(lines)


def _share(w: Waste, repeat: bool) -> str:
    judged = sum(w.judged[(p, repeat)] for p in DILATIONS)
    changed = sum(w.changed[(p, repeat)] for p in DILATIONS)
    return f"{changed} of {judged}" if judged else "-"


def _found(w: Waste, aim: str) -> str:
    return f"{w.blind_found[aim]} of {w.blind_perturbed[aim]}" if w.blind_perturbed[aim] else "-"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", nargs="+", type=Path, help="session folders, or folders that hold them (at any depth)")
    parser.add_argument(
        "--presets",
        nargs="+",
        help=f"only sessions of these systems (known: {', '.join(presets.names())}; {presets.OTHER}: records in no preset's folder)",
    )
    parser.add_argument("--results", type=arguments.output_file, help="also write the table here")
    args = parser.parse_args()
    folders = []
    for path in args.records:
        if not path.is_dir():
            parser.error(f"{path} is not a folder")
        folders += [path] if (path / "summary.json").is_file() else sorted(p.parent for p in path.rglob("summary.json"))
    sessions = [(f, presets.preset_of(f)) for f in folders]
    sessions = [(f, system) for f, system in sessions if not args.presets or system in args.presets]
    if not sessions:
        parser.error("no finished session records (folders with summary.json) under the paths given")
    systems = f" --presets {' '.join(args.presets)}" if args.presets else ""
    text = (
        f"Reproduce: `.venv/bin/python benchmarks/session_waste.py RECORDS{systems}`, RECORDS being the untangling "
        f"benchmark's `--out` folder(s); {len(sessions)} sessions read.\n\n{report(sessions)}\n"
    )
    if args.results:
        args.results.write_text(text)
    print(text)


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
