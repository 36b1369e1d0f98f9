"""Multi-cable inspection: each cable traced from its free end names the adapter it reaches, or where it ended."""

from __future__ import annotations

import numpy as np
import pytest

from config import load_config
from hardware.sim.rendering import CableDrawing, render_cables
from perception.endpoints import TouchingEnd, detect_endpoints, detect_touching_ends
from perception.inspection import (
    BackTrace,
    InspectionEnd,
    InspectionResult,
    adapters_not_reached_once,
    agreeing_with_back_traces,
    draw_inspection,
    ends_not_traced,
    every_cable_at_an_adapter,
    free_ends,
    inspect_cables,
    reaching_unreached,
    starts_behind_touching_ends,
    trace_back,
)

SHAPE_HW = (480, 640)
PX_PER_M = 1032.0
RADIUS_PX = 4.0
ADAPTER_PX = 31.0  # 3 cm at 1032 px/m, drawn 2.5 radii wide, as the scene library's adapters


def _line(start, end, count: int = 300) -> np.ndarray:
    return np.column_stack([np.linspace(start[0], end[0], count), np.linspace(start[1], end[1], count)])


def _with_adapter(line: np.ndarray, height_m: float) -> tuple[CableDrawing, np.ndarray]:
    """The cable drawn with an adapter over its last ADAPTER_PX, and the adapter's middle."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
    radius = np.where(arc >= arc[-1] - ADAPTER_PX, 2.5 * RADIUS_PX, RADIUS_PX)
    middle = np.array([np.interp(arc[-1] - ADAPTER_PX / 2, arc, line[:, k]) for k in (0, 1)])
    return CableDrawing(line, np.full(len(line), height_m), radius), middle


def _render(drawings: list[CableDrawing]) -> np.ndarray:
    view = render_cables(drawings, SHAPE_HW, load_config().appearance, px_per_m=PX_PER_M, camera_height_m=1.0, rng=np.random.default_rng(0))
    return view.image


@pytest.fixture(scope="module")
def crossing_an_adapter():
    """Cable 0 runs left to right into its adapter; cable 1 runs up, across cable 0's adapter, into its own."""
    first, first_adapter = _with_adapter(_line((60, 150), (560, 150)), 0.004)
    second, second_adapter = _with_adapter(_line((545, 440), (545, 40)), 0.012)
    return _render([first, second]), np.array([first_adapter, second_adapter]), (first.points_px[0], second.points_px[0])


def test_each_cable_names_its_own_adapter_and_one_it_only_crosses_is_passed(crossing_an_adapter):
    image, adapters, starts = crossing_an_adapter
    first, second = inspect_cables(image, starts, adapters, method="analytic")
    assert (first.adapter_index, first.ended_by, first.passed_adapters) == (0, InspectionEnd.ADAPTER, ())
    assert (second.adapter_index, second.ended_by, second.passed_adapters) == (1, InspectionEnd.ADAPTER, (0,))
    assert np.linalg.norm(second.trace_px[-1] - adapters[1]) <= 15.0
    assert every_cable_at_an_adapter((first, second), len(adapters))


def test_a_cable_that_runs_past_the_only_adapter_is_reported_as_ending_elsewhere(crossing_an_adapter):
    image, adapters, starts = crossing_an_adapter
    (result,) = inspect_cables(image, [starts[1]], adapters[:1], method="analytic")
    assert result.adapter_index is None
    assert result.passed_adapters == (0,)


def test_a_trace_to_an_adapter_longer_than_any_cable_names_no_adapter(crossing_an_adapter):
    """Cable 0 is about 500 px long: in a workcell whose longest cable is 400 px, a trace that long left its cable."""
    image, adapters, starts = crossing_an_adapter
    (within,) = inspect_cables(image, [starts[0]], adapters, cable_length_px=500.0)
    (over,) = inspect_cables(image, [starts[0]], adapters, cable_length_px=400.0)
    assert (within.adapter_index, within.ended_by) == (0, InspectionEnd.ADAPTER)
    assert (over.adapter_index, over.ended_by) == (None, InspectionEnd.OVER_LENGTH)
    assert np.array_equal(over.trace_px, within.trace_px)  # the trace is kept, for its picture
    with pytest.raises(ValueError, match="cable_length_px"):
        inspect_cables(image, [starts[0]], adapters, cable_length_px=0.0)


