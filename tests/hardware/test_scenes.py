"""The scene library keeps its promises: knot types by construction and after settling, determinism
by seed, tier crossing counts, fake knots that fool the paper's rule, adapters, variations."""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from config import load_config
from hardware.sim.ground_truth import ground_truth
from hardware.sim.scenes import (
    TEMPLATES,
    TIER_SPECS,
    TIERS,
    VARIATIONS,
    Bend,
    SceneRejected,
    apply_variation,
    build_scene_world,
    generate_scene,
    generate_valid_world,
)
from hardware.sim.scenes.checks import closure_name, joined_name, self_crossings
from hardware.sim.scenes.curves import chain_crossings
from hardware.sim.scenes.templates import geometry
from hardware.sim.scenes.tiers import DISTRACTOR_LENGTH_M, MULTI_CABLE_LENGTH_M, TYING_CABLE_LENGTH_M
from hardware.workspace import Workspace
from perception.topology import analyze, close_over, gauss_code_from_polyline, pd_code

CONFIG = load_config()
WORKSPACE = Workspace.from_config(CONFIG)
RADIUS_M = CONFIG.cable.radius_m
FOOLS_THE_RULE = {"fake_figure_eight", "fake_overhand_honda", "fake_figure_eight_honda", "fake_bowline"}


@cache
def scene(tier: str, seed: int = 0):
    return generate_scene(tier, seed, CONFIG)


def template_chains(key: str, size_m: float = 0.2) -> list[np.ndarray]:
    """The template's strands in metres with heights from its layer marks (over high, under low)."""
    g = geometry(key)
    return [np.column_stack([s * size_m, RADIUS_M * (2.0 + layer)]) for s, layer in zip(g.strands, g.layers)]


def signature(points_xy_m: np.ndarray, heights_m: np.ndarray) -> int:
    """Knot signature of a chain's closure, from its Seifert matrix (chirality-sensitive)."""
    import spherogram

    pixels = WORKSPACE.table_to_pixel(np.column_stack([points_xy_m, np.zeros(len(points_xy_m))]))
    code = gauss_code_from_polyline(pixels, heights_m)
    knot = spherogram.Link([tuple(c) for c in pd_code(close_over(code))])
    knot.simplify("global")
    seifert = np.array(knot.seifert_matrix(), dtype=float)
    eigenvalues = np.linalg.eigvalsh(seifert + seifert.T)
    return int(np.sum(eigenvalues > 1e-9) - np.sum(eigenvalues < -1e-9))


# -- templates ----------------------------------------------------------------------------------


@pytest.mark.parametrize("key", sorted(TEMPLATES))
def test_template_closure_has_the_recorded_knot_type(key):
    chains = template_chains(key)
    assert [closure_name(c, WORKSPACE) for c in chains] == list(TEMPLATES[key].expected)


@pytest.mark.parametrize("key", [k for k, t in TEMPLATES.items() if t.joined])
def test_bend_joined_closure_has_the_recorded_knot_type(key):
    chains = template_chains(key)
    spec = TEMPLATES[key]
    bend = Bend(spec.name, (0, 1), ((0, len(chains[0]) - 1), (0, len(chains[1]) - 1)), (True, not spec.join_reversed), spec.joined)
    assert joined_name(chains, bend, WORKSPACE) == spec.joined


def test_square_knot_is_the_reef_not_the_granny():
    """3_1 # mirror(3_1) has signature 0; the granny 3_1 # 3_1 has signature +-4. Names cannot tell."""
    a, b = template_chains("square_knot")
    b = b[::-1]
    points = np.vstack([a[:, :2], a[-1:, :2], b[:1, :2], b[:, :2]])
    heights = np.concatenate([a[:, 2], [10.0, 10.0], b[:, 2]])  # the join passes over everything
    assert signature(points, heights) == 0


