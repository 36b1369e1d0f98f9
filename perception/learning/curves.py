"""Random cable centrelines for synthetic training images: the paper's three curve families.

A curve is a smooth composite cubic Bezier through random anchors, resampled to a fixed arc-length
spacing (image pixels, x = column, y = row). The families target the tracer's known failures:
  - "bezier": each next anchor is drawn outside an exclusion radius around the current one, so
    the curve wanders and crosses itself now and then;
  - "parallel": the curve folds back (a hairpin) or a second stretch runs beside an earlier one,
    a few pixels apart, so near-parallel strands are common;
  - "dense": a run of anchors is confined to a small disc, so crossings pile up as in a knot.
Any family may also get tight loops spliced in (`loop_probability`): a cable that curls round a few
cable widths and crosses itself, where the tracer's RETRACE stop fired on real-looking cables.
Scale: the simulated camera sees ~1 px per mm, so anchors 30-110 px apart give bends of a few cm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FAMILIES = ("bezier", "parallel", "dense")
SPACING_PX = 2.0  # arc length between stored centreline points
_MARGIN_PX = 12.0
_REDRAWS = 30


@dataclass(frozen=True)
class CurveSpec:
    """Canvas and sampling ranges shared by the families."""

    canvas_hw: tuple[int, int] = (384, 384)
    anchors: tuple[int, int] = (8, 15)  # anchors per curve (bezier family)
    exclusion_px: float = 30.0  # next anchor at least this far from the current one
    reach_px: float = 110.0  # ... and at most this far
    dense_radius_px: tuple[float, float] = (28.0, 70.0)
    dense_anchors: tuple[int, int] = (6, 11)
    max_turn_rad: float = 2.1  # heading change between anchor chords (bezier, parallel)
    dense_turn_rad: float = 2.6
    parallel_gap_px: tuple[float, float] = (1.0, 14.0)  # free space between the two surfaces
    touching_probability: float = 0.0  # parallel family: the two passes lie against each other (no gap)
    max_step_turn_deg: float = 60.0  # per SPACING_PX step: a bend radius under ~2 px is a kink
    loop_probability: float = 0.0  # a curve gets tight loops spliced in
    loops: tuple[int, int] = (1, 2)  # how many, when it does
    loop_radius_widths: tuple[float, float] = (3.0, 6.0)  # loop radius in cable widths (diameters)
    loop_pitch: tuple[float, float] = (0.3, 0.65)  # advance per turn / (2 pi loop radius): below 1 it crosses itself


def random_curve(family: str, rng: np.random.Generator, spec: CurveSpec, radius_px: float) -> np.ndarray:
    """One centreline (N, 2) of the given family, spaced SPACING_PX apart, without kinks.

    A draw that turns more than `spec.max_step_turn_deg` between consecutive points (a fold no
    cable makes) is redrawn; after `_REDRAWS` tries the last draw is used as is.
    """
    if family not in FAMILIES:
        raise ValueError(f"unknown curve family {family!r}; expected one of {FAMILIES}")
    draw = {"bezier": _bezier, "parallel": _parallel, "dense": _dense}[family]
    for _ in range(_REDRAWS):
        curve = draw(rng, spec, radius_px)
        if spec.loop_probability > 0 and rng.random() < spec.loop_probability:
            curve = with_loops(curve, rng, spec, radius_px)
        if max_step_turn_deg(curve) <= spec.max_step_turn_deg:
            break
    return curve


def max_step_turn_deg(points: np.ndarray) -> float:
    """The largest heading change between consecutive polyline steps, in degrees."""
    step = np.diff(points, axis=0)
    heading = np.arctan2(step[:, 1], step[:, 0])
    turn = np.abs(np.angle(np.exp(1j * np.diff(heading))))
    return float(np.degrees(turn.max())) if len(turn) else 0.0


def _bezier(rng: np.random.Generator, spec: CurveSpec, radius_px: float) -> np.ndarray:
    anchors = _wander(rng, spec, int(rng.integers(spec.anchors[0], spec.anchors[1] + 1)))
    return resample(bezier_through(anchors, rng), SPACING_PX)


def bezier_through(anchors: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
    """A C1 composite cubic Bezier through `anchors` (handles along the neighbours' chord)."""
    anchors = np.asarray(anchors, np.float64)
    if anchors.ndim != 2 or anchors.shape[1] != 2 or len(anchors) < 2:
        raise ValueError(f"anchors must have shape (N >= 2, 2), got {anchors.shape}")
    padded = np.vstack([2 * anchors[0] - anchors[1], anchors, 2 * anchors[-1] - anchors[-2]])
    tangents = padded[2:] - padded[:-2]
    tangents /= np.maximum(np.linalg.norm(tangents, axis=1, keepdims=True), 1e-9)
    pieces = [anchors[:1]]
    for k in range(len(anchors) - 1):
        a, b = anchors[k], anchors[k + 1]
        chord = np.linalg.norm(b - a)
        handle = chord * (rng.uniform(0.25, 0.42) if rng is not None else 1 / 3)
        c0, c1 = a + tangents[k] * handle, b - tangents[k + 1] * handle
        t = np.linspace(0, 1, max(8, int(chord)) + 1)[1:, None]
        pieces.append((1 - t) ** 3 * a + 3 * (1 - t) ** 2 * t * c0 + 3 * (1 - t) * t**2 * c1 + t**3 * b)
    return np.vstack(pieces)


def resample(points: np.ndarray, spacing_px: float) -> np.ndarray:
    """Points at equal arc-length steps along a polyline (its two ends kept)."""
    points = np.asarray(points, np.float64)
    step = np.linalg.norm(np.diff(points, axis=0), axis=1)
    keep = np.concatenate([[True], step > 1e-9])
    points, arc = points[keep], np.concatenate([[0.0], np.cumsum(step[step > 1e-9])])
    if len(points) < 2:
        raise ValueError("a curve needs two distinct points")
    count = max(2, int(round(arc[-1] / spacing_px)) + 1)
    s = np.linspace(0.0, arc[-1], count)
    return np.column_stack([np.interp(s, arc, points[:, 0]), np.interp(s, arc, points[:, 1])])


def arc_length(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length (N,) along a polyline, starting at 0."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


def _inside(point: np.ndarray, spec: CurveSpec) -> bool:
    height, width = spec.canvas_hw
    return bool(_MARGIN_PX <= point[0] <= width - _MARGIN_PX and _MARGIN_PX <= point[1] <= height - _MARGIN_PX)


def _step(
    current: np.ndarray, heading: float | None, rng: np.random.Generator, spec: CurveSpec, lo: float, hi: float, max_turn_rad: float
) -> np.ndarray:
    """An anchor lo..hi px from `current`, turning at most `max_turn_rad` from `heading`.

    The turn limit keeps the curve from folding into a cusp (a cable bends, it does not kink);
    candidates outside the canvas are redrawn, and the last resort is clipped into it.
    """
    height, width = spec.canvas_hw
    for attempt in range(30):
        widen = max_turn_rad if attempt < 15 else np.pi  # boxed in at the border: allow any turn
        angle = rng.uniform(0, 2 * np.pi) if heading is None else heading + rng.uniform(-widen, widen)
        candidate = current + rng.uniform(lo, hi) * np.array([np.cos(angle), np.sin(angle)])
        if _inside(candidate, spec):
            return candidate
    return np.clip(candidate, _MARGIN_PX, [width - _MARGIN_PX, height - _MARGIN_PX])


def _heading(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arctan2(b[1] - a[1], b[0] - a[0]))


def _random_start(rng: np.random.Generator, spec: CurveSpec) -> np.ndarray:
    height, width = spec.canvas_hw
    return rng.uniform([_MARGIN_PX, _MARGIN_PX], [width - _MARGIN_PX, height - _MARGIN_PX])


def _wander(
    rng: np.random.Generator, spec: CurveSpec, count: int, start: np.ndarray | None = None, heading: float | None = None
) -> np.ndarray:
    """`count` anchors from `start` (random if None), each outside the exclusion radius."""
    anchors = [_random_start(rng, spec) if start is None else np.asarray(start, np.float64)]
    for _ in range(count - 1):
        anchors.append(_step(anchors[-1], heading, rng, spec, spec.exclusion_px, spec.reach_px, spec.max_turn_rad))
        heading = _heading(anchors[-2], anchors[-1])
    return np.array(anchors)


def _parallel(rng: np.random.Generator, spec: CurveSpec, radius_px: float) -> np.ndarray:
    """A stretch and the same stretch again a few px to its side: a hairpin or a lap beside itself.

    The second pass is anchored on the first's offset (every ~20 px), so the Bezier through all
    anchors stays parallel to the first pass.
    """
    lead_in = _wander(rng, spec, int(rng.integers(2, 4)))
    base_anchors = _wander(rng, spec, int(rng.integers(2, 4)), lead_in[-1], _heading(lead_in[-2], lead_in[-1]))
    base = resample(bezier_through(base_anchors), 20.0)
    tangent = np.gradient(base, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-9)
    normal = rng.choice([-1.0, 1.0]) * np.column_stack([-tangent[:, 1], tangent[:, 0]])
    touching = spec.touching_probability > 0 and rng.random() < spec.touching_probability
    offset = 2 * radius_px + (0.0 if touching else rng.uniform(*spec.parallel_gap_px))
    beside = base + offset * normal
    if rng.random() < 0.6:  # hairpin: fold back beside the stretch
        tip = base[-1] + 0.5 * offset * (tangent[-1] + normal[-1])
        middle, second = [tip[None]], beside[::-1]
    else:  # come round in a loop and run beside the stretch the same way
        loop = _wander(rng, spec, 3, base[-1], _heading(base[-2], base[-1]))[1:]
        middle, second = [loop, (beside[0] - 30 * tangent[0])[None]], beside
    heading = _heading(second[-2], second[-1])
    lead_out = _wander(rng, spec, int(rng.integers(2, 4)), second[-1], heading)[1:]
    anchors = np.vstack([lead_in[:-1], base, *middle, second, lead_out])
    return resample(bezier_through(anchors, rng), SPACING_PX)


def _dense(rng: np.random.Generator, spec: CurveSpec, radius_px: float) -> np.ndarray:
    """Anchors confined to a small disc (a knot-like tangle), entered and left from outside it."""
    radius = rng.uniform(*spec.dense_radius_px)
    height, width = spec.canvas_hw
    centre = rng.uniform([radius + _MARGIN_PX] * 2, [width - radius - _MARGIN_PX, height - radius - _MARGIN_PX])
    lead_in = _step(centre, None, rng, spec, radius + 30, radius + 120, np.pi)
    inner = [centre + 0.5 * radius * (lead_in - centre) / np.linalg.norm(lead_in - centre)]
    heading = _heading(lead_in, inner[0])
    for _ in range(int(rng.integers(spec.dense_anchors[0], spec.dense_anchors[1] + 1))):
        for _ in range(30):
            angle = heading + rng.uniform(-spec.dense_turn_rad, spec.dense_turn_rad)
            point = inner[-1] + rng.uniform(0.5, 1.2) * radius * np.array([np.cos(angle), np.sin(angle)])
            if np.linalg.norm(point - centre) <= radius:
                break
        else:
            point = centre + rng.uniform(-0.5, 0.5, 2) * radius
        heading = _heading(inner[-1], point)
        inner.append(point)
    lead_out = _step(inner[-1], heading, rng, spec, radius + 30, radius + 120, spec.max_turn_rad)
    return resample(bezier_through(np.vstack([lead_in, inner, lead_out]), rng), SPACING_PX)


def with_loops(curve: np.ndarray, rng: np.random.Generator, spec: CurveSpec, radius_px: float) -> np.ndarray:
    """The curve with `spec.loops` tight loops spliced in, each a prolate trochoid that crosses itself once.

    At a random arc position the curve is cut, a loop of radius b (`loop_radius_widths` cable widths)
    advancing a = b x pitch per radian is inserted tangent to the curve, and the rest of the curve
    follows on from the loop's end, turned to keep its heading continuous.
    """
    for _ in range(int(rng.integers(spec.loops[0], spec.loops[1] + 1))):
        arc = arc_length(curve)
        b = 2 * radius_px * rng.uniform(*spec.loop_radius_widths)
        a = b * rng.uniform(*spec.loop_pitch)
        span = 2 * np.pi * a
        if arc[-1] < span + 40.0:  # too short to take the loop 20 px clear of either end
            break
        start = rng.uniform(20.0, arc[-1] - span - 20.0)
        i, j = (int(np.searchsorted(arc, s)) for s in (start, start + span))
        heading_in, heading_out = (_unit(curve[k + 1] - curve[k - 1]) for k in (i, j))
        side = rng.choice([-1.0, 1.0])
        normal = side * np.array([-heading_in[1], heading_in[0]])
        theta = np.linspace(0.0, 2 * np.pi, max(16, int(2 * np.pi * (a + b))))[:, None]
        loop = curve[i] + (a * theta + b * np.sin(theta)) * heading_in + b * (1 - np.cos(theta)) * normal
        turn = np.arctan2(heading_in[1], heading_in[0]) - np.arctan2(heading_out[1], heading_out[0])
        rotation = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
        tail = (curve[j + 1 :] - curve[j]) @ rotation.T + loop[-1]
        curve = resample(np.vstack([curve[:i], loop, tail]), SPACING_PX)
    return curve


def _unit(vector: np.ndarray) -> np.ndarray:
    return vector / max(float(np.linalg.norm(vector)), 1e-9)
