"""The held-out photo family: independent of the training renderer, exact truth, seeded."""

import ast
from pathlib import Path

import numpy as np
import pytest

from benchmarks import photo_cables
from benchmarks.photo_cables import photo_scene

ROOT = Path(__file__).resolve().parents[3]


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def test_the_photo_family_shares_no_code_with_training_and_training_never_reads_it():
    assert _imports(ROOT / "benchmarks" / "photo_cables.py") <= {"__future__", "dataclasses", "cv2", "numpy"}
    for path in (ROOT / "perception").rglob("*.py"):
        assert not any(name.startswith("benchmarks") for name in _imports(path)), path


def test_the_lifted_strand_of_a_crossing_is_the_one_on_top():
    line = np.arange(0.0, 120.0, photo_cables._STEP_PX)
    across = np.column_stack([10 + line, np.full_like(line, 60.0)])
    down = np.column_stack([np.full_like(line, 70.0), line])
    for lifted in (0, 1):
        heights = [np.zeros(len(line)), np.zeros(len(line))]
        heights[lifted] = 8.0 * np.exp(-0.5 * ((line - 60.0) / 10.0) ** 2)
        top = photo_cables._rasterise([across, down], heights, 3.0, (128, 128))
        (crossing,) = photo_cables._intersections([across, down])
        truth = photo_cables._read_top(top, crossing)
        assert truth.clear and truth.a_on_top == (lifted == 0)
        assert truth.xy == pytest.approx((70.0, 60.0), abs=0.1)


@pytest.mark.slow
def test_scenes_are_seeded_in_view_and_cross_as_promised():
    singles = [photo_scene(seed, "single") for seed in range(3)]
    multis = [photo_scene(seed, "multi") for seed in range(3)]
    assert np.array_equal(photo_scene(0, "single").image, singles[0].image)
    assert not np.array_equal(singles[0].image, singles[1].image)
    for scene in singles + multis:
        assert scene.image.dtype == np.uint8 and scene.image.shape == photo_cables.PhotoSpec().canvas_hw
        for line in scene.centrelines_px:
            assert np.all(line >= 0) and np.all(line <= 383)
            step = np.linalg.norm(np.diff(line, axis=0), axis=1)
            assert np.all(np.abs(step - 1.0) < 1e-3)
            on_cable = scene.image[np.rint(line[:, 1]).astype(int), np.rint(line[:, 0]).astype(int)]
            assert np.median(on_cable) > np.median(scene.image) + 25  # the tracer needs 25 grey levels (MIN_CONTRAST)
        for c in scene.crossings:
            for cable, arc in ((c.cable_a, c.arc_a_px), (c.cable_b, c.arc_b_px)):
                line = scene.centrelines_px[cable]
                at = np.array([np.interp(arc, np.arange(len(line)), line[:, k]) for k in (0, 1)])
                assert np.linalg.norm(at - c.xy) < 1.5
    assert all(len(s.centrelines_px) == 1 and len(s.crossings) >= 1 for s in singles)
    assert all(len(s.centrelines_px) in (2, 3) for s in multis)
    assert sum(any(c.cable_a != c.cable_b for c in s.crossings) for s in multis) >= 2
    on_top = [c.a_on_top for s in singles + multis for c in s.crossings if c.clear]
    assert 0.2 < np.mean(on_top) < 0.8


def test_an_unknown_kind_is_refused_by_name():
    with pytest.raises(ValueError, match="unknown photo scene kind 'triple'"):
        photo_scene(0, "triple")
