"""Topology: Gauss codes, cancellation, the paper's rule, invariants, and the crossing finder."""

from __future__ import annotations

import multiprocessing
import time

import knot_floer_homology
import numpy as np
import pytest
import spherogram

from perception.topology import (
    Visit,
    cancel_crossings,
    close_over,
    code_from_pd,
    compute_invariants,
    diagram_faces,
    find_self_crossings,
    gauss_code_from_crossings,
    gauss_code_from_polyline,
    is_planar,
    paper_knot_rule,
    pd_code,
)
from perception.topology import analyze as analyze_within
from perception.topology.invariants import INLINE_MAX_CROSSINGS

UNHURRIED_S = 60.0  # a verdict test must not turn "unknown" on a loaded machine; the time limit has tests of its own


def analyze(code, *, time_limit_s: float = UNHURRIED_S):
    return analyze_within(code, time_limit_s=time_limit_s)


# ---------------------------------------------------------------- helpers


def _tabulated(name: str) -> list[Visit]:
    """Closed Gauss code of a tabulated knot; 'a#b' builds the connected sum."""
    links = [spherogram.Link(part) for part in name.split("#")]
    knot = links[0]
    for other in links[1:]:
        knot = knot.connected_sum(other)
    return list(code_from_pd(knot.PD_code()))


def _insert_kink(code: list[Visit], rng: np.random.Generator, new_id: int) -> list[Visit]:
    position = int(rng.integers(len(code) + 1))
    over_first = bool(rng.random() < 0.5)
    sign = int(rng.choice([-1, 1]))
    kink = [Visit(new_id, over_first, sign), Visit(new_id, not over_first, sign)]
    return code[:position] + kink + code[position:]


def _insert_bigon(code: list[Visit], rng: np.random.Generator, new_id: int) -> list[Visit]:
    """Push strand 2 under strand 1 across a shared face (a Reidemeister II move).

    Edge k is the stretch before visit k. The face lies right of a forward edge, so strand 2
    is on strand 1's right iff e1 is forward; the strands run parallel iff exactly one of the
    two edges is walked forward. Parallel strands meet the new crossings in the same order.
    """
    faces = [face for face in diagram_faces(code, closed=True).faces if len(face) >= 2]
    face = faces[int(rng.integers(len(faces)))]
    k1, k2 = rng.choice(len(face), size=2, replace=False)
    e1, e2 = face[k1], face[k2]
    right = 1 if e1.forward else -1
    parallel = e1.forward != e2.forward
    sign_x = right if parallel else -right
    x, y = new_id, new_id + 1
    over_pair = [Visit(x, True, sign_x), Visit(y, True, -sign_x)]
    under_pair = [Visit(x, False, sign_x), Visit(y, False, -sign_x)]
    if not parallel:
        under_pair.reverse()
    code = list(code)
    for edge, pair in sorted([(e1.edge, over_pair), (e2.edge, under_pair)], key=lambda p: -p[0]):
        code[edge:edge] = pair
    return code


def _scramble(code: list[Visit], seed: int, moves: int) -> list[Visit]:
    """Random R1 kinks and R2 pairs on a closed code; each step must stay a planar diagram."""
    rng = np.random.default_rng(seed)
    for _ in range(moves):
        new_id = max((v.crossing_id for v in code), default=-1) + 1
        if not code or rng.random() < 0.4:
            code = _insert_kink(code, rng, new_id)
        else:
            code = _insert_bigon(code, rng, new_id)
        assert is_planar(code, closed=True)
    return code


def _closed_over_everything(points: np.ndarray, heights: np.ndarray, gap: float = 1e-4):
    """The same cable in 3D, joined end to start by a straight segment above everything."""
    start, end = points[0], points[-1]
    top = heights.max() + 1.0
    arc = np.array([end + gap * (start - end), start + gap * (end - start)])
    return np.vstack([points, arc]), np.concatenate([heights, [top, top]])


