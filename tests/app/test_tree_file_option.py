"""`--tree path.xml`: a bad tree file stops the command before any record or motion; a good one runs a session."""

import json
from pathlib import Path

import pytest

from app.main import main

UNTANGLE_XML = Path(__file__).resolve().parents[2] / "behaviours" / "trees" / "xml" / "untangle.xml"


def test_a_bad_tree_file_exits_2_naming_the_node_and_leaves_no_record(tmp_path, capsys):
    bad = tmp_path / "bad.xml"
    bad.write_text(
        '<root BTCPP_format="4" main_tree_to_execute="Main">\n'
        '  <BehaviorTree ID="Main">\n'
        '    <Sequence name="Cycle">\n'
        '      <Capture name="Look"/>\n'
        '      <KnotFound name="Knot Found?" rule="fancy"/>\n'
        "    </Sequence>\n"
        "  </BehaviorTree>\n"
        "</root>\n"
    )
    out = tmp_path / "runs"
    assert main(["--tree", str(bad), "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert f"{bad}, line 5" in error and '<KnotFound name="Knot Found?">' in error and "'fancy'" in error
    assert "Traceback" not in error and error.count("\n") == 1  # one line, one error
    assert not out.exists()


def test_a_missing_tree_file_exits_2_naming_it(tmp_path, capsys):
    out = tmp_path / "runs"
    assert main(["--tree", str(tmp_path / "nowhere.xml"), "--out", str(out)]) == 2
    assert "nowhere.xml: cannot read the tree file" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.slow
def test_the_shipped_untangle_file_runs_a_session_to_its_time_limit(tmp_path, capsys):
    """About 10 s: a D1 scene, the session clock's shortest limit (0.6 s), so it ends after the first look."""
    code = main(["--tree", str(UNTANGLE_XML), "--scene", "D1", "--seed", "0", "--out", str(tmp_path), "--max-minutes", "0.01"])
    printed = capsys.readouterr().out
    (summary_path,) = tmp_path.rglob("summary.json")
    summary = json.loads(summary_path.read_text())
    assert code == 1 and summary["result"] == "time_limit/time_limit" and summary["tree"] == str(UNTANGLE_XML)
    assert summary["cycles"] == 1
    snapshots = (summary_path.parent / "snapshots.txt").read_text()
    assert "Untangling Session" in snapshots and "Trace From Either End" in snapshots and "Untangling Session" in printed
