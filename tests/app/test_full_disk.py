"""A record that cannot be written (a full disk) stops the session and says so; nothing is silently lost."""

import errno
import os
from types import SimpleNamespace

import numpy as np
import pytest

from app.main import main
from app.record import SessionRecord, read_events
from behaviours.services import RecordWriteError

FULL = "/dev/full"  # every write fails with ENOSPC, as on a full disk


def test_a_full_disk_under_the_events_file_is_an_error_naming_the_file(tmp_path):
    record = SessionRecord.create(tmp_path, "test")
    record.event("session_start")
    record._events = open(FULL, "a", buffering=1)
    with pytest.raises(RecordWriteError, match="events.jsonl: No space left on device") as raised:
        record.event("observation")
    assert raised.value.errno == errno.ENOSPC
    assert [e["type"] for e in read_events(record.folder)] == ["session_start"]  # what was written stays readable


def test_an_image_that_cannot_be_written_is_an_error_not_a_missing_file(tmp_path, monkeypatch):
    record = SessionRecord.create(tmp_path, "test")
    monkeypatch.setattr("app.record.cv2.imwrite", lambda path, image: False)
    with pytest.raises(RecordWriteError, match="tree.png"):
        record.save_picture("tree.png", np.zeros((4, 4), np.uint8))


def test_a_summary_that_cannot_be_written_leaves_no_partial_file(tmp_path, monkeypatch):
    record = SessionRecord.create(tmp_path, "test")
    monkeypatch.setattr("app.record.os.replace", lambda *_: (_ for _ in ()).throw(OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))))
    with pytest.raises(RecordWriteError, match="summary.json"):
        record.write_json("summary.json", {"result": "success"})
    assert sorted(p.name for p in record.folder.iterdir() if p.is_file()) == ["events.jsonl", "snapshots.txt"]


def test_a_record_that_cannot_be_opened_stops_the_session_before_it_starts(tmp_path, monkeypatch, capsys):
    def full(self, folder):
        raise RecordWriteError(errno.ENOSPC, f"cannot write the session record at {folder}: No space left on device")

    monkeypatch.setattr(SessionRecord, "__init__", full)
    monkeypatch.setattr("app.session.make_backend", lambda config, printer: SimpleNamespace(close=lambda: None))
    assert main(["--scene", "D1", "--out", str(tmp_path)]) == 74
    assert "No space left on device" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists(FULL), reason="needs /dev/full")
def test_a_disk_that_fills_mid_session_stops_the_session_with_its_own_exit_code(tmp_path, monkeypatch, capsys):
    real_event, seen = SessionRecord.event, []

    def filling_event(self, event_type, **fields):
        seen.append(event_type)
        if event_type == "state":  # the disk fills once the first trace is recorded
            self._events = open(FULL, "a", buffering=1)
        real_event(self, event_type, **fields)

    monkeypatch.setattr(SessionRecord, "event", filling_event)
    code = main(["--scene", "D1", "--seed", "0", "--out", str(tmp_path), "--max-minutes", "3", "--snapshots", "none"])
    assert code == 74
    assert "record could not be written" in capsys.readouterr().err
    (folder,) = tmp_path.iterdir()
    events = read_events(folder)
    assert events[0]["type"] == "session_start" and "state" not in [e["type"] for e in events]
    assert seen.count("action") == 0  # no move was made once the record could not be written
