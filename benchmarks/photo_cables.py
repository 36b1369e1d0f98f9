"""Held-out cable pictures: a second way of drawing cables that training never sees (evaluation only).

Nothing here is shared with the training data's generator (perception/learning/synth.py, curves.py)
or the sim's renderer (hardware/sim/rendering.py), and no training code imports this module
(tests/perception/learning/test_photo_cables.py checks both). It differs from them on purpose:
  - centrelines are integrated from a random curvature signal (a sum of random sinusoids) with
    steering that keeps them on the canvas and Hann-shaped curvature bursts that curl tight loops (turning 260-320 degrees, so the way out
    crosses the way in);
    several cables aim through the middle of the table, so they cross each other often;
  - each crossing's over strand rises on a raised-cosine bump; the render's height buffer says which
    strand is on top (read back at the crossing), so the truth is what the picture shows;
  - the rasteriser sweeps each cable's cross-section over short chunks on a 2x supersampled grid;
  - colour: cables and table in RGB, twisted three-strand rope texture, Phong shading from a lamp
    at a finite position (uneven light by distance), soft cast shadows by marching the height field
    toward several points of an area light, cos^4 lens vignetting, Poisson-Gaussian sensor noise,
    JPEG compression, then converted to the greyscale the tracer takes.
Single scenes hold one cable with 1-3 tight loops; multi scenes 2-3 cables. Everything is seeded.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

SUPERSAMPLE = 2
_STEP_PX = 0.5  # integration step of the centreline
_INSIDE_PX = 16.0  # every cable lies wholly in view, this far from the border
_REDRAWS = 40
_CHUNK_PX = 24.0  # a chunk this short cannot cross itself, so its nearest point is unique
_LUMA = np.array([0.299, 0.587, 0.114])  # RGB -> grey, as a camera's Y channel
_CABLE_COLOURS = np.array(  # RGB in 0-1: white, light grey, yellow, orange, light blue, pink, green (grey 0.6-0.9)
    [[0.92, 0.92, 0.9], [0.75, 0.75, 0.78], [0.95, 0.85, 0.25], [0.98, 0.55, 0.15], [0.55, 0.75, 0.95], [0.95, 0.6, 0.6], [0.35, 0.8, 0.4]]
)
_TABLE_COLOURS = np.array([[0.1, 0.1, 0.11], [0.22, 0.16, 0.1], [0.07, 0.16, 0.11], [0.3, 0.3, 0.31]])  # black, wood, mat, grey


@dataclass(frozen=True)
class PhotoSpec:
    canvas_hw: tuple[int, int] = (384, 384)
    width_px: tuple[float, float] = (5.0, 9.0)  # cable diameter (the braided cable: ~6 px)
    length_px: tuple[float, float] = (520.0, 900.0)
    margin_px: float = 30.0  # steering keeps the centreline this far inside the canvas
    loop_radius_widths: tuple[float, float] = (2.5, 4.5)
    loop_turn_share: tuple[float, float] = (0.72, 0.88)  # of a full turn: the way out crosses the way in at 45-100 degrees
    lift_widths: tuple[float, float] = (1.0, 1.4)  # over strand's rise at a crossing, in cable widths
    twist_pitch_widths: tuple[float, float] = (1.5, 3.0)
    lamp_height_px: tuple[float, float] = (350.0, 700.0)
    area_light_px: float = 60.0  # half-size of the lamp: the shadows' softness
    read_noise_sd: tuple[float, float] = (1.0, 5.0)
    full_well_levels: tuple[float, float] = (0.15, 0.6)  # photons per grey level (shot noise: fewer, noisier)
    jpeg_quality: tuple[int, int] = (35, 85)
    focal_px: tuple[float, float] = (420.0, 800.0)  # for cos^4 vignetting


@dataclass(frozen=True)
class PhotoCrossing:
    """Where cable_a (at arc arc_a_px) and cable_b (at arc_b_px) cross, and which the picture shows on top."""

    xy: tuple[float, float]
    cable_a: int
    arc_a_px: float
    cable_b: int
    arc_b_px: float
    a_on_top: bool
    clear: bool  # the top strand covers the crossing's centre (False where a third strand lies over it)


@dataclass(frozen=True)
class PhotoScene:
    image: np.ndarray  # (H, W) uint8 greyscale
    centrelines_px: tuple[np.ndarray, ...]  # per cable (N, 2), 1 px apart, from its start end
    radii_px: tuple[float, ...]
    crossings: tuple[PhotoCrossing, ...]
    seed: int
    kind: str  # "single" or "multi"


def photo_scene(seed: int, kind: str, spec: PhotoSpec = PhotoSpec()) -> PhotoScene:
    """One seeded picture: `kind` "single" (one looped cable) or "multi" (2-3 cables crossing)."""
    if kind not in ("single", "multi"):
        raise ValueError(f"unknown photo scene kind {kind!r}; expected 'single' or 'multi'")
    rng = np.random.default_rng([7919, seed, 0 if kind == "single" else 1])
    count = 1 if kind == "single" else int(rng.integers(2, 4))
    width = float(rng.uniform(*spec.width_px))
    loops = (1, 3) if kind == "single" else (0, 1)
    lines = [_inside_centreline(rng, spec, width, loops, kind == "multi") for _ in range(count)]
    raw = _intersections(lines)
    heights = _lift(lines, raw, rng, spec, width)
    radius = width / 2
    top = _rasterise(lines, heights, radius, spec.canvas_hw)
    crossings = tuple(_read_top(top, c) for c in raw)
    image = _photograph(top, lines, radius, rng, spec)
    return PhotoScene(image, tuple(_resampled(line, 1.0) for line in lines), (radius,) * count, crossings, seed, kind)


def _inside_centreline(rng: np.random.Generator, spec: PhotoSpec, width: float, loops: tuple[int, int], through_middle: bool) -> np.ndarray:
    """A centreline that stays `_INSIDE_PX` inside the canvas (redrawn until it does; the last draw otherwise)."""
    high = np.array(spec.canvas_hw[::-1]) - 1 - _INSIDE_PX
    for _ in range(_REDRAWS):
        line = _centreline(rng, spec, width, int(rng.integers(loops[0], loops[1] + 1)), through_middle)
        if np.all(line >= _INSIDE_PX) and np.all(line <= high):
            break
    return line


def _centreline(rng: np.random.Generator, spec: PhotoSpec, width: float, loops: int, through_middle: bool) -> np.ndarray:
    """Integrate a heading from a smooth random curvature, steered inside the canvas, with loop bursts."""
    height, width_px = spec.canvas_hw
    length = rng.uniform(*spec.length_px)
    steps = int(length / _STEP_PX)
    s = np.arange(steps) * _STEP_PX
    frequencies = rng.uniform(1 / 300, 1 / 50, 4)
    curvature = sum(rng.uniform(-1, 1) * 0.022 * np.sin(2 * np.pi * f * s + rng.uniform(0, 2 * np.pi)) for f in frequencies)
    for _ in range(loops):
        radius = width * rng.uniform(*spec.loop_radius_widths)
        total_turn = 2 * np.pi * rng.uniform(*spec.loop_turn_share)
        span = total_turn * radius * 1.3
        start = rng.uniform(0.15, 0.85) * (length - span)
        inside = (s >= start) & (s < start + span)
        hann = 1 - np.cos(2 * np.pi * (s[inside] - start) / span)  # mean 1
        curvature[inside] += rng.choice([-1.0, 1.0]) * total_turn / span * hann
    centre = np.array([width_px, height]) / 2
    if through_middle:  # from a ring round the middle, heading across it
        angle = rng.uniform(0, 2 * np.pi)
        point = centre + 0.3 * min(width_px, height) * np.array([np.cos(angle), np.sin(angle)])
        heading = angle + np.pi + rng.uniform(-0.5, 0.5)
    else:
        point = centre + rng.uniform(-0.3, 0.3, 2) * [width_px, height]
        heading = rng.uniform(0, 2 * np.pi)
    max_curvature = 1 / (2 * width)  # a cable bends no tighter than a radius of 2 widths
    points = np.empty((steps, 2))
    lo, hi = spec.margin_px, np.array([width_px, height]) - spec.margin_px
    for k in range(steps):
        points[k] = point
        direction = np.array([np.cos(heading), np.sin(heading)])
        ahead = point + 50.0 * direction
        turn = curvature[k]
        if np.any(ahead < lo) or np.any(ahead > hi):  # turn back in before the border
            inward = centre - point
            turn += 0.05 * np.sign(direction[0] * inward[1] - direction[1] * inward[0])
        heading += np.clip(turn, -max_curvature, max_curvature) * _STEP_PX
        point = point + _STEP_PX * np.array([np.cos(heading), np.sin(heading)])
    return points


def _resampled(line: np.ndarray, spacing: float) -> np.ndarray:
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
    at = np.arange(0.0, arc[-1] + 1e-9, spacing)
    return np.column_stack([np.interp(at, arc, line[:, 0]), np.interp(at, arc, line[:, 1])])


def _intersections(lines: list[np.ndarray]) -> list[tuple]:
    """(xy, cable_a, arc_a, cable_b, arc_b) of every proper crossing, on 2 px polylines."""
    coarse = [_resampled(line, 2.0) for line in lines]
    found = []
    for a, line_a in enumerate(coarse):
        for b in range(a, len(coarse)):
            line_b = coarse[b]
            p, r = line_a[:-1], np.diff(line_a, axis=0)
            q, t = line_b[:-1], np.diff(line_b, axis=0)
            cross = r[:, None, 0] * t[None, :, 1] - r[:, None, 1] * t[None, :, 0]
            qp = q[None] - p[:, None]
            safe = np.where(np.abs(cross) < 1e-12, np.nan, cross)
            u = (qp[..., 0] * t[None, :, 1] - qp[..., 1] * t[None, :, 0]) / safe
            v = (qp[..., 0] * r[:, None, 1] - qp[..., 1] * r[:, None, 0]) / safe
            hit = (u >= 0) & (u < 1) & (v >= 0) & (v < 1)
            if a == b:
                i, j = np.indices(hit.shape)
                hit &= j > i + 2  # a polyline's neighbouring segments touch, they do not cross
            for i, j in zip(*np.nonzero(hit)):
                xy = p[i] + u[i, j] * r[i]
                found.append(((float(xy[0]), float(xy[1])), a, 2.0 * (i + u[i, j]), b, 2.0 * (j + v[i, j])))
    return found


def _lift(lines: list[np.ndarray], crossings: list[tuple], rng: np.random.Generator, spec: PhotoSpec, width: float) -> list[np.ndarray]:
    """Centreline heights (px): at each crossing one strand, chosen at random, rises on a raised-cosine bump."""
    arcs = [np.arange(len(line)) * _STEP_PX for line in lines]
    heights = [np.zeros(len(line)) for line in lines]
    for _, a, arc_a, b, arc_b in crossings:
        cable, at = (a, arc_a) if rng.random() < 0.5 else (b, arc_b)
        rise, half = width * rng.uniform(*spec.lift_widths), 3.0 * width
        near = np.abs(arcs[cable] - at) < half
        bump = rise * 0.5 * (1 + np.cos(np.pi * (arcs[cable][near] - at) / half))
        heights[cable][near] = np.maximum(heights[cable][near], bump)
    return heights


@dataclass(frozen=True)
class _Top:
    """The supersampled height buffer: the top surface's height, cable, arc, across-offset and direction."""

    height: np.ndarray  # (H', W') px above the table (0: table)
    cable: np.ndarray  # int, -1: table
    arc: np.ndarray  # px along that cable
    across: np.ndarray  # signed distance from its centreline / radius
    direction: np.ndarray  # (H', W', 2) unit tangent there


