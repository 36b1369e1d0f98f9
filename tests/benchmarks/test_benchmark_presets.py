"""The benchmarks' systems are presets: `untangle` the defaults, any other name a file in config/presets/."""

import argparse
import json
from dataclasses import asdict

import pytest

from benchmarks import presets, untangling
from config import load_config


def test_untangle_is_the_shipped_defaults_and_every_preset_file_is_a_system():
    # BENCHMARKS.md and README report the `untangle` rows as the defaults' numbers
    assert presets.load("untangle") == load_config()
    files = sorted(p.stem for p in presets.PRESETS.glob("*.yaml"))
    assert presets.names() == ["untangle", *files] and "baseline" in files


def test_the_baseline_preset_is_the_papers_tree_with_the_analytic_tracer():
    config = presets.load("baseline", overrides={"session": {"seed": 2003}})
    assert (config.session.tree, config.perception.tracer, config.session.seed) == ("handloom", "analytic", 2003)


def test_a_name_with_no_preset_file_is_refused_with_the_known_names():
    with pytest.raises(ValueError, match="analytic-tracer"):
        presets.path("no-such-preset")
    with pytest.raises(argparse.ArgumentTypeError, match="untangle, analytic-tracer, baseline"):
        presets.argument("ours_far_end")


def test_the_benchmark_command_line_rejects_an_unknown_preset(monkeypatch, capsys):
    monkeypatch.setattr("sys.argv", ["untangling.py", "--report", "--presets", "ours_far_end"])
    with pytest.raises(SystemExit) as stopped:
        untangling.main()
    assert stopped.value.code == 2 and "no preset 'ours_far_end'" in capsys.readouterr().err


def test_a_preset_is_described_by_its_files_leading_comment(tmp_path, monkeypatch):
    monkeypatch.setattr(presets, "PRESETS", tmp_path)
    (tmp_path / "slow.yaml").write_text("# A slower tree,\n#   for tests.\nsession:  # not this\n  max_minutes: 30.0\n# nor this\n")
    (tmp_path / "bare.yaml").write_text("session:\n  max_minutes: 30.0\n")
    assert presets.description("slow") == "A slower tree, for tests."
    assert "no leading comment" in presets.description("bare")
    assert presets.description("untangle") == presets.DEFAULT_DESCRIPTION


def test_reports_list_presets_first_then_old_names():
    assert presets.order(["ours", "baseline", "untangle", "baseline", "analytic-tracer"]) == [
        "untangle",
        "analytic-tracer",
        "baseline",
        "ours",
    ]


def test_a_session_record_is_named_by_the_preset_folder_it_lies_in(tmp_path):
    assert presets.preset_of(tmp_path / "baseline" / "20261218-101500_handloom_sim_D1_s2000") == "baseline"
    assert presets.preset_of(tmp_path / "untangle" / "20261218-101500_untangle_sim_D1_s2000") == "untangle"
    assert presets.preset_of(tmp_path / "runs" / "20261218-101500_untangle_sim_D1_s2000") == presets.OTHER


def test_a_records_settings_are_checked_against_the_preset_it_is_filed_under():
    baseline = asdict(presets.load("baseline", overrides={"session": {"seed": 7}}))
    assert presets.differing_settings("baseline", baseline) == []
    differ = presets.differing_settings("untangle", baseline)
    assert any(d.startswith("session.tree is 'handloom'") for d in differ)
    assert any(d.startswith("perception.tracer is 'analytic'") for d in differ)


def _record(folder, config):
    folder.mkdir(parents=True)
    (folder / "config.json").write_text(json.dumps(asdict(config)))
    (folder / "events.jsonl").write_text("")
    summary = {
        "tree_succeeded": True,
        "ground_truth_unknotted": True,
        "ground_truth_closures": ["0_1"],
        "result": "success",
        "actions": [{}],
        "robot_seconds": 60.0,
        "wall_seconds": 80.0,
        "scene": "D2",
        "seed": 2004,
        "folder": str(folder),
    }
    (folder / "summary.json").write_text(json.dumps(summary))
    return folder


def test_a_recovered_episode_is_the_preset_of_its_folder(tmp_path, monkeypatch):
    monkeypatch.setattr(untangling, "_scene_knots", lambda config: 1)  # no scene built
    config = presets.load("baseline", overrides={"session": {"scene": "D2", "seed": 2004, "max_minutes": 15.0}})
    episode = untangling.recovered_episode(_record(tmp_path / "out" / "baseline" / "s", config), "some CPU")
    assert (episode.system, episode.tier, episode.seed, episode.max_minutes, episode.outcome) == ("baseline", "D2", 2004, 15.0, "success")


def test_a_record_misfiled_or_outside_any_preset_folder_is_not_recovered(tmp_path, monkeypatch):
    monkeypatch.setattr(untangling, "_scene_knots", lambda config: 1)
    baseline = presets.load("baseline")
    with pytest.raises(ValueError, match="was not run as untangle"):
        untangling.recovered_episode(_record(tmp_path / "out" / "untangle" / "s", baseline), "some CPU")
    with pytest.raises(ValueError, match="no preset's folder"):
        untangling.recovered_episode(_record(tmp_path / "runs" / "s", baseline), "some CPU")


def test_an_episode_runs_its_presets_settings_and_files_its_record_under_the_preset(tmp_path, monkeypatch):
    ran = {}

    def run_session(config, printer):
        ran["config"] = config
        return ran  # stands in for the summary, which episode_of reads

    monkeypatch.setattr("app.session.run_session", run_session)
    monkeypatch.setattr(untangling, "_scene_knots", lambda config: 1)
    monkeypatch.setattr(untangling, "asdict", lambda summary: summary)
    monkeypatch.setattr(untangling, "this_code", lambda: "abc1234")
    monkeypatch.setattr(untangling, "episode_of", lambda system, minutes, knots, summary, machine, code: (system, minutes, code))
    assert untangling.run_episode("baseline", "D3", 2001, str(tmp_path), 15.0) == ("baseline", 15.0, "abc1234")
    session = ran["config"].session
    assert (session.tree, ran["config"].perception.tracer) == ("handloom", "analytic")
    assert (session.scene, session.seed, session.max_minutes, session.out_dir) == ("D3", 2001, 15.0, str(tmp_path / "baseline"))
