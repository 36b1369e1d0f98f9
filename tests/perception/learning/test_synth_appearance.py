"""The randomised synthetic distribution: each look option does what it says, labels stay exact, ranges are recorded.

Scenes here are drawn from seeds 900-999, which no data set of the training commands uses.
"""

import dataclasses
import json

import numpy as np
import pytest

from config import AppearanceConfig
from perception.learning.appearance import TEXTURES, AppearanceSpec, Look, draw_look
from perception.learning.curves import CurveSpec, arc_length, random_curve, with_loops
from perception.learning.dataset import SynthDataset
from perception.learning.generate import generate
from perception.learning.synth import RANDOMISED, SYNTH_SPECS, SynthScene, find_all_crossings, label_crossing, synth_scene
from perception.learning.training import data_record

SHAPE = (160, 160)
RADIUS_PX = 6.0
PLAIN = AppearanceConfig(
    cable_brightness=200.0, background_brightness=30.0, texture="smooth", braid_period_px=8.0, noise_sd=0.0, blur_sigma_px=0.0
)
NEUTRAL = Look(
    background_level=30.0,
    cable_levels=(180.0, 180.0),
    ambient=0.4,
    light_azimuth_rad=0.0,
    light_elevation_rad=np.pi / 2,
    specular_strength=0.0,
    specular_exponent=12.0,
    texture="matte",
    texture_contrast=0.4,
    texture_period_px=8.0,
    mark_period_px=30.0,
    shadow_strength=0.0,
    shadow_offset_px=4.0,
    shadow_softness_px=1.0,
    uneven_light=0.0,
    vignetting=0.0,
    background_texture_levels=0.0,
    specks=0,
    exposure_gain=1.0,
    gamma=1.0,
    blur_sigma_px=0.0,
    read_noise_sd=0.0,
    shot_noise_gain=0.0,
    seed=0,
)


def _scene(look: Look | None, *, crossing: bool = False) -> SynthScene:
    """A horizontal cable along row 80 (and, if `crossing`, a vertical one lifted over it at column 80)."""
    xs = np.arange(10.0, 151.0, 2.0)
    traces = [np.column_stack([xs, np.full_like(xs, 80.0)])]
    heights = [np.zeros(len(xs))]
    if crossing:
        traces.append(np.column_stack([np.full_like(xs, 80.0), xs]))
        heights.append(0.014 * np.exp(-0.5 * ((xs - 80.0) / 12.0) ** 2))
    intersections = tuple(find_all_crossings(traces))
    return SynthScene(tuple(traces), tuple(heights), (RADIUS_PX,) * len(traces), intersections, (False,) * len(intersections), PLAIN, look)


def _image(**changes) -> np.ndarray:
    crossing = changes.pop("crossing", False)
    return _scene(dataclasses.replace(NEUTRAL, **changes), crossing=crossing).render(SHAPE).image.astype(float)


def test_overhead_light_shades_a_cylinder_brightest_on_its_centreline_and_symmetric():
    image = _image()
    profile = image[80 - 5 : 80 + 6, 60]
    assert np.argmax(profile) == 5 and profile[5] > profile[0] + 40
    assert abs(profile[2] - profile[8]) < 3


def test_a_low_light_from_one_side_lights_that_flank_of_the_cable():
    below = _image(light_azimuth_rad=np.pi / 2, light_elevation_rad=np.radians(35))  # +y: toward larger rows
    assert below[84, 60] > below[76, 60] + 40


def test_a_specular_highlight_is_a_bright_thin_line_along_the_cable():
    dull, shiny = _image(), _image(specular_strength=0.5, specular_exponent=40.0)
    gain = shiny[:, 60] - dull[:, 60]
    assert gain[80] > 60 and gain[76] < 0.3 * gain[80] and gain[84] < 0.3 * gain[80]
    np.testing.assert_allclose(gain[20:60], 0.0)  # the table does not shine


@pytest.mark.parametrize("texture", ["braided", "twisted", "printed"])
def test_textures_along_the_cable_repeat_at_their_period(texture):
    matte, textured = _image(), _image(texture=texture)
    along = textured[80, 30:130]
    assert np.ptp(matte[80, 30:130]) < 1.0 and np.ptp(along) > 20
    period = NEUTRAL.mark_period_px if texture == "printed" else NEUTRAL.texture_period_px
    spectrum = np.abs(np.fft.rfft(along - along.mean()))
    frequency = np.fft.rfftfreq(len(along))[np.argmax(spectrum)]
    repeats = period if texture == "printed" else [period, period / 2]  # a braid's two helices halve it on the centreline
    assert np.min(np.abs(1 / frequency - np.asarray(repeats))) < 0.2 * period


