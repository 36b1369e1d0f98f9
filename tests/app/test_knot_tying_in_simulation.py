"""`--tree tie-knot` through the app: a bad demonstration file stops it before any record or motion; the wiring maps and plans each action."""

import threading
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from app.main import main
from app.wiring import CableManipulation
from behaviours.jobs import JobFailed
from behaviours.services import SessionClock
from config import load_config
from hardware.workspace import Workspace
from manipulation.demonstration import DemonstrationAction, TracePosition


def _config(tmp_path, demonstration: str):
    path = tmp_path / "tie.yaml"
    path.write_text(yaml.safe_dump({"session": {"tree": "tie-knot", "demonstration": demonstration}}))
    return path


@pytest.mark.parametrize(
    "contents, named",
    [
        ("format: handloom-demonstration/3\n", "field 'format': expected one of ['handloom-demonstration/1', 'handloom-demonstration/2']"),
        ("format: [unclosed\n", "field '<file>': expected valid YAML"),
        (None, "field '<file>': expected a readable demonstration file"),
    ],
    ids=["unknown-version", "malformed", "missing"],
)
def test_a_bad_demonstration_file_exits_2_naming_it_and_leaves_no_record(tmp_path, capsys, contents, named):
    demonstration = tmp_path / "demo.yaml"
    if contents is not None:
        demonstration.write_text(contents)
    out = tmp_path / "runs"
    assert main(["--config", str(_config(tmp_path, str(demonstration))), "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.startswith(f"demonstration file error: {demonstration}: ") and named in error
    assert "Traceback" not in error and error.count("\n") == 1
    assert not out.exists()


def test_a_session_run_without_the_command_line_leaves_no_record_when_its_demonstration_cannot_be_opened(tmp_path):
    """The benchmarks call run_session directly; a trial whose demonstration could not be opened left an empty record folder."""
    from app.session import run_session
    from manipulation.demonstration import DemonstrationError

    out = tmp_path / "runs"
    config = load_config(overrides={"session": {"tree": "tie-knot", "demonstration": str(tmp_path / "missing.yaml"), "out_dir": str(out)}})
    with pytest.raises(DemonstrationError, match="missing.yaml"):
        run_session(config, printer=lambda *_: None)
    assert not out.exists() or not list(out.iterdir())


def test_the_demonstration_flag_replaces_the_presets_file(tmp_path, capsys):
    from app.demonstrate import PRESET

    missing = tmp_path / "missing.yaml"
    out = tmp_path / "runs"
    assert main(["--config", str(PRESET), "--demonstration", str(missing), "--out", str(out)]) == 2
    assert capsys.readouterr().err.startswith(f"demonstration file error: {missing}: ")
    assert not out.exists()


@pytest.mark.parametrize("tree", ["tie-knot", str(Path(__file__).resolve().parents[2] / "behaviours/trees/xml/tie-knot.xml")])
def test_tie_knot_without_a_demonstration_exits_2_naming_the_config_key(tmp_path, capsys, tree):
    out = tmp_path / "runs"
    assert main(["--config", str(_config(tmp_path, "")), "--tree", tree, "--out", str(out)]) == 2
    assert "session.demonstration" in capsys.readouterr().err
    assert not out.exists()


def _manipulation(config):
    return CableManipulation(
        config,
        backend=SimpleNamespace(workspace=Workspace.from_config(config)),
        rng=np.random.default_rng(0),
        requirements=None,
        clock=SessionClock(SimpleNamespace(robot_seconds=0.0), config.compute_costs),
    )


def _straight_state(crossing_positions=()):
    points = np.column_stack([np.linspace(100.0, 500.0, 41), np.full(41, 240.0)])
    return SimpleNamespace(trace=SimpleNamespace(points=points), crossing_positions=list(crossing_positions))


def test_the_wiring_maps_an_action_in_the_cameras_scale_and_refuses_one_off_the_trace():
    config = load_config()
    px_per_m = Workspace.from_config(config).px_per_m
    action = DemonstrationAction(TracePosition(0.1, 1, 0.5), 0.0, 0.05, 0.06, "right", 1)
    mapped = _manipulation(config).map_action(_straight_state([10.0, 30.0]), action, by="fraction")
    # halfway between the visits 10 and 30 segments (10 px each) along: 200 px from the start, 5 cm across
    np.testing.assert_allclose(mapped.pick_px, (300.0, 240.0))
    np.testing.assert_allclose(mapped.place_px, (300.0, 240.0 + 0.05 * px_per_m))
    with pytest.raises(JobFailed) as refused:
        _manipulation(config).map_action(_straight_state(), action, by="fraction")
    assert (refused.value.kind.value, refused.value.code) == ("precondition", "action_not_on_trace")


def test_a_pick_and_place_is_planned_with_the_demonstrated_arm_lift_and_held_strand(monkeypatch):
    import manipulation
    from manipulation import PlanFailure
    from manipulation.demonstration_mapping import MappedAction

    seen = {}
    monkeypatch.setattr(manipulation, "plan_pick_and_place", lambda *a, **kw: seen.update(kw) or PlanFailure("no_clearance", "stub"))
    config = load_config()
    state = _straight_state()
    mapped = MappedAction((120.0, 240.0), (300.0, 300.0), 0.05, "left", 0.12, hold_px=(200.0, 240.0), hold_lift_m=0.09)
    with pytest.raises(JobFailed):
        _manipulation(config).pick_and_place(None, state, mapped, threading.Event())
    assert (seen["pick_px"], seen["place_px"], seen["arm"]) == (mapped.pick_px, mapped.place_px, "left")
    assert (seen["hold_px"], seen["hold_lift_m"]) == ((200.0, 240.0), 0.09)
    assert seen["robot_config"].lift_height_m == 0.12 and seen["robot_config"].reach_m == config.robot.reach_m
    assert seen["trace_px"] is state.trace.points


@pytest.mark.slow
def test_a_demonstration_recorded_in_simulation_ties_its_knot_when_replayed_on_another_cable(tmp_path, capsys):
    from app.demonstrate import PRESET, record
    from manipulation.demonstration import load_demonstration

    demonstration = tmp_path / "overhand.yaml"
    assert record("overhand", demonstration, printer=lambda *_: None) == 0
    recorded = load_demonstration(demonstration)
    assert recorded.knot == "3_1" and recorded.final_crossings == 3
    assert [a.hold is not None for a in recorded.actions] == [False, False, False, True]  # the end passes under the loop last
    settings = yaml.safe_load(PRESET.read_text())
    settings["session"]["demonstration"] = str(demonstration)
    config = tmp_path / "tie.yaml"
    config.write_text(yaml.safe_dump(settings))
    out = tmp_path / "runs"
    assert main(["--config", str(config), "--scene", "B2", "--seed", "7", "--out", str(out), "--snapshots", "none"]) == 0
    (folder,) = out.iterdir()
    summary = yaml.safe_load((folder / "summary.json").read_text())
    assert summary["result"] == "success" and summary["ground_truth_closures"][0] == "3_1"  # tied, by the simulator's ground truth
    assert summary["ground_truth_closures"][1] == "0_1" and len(summary["actions"]) == 4  # the distractor left as it lay
    assert "tree succeeded: True | ground truth knots: 3_1, 0_1 |" in capsys.readouterr().out  # what was tied, not "unknotted"


def test_the_tie_knot_preset_names_a_shipped_demonstration_that_loads():
    from app.demonstrate import PRESET
    from manipulation.demonstration import load_demonstration

    config = load_config(PRESET)
    assert (config.session.tree, config.session.scene) == ("tie-knot", "B1")
    demonstration = load_demonstration(Path(__file__).resolve().parents[2] / config.session.demonstration)
    assert demonstration.knot == "3_1" and any(a.hold is not None for a in demonstration.actions)


@pytest.mark.slow
def test_the_shipped_overhand_ties_on_a_cable_beside_two_distractors(tmp_path, monkeypatch):
    from app.demonstrate import PRESET

    monkeypatch.chdir(Path(__file__).resolve().parents[2])  # the preset names its demonstration from the repository root
    out = tmp_path / "runs"
    assert main(["--config", str(PRESET), "--scene", "B3", "--seed", "8", "--out", str(out), "--snapshots", "none"]) == 0
    (folder,) = out.iterdir()
    summary = yaml.safe_load((folder / "summary.json").read_text())
    assert summary["ground_truth_closures"] == ["3_1", "0_1", "0_1"]


@pytest.mark.slow
def test_the_figure_eight_teacher_ties_4_1_by_a_wrap_and_a_tuck_as_the_shipped_file_records(tmp_path):
    from app.demonstrate import record
    from manipulation.demonstration import load_demonstration

    demonstration = tmp_path / "figure-eight.yaml"
    assert record("figure-eight", demonstration, printer=lambda *_: None) == 0  # written only once the ground truth shows 4_1
    recorded = load_demonstration(demonstration)
    assert (recorded.knot, recorded.final_crossings) == ("4_1", 4)
    held = [a.hold is not None for a in recorded.actions]
    assert held == [False] * 4 + [True, True]  # under the standing part, then under the loop's base
    shipped = load_demonstration(Path(__file__).resolve().parents[2] / "config/demonstrations/figure-eight.yaml")
    assert [(a.arm, a.crossings_before) for a in shipped.actions] == [(a.arm, a.crossings_before) for a in recorded.actions]


@pytest.mark.slow
def test_the_shipped_figure_eight_ties_when_replayed_on_a_b1_cable(tmp_path, monkeypatch):
    from app.demonstrate import PRESET

    monkeypatch.chdir(Path(__file__).resolve().parents[2])
    out = tmp_path / "runs"
    flags = ["--config", str(PRESET), "--demonstration", "config/demonstrations/figure-eight.yaml", "--seed", "1000"]
    assert main([*flags, "--out", str(out), "--snapshots", "none"]) == 0
    (folder,) = out.iterdir()
    summary = yaml.safe_load((folder / "summary.json").read_text())
    assert summary["ground_truth_closures"] == ["4_1"] and len(summary["actions"]) == 6  # tied, by the simulator's ground truth
    assert summary["result"] == "success"  # and the tree's last look names the figure-eight


def test_a_demonstration_bound_for_a_folder_that_cannot_be_written_is_refused_before_the_teacher_moves(tmp_path, capsys, monkeypatch):
    from app import demonstrate

    monkeypatch.setattr(demonstrate, "record", lambda *args: pytest.fail("the teacher moved"))
    with pytest.raises(SystemExit) as exited:
        demonstrate.main(["overhand", "--out", str(tmp_path / "missing" / "mine.yaml")])
    assert exited.value.code == 2 and "missing" in capsys.readouterr().err