def _brute_force_crossings(points: np.ndarray) -> list[tuple[int, int, float, float]]:
    found = []
    for i in range(len(points) - 1):
        for j in range(i + 2, len(points) - 1):
            (px, py), (rx, ry) = points[i], points[i + 1] - points[i]
            (qx, qy), (sx, sy) = points[j], points[j + 1] - points[j]
            denominator = rx * sy - ry * sx
            if denominator == 0:
                continue
            t = ((qx - px) * sy - (qy - py) * sx) / denominator
            u = ((qx - px) * ry - (qy - py) * rx) / denominator
            if 0 < t < 1 and 0 < u < 1:
                found.append((i, j, t, u))
    return found


# ------------------------------------------------------------ PD and faces


@pytest.mark.parametrize("name", ["3_1", "4_1", "5_2", "6_3"])
def test_pd_code_round_trips_spherogram(name):
    pd = spherogram.Link(name).PD_code()
    code = code_from_pd(pd)
    assert sorted(map(tuple, pd_code(code))) == sorted(map(tuple, pd))
    assert spherogram.Link(pd_code(code)).writhe() == sum(v.sign for v in code) // 2
    assert is_planar(code, closed=True)


def test_flipping_one_sign_makes_a_code_non_planar_and_rejected():
    code = _tabulated("5_2")
    flipped = [v._replace(sign=-v.sign) if v.crossing_id == 0 else v for v in code]
    assert not is_planar(flipped, closed=True)
    with pytest.raises(ValueError, match="planar"):
        analyze(flipped)


# -------------------------------------------------------- tabulated knots


@pytest.mark.parametrize(
    ("name", "genus", "seed"),
    [("3_1", 1, 0), ("3_1", 1, 1), ("4_1", 1, 2), ("5_2", 1, 3), ("3_1#3_1", 2, 4), ("3_1#4_1", 2, 5)],
)
def test_scrambled_tabulated_knots_keep_their_invariants(name, genus, seed):
    code = _scramble(_tabulated(name), seed, moves=7)
    report = analyze(code)
    assert report.status == "knotted" and report.knotted
    assert report.genus == genus
    assert report.name == name
    assert report.closing_arc_crossings == 0
    assert report.knots == report.heuristic_knots
    assert compute_invariants(pd_code(close_over(report.cancelled))).name == name


def test_figure_eight_is_not_the_trefoil():
    trefoil, figure_eight = analyze(_tabulated("3_1")), analyze(_tabulated("4_1"))
    assert trefoil.genus == figure_eight.genus == 1
    assert trefoil.alexander == (1, -1, 1)
    assert figure_eight.alexander == (-1, 3, -1)
    assert trefoil.name != figure_eight.name


# ----------------------------------------------------------------- unknots


@pytest.mark.parametrize("seed", range(4))
def test_scrambled_unknots_are_not_knotted(seed):
    code = _scramble([], seed, moves=8)
    report = analyze(code)
    assert report.status == "unknot"
    assert report.knotted is False and report.genus == 0 and report.name == "0_1"
    assert report.knots == ()
    assert compute_invariants(pd_code(close_over(code))).genus == 0  # without the cancellation


def test_hand_drawn_curl_is_trivial():
    curl = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, -1]], dtype=float)
    for heights in (np.array([0, 0, 0, 1, 1.0]), np.array([1, 1, 0, 0, 0.0])):
        report = analyze(gauss_code_from_polyline(curl, heights))
        assert report.crossing_count == 1
        assert report.status == "unknot" and report.knots == () and report.cancelled == ()


# ------------------------------------------------- the paper's cancellation


def test_r1_kink_cancels_and_keeps_original_indices():
    kink = [Visit(9, True, 1), Visit(9, False, 1)]
    trefoil = _tabulated("3_1")
    cancelled = cancel_crossings(trefoil[:2] + kink + trefoil[2:])
    assert [v.visit for v in cancelled] == trefoil
    assert [v.index for v in cancelled] == [0, 1, 4, 5, 6, 7]


def test_r2_pair_cancels_only_with_opposite_signs():
    trefoil = [Visit(v.crossing_id + 10, v.over, v.sign) for v in _tabulated("3_1")]
    bigon = [Visit(0, True, 1), Visit(1, True, -1)] + trefoil + [Visit(1, False, -1), Visit(0, False, 1)]
    assert is_planar(bigon, closed=False)
    assert [v.visit for v in cancel_crossings(bigon)] == trefoil
    # Same pattern, equal signs: the strands wrap round the cable end instead of forming a bigon.
    wrap = [Visit(0, True, 1), Visit(1, True, 1)] + trefoil + [Visit(1, False, 1), Visit(0, False, 1)]
    assert is_planar(wrap, closed=False)
    assert len(cancel_crossings(wrap)) == len(wrap)
    assert analyze(wrap).name == "3_1"


