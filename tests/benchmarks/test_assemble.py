"""BENCHMARKS.md is what benchmarks/assemble.py builds from the result files: edit those, then assemble."""

from benchmarks import assemble


def test_benchmarks_md_is_assembled_from_the_result_files():
    assert (assemble.ROOT / "BENCHMARKS.md").read_text() == assemble.page()


def test_every_section_has_a_result_file_or_says_it_was_not_run(tmp_path, monkeypatch):
    monkeypatch.setattr(assemble, "RESULTS", tmp_path)
    (tmp_path / "tracing.md").write_text("# Tracing\n\nfigures\n\n## By tier\n\nrows\n")
    (tmp_path / "tracing_notes.md").write_text("# Notes on tracing\n\nwhere it ran\n")
    page = assemble.page()
    tracing = page[page.index("## Tracing\n") : page.index("## Tracing: appearance")]
    assert tracing == (
        "## Tracing\n\nfigures\n\n### By tier\n\nrows\n\nwhere it ran\n\n### Image-border buffer\n\nNot run yet.\n\n"
        "### Speed inside the library\n\nNot run yet.\n\n"
    )
    assert page.count("Not run yet.") == sum(len(files) for _, files in assemble.SECTIONS) - 1  # all but tracing.md
    assert [line for line in page.splitlines() if line.startswith("# ")] == ["# Benchmarks"]  # the notes' own title too
