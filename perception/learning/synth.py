"""Synthetic training images: random curves rendered by the sim's own renderer, over/under known.

Each image holds 1-3 cables drawn from the curve families. Every crossing (of a cable with itself
or with another) gets a random over strand, which is raised smoothly in height so the z-buffer of
`hardware.sim.rendering.render_cables` hides the under strand exactly as in a simulated scene. The
label is read back from the render (which visit's pixels the camera sees at the crossing), so it
can never disagree with the image; crossings a third strand covers are marked ambiguous. Scale
matches the simulated camera: 1 px per mm, camera 1 m above the table.

Two distributions (`SYNTH_SPECS`, chosen by `generate --spec`): "sim-look", the sim camera's own
look (what the committed checkpoints were trained on: stored noise-free, `augment` adds the paper's
sensor-like noise to each training crop), and "randomised", which adds thin to thick cables, tight
loops, touching strands, cables that cross each other often and a randomised look
(`perception.learning.appearance`: shading, textures, shadows, light, sensor noise). Every range
lives in these specs and is written into the data set's manifest.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from config import AppearanceConfig
from hardware.sim.rendering import CableDrawing, RenderedView, render_cables
from perception.learning.appearance import AppearanceSpec, Look, draw_look, paint
from perception.learning.curves import FAMILIES, CurveSpec, arc_length, random_curve

PX_PER_M = 1000.0  # the simulated camera: 1032 px across 1 m of table
CAMERA_HEIGHT_M = 1.0
_LIFT_PASSES = 2
SHARPEN_KERNEL = np.array([[0, -0.25, 0], [-0.25, 2, -0.25], [0, -0.25, 0]], np.float32)


@dataclass(frozen=True)
class SynthSpec:
    """The distribution of synthetic images (ranges are sampled uniformly)."""

    curves: CurveSpec = field(default_factory=CurveSpec)
    family_weights: tuple[float, float, float] = (0.4, 0.3, 0.3)  # bezier, parallel, dense
    cable_count_weights: tuple[float, float, float] = (0.45, 0.35, 0.2)  # 1, 2, 3 cables
    radius_px: tuple[float, float] = (2.5, 6.0)
    cable_brightness: tuple[float, float] = (110.0, 255.0)
    background_brightness: tuple[float, float] = (0.0, 50.0)
    braided_probability: float = 0.35
    braid_period_px: tuple[float, float] = (4.0, 12.0)
    blur_sigma_px: tuple[float, float] = (0.0, 1.2)
    lift_per_diameter: tuple[float, float] = (0.9, 1.3)  # over strand height / cable diameter
    lift_sigma_px: tuple[float, float] = (8.0, 16.0)  # arc length of the smooth rise
    min_over_share: float = 0.67  # below this (e.g. a third strand on top) a crossing is ambiguous
    cross_other_probability: float = 0.0  # a second or third cable is moved to pass through an earlier one
    appearance: AppearanceSpec | None = None  # None: the sim camera's look only


RANDOMISED = SynthSpec(
    curves=CurveSpec(touching_probability=0.3, loop_probability=0.35),
    cable_count_weights=(0.35, 0.35, 0.3),
    radius_px=(2.0, 7.0),  # cable widths 4-14 px
    cross_other_probability=0.8,
    appearance=AppearanceSpec(),
)
SYNTH_SPECS = {"sim-look": SynthSpec(), "randomised": RANDOMISED}
_CROSS_TRIES = 10
_MIN_INSIDE_SHARE = 0.8  # a moved cable keeps at least this share of its points on the canvas


@dataclass(frozen=True)
class Intersection:
    """Cable `cable_a`'s segment `index_a` (at fraction `t_a`) crosses cable_b's segment index_b."""

    cable_a: int
    index_a: int
    t_a: float
    cable_b: int
    index_b: int
    t_b: float
    xy: tuple[float, float]


@dataclass(frozen=True)
class Crossing(Intersection):
    """An intersection labelled from the rendered image: which visit the camera sees on top."""

    a_over: bool
    over_share: float  # share of the 3 x 3 pixels at the crossing that show the over strand

    def ambiguous(self, spec: SynthSpec) -> bool:
        return self.over_share < spec.min_over_share


@dataclass(frozen=True)
class SynthImage:
    image: np.ndarray  # (H, W) uint8: noise-free in the sim's look; a randomised look carries its sensor noise
    traces: tuple[np.ndarray, ...]  # per cable (N, 2) float32 centreline, ordered
    crossings: tuple[Crossing, ...]
    radii_px: tuple[float, ...] = ()  # per cable, as drawn (not stored in a data set's shards)


@dataclass(frozen=True)
class SynthScene:
    """What is drawn: centrelines, their heights and radii, the crossings and the planned over."""

    traces: tuple[np.ndarray, ...]  # (N, 2) float64 px
    heights_m: tuple[np.ndarray, ...]  # (N,)
    radii_px: tuple[float, ...]
    intersections: tuple[Intersection, ...]
    planned_a_over: tuple[bool, ...]
    appearance: AppearanceConfig
    look: Look | None = None  # a randomised look painted over the render (None: the sim camera's look)

    def render(self, shape_hw: tuple[int, int]) -> RenderedView:
        """The z-buffered view; with a `look`, its image is repainted in that look (labels unchanged)."""
        cables = [CableDrawing(t, h, r) for t, h, r in zip(self.traces, self.heights_m, self.radii_px)]
        view = render_cables(cables, shape_hw, self.appearance, px_per_m=PX_PER_M, camera_height_m=CAMERA_HEIGHT_M, rng=None)
        if self.look is None:
            return view
        image = paint(view, cables, self.look, px_per_m=PX_PER_M, camera_height_m=CAMERA_HEIGHT_M)
        return RenderedView(image, view.depth_m, view.cable_index, view.arc_length_px)


def synth_scene(rng: np.random.Generator, spec: SynthSpec = SynthSpec()) -> SynthScene:
    """Draw curves, plan a random over strand at every crossing and lift it there."""
    count = 1 + int(rng.choice(3, p=_normalised(spec.cable_count_weights)))
    radii = [float(rng.uniform(*spec.radius_px)) for _ in range(count)]
    families = rng.choice(FAMILIES, size=count, p=_normalised(spec.family_weights))
    traces = [random_curve(str(f), rng, spec.curves, r) for f, r in zip(families, radii)]
    if spec.cross_other_probability > 0:
        for k in range(1, count):
            if rng.random() < spec.cross_other_probability:
                traces[k] = _through_earlier(traces[k], traces[:k], rng, spec.curves.canvas_hw)
    intersections = find_all_crossings(traces)
    planned = tuple(bool(rng.random() < 0.5) for _ in intersections)
    heights = _lift_over_strands(traces, intersections, planned, radii, rng, spec)
    appearance = _appearance(rng, spec)
    look = None
    if spec.appearance is not None and not rng.random() < spec.appearance.plain_share:
        look = draw_look(rng, spec.appearance, count)
    return SynthScene(tuple(traces), tuple(heights), tuple(radii), tuple(intersections), planned, appearance, look)


def synth_image(rng: np.random.Generator, spec: SynthSpec = SynthSpec()) -> SynthImage:
    """A scene rendered noise-free (as stored on disk), each crossing labelled from the render."""
    scene = synth_scene(rng, spec)
    view = scene.render(spec.curves.canvas_hw)
    arcs = [arc_length(t) for t in scene.traces]
    crossings = tuple(label_crossing(view, arcs, scene.radii_px, c) for c in scene.intersections)
    return SynthImage(view.image, tuple(t.astype(np.float32) for t in scene.traces), crossings, scene.radii_px)


def _through_earlier(curve: np.ndarray, earlier: list[np.ndarray], rng: np.random.Generator, canvas_hw: tuple[int, int]) -> np.ndarray:
    """The curve moved so a point of its middle lies on a point of an earlier cable's middle (so they cross).

    A move that would put more than 1 - _MIN_INSIDE_SHARE of it off the canvas is redrawn; the
    curve stays where it was if no move keeps it in view.
    """
    height, width = canvas_hw
    for _ in range(_CROSS_TRIES):
        target = earlier[int(rng.integers(len(earlier)))]
        on_target = target[int(rng.integers(len(target) // 5, max(len(target) * 4 // 5, len(target) // 5 + 1)))]
        own = curve[int(rng.integers(len(curve) // 5, max(len(curve) * 4 // 5, len(curve) // 5 + 1)))]
        moved = curve + (on_target - own)
        inside = (moved[:, 0] >= 0) & (moved[:, 0] < width) & (moved[:, 1] >= 0) & (moved[:, 1] < height)
        if inside.mean() >= _MIN_INSIDE_SHARE:
            return moved
    return curve


def find_all_crossings(traces: list[np.ndarray]) -> list[Intersection]:
    """Every crossing within and between cables.

    The cables are chained into one polyline for `find_self_crossings`; crossings on the joining
    segments (which are not cable) are dropped.
    """
    from perception.topology import find_self_crossings

    starts = np.cumsum([0] + [len(t) for t in traces])
    joins = set(int(s) - 1 for s in starts[1:-1])  # segment from one cable's end to the next start
    found = []
    for c in find_self_crossings(np.vstack(traces)):
        if c.i in joins or c.j in joins:
            continue
        cable_a = int(np.searchsorted(starts, c.i, side="right") - 1)
        cable_b = int(np.searchsorted(starts, c.j, side="right") - 1)
        found.append(
            Intersection(
                cable_a,
                c.i - int(starts[cable_a]),
                float(c.t_i),
                cable_b,
                c.j - int(starts[cable_b]),
                float(c.t_j),
                (float(c.xy[0]), float(c.xy[1])),
            )
        )
    return found


def augment(
    grey: np.ndarray, rng: np.random.Generator, *, noise_sd: float = 6.0, brightness_sd: float = 5.0, sharpen_probability: float = 0.3
) -> np.ndarray:
    """The paper's augmentation on greyscale crops (..., H, W) in [0, 1], drawn per crop.

    Sharpening (with the paper's kernel), a brightness offset and pixelwise Gaussian noise; the
    standard deviations are in 0-255 grey levels, as the paper states them.
    """
    out = np.asarray(grey, np.float32)
    flat = out.reshape(-1, *out.shape[-2:])
    sharpen = rng.random(len(flat)) < sharpen_probability
    if sharpen.any():
        flat = flat.copy()
        flat[sharpen] = _sharpen(flat[sharpen])
    offset = rng.normal(0.0, brightness_sd / 255.0, (len(flat), 1, 1)).astype(np.float32)
    noisy = flat + offset + rng.normal(0.0, noise_sd / 255.0, flat.shape).astype(np.float32)
    return np.clip(noisy, 0.0, 1.0).reshape(out.shape)


def _sharpen(crops: np.ndarray) -> np.ndarray:
    """SHARPEN_KERNEL on (B, H, W), edges replicated."""
    p = np.pad(crops, ((0, 0), (1, 1), (1, 1)), mode="edge")
    centre, k = p[:, 1:-1, 1:-1], SHARPEN_KERNEL
    return k[1, 1] * centre + k[0, 1] * p[:, :-2, 1:-1] + k[2, 1] * p[:, 2:, 1:-1] + k[1, 0] * p[:, 1:-1, :-2] + k[1, 2] * p[:, 1:-1, 2:]


def _position(arc: np.ndarray, index: int, t: float) -> float:
    return float(arc[index] + t * (arc[index + 1] - arc[index]))


def _lift_over_strands(
    traces: list[np.ndarray],
    intersections: list[Intersection],
    planned_a_over: tuple[bool, ...],
    radii: list[float],
    rng: np.random.Generator,
    spec: SynthSpec,
) -> list[np.ndarray]:
    """Heights (m) per cable point: the planned over strand rises smoothly over the under one.

    Each pass adds, at every crossing still short of its lift, a Gaussian bump of just the
    missing height to the over strand; nearby crossings that pull the other way converge or
    stay short (a few passes only), and the render-based label settles what is seen.
    """
    arcs = [arc_length(t) for t in traces]
    heights = [np.zeros(len(t)) for t in traces]
    plans = []
    for c, a_over in zip(intersections, planned_a_over):
        visit_a, visit_b = (c.cable_a, c.index_a, c.t_a), (c.cable_b, c.index_b, c.t_b)
        lift = 2 * max(radii[c.cable_a], radii[c.cable_b]) / PX_PER_M * rng.uniform(*spec.lift_per_diameter)
        plans.append(
            (visit_a, visit_b, lift, rng.uniform(*spec.lift_sigma_px))
            if a_over
            else (visit_b, visit_a, lift, rng.uniform(*spec.lift_sigma_px))
        )
    for _ in range(_LIFT_PASSES):
        short = False
        for over, under, lift, sigma in plans:
            deficit = _height_at(heights, under) + lift - _height_at(heights, over)
            if deficit > 1e-4:
                s = _position(arcs[over[0]], over[1], over[2])
                heights[over[0]] = heights[over[0]] + deficit * np.exp(-0.5 * ((arcs[over[0]] - s) / sigma) ** 2)
                short = True
        if not short:
            break
    return heights


def _height_at(heights: list[np.ndarray], visit: tuple[int, int, float]) -> float:
    cable, index, t = visit
    return float(heights[cable][index] + t * (heights[cable][index + 1] - heights[cable][index]))


def label_crossing(view: RenderedView, arcs: list[np.ndarray], radii: tuple[float, ...], c: Intersection) -> Crossing:
    """Which visit the camera sees in the 3 x 3 pixels at the crossing (by cable and arc length)."""
    height, width = view.image.shape
    x, y = int(round(c.xy[0])), int(round(c.xy[1]))
    rows, cols = slice(max(y - 1, 0), min(y + 2, height)), slice(max(x - 1, 0), min(x + 2, width))
    cable, arc = view.cable_index[rows, cols].ravel(), view.arc_length_px[rows, cols].ravel()
    counts = []
    for visit_cable, index, t in ((c.cable_a, c.index_a, c.t_a), (c.cable_b, c.index_b, c.t_b)):
        near = np.abs(arc - _position(arcs[visit_cable], index, t)) <= radii[visit_cable] + 3
        counts.append(int(np.sum((cable == visit_cable) & near)))
    a_over = counts[0] >= counts[1]
    return Crossing(**vars(c), a_over=a_over, over_share=max(counts) / 9.0)


def _appearance(rng: np.random.Generator, spec: SynthSpec) -> AppearanceConfig:
    return AppearanceConfig(
        cable_brightness=float(rng.uniform(*spec.cable_brightness)),
        background_brightness=float(rng.uniform(*spec.background_brightness)),
        texture="braided" if rng.random() < spec.braided_probability else "smooth",
        braid_period_px=float(rng.uniform(*spec.braid_period_px)),
        noise_sd=0.0,
        blur_sigma_px=float(rng.uniform(*spec.blur_sigma_px)),
    )


def _normalised(weights) -> np.ndarray:
    w = np.asarray(weights, np.float64)
    return w / w.sum()