def _rasterise(lines: list[np.ndarray], heights: list[np.ndarray], radius: float, canvas_hw: tuple[int, int]) -> _Top:
    """Sweep the cable's circular cross-section along short chunks; each pixel keeps the highest surface."""
    h, w = canvas_hw[0] * SUPERSAMPLE, canvas_hw[1] * SUPERSAMPLE
    top = _Top(np.full((h, w), -1.0), np.full((h, w), -1, int), np.zeros((h, w)), np.zeros((h, w)), np.zeros((h, w, 2)))
    per_chunk = int(_CHUNK_PX / _STEP_PX)
    for cable, (line, z) in enumerate(zip(lines, heights)):
        for start in range(0, len(line) - 1, per_chunk):
            piece, pz = line[start : start + per_chunk + 1], z[start : start + per_chunk + 1]
            lo = np.floor((piece.min(0) - radius - 1) * SUPERSAMPLE).astype(int).clip(0, [w, h])
            hi = np.ceil((piece.max(0) + radius + 1) * SUPERSAMPLE).astype(int).clip(0, [w, h])
            if np.any(hi <= lo):
                continue
            ys, xs = np.mgrid[lo[1] : hi[1], lo[0] : hi[0]]
            pixel = np.stack([(xs + 0.5) / SUPERSAMPLE - 0.5, (ys + 0.5) / SUPERSAMPLE - 0.5], -1)[..., None, :]
            a, d = piece[:-1], np.diff(piece, axis=0)
            t = np.clip(((pixel - a) * d).sum(-1) / np.maximum((d**2).sum(-1), 1e-12), 0.0, 1.0)
            offset = pixel - (a + t[..., None] * d)
            distance = np.linalg.norm(offset, axis=-1)
            nearest = np.argmin(distance, axis=-1)
            pick = np.take_along_axis
            dist = pick(distance, nearest[..., None], -1)[..., 0]
            tt = pick(t, nearest[..., None], -1)[..., 0]
            seg = d[nearest]
            off = pick(offset, nearest[..., None, None].repeat(2, -1), -2)[..., 0, :]
            centre_z = pz[nearest] + tt * (pz[nearest + 1] - pz[nearest])
            surface = centre_z + np.sqrt(np.clip(radius**2 - dist**2, 0.0, None))
            window = (slice(lo[1], hi[1]), slice(lo[0], hi[0]))
            higher = (dist <= radius) & (surface > top.height[window])
            tangent = seg / np.maximum(np.linalg.norm(seg, axis=-1, keepdims=True), 1e-12)
            side = np.sign(tangent[..., 0] * off[..., 1] - tangent[..., 1] * off[..., 0])
            top.height[window][higher] = surface[higher]
            top.cable[window][higher] = cable
            top.arc[window][higher] = ((start + nearest + tt) * _STEP_PX)[higher]
            top.across[window][higher] = (side * dist / radius)[higher]
            top.direction[window][higher] = tangent[higher]
    top.height[top.cable < 0] = 0.0
    return top