def test_stripes_run_along_the_cable():
    striped = _image(texture="striped")
    assert np.ptp(striped[80, 30:130]) < 1.0  # the same all along ...
    matte = _image()
    assert np.abs(striped[74:87, 60] - matte[74:87, 60]).max() > 20  # ... but not across


def test_an_over_strand_casts_a_soft_shadow_on_the_strand_beneath_it():
    lit = _image(crossing=True)
    shaded = _image(crossing=True, shadow_strength=0.6, shadow_offset_px=5.0, shadow_softness_px=1.5, light_azimuth_rad=np.pi)
    darker = lit - shaded  # light from -x: the shadow falls on +x of the over strand
    assert darker[80, 88] > 25 and darker[80, 72] < 3
    assert darker[80, 130] < 1  # the under strand far from the crossing is lit
    np.testing.assert_allclose(lit[40:60, 20:40], shaded[40:60, 20:40])  # open table far from both


def test_uneven_light_and_vignetting_darken_parts_of_the_image():
    flat = _image(background_level=60.0)
    vignetted = _image(background_level=60.0, vignetting=0.4)
    assert vignetted[2, 2] < 0.7 * flat[2, 2] and vignetted[80, 60] > 0.97 * flat[80, 60]
    uneven = _image(background_level=60.0, uneven_light=0.4, seed=3)
    assert np.ptp(uneven[:40, :]) > 10 and np.ptp(flat[:40, :]) == 0


def test_the_table_gets_grain_and_specks():
    plain = _image(background_level=40.0)[:60]
    grain = _image(background_level=40.0, background_texture_levels=15.0)[:60]
    specks = _image(background_level=40.0, specks=60)[:60]
    assert np.std(plain) == 0 and 5 < np.std(grain) < 25
    assert 0 < np.mean(np.abs(specks - 40.0) > 15) < 0.1


def test_contrast_runs_from_faint_to_saturated():
    faint = _image(cable_levels=(80.0,))
    saturated = _image(exposure_gain=1.7)
    assert faint[80, 60] - faint[20, 60] <= 50
    assert np.mean(saturated[78:83, 30:130] == 255) > 0.9 and np.mean(_image()[78:83, 30:130] == 255) == 0


def test_gamma_blur_and_noise_act_on_the_whole_image():
    base = _image()
    dark = _image(gamma=1.5)
    assert dark[80, 60] < base[80, 60] and dark[20, 60] < base[20, 60]
    blurred = _image(blur_sigma_px=1.5)
    assert np.abs(np.diff(blurred[:, 60])).max() < 0.7 * np.abs(np.diff(base[:, 60])).max()
    noisy = _image(read_noise_sd=4.0, shot_noise_gain=0.25)
    table_sd, cable_sd = np.std(noisy[10:50, 10:150] - base[10:50, 10:150]), np.std(noisy[79:82, 30:130] - base[79:82, 30:130])
    assert 4.0 < table_sd < 6.5  # sqrt(16 + 0.25 x 30)
    assert cable_sd > table_sd + 1.0  # shot noise grows with the signal


@pytest.mark.parametrize("seed", range(900, 906))
def test_crossing_labels_are_those_of_the_plain_render_whatever_the_look(seed):
    scene = synth_scene(np.random.default_rng(seed), RANDOMISED)
    scene = dataclasses.replace(scene, look=draw_look(np.random.default_rng(seed + 1), RANDOMISED.appearance, len(scene.traces)))
    plain = dataclasses.replace(scene, look=None).render(RANDOMISED.curves.canvas_hw)
    looked = scene.render(RANDOMISED.curves.canvas_hw)
    assert not np.array_equal(plain.image, looked.image)
    assert np.array_equal(plain.cable_index, looked.cable_index)
    arcs = [arc_length(t) for t in scene.traces]
    for c in scene.intersections:
        assert label_crossing(looked, arcs, scene.radii_px, c) == label_crossing(plain, arcs, scene.radii_px, c)