def test_cancellation_empties_a_nested_kink_and_bigon():
    code = [Visit(0, True, 1), Visit(1, False, -1), Visit(1, True, -1), Visit(2, True, -1)]
    code += [Visit(2, False, -1), Visit(0, False, 1)]
    assert is_planar(code, closed=False)
    assert cancel_crossings(code) == ()


FAKE_KNOT = [
    Visit(0, False, 1),
    Visit(1, True, -1),
    Visit(2, False, -1),
    Visit(0, True, 1),
    Visit(3, True, -1),
    Visit(2, True, -1),
    Visit(1, False, -1),
    Visit(3, False, -1),
]


def test_fake_knot_is_flagged_by_the_paper_rule_only():
    assert is_planar(FAKE_KNOT, closed=True)
    report = analyze(FAKE_KNOT)
    assert report.heuristic_knots and paper_knot_rule(FAKE_KNOT)
    assert report.status == "unknot" and report.knots == ()


def test_paper_rule_needs_an_overcrossing_inside_the_span():
    trefoil = _tabulated("3_1")
    spans = paper_knot_rule(trefoil)
    assert spans
    for span in spans:
        assert not trefoil[span.start].over and trefoil[span.end].over
        assert trefoil[span.start].crossing_id == trefoil[span.end].crossing_id == span.crossing_id
        assert any(v.over for v in trefoil[span.start + 1 : span.end])
    descending = [Visit(0, True, 1), Visit(1, True, 1), Visit(0, False, 1), Visit(1, False, 1)]
    assert paper_knot_rule(descending) == ()
    only_unders_inside = [Visit(0, False, 1), Visit(1, False, 1), Visit(0, True, 1), Visit(1, True, 1)]
    assert [(s.start, s.end) for s in paper_knot_rule(only_unders_inside)] == [(1, 3)]


# --------------------------------------------------------------- malformed


@pytest.mark.parametrize(
    ("code", "bad_id"),
    [
        ([(7, True, 1), (3, True, 1), (3, False, 1)], "7"),
        ([(5, True, 1), (5, True, 1)], "5"),
        ([(4, True, 1), (4, False, -1)], "4"),
        ([(6, True, 1), (6, False, 1), (6, True, 1)], "6"),
        ([(8, True, 2), (8, False, 2)], "8"),
        ([("a", True, 1), ("a", False, 1)], "a"),
    ],
)
def test_malformed_codes_name_the_crossing(code, bad_id):
    with pytest.raises(ValueError, match=rf"id '?{bad_id}\b"):
        analyze(code)


# ------------------------------------------------------- open-cable closure


KNOTOID = np.array([[-3, 0], [1, 0], [1, 1], [-1, 1], [-1, -1], [0.5, -1], [0.5, 0.5]])


@pytest.mark.parametrize(("h1", "h2", "name"), [(1, 1, "0_1"), (1, -1, "3_1"), (-1, 1, "0_1"), (-1, -1, "0_1")])
def test_open_cable_with_ends_in_different_faces_matches_its_3d_closure(h1, h2, name):
    """Two crossings, the end trapped in a loop: the arc over the loop can close a trefoil."""
    heights = np.array([0, 0, 0, h1, h1, h2, h2], dtype=float)
    code = gauss_code_from_polyline(KNOTOID, heights)
    assert not is_planar(code, closed=True)  # reading it cyclically would be meaningless
    assert is_planar(close_over(code), closed=True)
    report = analyze(code)
    truth = analyze(gauss_code_from_polyline(*_closed_over_everything(KNOTOID, heights)))
    assert report.closing_arc_crossings == 1 and truth.closing_arc_crossings == 0
    assert report.name == truth.name == name