def _read_top(top: _Top, crossing: tuple) -> PhotoCrossing:
    """Which visit the height buffer shows at the crossing (the 5 x 5 supersampled pixels at its centre)."""
    xy, a, arc_a, b, arc_b = crossing
    col, row = (int(round((v + 0.5) * SUPERSAMPLE - 0.5)) for v in xy)
    window = (slice(max(row - 2, 0), row + 3), slice(max(col - 2, 0), col + 3))
    cable, arc = top.cable[window].ravel(), top.arc[window].ravel()
    votes_a = np.sum((cable == a) & (np.abs(arc - arc_a) < 12.0))
    votes_b = np.sum((cable == b) & (np.abs(arc - arc_b) < 12.0))
    return PhotoCrossing(xy, a, float(arc_a), b, float(arc_b), bool(votes_a >= votes_b), bool(max(votes_a, votes_b) >= 0.7 * cable.size))


def _photograph(top: _Top, lines: list[np.ndarray], radius: float, rng: np.random.Generator, spec: PhotoSpec) -> np.ndarray:
    """Colour, rope texture, Phong from a lamp, soft shadows, vignetting, sensor noise, JPEG, grey."""
    h, w = top.height.shape
    ys, xs = np.mgrid[0:h, 0:w] / SUPERSAMPLE
    lamp = np.array([rng.uniform(0, w / SUPERSAMPLE), rng.uniform(0, h / SUPERSAMPLE), rng.uniform(*spec.lamp_height_px)])
    to_lamp = np.stack([lamp[0] - xs, lamp[1] - ys, np.full_like(xs, lamp[2]) - top.height], -1)
    distance = np.linalg.norm(to_lamp, axis=-1)
    light = to_lamp / distance[..., None]
    falloff = (lamp[2] / distance) ** 2  # inverse square: uneven light across the table
    on = top.cable >= 0
    across = np.clip(top.across, -1.0, 1.0)
    normal_side = np.stack([-top.direction[..., 1], top.direction[..., 0]], -1)
    normal = np.concatenate([across[..., None] * normal_side, np.sqrt(1 - across**2)[..., None]], -1)
    normal[~on] = [0.0, 0.0, 1.0]
    diffuse = np.clip((normal * light).sum(-1), 0.0, 1.0)
    half = light + [0.0, 0.0, 1.0]
    half /= np.linalg.norm(half, axis=-1, keepdims=True)
    shininess = rng.uniform(10.0, 60.0)
    specular = np.where(on, rng.uniform(0.05, 0.35) * np.clip((normal * half).sum(-1), 0.0, 1.0) ** shininess, 0.0)
    pitch = 2 * radius * rng.uniform(*spec.twist_pitch_widths)
    strands = 0.5 + 0.5 * np.cos(2 * np.pi * (top.arc / pitch + 3 * np.arcsin(across) / (2 * np.pi)))
    rope = np.where(on, 0.55 + 0.45 * strands**0.6, 1.0)
    colours = _CABLE_COLOURS[rng.choice(len(_CABLE_COLOURS), len(lines), replace=False)]
    table = _TABLE_COLOURS[rng.integers(len(_TABLE_COLOURS))] * rng.uniform(0.7, 1.3)
    albedo = np.where(on[..., None], colours[np.clip(top.cable, 0, None)], table)
    ambient = rng.uniform(0.15, 0.35)
    shadow = _soft_shadow(top.height, lamp, spec.area_light_px, rng)
    radiance = albedo * ((ambient + (1 - ambient) * diffuse * shadow * falloff) * rope)[..., None] + specular[..., None] * shadow[..., None]
    focal = rng.uniform(*spec.focal_px)
    centre = np.array([w, h]) / SUPERSAMPLE / 2
    vignette = np.cos(np.arctan(np.hypot(xs - centre[0], ys - centre[1]) / focal)) ** 4
    exposure = rng.uniform(200.0, 330.0)
    rgb = cv2.resize(
        (radiance * vignette[..., None] * exposure).astype(np.float32), (w // SUPERSAMPLE, h // SUPERSAMPLE), interpolation=cv2.INTER_AREA
    )
    photons_per_level = rng.uniform(*spec.full_well_levels)
    rgb = rng.poisson(np.clip(rgb, 0, None) * photons_per_level) / photons_per_level
    rgb = rgb + rng.normal(0.0, rng.uniform(*spec.read_noise_sd), rgb.shape)
    bgr = np.clip(np.rint(rgb[..., ::-1]), 0, 255).astype(np.uint8)
    ok, jpeg = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(rng.integers(spec.jpeg_quality[0], spec.jpeg_quality[1] + 1))])
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    decoded = cv2.imdecode(jpeg, cv2.IMREAD_COLOR)[..., ::-1].astype(np.float64)
    return np.clip(np.rint(decoded @ _LUMA), 0, 255).astype(np.uint8)


