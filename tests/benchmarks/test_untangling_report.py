"""The untangling report counts knots the way the paper does (a D3 cable holds two), and names its systems and command."""

import argparse
import dataclasses
import json
import subprocess
from collections import Counter

import pytest

from benchmarks import presets
from benchmarks.sweep import JobError
from benchmarks.untangling import (
    RESULTS,
    Episode,
    _append,
    _code_note,
    _command,
    _load,
    error_episode,
    paired_table,
    seed_set,
    summand_count,
    table,
    this_code,
)


def _episode(seed: int, outcome: str, knots: int, knots_left: int | None, machine: str | None = None) -> Episode:
    return Episode("untangle", "D3", seed, 15.0, outcome, "success", 20, knots, 3.0, 100.0, {}, knots_left=knots_left, machine=machine)


def test_summands_of_a_composite_closure_are_counted():
    assert [summand_count(name) for name in ("0_1", "6_3", "3_1#6_3")] == [0, 1, 2]


def test_a_two_knot_episode_that_untied_one_knot_counts_as_a_knot_untied():
    runs = [_episode(1, "success", 2, 0), _episode(2, "not_untied", 2, 1), _episode(3, "not_untied", 2, 2)]
    row = table(runs, ["D3"]).splitlines()[2].split(" | ")
    assert row[2] == "1/3 (6-79 %)"  # with its Wilson interval
    assert row[4:9] == ["0", "0", "2", "0", "2/3"]
    assert row[10] == "1.5"  # 3.0 robot minutes over the success's two knots


def test_a_two_knot_episode_without_a_recorded_knot_type_is_left_out_of_the_count():
    runs = [_episode(1, "not_untied", 2, None), _episode(2, "not_untied", 2, 1)]
    assert table(runs, ["D3"]).splitlines()[2].split(" | ")[8] == "1 of 1 known"


def test_each_row_says_which_machine_its_runs_came_from():
    runs = [_episode(1, "success", 2, 0, "AMD EPYC"), _episode(2, "success", 2, 0, "AMD EPYC"), _episode(3, "success", 2, 0)]
    assert table(runs[:2], ["D3"]).splitlines()[2].split(" | ")[-1] == "AMD EPYC |"
    assert table(runs, ["D3"]).splitlines()[2].split(" | ")[-1] == "AMD EPYC: 2, not recorded: 1 |"


def test_rows_come_presets_first_in_each_tier_and_old_names_still_show():
    runs = [
        Episode(system, "D1", 1, 15.0, "success", "success", 5, 1, 1.0, 10.0, {}) for system in ("ours_seeking", "baseline", "untangle")
    ]
    assert [line.split(" | ")[1] for line in table(runs, ["D1"]).splitlines()[2:]] == ["untangle", "baseline", "ours_seeking"]


def test_the_reported_command_names_what_differs_from_the_defaults():
    args = argparse.Namespace(
        set="development",
        tiers=["D3"],
        max_minutes=15.0,
        results=str(RESULTS / "untangling.md"),
        episodes_file=str(RESULTS / "untangling_episodes.jsonl"),
    )
    assert _command(args, ["untangle", "baseline"], list(range(2000, 2015))) == (
        ".venv/bin/python benchmarks/untangling.py --set development --tiers D3 --max-minutes 15"
    )
    assert _command(args, ["untangle", "baseline"], list(range(2000, 2005))) == (
        ".venv/bin/python benchmarks/untangling.py --set development --tiers D3 --episodes 5 --max-minutes 15"
    )
    assert _command(args, ["untangle"], [2003, 2011]) == (
        ".venv/bin/python benchmarks/untangling.py --set development --tiers D3 --seeds 2003 2011 --presets untangle --max-minutes 15"
    )


def test_a_rerun_row_replaces_the_errored_one_and_errors_are_counted(tmp_path):
    path = tmp_path / "episodes.jsonl"
    error = error_episode("untangle", "D1", 5, 15.0, JobError("WorkerCrashedError: worker lost"))
    _append(path, [error, Episode("untangle", "D1", 6, 15.0, "success", "success", 3, 1, 1.0, 10.0, {})])
    assert table(_load(path), ["D1"]).splitlines()[2].split(" | ")[7] == "1"
    _append(path, [Episode("untangle", "D1", 5, 15.0, "success", "success", 4, 1, 1.0, 10.0, {})])
    episodes = _load(path)
    assert sorted((e.seed, e.outcome) for e in episodes) == [(5, "success"), (6, "success")]


def test_paired_counts_compare_systems_on_the_seeds_both_ran():
    runs = [
        Episode(system, "D1", seed, 15.0, "success" if ok else "not_untied", "-", 3, 1, 1.0, 1.0, {})
        for system, seed, ok in [
            ("untangle", 1, True),
            ("untangle", 2, True),
            ("untangle", 3, False),
            ("baseline", 1, True),
            ("baseline", 2, False),
        ]
    ]
    assert paired_table(runs, ["D1"]).splitlines()[2] == "| D1 | baseline | 2 | 1 | 0 | 1 | 0 |"


def test_the_seed_sets_are_disjoint_and_the_test_set_holds_thirty_per_tier():
    development, test = seed_set("development"), seed_set("test")
    assert len(test) == 30 and not set(development) & set(test)
    assert seed_set("test", 3) == test[:3]
    with pytest.raises(ValueError, match="no seed set 'dev'"):
        seed_set("dev")


def test_the_current_episodes_file_holds_the_presets_only_one_row_per_session():
    # the rows of older systems live in docs/experiments/, under their old names
    episodes = _load(RESULTS / "untangling_episodes.jsonl")
    assert {e.system for e in episodes} <= set(presets.names())
    rows = [json.loads(line) for line in (RESULTS / "untangling_episodes.jsonl").read_text().splitlines() if line.strip()]
    keys = [(r["system"], r["tier"], r["seed"], r["max_minutes"]) for r in rows]
    assert len(keys) == len(set(keys))
    at_limit = Counter((e.system, e.tier) for e in episodes if e.max_minutes == 15.0)
    assert set(at_limit) == {(s, t) for s in ("untangle", "baseline") for t in ("D1", "D2", "D3")} and set(at_limit.values()) == {15}


def test_the_report_says_which_commits_its_rows_ran_at():
    runs = [_episode(seed, "success", 2, 0) for seed in (1, 2, 3)]
    runs = [dataclasses.replace(runs[0], code="973dfd4"), dataclasses.replace(runs[1], code="973dfd4"), runs[2]]
    assert _code_note(runs) == " Code the rows ran at: 973dfd4 (2), not recorded (1)."


def test_an_episode_records_the_commit_it_ran_at():
    head = subprocess.run(["git", "-C", str(RESULTS.parents[1]), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    if head.returncode != 0:
        pytest.skip("not a git checkout")
    assert this_code().rstrip("+") == head.stdout.strip()


def test_an_episode_appended_to_the_results_is_no_change_of_code_but_an_edited_module_is(tmp_path):
    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    (tmp_path / "benchmarks" / "results").mkdir(parents=True)
    (tmp_path / "benchmarks" / "results" / "episodes.jsonl").write_text("{}\n")
    (tmp_path / "module.py").write_text("x = 1\n")
    git("init", "-q")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "start")
    (tmp_path / "benchmarks" / "results" / "episodes.jsonl").write_text("{}\n{}\n")
    assert not this_code(tmp_path).endswith("+")
    (tmp_path / "module.py").write_text("x = 2\n")
    assert this_code(tmp_path).endswith("+")