def _arc(centre, radius: float, from_deg: float, to_deg: float, count: int = 200) -> np.ndarray:
    angle = np.radians(np.linspace(from_deg, to_deg, count))
    return np.column_stack([centre[0] + radius * np.cos(angle), centre[1] + radius * np.sin(angle)])


def test_a_cable_that_runs_past_an_adapter_beside_it_and_bends_away_is_traced_on_to_its_own():
    """Cable 1 comes up against the side of cable 0's adapter and bends away past it: no straight ray beyond finds it."""
    first, first_adapter = _with_adapter(_line((60, 150), (460, 150)), 0.004)
    x = first_adapter[0] + 3.5 * RADIUS_PX  # touching the adapter's side (2.5 radii) with its own (1 radius)
    path = np.vstack([_line((x, 440), (x, 150)), _arc((x + 40, 150), 40, 180, 270)[1:], _line((x + 40, 110), (630, 110))[1:]])
    second, second_adapter = _with_adapter(path, 0.012)
    adapters = np.array([first_adapter, second_adapter])
    (result,) = inspect_cables(_render([first, second]), [second.points_px[0]], adapters, method="analytic")
    assert (result.adapter_index, result.ended_by, result.passed_adapters) == (1, InspectionEnd.ADAPTER, (0,))


def test_a_cable_leaving_the_view_is_reported_as_such_not_matched_to_an_adapter():
    plugged, adapter = _with_adapter(_line((60, 300), (400, 300)), 0.004)
    leaving = CableDrawing(_line((100, 100), (700, 100)), np.full(300, 0.004), RADIUS_PX)
    (result,) = inspect_cables(_render([plugged, leaving]), [leaving.points_px[0]], [adapter], method="analytic")
    assert (result.adapter_index, result.ended_by) == (None, InspectionEnd.EDGE)
    assert not every_cable_at_an_adapter((result,), 1)
    assert adapters_not_reached_once((result,), 1) == (0,)
    assert draw_inspection(_render([plugged, leaving]), result, [adapter]).shape == (*SHAPE_HW, 3)


def test_the_ends_at_adapters_are_not_starts():
    adapters = [(100.0, 100.0), (300.0, 300.0)]
    ends = [(110.0, 95.0), (50.0, 400.0), (320.0, 310.0), (500.0, 60.0)]
    assert free_ends(ends, adapters) == ((50.0, 400.0), (500.0, 60.0))


def test_an_inspection_without_adapters_says_so(crossing_an_adapter):
    image, _, starts = crossing_an_adapter
    with pytest.raises(ValueError, match="adapters_px is empty"):
        inspect_cables(image, starts, [])
    with pytest.raises(ValueError, match="starts_px must be a list of finite"):
        inspect_cables(image, [(1.0, 2.0, 3.0)], [(5.0, 5.0)])


@pytest.mark.slow
def test_a_simulated_a1_scene_names_each_cables_own_adapter():
    from benchmarks.tracing import scene_cases

    cases = scene_cases("A1", 500)  # a development seed, outside the benchmark's held-out range
    results = inspect_cables(cases[0].image, [c.start_xy for c in cases], cases[0].endpoints)  # the learned tracer
    assert [r.adapter_index for r in results] == [c.cable for c in cases] == [0, 1, 2]


