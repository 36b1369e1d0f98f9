"""Write BENCHMARKS.md from the result files the benchmark scripts wrote (each names its command).

A script rewrites its result file on every run; what a person wrote about those figures (where and
at which commit they ran, what they mean) lives beside it in `<name>_notes.md` and is placed after
them, so a rerun never erases it. One section per benchmark, for the present code and presets; the
dated experiments that led there are in `docs/experiments/`, not here.

    .venv/bin/python benchmarks/assemble.py
"""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
SECTIONS = [  # (title, result files: the first as the section's body, any further one as "### subtitle")
    ("Simulated workcell: speed", ["sim_speed.md"]),
    ("Simulated workcell: scene generation", ["scene_generation.md"]),
    ("Learned models: held-out accuracy and speed", ["learning_eval.md"]),
    ("Tracing", ["tracing.md", ("Image-border buffer", "tracing_edge.md"), ("Speed inside the library", "trace_speed.md")]),
    ("Tracing: appearance variations and a held-out picture family", ["tracer_families.md"]),
    ("Cable state: over/under, knot detection, endpoints, time", ["perception_state.md"]),
    ("Multi-cable inspection", ["inspection.md"]),
    ("Knot tying from one demonstration", ["knot_tying.md"]),
    ("Manipulation primitives", ["manipulation.md"]),
    ("Untangling sessions, test set (never used to choose a rule)", ["untangling_test.md"]),
    ("Untangling sessions, development set, at the paper's 15-minute limit", ["untangling.md"]),
    ("Untangling sweep on a local Ray", ["sweep.md"]),
    ("Session clock: the modelled compute costs", ["compute_costs.md"]),
    ("Reliability: injected faults", ["faults.md"]),
    ("Reliability: 50 sessions in one process", ["soak.md"]),
    ("Untangling sessions: where the moves went", ["session_waste.md"]),
]
INTRO = """# Benchmarks

Every figure below was produced by the command written beside it, on this project's machine kind
(2 CPU cores, no GPU, often shared with other jobs while these ran: wall times are upper bounds);
each section says where and at which commit it ran. Each section is the result file its script
wrote under `benchmarks/results/`, then its notes; this page is put together by
`.venv/bin/python benchmarks/assemble.py`. The untangling benchmark compares systems by preset:
`untangle` is the shipped defaults, any other name is `config/presets/NAME.yaml`.

The dated experiments behind the present defaults, under the old system names: `docs/experiments/`.
"""


def _untitled(text: str) -> str:
    """`text` without its own "# " title: the page gives each section its title."""
    lines = text.strip().splitlines()
    return "\n".join(lines[1:] if lines and lines[0].startswith("# ") else lines).strip()


def _part(name: str) -> str:
    """A result file and its notes, each one's own title dropped and their sections one level down."""
    path = RESULTS / name
    body = _untitled(path.read_text()) if path.exists() else "Not run yet."
    notes = path.with_name(f"{path.stem}_notes.md")
    if notes.exists():
        body += "\n\n" + _untitled(notes.read_text())
    return body.replace("\n## ", "\n### ")


def page() -> str:
    parts = [INTRO]
    for title, files in SECTIONS:
        body = [_part(f) if isinstance(f, str) else f"### {f[0]}\n\n{_part(f[1])}" for f in files]
        parts.append(f"## {title}\n\n" + "\n\n".join(body) + "\n")
    return "\n".join(parts)


def main() -> None:
    (ROOT / "BENCHMARKS.md").write_text(page())


if __name__ == "__main__":
    main()
