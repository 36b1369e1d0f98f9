"""Demonstration files (load, save, one clear error per bad file) and the mapping of their actions onto a trace."""

import numpy as np
import pytest
import yaml

from manipulation.demonstration import (
    FORMAT,
    Demonstration,
    DemonstrationAction,
    DemonstrationError,
    HeldStrand,
    TracePosition,
    load_demonstration,
    save_demonstration,
)
from manipulation.demonstration_mapping import crossing_arcs_px, map_action, record_action

PX_PER_M = 500.0


def _demo() -> Demonstration:
    return Demonstration(
        knot="3_1",
        replay_by="fraction",
        final_crossings=1,
        actions=(
            DemonstrationAction(TracePosition(0.05, 0, 0.1), 0.2, -0.1, 0.05, "left", 0),
            DemonstrationAction(TracePosition(0.3, 1, 0.5), -0.05, 0.15, 0.08, "right", 1, HeldStrand(TracePosition(0.4, 2, 0.25), 0.09)),
        ),
        description="two moves, the second under a held strand",
    )


def _raw() -> dict:
    return {
        "format": FORMAT,
        "knot": "3_1",
        "replay_by": "fraction",
        "final_crossings": 1,
        "actions": [
            {
                "arm": "left",
                "crossings_before": 0,
                "pick": {"arc_m": 0.05, "interval": 0, "fraction": 0.1},
                "displacement": {"along_m": 0.2, "across_m": -0.1},
                "lift_m": 0.05,
            },
            {
                "arm": "right",
                "crossings_before": 1,
                "pick": {"arc_m": 0.3, "interval": 1, "fraction": 0.5},
                "displacement": {"along_m": -0.05, "across_m": 0.15},
                "lift_m": 0.08,
                "hold": {"arc_m": 0.4, "interval": 2, "fraction": 0.25, "lift_m": 0.09},
            },
        ],
    }


def test_a_saved_demonstration_loads_back_equal(tmp_path):
    path = tmp_path / "demo.yaml"
    save_demonstration(_demo(), path)
    assert yaml.safe_load(path.read_text())["format"] == "handloom-demonstration/2"
    assert load_demonstration(path) == _demo()


def test_a_version_1_file_still_loads_and_may_not_hold_a_strand(tmp_path):
    raw = _raw()
    raw["format"] = "handloom-demonstration/1"
    del raw["actions"][1]["hold"]
    path = tmp_path / "v1.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    assert [a.hold for a in load_demonstration(path).actions] == [None, None]
    raw["actions"][1]["hold"] = _raw()["actions"][1]["hold"]
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    with pytest.raises(DemonstrationError, match="action 1, field 'hold': expected a known field"):
        load_demonstration(path)
    assert [_demo().crossings_before(step) for step in range(3)] == [0, 1, 1]  # each action's, then the final count


def _edit(raw: dict, path: tuple, value) -> dict:
    target = raw
    for key in path[:-1]:
        target = target[key]
    if value is _DELETE:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return raw


_DELETE = object()


@pytest.mark.parametrize(
    "where, value, action, field, expected",
    [
        (("actions", 1, "lift_m"), _DELETE, 1, "lift_m", "missing"),
        (("actions", 0, "pick", "fraction"), _DELETE, 0, "pick.fraction", "missing"),
        (("knot",), _DELETE, None, "knot", "missing"),
        (("actions", 0, "arm"), 3, 0, "arm", "a string"),
        (("actions", 1, "pick", "arc_m"), "far", 1, "pick.arc_m", "a number"),
        (("actions", 0, "crossings_before"), 1.5, 0, "crossings_before", "an integer"),
        (("actions", 0, "displacement"), [0.1, 0.2], 0, "displacement", "a mapping"),
        (("format",), "handloom-demonstration/3", None, "format", "['handloom-demonstration/1', 'handloom-demonstration/2']"),
        (("actions", 1, "hold", "lift_m"), 0.9, 1, "hold.lift_m", "[0.01, 0.4]"),
        (("actions", 1, "hold", "interval"), 3, 1, "hold.interval", "[0, 2]"),
        (("actions", 1, "hold"), 0.4, 1, "hold", "a mapping"),
        (("format",), _DELETE, None, "format", "missing"),
        (("actions", 1, "pick", "fraction"), 1.5, 1, "pick.fraction", "[0.0, 1.0]"),
        (("actions", 0, "lift_m"), 0.0, 0, "lift_m", "[0.01, 0.4]"),
        (("actions", 0, "lift_m"), float("nan"), 0, "lift_m", "[0.01, 0.4]"),
        (("actions", 1, "displacement", "across_m"), 5.0, 1, "displacement.across_m", "[-2.0, 2.0]"),
        (("actions", 0, "pick", "interval"), 1, 0, "pick.interval", "[0, 0]"),
        (("actions", 1, "arm"), "middle", 1, "arm", "['left', 'right']"),
        (("replay_by",), "nearest", None, "replay_by", "['fraction', 'arc_length']"),
        (("actions", 0, "speed"), 1.0, 0, "speed", "a known field"),
        (("actions",), [], None, "actions", "at least one action"),
        (("actions", 1), "pick here", 1, "<root>", "a mapping"),
    ],
)
def test_a_bad_file_raises_one_error_naming_file_action_and_field(tmp_path, where, value, action, field, expected):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(_edit(_raw(), where, value), sort_keys=False))
    with pytest.raises(DemonstrationError) as caught:
        load_demonstration(path)
    message = str(caught.value)
    assert isinstance(caught.value, ValueError)
    assert message.startswith(f"{path}: ")
    assert f"field '{field}'" in message and expected in message
    assert (caught.value.action, caught.value.field) == (action, field)
    assert (f"action {action}," in message) == (action is not None)