def _soft_shadow(
    height: np.ndarray, lamp: np.ndarray, area_px: float, rng: np.random.Generator, samples: int = 4, march: int = 8
) -> np.ndarray:
    """(H', W') share of the lamp each pixel sees: march toward `samples` points of the lamp over the height field."""
    h, w = height.shape
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    lit = np.zeros((h, w), np.float32)
    for _ in range(samples):
        point = lamp + [rng.uniform(-area_px, area_px), rng.uniform(-area_px, area_px), 0.0]
        direction = point - np.stack([xs / SUPERSAMPLE, ys / SUPERSAMPLE, height], -1)
        rise = direction[..., 2] / np.maximum(np.linalg.norm(direction[..., :2], axis=-1), 1e-6)  # height gained per px
        unit = direction[..., :2] / np.maximum(np.linalg.norm(direction[..., :2], axis=-1, keepdims=True), 1e-6)
        blocked = np.zeros((h, w), bool)
        for k in range(1, march + 1):
            step_px = 1.5 * k  # 12 px in all: far enough for a strand a few widths high
            map_x = (xs + unit[..., 0] * step_px * SUPERSAMPLE).astype(np.float32)
            map_y = (ys + unit[..., 1] * step_px * SUPERSAMPLE).astype(np.float32)
            there = cv2.remap(height.astype(np.float32), map_x, map_y, cv2.INTER_LINEAR, borderValue=0.0)
            blocked |= there > height + rise * step_px + 0.5
        lit += ~blocked
    return lit / samples