def test_random_open_cables_match_their_3d_closure():
    rng = np.random.default_rng(11)
    arc_crossings = 0
    for _ in range(6):
        points, heights = rng.random((11, 2)), rng.random(11)
        report = analyze(gauss_code_from_polyline(points, heights))
        truth = analyze(gauss_code_from_polyline(*_closed_over_everything(points, heights)))
        assert (report.genus, report.alexander) == (truth.genus, truth.alexander)
        after_cancelling = compute_invariants(pd_code(close_over(report.cancelled)))
        assert (after_cancelling.genus, after_cancelling.alexander) == (truth.genus, truth.alexander)
        arc_crossings += report.closing_arc_crossings
    assert arc_crossings > 0


# ---------------------------------------------------------- sign convention


def _image_code(xyz: np.ndarray):
    """Project a 3D curve (z toward the camera) to image coordinates: row = -y."""
    return gauss_code_from_polyline(np.stack([xyz[:, 0], -xyz[:, 1]], axis=1), xyz[:, 2])


@pytest.mark.parametrize(("handedness", "sign"), [(1, 1), (-1, -1)])
def test_double_helix_handedness_gives_crossing_signs(handedness, sign):
    """Two parallel strands twisted like a right-handed screw cross positively (the definition)."""
    t = np.linspace(0, 4 * np.pi, 400)
    strand_1 = np.stack([t, np.cos(t), handedness * np.sin(t)], axis=1)
    strand_2 = np.stack([t, -np.cos(t), -handedness * np.sin(t)], axis=1)
    way_back = np.array([[4 * np.pi + 1, 3, 0], [-1, 3, 0], [-1, -1, 0]])
    code = _image_code(np.vstack([strand_1, way_back, strand_2]))
    assert len(code) == 8
    assert {v.sign for v in code} == {sign}


@pytest.mark.parametrize(("z_sign", "sign"), [(1, 1), (-1, -1)])
def test_trefoil_handedness_from_image_coordinates(z_sign, sign):
    t = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    curve = np.stack([np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t), z_sign * np.sin(3 * t)], axis=1)
    open_cable = curve[5:]  # a short gap: the arc above everything just bridges it
    code = _image_code(open_cable)
    assert {v.sign for v in code} == {sign} and len(code) == 6
    report = analyze(code)
    assert report.name == "3_1" and report.closing_arc_crossings == 0
    pd = pd_code(close_over(code))
    assert spherogram.Link(pd).writhe() == 3 * sign
    assert knot_floer_homology.pd_to_hfk(pd)["tau"] == sign


# ----------------------------------------------------------- time limits


def test_large_random_diagram_gets_a_verdict_or_unknown_never_a_wrong_flag():
    rng = np.random.default_rng(7)
    points, heights = rng.random((30, 2)), rng.random(30)
    code = gauss_code_from_polyline(points, heights)
    assert len(code) // 2 >= 40
    report = analyze(code, time_limit_s=1.0)
    assert report.status in {"unknot", "knotted", "unknown"}
    assert report.knotted == (None if report.status == "unknown" else report.status == "knotted")
    assert multiprocessing.active_children() == []


@pytest.mark.parametrize("budget_s", [0.0, 0.001])
def test_a_spent_cpu_budget_gives_unknown_and_leaves_no_worker(budget_s):
    rng = np.random.default_rng(7)
    code = gauss_code_from_polyline(rng.random((30, 2)), rng.random(30))  # tens of ms of CPU time to analyse
    assert len(code) // 2 > INLINE_MAX_CROSSINGS  # so a worker runs (for a budget above zero) and is stopped
    report = analyze(code, time_limit_s=budget_s)
    assert report.status == "unknown" and report.knotted is None and report.genus is None
    assert report.knots == report.heuristic_knots
    assert multiprocessing.active_children() == []


def test_the_budget_counts_the_workers_cpu_time_not_the_wall_clock(monkeypatch):
    """A worker that waits, as on a machine too busy to run it, is not stopped by its CPU budget."""
    from types import SimpleNamespace

    from perception.topology import invariants

    def waiting_floer(pd):
        time.sleep(0.5)  # ten budgets of wall time, almost no CPU time
        return [], SimpleNamespace(genus=0, fibered=False, alexander=(1,))

    monkeypatch.setattr(invariants, "_floer", waiting_floer)  # the forked worker inherits it
    result = invariants.invariants_within([(1, 2, 3, 4)] * (INLINE_MAX_CROSSINGS + 1), time_limit_s=0.05)
    assert result is not None and result.genus == 0


