"""The waste report finds a move repeated on a look that showed no change, and nothing else."""

import json

import cv2
import numpy as np

from benchmarks.session_waste import main, session_waste


def _record(folder, looks_and_moves, *, blank_look=False):
    (folder / "observations").mkdir(parents=True)
    events = []
    for cycle, (look, move) in enumerate(looks_and_moves, start=1):
        events += [{"type": "cycle", "cycle": cycle}, {"type": "observation", "capture": cycle}]
        image = np.zeros((100, 100), np.uint8)
        if not blank_look:
            cv2.line(image, (20, 50), (80, 50), 230, 8)
        cv2.imwrite(str(folder / "observations" / f"{cycle:03d}.png"), image)
        if look is None:
            events.append({"type": "endpoints", "endpoints_px": []})
            continue
        events.append({"type": "endpoints", "endpoints_px": [[20.0, 50.0]]})
        end, crossings = look
        events.append({"type": "state", "trace_end": end, "crossing_visits": crossings, "topology": {"status": "knotted", "genus": 1}})
        events.append({"type": "action", "primitive": move, "ok": True})
    (folder / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in events))
    return folder


def test_a_dilation_from_the_same_look_as_the_last_one_is_a_repeat(tmp_path):
    moves = [(("RETRACE", 8), "partial_dilation"), (("RETRACE", 8), "partial_dilation"), (("RETRACE", 6), "partial_dilation")]
    waste = session_waste(_record(tmp_path / "s", moves))
    assert waste.executed["partial_dilation"] == 3 and waste.repeats["partial_dilation"] == 1


def test_the_same_look_after_another_kind_of_move_is_not_a_repeat(tmp_path):
    moves = [(("ENDPOINT", 8), "cage_pinch_dilation"), (("ENDPOINT", 8), "partial_dilation"), (("ENDPOINT", 8), "cage_pinch_dilation")]
    assert sum(session_waste(_record(tmp_path / "s", moves)).repeats.values()) == 0


def test_a_look_with_no_endpoint_is_counted_with_what_its_image_holds(tmp_path):
    waste = session_waste(_record(tmp_path / "s", [(None, None)], blank_look=True))
    assert (waste.no_endpoint_looks, waste.touching_end, waste.cable_at_border) == (1, 0, 0)


def test_whether_the_next_look_differed_is_counted_for_first_moves_and_repeats(tmp_path):
    moves = [(("RETRACE", 8), "partial_dilation"), (("RETRACE", 8), "partial_dilation"), (("RETRACE", 6), "partial_dilation")]
    waste = session_waste(_record(tmp_path / "s", moves))
    first, repeat = ("partial_dilation", False), ("partial_dilation", True)
    assert (waste.changed[first], waste.judged[first]) == (0, 1)  # the last move's next look never came
    assert (waste.changed[repeat], waste.judged[repeat]) == (1, 1)


def test_the_report_names_each_session_by_its_preset_folder(tmp_path, monkeypatch):
    monkeypatch.setattr(
        "sys.argv", ["session_waste.py", str(tmp_path / "out"), "--presets", "baseline", "--results", str(tmp_path / "waste.md")]
    )
    for preset, seed in (("baseline", 1), ("baseline", 2), ("untangle", 3)):
        folder = _record(tmp_path / "out" / preset / f"s{seed}", [(("RETRACE", 8), "partial_dilation")])
        (folder / "summary.json").write_text(json.dumps({"scene": "D1", "result": "success", "ground_truth_unknotted": True}))
    main()
    rows = [line for line in (tmp_path / "waste.md").read_text().splitlines() if line.startswith("| D1")]
    assert [row.split(" | ")[1:3] for row in rows] == [["baseline", "2 succeeded"]]


def test_whether_the_look_after_a_blind_perturbation_found_an_endpoint_is_counted_by_its_aim(tmp_path):
    folder = _record(tmp_path / "s", [(None, None)] * 4, blank_look=True)  # the observations
    pulled = {"type": "action", "primitive": "perturbation", "ok": True, "plan": {"touching_end_px": [5.0, 5.0]}}
    anywhere = {"type": "action", "primitive": "perturbation", "ok": True, "plan": {}}
    looks = [([], pulled), ([[20.0, 50.0]], anywhere), ([], anywhere), ([], None)]
    events = []
    for capture, (endpoints, move) in enumerate(looks, start=1):
        events += [{"type": "cycle"}, {"type": "observation", "capture": capture}, {"type": "endpoints", "endpoints_px": endpoints}]
        events += [move] if move else []
    (folder / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in events))
    waste = session_waste(folder)
    assert (waste.blind_found["touching end"], waste.blind_perturbed["touching end"]) == (1, 1)
    assert (waste.blind_found["anywhere"], waste.blind_perturbed["anywhere"]) == (0, 1)  # the move after a look that found one is not blind


def test_partial_dilations_report_how_far_apart_their_grasps_were(tmp_path):
    folder = _record(tmp_path / "s", [(("RETRACE", 8), "partial_dilation"), (("RETRACE", 6), "partial_dilation")])
    lines = (folder / "events.jsonl").read_text().splitlines()
    planned = iter([{"pinch_px": [0.0, 0.0], "cage_px": [30.0, 40.0]}, {}])  # the second from a record that kept no plan
    events = [json.loads(line) for line in lines]
    for event in events:
        if event["type"] == "action":
            event["plan"] = next(planned)
    (folder / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in events))
    assert session_waste(folder).partial_apart_px == [50.0]