def test_a_cable_whose_end_lies_against_another_strand_is_traced_from_behind_that_end():
    """Cable 1's end touches cable 0's side: the endpoint detector finds no free end of it, the T junction does."""
    first, first_adapter = _with_adapter(_line((60, 150), (560, 150)), 0.004)
    second, second_adapter = _with_adapter(_line((300, 150 + 2 * RADIUS_PX), (300, 440)), 0.004)
    image, adapters = _render([first, second]), np.array([first_adapter, second_adapter])
    ends = free_ends([e.xy for e in detect_endpoints(image)], adapters)
    assert len(ends) == 1 and np.allclose(ends[0], (60, 150), atol=3)
    starts = starts_behind_touching_ends(detect_touching_ends(image), ends)
    assert len(starts) == 1 and abs(starts[0][0] - 300) < 3 and 160 < starts[0][1] < 175  # on its own cable, clear of the junction
    (traced,) = inspect_cables(image, starts, adapters)
    assert traced.adapter_index == 1


def test_ends_against_strands_already_traced_are_skipped_and_only_unreached_adapters_are_added():
    touching = [TouchingEnd((100.0, 100.0), (1.0, 0.0)), TouchingEnd((300.0, 300.0), (0.0, -1.0))]
    assert starts_behind_touching_ends(touching, [(105.0, 110.0)]) == ((300.0, 285.0),)
    traced = (InspectionResult((0.0, 0.0), 0, InspectionEnd.ADAPTER, np.zeros((2, 2)), 2, 0.0),)
    again, new, twice, lost = (
        InspectionResult(
            (9.0, 9.0), adapter, InspectionEnd.ADAPTER if adapter is not None else InspectionEnd.LOST, np.zeros((2, 2)), 2, 0.0
        )
        for adapter in (0, 1, 1, None)
    )
    assert reaching_unreached(traced, [again, new, twice, lost]) == (new,)


def test_an_adapters_cable_traced_back_runs_across_another_adapter_to_its_free_end(crossing_an_adapter):
    """Cable 1 crosses cable 0's adapter on its way: traced back from its own adapter it goes on to its free end."""
    image, adapters, starts = crossing_an_adapter
    ends = [e.xy for e in detect_endpoints(image)]
    (untraced,) = trace_back(image, ends, adapters, [1], [starts[0]])
    assert (untraced.adapter_index, untraced.start_index, untraced.never_left_adapter) == (1, None, False)
    (end,) = ends_not_traced([untraced])
    assert np.linalg.norm(np.subtract(end, starts[1])) < 15
    (traced,) = trace_back(image, ends, adapters, [1], starts)
    assert traced.start_index == 1 and ends_not_traced([traced]) == ()


def test_a_free_end_beside_another_cables_adapter_is_found_by_the_back_trace_and_settled_both_ways():
    """Cable 1's free end lies 28 px below cable 0's adapter, so the detector's end there counts as the adapter's own."""
    first, first_adapter = _with_adapter(_line((60, 150), (400, 150)), 0.004)
    second, second_adapter = _with_adapter(_line((first_adapter[0], 150 + 28), (first_adapter[0], 440)), 0.004)
    image, adapters = _render([first, second]), np.array([first_adapter, second_adapter])
    ends = [e.xy for e in detect_endpoints(image)]
    starts = free_ends(ends, adapters)
    assert len(starts) == 1 and np.allclose(starts[0], (60, 150), atol=3)  # cable 1's free end is taken for adapter 0's
    (first_trace,) = inspect_cables(image, starts, adapters)
    (back,) = trace_back(image, ends, adapters, [1], starts)
    assert (back.start_index, back.never_left_adapter, back.came_back) == (None, False, False)
    (end,) = ends_not_traced([back])
    assert np.linalg.norm(np.subtract(end, second.points_px[0])) < 12
    forwards = inspect_cables(image, [end], adapters)
    settled = agreeing_with_back_traces((first_trace,), [back], forwards)
    assert [r.adapter_index for r in settled] == [0, 1]


