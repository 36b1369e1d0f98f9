"""The fault benchmark runs its episodes as Ray tasks, each in a process of its own: one that runs past its
wall limit is killed and recorded as hung, and the table is rebuilt from every episode recorded."""

import json
from dataclasses import asdict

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
    assert "| D1 | none | - | 0/2 (0-66 %) |" in table and "| D1 | grasp_miss |" in table


def _episode(fault, seed, outcome, injected=0):
    episode = {"outcome": outcome, "failures": {}, "code": "abc1234"}
    met = {fault: injected} if injected else {}
    return faults.FaultEpisode(fault, None if fault == "none" else 0.05, "D1", seed, 6.0, "ended", episode, met, None, 1.0, "cpu")


def test_the_table_sets_each_fault_beside_the_fault_free_sessions_of_its_own_seeds():
    episodes = [_episode("none", seed, "success") for seed in (1, 2, 3, 4)]
    episodes += [_episode("grasp_miss", 1, "success"), _episode("grasp_miss", 2, "false_termination", injected=2)]
    episodes.append(_episode("grasp_miss", 5, "success"))
    row = next(line for line in faults.table(episodes, ["D1"], ["none", "grasp_miss"]).splitlines() if "grasp_miss" in line)
    cells = [cell.strip() for cell in row.strip("|").split("|")]
    assert cells[3].startswith("2/3 ")  # seed 5 has no fault-free session, but counts for the fault's own rate
    assert cells[4].startswith("2/2 ") and cells[5] == "-50" and cells[6] == "1 / 0"  # on seeds 1 and 2 only
    assert cells[7] == "1"  # the false termination
    assert cells[11] == "1: 0/1 (1/1)"  # only seed 2 met a missed grasp, and lost what the fault-free session won


def test_a_report_run_rebuilds_the_table_from_the_episodes_recorded_and_says_what_is_missing(tmp_path):
    episodes = [_episode("none", 1, "success"), _episode("none", 2, "not_untied"), _episode("grasp_miss", 1, "success")]
    (tmp_path / "faults_episodes.jsonl").write_text("".join(json.dumps(asdict(e)) + "\n" for e in episodes))
    faults.main(["--tiers", "D1", "--max-minutes", "6", "--results-dir", str(tmp_path), "--report"])
    text = (tmp_path / "faults.md").read_text()
    assert "| D1 | none | - | 1/2 (" in text and "| D1 | grasp_miss | 0.05 | 1/1 (" in text
    assert "--tiers D1 --seeds 1 2 --max-minutes 6`" in text and "Not yet run: 1 episode of" in text  # grasp_miss on seed 2
