"""Write BENCHMARKS.md from the result files the benchmark scripts wrote (each names its command).

A script rewrites its result file on every run; what a person wrote about those figures lives
beside it in `<name>_notes.md` and is placed after them, so a rerun never erases it.

    .venv/bin/python benchmarks/assemble.py
"""
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
SECTIONS = [
    ("Simulated workcell: speed", "sim_speed.md"),
    ("Simulated workcell: scene generation", "scene_generation.md"),
    ("Learned models: held-out accuracy and speed", "learning_eval.md"),
    ("Tracing", "tracing.md"),
    ("Tracing: image-border buffer", "tracing_edge.md"),
    ("Cable state: over/under, knot detection, endpoints, time", "perception_state.md"),
    ("Manipulation primitives", "manipulation.md"),
    ("Untangling sessions", "untangling.md"),
    ("Untangling sessions at the paper's 15-minute limit", "untangling_paper_limit.md"),
    ("Untangling sessions on one machine: ours beside ours_escalating", "untangling_machine_check.md"),
    ("Untangling sessions: where the moves went", "session_waste.md"),
    ("Untangling sessions: where the moves went, with repeated dilations escalated", "session_waste_escalating.md"),
    ("Untangling sessions: seeking a hidden end (ours_seeking beside ours_escalating, the default then)", "untangling_seeking_check.md"),
    ("Untangling sessions: where the moves went, seeking a hidden end", "session_waste_seeking.md"),
    ("Untangling sessions: partial dilations next to the knot (ours_near_partial beside ours_escalating, the default then)", "untangling_near_partial_check.md"),
    ("Untangling sessions: where the moves went, partial dilations next to the knot", "session_waste_near_partial.md"),
    ("Untangling sessions: the far end found by length (ours_far_end, the default, and the rules on the way to it, beside ours_escalating)", "untangling_far_end_check.md"),
]
INTRO = """# Benchmarks

Every figure below was produced by the command written beside it, on this project's machine kind
(2 CPU cores, no GPU, often shared with other jobs while these ran: wall times are upper bounds).
Each section is the result file its script wrote under `benchmarks/results/`; this page is put
together by `.venv/bin/python benchmarks/assemble.py`. The untangling sections were rerun, and
reproduce, under the versions pinned in `constraints.txt`; the earlier sections were measured
before the pins, with versions inside pyproject.toml's ranges.
"""


def main() -> None:
    parts = [INTRO]
    for title, name in SECTIONS:
        path = RESULTS / name
        body = path.read_text().strip() if path.exists() else "Not run yet."
        notes = path.with_name(f"{path.stem}_notes.md")
        if notes.exists():
            body += "\n\n" + notes.read_text().strip()
        lines = body.splitlines()
        if lines and lines[0].startswith("# "):
            lines = lines[1:]
        parts.append(f"## {title}\n\n" + "\n".join(lines).strip().replace("\n## ", "\n### ") + "\n")
    (ROOT / "BENCHMARKS.md").write_text("\n".join(parts))


if __name__ == "__main__":
    main()