def test_every_texture_is_drawn_and_the_plain_look_keeps_its_share():
    rng = np.random.default_rng(907)
    spec = AppearanceSpec()
    looks = [draw_look(rng, spec, 2) for _ in range(300)]
    assert {look.texture for look in looks} == set(TEXTURES)
    assert all(look.cable_levels[0] - look.background_level >= spec.cable_contrast[0] - 1e-9 for look in looks)
    scenes = [synth_scene(np.random.default_rng([908, k]), RANDOMISED) for k in range(60)]
    assert 0.08 < np.mean([s.look is None for s in scenes]) < 0.35  # plain_share 0.2


def test_cables_range_from_4_to_14_px_wide_and_cross_each_other_often():
    scenes = [synth_scene(np.random.default_rng([909, k]), RANDOMISED) for k in range(60)]
    widths = [2 * r for s in scenes for r in s.radii_px]
    assert min(widths) >= 4.0 and max(widths) <= 14.0 and np.ptp(widths) > 8.0
    multi = [s for s in scenes if len(s.traces) > 1]
    between = [any(c.cable_a != c.cable_b for c in s.intersections) for s in multi]
    assert len(multi) > 25 and np.mean(between) > 0.8


def test_tight_loops_cross_themselves_a_few_cable_widths_across():
    spec = CurveSpec(loop_radius_widths=(3.0, 4.0))
    rng = np.random.default_rng(910)
    for _ in range(10):
        base = random_curve("bezier", rng, CurveSpec(), RADIUS_PX / 2)
        looped = with_loops(base, rng, dataclasses.replace(spec, loops=(1, 1)), RADIUS_PX / 2)
        assert len(find_all_crossings([looped])) >= len(find_all_crossings([base])) + 1
        step = np.diff(looped, axis=0)
        turn = np.abs(np.angle(np.exp(1j * np.diff(np.arctan2(step[:, 1], step[:, 0])))))
        bend_radius_px = np.linalg.norm(step, axis=1)[1:] / np.maximum(turn, 1e-9)
        assert np.percentile(bend_radius_px, 2) < 4.5 * 2 * RADIUS_PX / 2  # the loop bends about its 3-4 widths
        assert bend_radius_px.min() > 0.3 * 2 * RADIUS_PX / 2  # and does not kink


def test_touching_strands_lie_one_cable_width_apart():
    spec = CurveSpec(touching_probability=1.0)
    for seed in range(911, 916):
        curve = random_curve("parallel", np.random.default_rng(seed), spec, radius_px=4.0)
        arc = arc_length(curve)
        dist = np.linalg.norm(curve[:, None] - curve[None], axis=2)
        far_along = np.abs(arc[:, None] - arc[None]) > 60
        beside = far_along & (np.abs(dist - 8.0) < 1.0)
        assert beside.sum() > 20, seed


def test_the_manifest_and_the_checkpoint_record_the_spec_and_every_range(tmp_path):
    generate(tmp_path, images=2, seed=912, workers=1, shard_size=2, command="test", spec_name="randomised")
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    recorded = manifest["spec"]
    assert recorded["name"] == "randomised"
    assert recorded["radius_px"] == [2.0, 7.0] and recorded["curves"]["loop_radius_widths"] == list(RANDOMISED.curves.loop_radius_widths)
    expected = json.loads(json.dumps(dataclasses.asdict(AppearanceSpec())))
    assert recorded["appearance"] == expected and set(expected) == {f.name for f in dataclasses.fields(AppearanceSpec)}
    assert data_record(SynthDataset(tmp_path), 2)["spec"] == "randomised"
    with pytest.raises(ValueError, match="unknown --spec 'photo'"):
        generate(tmp_path / "x", images=2, seed=0, workers=1, shard_size=2, command="test", spec_name="photo")
    assert set(SYNTH_SPECS) == {"sim-look", "randomised"} and SYNTH_SPECS["sim-look"].appearance is None


def test_fine_tuning_starts_from_a_checkpoint_of_the_same_model_only():
    from perception.learning.inference import DEFAULT_TRACER, load_tracer
    from perception.learning.train_tracer import initial_weights

    weights = initial_weights(DEFAULT_TRACER, "small")
    committed = load_tracer().network.state_dict()
    assert set(weights) == set(committed) and all(np.array_equal(weights[k], committed[k]) for k in committed)
    with pytest.raises(SystemExit, match="holds a 'small' tracer, not the 'paper' model"):
        initial_weights(DEFAULT_TRACER, "paper")