def test_malformed_yaml_and_a_missing_file_are_named(tmp_path):
    broken = tmp_path / "broken.yaml"
    broken.write_text("format: handloom-demonstration/1\nactions: [\n  - arm: left\n")
    with pytest.raises(DemonstrationError, match=r"broken\.yaml: field '<file>': expected valid YAML"):
        load_demonstration(broken)
    with pytest.raises(DemonstrationError, match=r"absent\.yaml: field '<file>': expected a readable demonstration file"):
        load_demonstration(tmp_path / "absent.yaml")
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\xff\xfe\x00format")
    with pytest.raises(DemonstrationError, match=r"binary\.yaml: field '<file>': expected a UTF-8 text file"):
        load_demonstration(binary)
    scalar = tmp_path / "scalar.yaml"
    scalar.write_text("just words\n")
    with pytest.raises(DemonstrationError, match="field '<root>': expected a mapping"):
        load_demonstration(scalar)


def test_save_refuses_a_demonstration_that_would_not_load(tmp_path):
    bad = Demonstration("3_1", "fraction", 0, (DemonstrationAction(TracePosition(0.1, 0, 2.0), 0.0, 0.0, 0.05, "left", 0),))
    with pytest.raises(DemonstrationError, match="pick.fraction"):
        save_demonstration(bad, tmp_path / "bad.yaml")
    assert not (tmp_path / "bad.yaml").exists()


# ---- mapping ----------------------------------------------------------------------------------


def _loop_trace() -> tuple[np.ndarray, np.ndarray]:
    """A trace (px) that runs right, loops back over itself, and runs on: two visits of one crossing."""
    t = np.linspace(-1.0, 2 * np.pi + 1.0, 300)  # a prolate cycloid's arch: one loop
    x = 130 + 60 * t + 100 * np.sin(t)
    y = 300 + 100 * np.cos(t)
    trace = np.column_stack([x, y])
    from perception.topology import find_self_crossings

    hits = find_self_crossings(trace)
    assert len(hits) == 1
    positions = np.array([hits[0].i + hits[0].t_i, hits[0].j + hits[0].t_j])
    return trace, positions


def _rotate(points, angle, centre=(320.0, 240.0), shift=(0.0, 0.0)):
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.array([[c, -s], [s, c]])
    return (np.asarray(points, float) - centre) @ rotation.T + centre + shift


@pytest.mark.parametrize("by", ["fraction", "arc_length"])
def test_record_then_map_on_the_same_trace_gives_back_the_pick_and_place(by):
    trace, positions = _loop_trace()
    for pick_index, place in ((40, (150.0, 420.0)), (150, (330.0, 100.0)), (280, (520.0, 200.0))):
        pick = trace[pick_index]
        action = record_action(trace, positions, pick, place, px_per_m=PX_PER_M, arm="left", lift_m=0.05, crossings=1)
        mapped = map_action(trace, positions, action, px_per_m=PX_PER_M, by=by)
        np.testing.assert_allclose(mapped.pick_px, pick, atol=1e-6)
        np.testing.assert_allclose(mapped.place_px, place, atol=1e-6)
        assert (mapped.arm, mapped.lift_m) == ("left", 0.05)


def test_the_pick_is_placed_between_the_crossing_visits_around_it():
    trace, positions = _loop_trace()
    visits = crossing_arcs_px(trace, positions)
    before, between, after = (
        record_action(trace, positions, trace[i], trace[i] + 5, px_per_m=PX_PER_M, arm="right", lift_m=0.05, crossings=1)
        for i in (10, 150, 290)
    )
    assert (before.pick.interval, between.pick.interval, after.pick.interval) == (0, 1, 2)
    middle_arc_px = between.pick.arc_m * PX_PER_M
    assert between.pick.fraction == pytest.approx((middle_arc_px - visits[0]) / (visits[1] - visits[0]))