# ------------------------------------------------------- crossing finder


def test_three_known_crossings():
    points = np.array([[0, 0], [1, 2], [2, 0], [3, 2], [3, 1], [-1, 1]], dtype=float)
    crossings = find_self_crossings(points)
    assert [(c.i, c.j) for c in crossings] == [(0, 4), (1, 4), (2, 4)]
    assert [c.t_i for c in crossings] == pytest.approx([0.5, 0.5, 0.5])
    assert [c.t_j for c in crossings] == pytest.approx([0.625, 0.375, 0.125])
    assert [c.xy for c in crossings] == [pytest.approx((x, 1.0)) for x in (0.5, 1.5, 2.5)]


def test_vertex_hits_are_counted_consistently():
    through = np.array([[0, -1], [0, 0], [0, 1], [1, 1], [1, 0], [-1, 0]], dtype=float)
    assert len(find_self_crossings(through)) == 1
    for side in (-1, 1):
        touch = np.array([[-1, side], [0, 0], [1, side], [2, side], [2, 0], [-2, 0]], dtype=float)
        assert len(find_self_crossings(touch)) in {0, 2}
        report = analyze(gauss_code_from_polyline(touch, np.arange(6.0)))
        assert report.status == "unknot"
    overlap = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 0], [3, 0]], dtype=float)
    report = analyze(gauss_code_from_polyline(overlap, np.arange(6.0)))
    assert report.status == "unknot"


def test_random_polyline_matches_brute_force():
    points = np.cumsum(np.random.default_rng(3).normal(size=(120, 2)), axis=0)
    fast = [(c.i, c.j, c.t_i, c.t_j) for c in find_self_crossings(points)]
    slow = sorted(_brute_force_crossings(points), key=lambda c: (c[0], c[2]))
    assert len(fast) == len(slow) > 20
    assert [f[:2] for f in fast] == [s[:2] for s in slow]
    assert np.allclose([f[2:] for f in fast], [s[2:] for s in slow])


def test_crossing_finder_is_fast_for_500_points():
    points = np.cumsum(np.random.default_rng(4).normal(size=(500, 2)), axis=0)
    find_self_crossings(points)
    best_s = min(timed_compute(find_self_crossings, points) for _ in range(3))
    assert best_s < 0.05


def timed_compute(function, *args) -> float:
    started = time.perf_counter()
    function(*args)
    return time.perf_counter() - started


def test_classifier_flags_match_heights_and_flipping_them_mirrors_the_code():
    rng = np.random.default_rng(5)
    points, heights = rng.random((12, 2)), rng.random(12)
    from_heights = gauss_code_from_polyline(points, heights)
    crossings = find_self_crossings(points)
    assert len(crossings) >= 3
    z_at = lambda segment, t: heights[segment] + t * (heights[segment + 1] - heights[segment])  # noqa: E731
    flags = [z_at(c.i, c.t_i) > z_at(c.j, c.t_j) for c in crossings]
    assert gauss_code_from_crossings(points, crossings, flags) == from_heights
    flipped = gauss_code_from_crossings(points, crossings, [not f for f in flags])
    assert [(v.crossing_id, not v.over, -v.sign) for v in flipped] == list(from_heights.code)
    assert all(v.xy == from_heights.crossings[v.crossing_id].xy for v in from_heights)


def test_analysis_off_the_main_thread_names_a_hyperbolic_knot():
    """Sessions analyse on worker threads; the figure-eight is named from SnapPy's census there too (it once came back None)."""
    from concurrent.futures import ThreadPoolExecutor

    figure_eight = [(0, True, -1), (1, False, -1), (2, True, 1), (3, False, 1), (1, True, -1), (0, False, -1), (3, True, 1), (2, False, 1)]
    on_main = analyze(figure_eight)
    with ThreadPoolExecutor(1) as worker:
        off_main = worker.submit(analyze, figure_eight).result()
    assert on_main.name == off_main.name == "4_1"
    assert (off_main.knotted, off_main.genus) == (True, 1)
