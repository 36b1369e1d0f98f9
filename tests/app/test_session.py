"""A short simulated session leaves a complete record and exits by what it concluded."""

import io
import json

import pytest

from app.main import main, parse_args


@pytest.mark.slow
def test_short_session_records_events_pictures_snapshots_and_summary(tmp_path, capsys):
    code = main(["--scene", "C1", "--seed", "1", "--out", str(tmp_path), "--max-minutes", "0.25", "--snapshots", "changes"])
    printed = capsys.readouterr().out
    (folder,) = tmp_path.iterdir()
    summary = json.loads((folder / "summary.json").read_text())
    for key in ("tree_succeeded", "ground_truth_unknotted", "actions", "robot_seconds", "wall_seconds", "result"):
        assert key in summary
    assert code == (0 if summary["tree_succeeded"] else 1)
    assert summary["ground_truth_unknotted"] is False  # a C1 knot cannot be untied in 15 s
    assert "| ground truth unknotted: False |" in printed
    (closure,) = summary["ground_truth_closures"]  # one cable, still knotted
    assert closure != "0_1"
    events = [json.loads(line) for line in (folder / "events.jsonl").read_text().splitlines()]
    assert events[0]["type"] == "session_start" and events[-1]["type"] == "session_end"
    states = [e for e in events if e["type"] == "state"]
    assert states and any(e["crossings"] for e in states)  # C1 is a knot: its looks show crossings
    assert all(e["crossing_visits"] == 2 * e["crossings"] for e in states)  # the picture's count, and the tree's
    assert list((folder / "observations").glob("*.png")) and list((folder / "overlays").glob("*.png"))
    assert (folder / "tree.png").stat().st_size > 0
    snapshots = (folder / "snapshots.txt").read_text()
    assert "Untangling Session" in snapshots and "Untangling Session" in printed


def test_bad_config_file_is_reported_without_a_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("robot:\n  speed_m_per_s: 3.0\n")
    assert main(["--config", str(bad), "--out", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert "robot.speed_m_per_s" in error and "Traceback" not in error


def test_unknown_tree_is_named_with_the_known_ones_before_anything_is_recorded(tmp_path, capsys):
    assert main(["--tree", "knit", "--out", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert "knit" in error and "handloom, inspect, tie-knot, untangle" in error and "Traceback" not in error
    assert not list(tmp_path.iterdir())


def test_unknown_scene_tier_is_named(tmp_path, capsys):
    assert main(["--scene", "Z9", "--out", str(tmp_path)]) == 2
    assert "Z9" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # a session that never started leaves no record


def test_a_simulated_scene_asked_of_the_real_cell_is_refused_before_it_connects(tmp_path, capsys):
    assert main(["--backend", "yumi", "--scene", "D2", "--out", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert "--scene D2 picks a simulated scene" in error and "rws_url" not in error
    assert not list(tmp_path.iterdir())


def test_command_line_covers_the_session_options():
    args = parse_args(
        ["--tree", "untangle", "--backend", "sim", "--scene", "D2", "--seed", "4", "--max-minutes", "3", "--snapshots", "none", "--step"]
    )
    assert (args.tree, args.backend, args.scene, args.seed, args.max_minutes, args.snapshots, args.step) == (
        "untangle",
        "sim",
        "D2",
        4,
        3.0,
        "none",
        True,
    )


@pytest.mark.slow
def test_step_mode_whose_input_ends_stops_the_session_and_finishes_its_record(tmp_path, monkeypatch):
    """Ctrl-D, or a pipe that runs dry, at the step prompt: before, an EOFError traceback and no summary."""
    monkeypatch.setattr("sys.stdin", io.StringIO("\n"))  # one tick's Enter, then the end of the input
    assert main(["--scene", "C1", "--seed", "1", "--out", str(tmp_path), "--max-minutes", "0.25", "--snapshots", "none", "--step"]) == 1
    (folder,) = tmp_path.iterdir()
    summary = json.loads((folder / "summary.json").read_text())
    assert (summary["result"], summary["failure_message"]) == ("cancelled/interrupted", "the step-mode input ended")