@pytest.mark.parametrize("by", ["fraction", "arc_length"])
def test_on_a_shifted_and_rotated_trace_the_mapped_points_move_with_it(by):
    trace, positions = _loop_trace()
    pick, place = trace[120], np.array([260.0, 430.0])
    action = record_action(trace, positions, pick, place, px_per_m=PX_PER_M, arm="left", lift_m=0.05, crossings=1)
    angle, shift = 0.7, (35.0, -20.0)
    moved = _rotate(trace, angle, shift=shift)
    mapped = map_action(moved, positions, action, px_per_m=PX_PER_M, by=by)
    np.testing.assert_allclose(mapped.pick_px, _rotate(pick[None], angle, shift=shift)[0], atol=1e-6)
    np.testing.assert_allclose(mapped.place_px, _rotate(place[None], angle, shift=shift)[0], atol=1e-6)
    unmoved = map_action(trace, positions, action, px_per_m=PX_PER_M, by=by)
    assert np.linalg.norm(np.subtract(mapped.place_px, unmoved.place_px)) > 50  # it did move


def _pass_under(trace, positions):
    """The end (trace[10]) carried under the strand at trace[170], held 9 cm up."""
    return record_action(
        trace,
        positions,
        trace[10],
        (300.0, 250.0),
        px_per_m=PX_PER_M,
        arm="right",
        lift_m=0.011,
        crossings=1,
        hold_px=trace[170],
        hold_lift_m=0.09,
    )


@pytest.mark.parametrize("by", ["fraction", "arc_length"])
def test_a_held_strand_moves_with_the_trace_as_the_pick_does(by):
    trace, positions = _loop_trace()
    action = _pass_under(trace, positions)
    assert (action.hold.at.interval, action.hold.lift_m) == (1, 0.09)
    angle, shift = -0.4, (10.0, 25.0)
    mapped = map_action(_rotate(trace, angle, shift=shift), positions, action, px_per_m=PX_PER_M, by=by)
    np.testing.assert_allclose(mapped.hold_px, _rotate(trace[170][None], angle, shift=shift)[0], atol=1e-6)
    assert mapped.hold_lift_m == 0.09
    plain = record_action(trace, positions, trace[10], trace[10], px_per_m=PX_PER_M, arm="left", lift_m=0.05, crossings=1)
    assert map_action(trace, positions, plain, px_per_m=PX_PER_M, by=by).hold_px is None


def test_a_held_strand_the_trace_cannot_hold_is_refused_naming_it():
    trace, positions = _loop_trace()
    action = _pass_under(trace, positions)
    with pytest.raises(ValueError, match="held strand lies after crossing visit 1, but the trace has 0 visits"):
        map_action(trace, [], action, px_per_m=PX_PER_M, by="fraction")
    with pytest.raises(ValueError, match="held strand lies .* m along the cable, but the trace is"):
        map_action(trace[:120], positions[:0], action, px_per_m=PX_PER_M, by="arc_length")
    with pytest.raises(ValueError, match="needs hold_lift_m"):
        record_action(trace, positions, trace[10], trace[10], px_per_m=PX_PER_M, arm="right", lift_m=0.05, crossings=1, hold_px=trace[170])


def test_by_fraction_follows_the_crossings_by_arc_length_the_cable():
    trace, positions = _loop_trace()
    action = record_action(trace, positions, trace[150], trace[150], px_per_m=PX_PER_M, arm="left", lift_m=0.05, crossings=1)
    # the same cable traced from 30 px further along: the crossings come 30 px earlier
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(trace, axis=0), axis=1))])
    start = int(np.searchsorted(arc, 30.0))
    shorter = trace[start:]
    by_fraction = map_action(shorter, positions - start, action, px_per_m=PX_PER_M, by="fraction")
    by_arc = map_action(shorter, positions - start, action, px_per_m=PX_PER_M, by="arc_length")
    assert np.linalg.norm(np.subtract(by_fraction.pick_px, trace[150])) < 2.0
    assert np.linalg.norm(np.subtract(by_arc.pick_px, trace[150])) > 20.0


def test_a_trace_that_cannot_hold_the_pick_is_refused():
    trace, positions = _loop_trace()
    action = record_action(trace, positions, trace[290], trace[290], px_per_m=PX_PER_M, arm="left", lift_m=0.05, crossings=1)
    with pytest.raises(ValueError, match="after crossing visit 2, but the trace has 0 visits"):
        map_action(trace, [], action, px_per_m=PX_PER_M, by="fraction")
    with pytest.raises(ValueError, match="m along the cable, but the trace is"):
        map_action(trace[:100], [], action, px_per_m=PX_PER_M, by="arc_length")
    with pytest.raises(ValueError, match="crossing positions must lie on the trace"):
        map_action(trace, [500.0], action, px_per_m=PX_PER_M, by="fraction")


