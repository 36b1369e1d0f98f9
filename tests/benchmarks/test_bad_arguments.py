"""A benchmark given an option no run can use stops before running anything, and leaves what was saved alone."""

from __future__ import annotations

import pytest


def test_a_zero_scene_inspection_run_is_refused_and_its_table_left_alone(tmp_path, monkeypatch, capsys):
    """Before, `--scenes 0` ran nothing and wrote an empty table over the committed one."""
    from benchmarks import inspection

    table = tmp_path / "inspection.md"
    table.write_text("the committed table\n")
    monkeypatch.setattr("sys.argv", ["inspection.py", "--scenes", "0", "--results", str(table), "--scenes-file", str(tmp_path / "s.jsonl")])
    with pytest.raises(SystemExit) as exited:
        inspection.main()
    assert exited.value.code == 2 and "--scenes" in capsys.readouterr().err
    assert table.read_text() == "the committed table\n"


def test_a_table_bound_for_a_missing_folder_is_refused_before_any_scene(tmp_path, monkeypatch, capsys):
    """Before, the whole run went ahead and died writing the table at its end."""
    from benchmarks import inspection

    monkeypatch.setattr(inspection, "run", lambda *args: pytest.fail("a scene ran"))
    table = tmp_path / "missing" / "inspection.md"
    monkeypatch.setattr("sys.argv", ["inspection.py", "--scenes", "1", "--results", str(table), "--scenes-file", str(tmp_path / "s.jsonl")])
    with pytest.raises(SystemExit) as exited:
        inspection.main()
    assert exited.value.code == 2 and "--results" in capsys.readouterr().err


def test_a_missing_demonstration_is_named_before_any_trial(tmp_path, capsys):
    from benchmarks import knot_tying

    missing = tmp_path / "missing.yaml"
    with pytest.raises(SystemExit) as exited:
        knot_tying.main(["--demonstrations", str(missing), "--tiers", "B1", "--seeds", "1", "--results-dir", str(tmp_path / "results")])
    assert exited.value.code == 2 and str(missing) in capsys.readouterr().err
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("module", ["faults", "untangling"])
def test_an_unknown_tier_is_refused_before_any_episode_and_no_table_is_written(tmp_path, capsys, module):
    """Before, every episode of an unknown tier failed as an error, and faults.py wrote a table of them."""
    import importlib

    benchmark = importlib.import_module(f"benchmarks.{module}")
    results = ["--results-dir", str(tmp_path)] if module == "faults" else ["--results", str(tmp_path / "u.md")]
    with pytest.raises(SystemExit) as exited:
        benchmark.main(["--tiers", "Q1", "--out", str(tmp_path / "runs"), *results])
    assert exited.value.code == 2 and "invalid choice: 'Q1'" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_a_demonstration_is_named_by_its_place_in_the_repository_whatever_the_working_directory(tmp_path, monkeypatch):
    """Trials on Ray workers whose working directory was not the command's could not open a relative path, and crashed."""
    from benchmarks import knot_tying

    monkeypatch.chdir(knot_tying.ROOT / "config")
    assert knot_tying.demonstration_file("demonstrations/overhand.yaml") == "config/demonstrations/overhand.yaml"
    outside = tmp_path / "mine.yaml"
    outside.write_text((knot_tying.ROOT / "config" / "demonstrations" / "overhand.yaml").read_text())
    monkeypatch.chdir(tmp_path)
    assert knot_tying.demonstration_file("mine.yaml") == str(outside.resolve())