def test_a_back_trace_that_came_back_to_its_adapter_offers_both_of_its_ends_and_keeps_the_one_whose_trace_agrees():
    trace = np.array([(100.0, 100.0), (300.0, 300.0), (110.0, 105.0)])
    came_back = BackTrace(0, trace, None, False, True, 30, 0.1)
    assert ends_not_traced([came_back]) == ((110.0, 105.0), (100.0, 100.0))
    lost = InspectionResult((110.0, 105.0), None, InspectionEnd.LOST, trace[::-1], 30, 0.1)
    reaches = InspectionResult((100.0, 100.0), 0, InspectionEnd.ADAPTER, trace, 30, 0.1)
    assert agreeing_with_back_traces((), [came_back], [lost, reaches]) == (reaches,)
    never_left = BackTrace(0, trace[:1], None, True, False, 1, 0.1)
    assert ends_not_traced([never_left]) == ()


def test_an_adapter_whose_cap_lies_against_another_strand_is_traced_back_from_its_tip():
    """Cable 0's adapter ends against cable 1, so the detector finds no end there; its tip is found from the mask."""
    first, first_adapter = _with_adapter(_line((60, 150), (400, 150)), 0.004)
    second, second_adapter = _with_adapter(_line((414, 440), (414, 40)), 0.012)
    image, adapters = _render([first, second]), np.array([first_adapter, second_adapter])
    ends = [e.xy for e in detect_endpoints(image)]
    assert min(np.linalg.norm(np.subtract(e, first_adapter)) for e in ends) > 30  # no end at adapter 0
    (back,) = trace_back(image, ends, adapters, [0], [second.points_px[0]])
    assert (back.adapter_index, back.start_index, back.never_left_adapter) == (0, None, False)
    (end,) = ends_not_traced([back])
    assert np.linalg.norm(np.subtract(end, first.points_px[0])) < 15


def test_an_adapter_without_a_detected_end_or_a_tip_to_start_from_is_not_traced_back(crossing_an_adapter):
    image, adapters, starts = crossing_an_adapter
    nowhere = np.array([[300.0, 400.0]])  # an adapter position with no adapter drawn: no axis, no tip
    assert trace_back(image, [starts[0]], nowhere, [0], starts) == ()


def test_a_back_trace_that_runs_past_its_cables_end_onto_another_strand_is_cut_at_the_cables_length():
    """Cable 1's end lies on top of cable 0: the back trace from cable 1's adapter goes on along cable 0 unless cut."""
    first, first_adapter = _with_adapter(_line((60, 150), (560, 150)), 0.004)
    second, second_adapter = _with_adapter(_line((420, 440), (300, 150))[::-1], 0.012)
    image, adapters = _render([first, second]), np.array([first_adapter, second_adapter])
    ends = [e.xy for e in detect_endpoints(image)]
    tip, length_px = np.array([300.0, 150.0]), float(np.hypot(120, 290))
    (uncut,) = trace_back(image, ends, adapters, [1], [])
    (cut,) = trace_back(image, ends, adapters, [1], [], cable_length_px=length_px)
    assert np.linalg.norm(uncut.trace_px[-1] - tip) > 60  # it went on along cable 0
    assert np.linalg.norm(cut.trace_px[-1] - tip) < 12 and not cut.never_left_adapter
    assert len(cut.trace_px) < len(uncut.trace_px)
    with pytest.raises(ValueError, match="cable_length_px"):
        trace_back(image, ends, adapters, [1], [], cable_length_px=0.0)


def test_a_back_trace_to_a_start_a_little_longer_than_the_cable_is_kept_whole_and_a_much_longer_one_is_cut(crossing_an_adapter):
    image, adapters, starts = crossing_an_adapter
    ends = [e.xy for e in detect_endpoints(image)]
    (whole,) = trace_back(image, ends, adapters, [1], starts)
    traced_px = float(np.sum(np.linalg.norm(np.diff(whole.trace_px, axis=0), axis=1)))
    (within_error,) = trace_back(image, ends, adapters, [1], starts, cable_length_px=traced_px / 1.03)
    (too_long,) = trace_back(image, ends, adapters, [1], starts, cable_length_px=traced_px / 1.2)
    assert whole.start_index == within_error.start_index == 1
    assert too_long.start_index is None and len(too_long.trace_px) < len(whole.trace_px)