@pytest.mark.parametrize("hold_px", [(150.0, 130.0), (150.0, 70.0)])
def test_a_carry_moved_aside_keeps_pick_and_hold_and_moves_its_place_square_to_it_away_from_the_held_strand(hold_px):
    from manipulation.demonstration_mapping import MappedAction, carry_moved_aside

    mapped = MappedAction((100.0, 100.0), (300.0, 100.0), 0.1, "left", 0.011, hold_px=hold_px, hold_lift_m=0.09)
    aside = carry_moved_aside(mapped, 20.0)
    assert (aside.pick_px, aside.hold_px, aside.hold_lift_m) == (mapped.pick_px, mapped.hold_px, mapped.hold_lift_m)
    away = -np.sign(hold_px[1] - 100.0)
    assert aside.place_px == pytest.approx((300.0, 100.0 + away * 20.0))


def test_only_a_held_strands_carry_with_a_length_moves_aside():
    from manipulation.demonstration_mapping import MappedAction, carry_moved_aside

    with pytest.raises(ValueError, match="holds a strand"):
        carry_moved_aside(MappedAction((0.0, 0.0), (10.0, 0.0), 0.1, "left", 0.011), 20.0)
    with pytest.raises(ValueError, match="no length"):
        carry_moved_aside(MappedAction((5.0, 5.0), (5.0, 5.0), 0.1, "left", 0.011, hold_px=(9.0, 9.0), hold_lift_m=0.09), 20.0)


@pytest.mark.parametrize("hold_px, side", [((150.0, 130.0), -1.0), ((150.0, 70.0), 1.0), ((150.0, 100.0), 1.0)])
def test_a_carry_bent_round_the_hold_passes_its_clearance_from_the_hold_on_the_side_its_line_passes(hold_px, side):
    from manipulation.demonstration_mapping import MappedAction, carry_around_the_hold

    mapped = MappedAction((100.0, 100.0), (300.0, 100.0), 0.1, "left", 0.011, hold_px=hold_px, hold_lift_m=0.09)
    bent = carry_around_the_hold(mapped, 75.0)
    assert (bent.pick_px, bent.place_px, bent.hold_px) == (mapped.pick_px, mapped.place_px, mapped.hold_px)
    assert bent.carry_via_px == pytest.approx((150.0, hold_px[1] + side * 75.0))  # a line through the hold goes round its left
    with pytest.raises(ValueError, match="clearance_px"):
        carry_around_the_hold(mapped, 0.0)
    with pytest.raises(ValueError, match="holds a strand"):
        carry_around_the_hold(MappedAction((0.0, 0.0), (10.0, 0.0), 0.1, "left", 0.011), 75.0)


@pytest.mark.parametrize("end, arc_px", [("free", 11.0), ("adapter", 40.0)])
def test_a_point_put_back_is_picked_on_the_trace_of_now_and_placed_where_it_lay_on_the_first_trace(end, arc_px):
    from manipulation.demonstration_mapping import put_back_where_it_began

    first = np.stack([np.linspace(100.0, 900.0, 81), np.full(81, 300.0)], axis=1)  # straight out from the adapter at x = 900
    now = np.array([[400.0, 100.0], [400.0, 500.0], [800.0, 500.0]])  # bent back on itself, 800 px long, adapter at (800, 500)
    moved = put_back_where_it_began(now, first, px_per_m=1000.0, end=end, arc_m=arc_px / 1000.0, lift_m=0.04)
    if end == "free":
        assert moved.pick_px == pytest.approx((400.0, 100.0 + arc_px)) and moved.place_px == pytest.approx((100.0 + arc_px, 300.0))
    else:
        assert moved.pick_px == pytest.approx((800.0 - arc_px, 500.0)) and moved.place_px == pytest.approx((900.0 - arc_px, 300.0))
    assert (moved.arm, moved.lift_m, moved.hold_px) == (None, 0.04, None)  # either arm, whichever reaches; nothing held


def test_a_put_back_refuses_a_trace_too_short_for_its_point_and_an_unknown_end():
    from manipulation.demonstration_mapping import put_back_where_it_began

    long, short = np.array([[0.0, 0.0], [500.0, 0.0]]), np.array([[0.0, 0.0], [20.0, 0.0]])
    with pytest.raises(ValueError, match="the first trace is 0.020 m long, too short for a point 0.04 m from its adapter end"):
        put_back_where_it_began(long, short, px_per_m=1000.0, end="adapter", arc_m=0.04, lift_m=0.03)
    with pytest.raises(ValueError, match=r"end must be one of \('free', 'adapter'\), got 'middle'"):
        put_back_where_it_began(long, long, px_per_m=1000.0, end="middle", arc_m=0.04, lift_m=0.03)