@pytest.mark.parametrize("key", sorted(k for k in TEMPLATES if k.startswith("fake_")))
def test_fake_templates_fool_the_paper_rule_as_documented(key):
    (chain,) = template_chains(key)
    report = analyze(gauss_code_from_polyline(WORKSPACE.table_to_pixel(chain), chain[:, 2]))
    assert report.name == "0_1"
    assert bool(report.heuristic_knots) == (key in FOOLS_THE_RULE)


# -- generation ---------------------------------------------------------------------------------


def test_tiers_are_the_papers():
    assert TIERS == ("D1", "D2", "D3", "C1", "C2", "C3", "A1", "A2", "A3", "B1", "B2", "B3")


def test_unknown_tier_names_it_and_lists_the_known_ones():
    with pytest.raises(ValueError, match=r"'Z9'.*D1, D2, D3, C1, C2, C3, A1, A2, A3, B1, B2, B3"):
        generate_scene("Z9", 0, CONFIG)


def test_negative_seed_is_refused():
    with pytest.raises(ValueError, match="seed"):
        generate_scene("D1", -1, CONFIG)


@pytest.mark.parametrize("tier", TIERS)
def test_same_seed_same_scene_different_seed_different_scene(tier):
    first, again, other = scene(tier), generate_scene(tier, 0, CONFIG), scene(tier, 1)
    assert len(first.cables_m) == len(again.cables_m)
    assert all(np.array_equal(a, b) for a, b in zip(first.cables_m, again.cables_m))
    assert first.expected == again.expected and first.adapter_ends == again.adapter_ends
    assert any(a.shape != b.shape or not np.allclose(a, b) for a, b in zip(first.cables_m, other.cables_m))


@pytest.mark.parametrize("tier", TIERS)
def test_laid_out_scene_has_its_knot_types_and_lies_on_the_table(tier):
    s = scene(tier)
    multi, tying = tier.startswith("A"), tier.startswith("B")
    count = 3 if multi else 1 + TIER_SPECS[tier].distractors
    assert len(s.cables_m) == count == len(s.expected) == len(s.adapter_ends)
    assert [closure_name(c, WORKSPACE) for c in s.cables_m] == list(s.expected)
    for bend in s.bends:
        assert joined_name(list(s.cables_m), bend, WORKSPACE) == bend.joined
    lengths = [MULTI_CABLE_LENGTH_M if multi else CONFIG.cable.length_m] * count
    if tying:
        lengths = [TYING_CABLE_LENGTH_M] + [DISTRACTOR_LENGTH_M] * (count - 1)
    for chain, length in zip(s.cables_m, lengths):
        chords = np.linalg.norm(np.diff(chain, axis=0), axis=1)
        assert chain.shape == (s.segments + 1, 3)
        assert np.ptp(chords) < 1e-6 and chords[0] > 2 * RADIUS_M
        assert chords.sum() == pytest.approx(length, rel=0.02)
        assert chain[:, 2].min() >= RADIUS_M - 1e-9
        half = np.array(CONFIG.sim.table_size_m) / 2
        assert np.all(np.abs(chain[:, :2]) < half)
    ends_in_view = [WORKSPACE.in_visible_area(c[k]) for c in s.cables_m for k in (0, -1)]
    assert all(ends_in_view) if multi or tying else any(ends_in_view)


def test_b_tiers_lay_the_cable_to_tie_with_its_adapter_and_distractors_beside_it():
    for tier in ("B1", "B2", "B3"):
        for seed in (0, 1, 2):
            s = scene(tier, seed)
            assert s.adapter_ends == (0,) + (None,) * TIER_SPECS[tier].distractors
            assert s.radius_profiles_m[0][0] > RADIUS_M and s.radius_profiles_m[0][-1] == pytest.approx(RADIUS_M)
            target = s.cables_m[0]
            assert target[-1, 0] > target[0, 0]  # the free end to the right, as demonstrations are shown
            for other in s.cables_m[1:]:
                gap = np.linalg.norm(target[:, None, :2] - other[None, :, :2], axis=2).min()
                assert gap > 0.05  # loose beside it, never touching or crossing it
    assert not np.allclose(scene("B1", 0).cables_m[0], scene("B1", 1).cables_m[0])


