"""A stopped session finishes its record and says so; a killed one leaves a record the summariser reads."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from app.record import main as record_main
from app.record import read_events

ROOT = Path(__file__).resolve().parents[2]


def _start(out: Path) -> subprocess.Popen:
    command = [sys.executable, "app/main.py", "--scene", "D1", "--seed", "0", "--out", str(out), "--snapshots", "none"]
    return subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _wait_for_event(out: Path, event_type: str, process: subprocess.Popen, timeout_s: float = 240.0) -> Path:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert process.poll() is None, f"the session ended early: {process.stderr.read()}"
        for events in out.glob("*/events.jsonl"):
            if any(e["type"] == event_type for e in read_events(events.parent)):
                return events.parent
        time.sleep(0.2)
    process.kill()
    raise AssertionError(f"no {event_type} event within {timeout_s} s")


@pytest.mark.slow
def test_sigterm_during_a_session_finishes_the_record_and_exits_143(tmp_path):
    session = _start(tmp_path)
    folder = _wait_for_event(tmp_path, "state", session)  # traced: the first move is being planned or run
    time.sleep(1.0)
    session.send_signal(signal.SIGTERM)
    assert session.wait(timeout=120) == 143
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["result"] == "cancelled/interrupted" and "SIGTERM" in summary["failure_message"]
    events = read_events(folder)
    assert events[-1]["type"] == "session_end"
    assert not any(a["ok"] is False and a["reason"] not in (None, "cancelled") for a in summary["actions"])  # a cut move is "cancelled"


@pytest.mark.slow
def test_a_killed_session_leaves_a_record_the_summariser_reads(tmp_path, capsys):
    session = _start(tmp_path)
    folder = _wait_for_event(tmp_path, "state", session)
    session.kill()
    session.wait(timeout=30)
    assert not (folder / "summary.json").exists()
    assert record_main(["summarise", str(folder)]) == 0
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["ended"] is False and summary["result"] == "interrupted/killed"
    assert summary["cycles"] >= 1 and (summary["tree"], summary["scene"], summary["seed"]) == ("untangle", "D1", 0)


def test_the_summariser_skips_a_torn_last_line_and_never_overwrites_a_sessions_own_summary(tmp_path, capsys):
    lines = [
        {"t_wall_s": 0.0, "type": "session_start", "tree": "untangle", "backend": "sim", "scene": "D2", "seed": 4},
        {"t_wall_s": 1.0, "type": "cycle", "cycle": 1},
        {"t_wall_s": 9.0, "type": "action", "primitive": "exposure", "ok": True, "reason": None, "robot_seconds": 7.5},
        {"t_wall_s": 9.5, "type": "failure", "kind": "execution", "code": "grasp_missed", "message": "m", "behaviour": "b"},
    ]
    (tmp_path / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in lines) + '{"t_wall_s": 10.0, "ty')
    (tmp_path / "summary.json").write_text('{"result": "success"}\n')
    assert record_main(["summarise", str(tmp_path)]) == 0
    assert json.loads((tmp_path / "summary.json").read_text()) == {"result": "success"}
    rebuilt = json.loads((tmp_path / "summary_rebuilt.json").read_text())
    assert (rebuilt["ended"], rebuilt["cycles"], rebuilt["robot_seconds"], rebuilt["seed"]) == (False, 1, 7.5, 4)
    assert rebuilt["last_failure"]["code"] == "grasp_missed" and len(rebuilt["actions"]) == 1


def test_the_summariser_stops_at_junk_a_kill_left_in_the_events(tmp_path, capsys):
    start = {"t_wall_s": 0.0, "type": "session_start", "tree": "untangle", "backend": "sim", "scene": "D1", "seed": 2}
    cycle = {"t_wall_s": 1.0, "type": "cycle", "cycle": 1}
    (tmp_path / "events.jsonl").write_bytes((json.dumps(start) + "\n" + json.dumps(cycle) + "\n").encode() + b"\x00\xff\x00\n7\n")
    assert record_main(["summarise", str(tmp_path)]) == 0
    rebuilt = json.loads((tmp_path / "summary.json").read_text())
    assert (rebuilt["ended"], rebuilt["cycles"], rebuilt["seed"]) == (False, 1, 2)


def test_the_summariser_names_a_folder_that_is_no_record(tmp_path, capsys):
    with pytest.raises(SystemExit) as stopped:
        record_main(["summarise", str(tmp_path)])
    assert stopped.value.code == 2 and "no events.jsonl" in capsys.readouterr().err
