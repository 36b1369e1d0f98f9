"""`--tree inspect` on a simulated scene whose cable end lies against another strand: every cable is still named."""

import json

from app.main import main


def test_a_cable_with_its_end_against_another_strand_is_traced_to_its_adapter(tmp_path):
    """A1 seed 1101 (a development seed): the endpoint detector finds two free ends of three; the third runs into a strand."""
    out = tmp_path / "runs"
    assert main(["--tree", "inspect", "--scene", "A1", "--seed", "1101", "--snapshots", "none", "--out", str(out)]) == 0
    (record,) = out.iterdir()
    events = [json.loads(line) for line in (record / "events.jsonl").read_text().splitlines()]
    touching = [e for e in events if e["type"] == "touching_end_trace"]
    assert [(e["adapter_index"], e["kept"]) for e in touching] == [(1, True)]
    (inspection,) = [e for e in events if e["type"] == "inspection"]
    assert sorted(inspection["adapters_reached"]) == [0, 1, 2]
    assert sorted(p.name for p in (record / "overlays").glob("inspection_*.png")) == [f"inspection_{k:02d}.png" for k in range(3)]
