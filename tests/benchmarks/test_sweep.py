"""The untangling sweep runs its episodes as Ray tasks and records every one, a failing one as an error."""

import json

import pytest

from benchmarks import untangling


@pytest.mark.slow
def test_a_two_worker_sweep_records_each_episode_and_a_failing_one_as_an_error(tmp_path, capsys, monkeypatch):
    # The command line refuses an unknown tier; widened here in this process only, it reaches a worker, whose scene library raises.
    monkeypatch.setattr(untangling, "TIERS", (*untangling.TIERS, "Z9"))
    episodes_file, results = tmp_path / "episodes.jsonl", tmp_path / "untangling.md"
    argv = ["--tiers", "D1", "Z9", "--seeds", "2000", "--presets", "untangle", "--max-minutes", "0.05", "--workers", "2"]
    argv += ["--out", str(tmp_path / "runs"), "--episodes-file", str(episodes_file), "--results", str(results)]
    with pytest.raises(SystemExit, match="1 episode"):
        untangling.main(argv)
    rows = {row["tier"]: row for row in map(json.loads, episodes_file.read_text().splitlines())}
    assert rows["D1"]["outcome"] == "not_untied" and rows["D1"]["result"] == "time_limit/time_limit"
    assert rows["Z9"]["outcome"] == "error" and "Z9" in rows["Z9"]["result"]  # an unknown tier, raised twice
    assert "| D1 | untangle | 0/1" in results.read_text()
    assert (tmp_path / "runs" / "untangle").is_dir()
