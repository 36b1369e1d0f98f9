"""The fault benchmark runs its episodes as Ray tasks, each in a process of its own: one that runs past its
wall limit is killed and recorded as hung, and the table is rebuilt from every episode recorded."""

import json

import pytest

from benchmarks import faults


@pytest.mark.slow
def test_a_fault_sweep_records_an_ended_episode_and_kills_a_hung_one(tmp_path):
    argv = ["--tiers", "D1", "--seeds", "2000", "--faults", "none", "grasp_miss", "--max-minutes", "0.05", "--workers", "2"]
    argv += ["--out", str(tmp_path / "runs"), "--results-dir", str(tmp_path)]
    faults.main(argv)
    rows = {row["fault"]: row for row in map(json.loads, (tmp_path / "faults_episodes.jsonl").read_text().splitlines())}
    assert rows["none"]["status"] == rows["grasp_miss"]["status"] == "ended"
    assert rows["none"]["episode"]["result"] == "time_limit/time_limit"
    faults.main([*argv, "--seeds", "2001", "--hang-minutes", "0.001"])  # 60 ms: no session starts in that
    rows = [json.loads(line) for line in (tmp_path / "faults_episodes.jsonl").read_text().splitlines()]
    hung = [row for row in rows if row["seed"] == 2001]
    assert len(hung) == 2 and all(row["status"] == "hung" and "killed" in row["error"] for row in hung)
    table = (tmp_path / "faults.md").read_text()
    assert "| D1 | none | - | 0/2 |" in table and "| D1 | grasp_miss |" in table