@pytest.mark.parametrize("tier", TIERS)
def test_crossings_start_with_strands_apart(tier):
    """Semi-planar: every crossing has its over strand a cable diameter above the under strand."""
    s = scene(tier)
    chains = list(s.cables_m)
    for c in chain_crossings([x[:, :2] for x in chains]):
        za = np.interp(c.segment_a + c.t_a, np.arange(len(chains[c.chain_a])), chains[c.chain_a][:, 2])
        zb = np.interp(c.segment_b + c.t_b, np.arange(len(chains[c.chain_b])), chains[c.chain_b][:, 2])
        assert abs(za - zb) >= 1.9 * RADIUS_M


@pytest.mark.parametrize("tier", ["D1", "D2", "D3"])
def test_d_tier_crossing_counts_are_in_range(tier):
    for seed in (0, 1):
        s = scene(tier, seed)
        low, high = s.crossing_range
        assert low <= self_crossings(s.cables_m[0]) < high


def test_multi_cable_tiers_carry_one_adapter_per_cable():
    for tier in ("A1", "A2", "A3"):
        s = scene(tier)
        for _, end, profile in zip(s.cables_m, s.adapter_ends, s.radius_profiles_m):
            assert end in (0, s.segments)
            assert profile[end] == pytest.approx(2.5 * RADIUS_M)
            assert profile[s.segments - end] == pytest.approx(RADIUS_M)
    assert scene("D1").adapter_ends == (None,) and scene("D1").radius_profiles_m == (None,)


def test_a3_joins_two_cables_with_a_bend():
    for seed in (0, 1):
        s = scene("A3", seed)
        (bend,) = s.bends
        assert bend.name in ("square knot", "sheet bend", "carrick bend")
        assert len(set(bend.cables)) == 2 and all(s.expected[c] == "0_1" for c in bend.cables)


def test_c3_fakes_are_unknots_that_the_paper_rule_often_calls_knotted():
    flagged = []
    for seed in range(8):
        s = scene("C3", seed)
        chain = s.cables_m[0]
        report = analyze(gauss_code_from_polyline(WORKSPACE.table_to_pixel(chain), chain[:, 2]))
        assert s.expected == ("0_1",) and report.name == "0_1"
        flagged.append(bool(report.heuristic_knots))
    print(f"C3: the paper's rule calls {sum(flagged)}/{len(flagged)} fake knots knotted")
    assert 0 < sum(flagged) < len(flagged)


# -- variations ---------------------------------------------------------------------------------


def test_variations_replace_only_their_fields():
    appearance, cable = apply_variation(CONFIG.appearance, CONFIG.cable, "thick")
    assert cable.radius_m > CONFIG.cable.radius_m and appearance == CONFIG.appearance
    assert replace(cable, radius_m=CONFIG.cable.radius_m) == CONFIG.cable
    appearance, cable = apply_variation(CONFIG.appearance, CONFIG.cable, "braided")
    assert appearance.texture == "braided" and cable == CONFIG.cable
    for name in VARIATIONS:
        apply_variation(CONFIG.appearance, CONFIG.cable, name)


def test_unknown_variation_names_it():
    with pytest.raises(ValueError, match="'glossy'"):
        apply_variation(CONFIG.appearance, CONFIG.cable, "glossy")


# -- settled scenes (simulation) ------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("tier", TIERS)
def test_settled_scene_keeps_its_knot_types(tier):
    valid = generate_valid_world(tier, 0, CONFIG, settle_s=0.5)
    truth = ground_truth(valid.world, WORKSPACE)
    assert tuple(c.knot_name for c in truth.cables) == valid.scene.expected
    if valid.scene.crossing_range is not None:
        low, high = valid.scene.crossing_range
        assert low <= len(truth.crossings_within(0)) < high


@pytest.mark.slow
def test_a_scene_whose_promise_is_false_is_rejected():
    wrong = replace(scene("D1"), expected=("0_1",))
    with pytest.raises(SceneRejected, match="expected 0_1"):
        build_scene_world(wrong, CONFIG, settle_s=0.2)
