"""Laying knots on the table: template shapes in metres, knots in series, placement, and the final
vertex chain of each cable with semi-planar heights.

Heights: every cable lies at z = radius except where it is the over strand of a crossing, where it
rises smoothly to about 3 radii, so strands touch but never interpenetrate at the start and
self-collision keeps the order while the cable settles. Which strand is over comes from the
template's layer marks that ride along with the shape; a crossing the template did not plan is
allowed only between different cables (a cable dropped later lies on top) and must then be
well separated from the others and not too shallow.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hardware.sim.scenes.curves import ChainCrossing, arc_lengths, chain_crossings, end_directions, resample_by_arc, rotation
from hardware.sim.scenes.templates import geometry
from hardware.sim.world import resample_equal_chords

OVER_LIFT_RADII = 2.0  # the over strand's centre sits this many radii above the under strand's
MIN_GAP_RADII = 1.9  # smallest height gap accepted at a crossing before settling
MIN_CROSSING_ANGLE_DEG = 30.0  # for unplanned crossings between cables
MIN_SEPARATION_DIAMETERS = 3.0  # unplanned crossings keep this far from every other crossing
DENSE_SPACING_M = 0.0025  # the assembled cable is resampled this fine before the vertex chain


class LayoutFailed(Exception):
    """This draw cannot be laid out as planned; the generator draws again (a new random layout)."""


@dataclass(frozen=True, eq=False)
class Shape:
    """Strands of one knot or bend in metres, with their layer marks (+1 over, -1 under, 0 none)."""

    strands: tuple[np.ndarray, ...]
    layers: tuple[np.ndarray, ...]
    min_visit_gap_m: float
    crossing_count: int

    def points(self) -> np.ndarray:
        return np.vstack(self.strands)


@dataclass(frozen=True, eq=False)
class DenseCable:
    """A whole cable as a fine 2D polyline in the table frame, with its layer marks."""

    points_m: np.ndarray
    layers: np.ndarray


def knot_shape(key: str, size_m: float, mirror: bool) -> Shape:
    """Template `key` scaled to `size_m` across, centred; mirrored (x -> -x) for the mirror knot."""
    g = geometry(key)
    flip = np.array([-1.0 if mirror else 1.0, 1.0])
    strands = [s * size_m * flip for s in g.strands]
    centre = 0.5 * (np.vstack(strands).min(axis=0) + np.vstack(strands).max(axis=0))
    return Shape(tuple(s - centre for s in strands), g.layers, g.min_visit_gap * size_m, len(g.crossings))


def transformed(shape: Shape, angle_rad: float, offset_m: np.ndarray) -> Shape:
    turn = rotation(angle_rad)
    return Shape(tuple(s @ turn.T + offset_m for s in shape.strands), shape.layers, shape.min_visit_gap_m, shape.crossing_count)


def in_series(first: Shape, second: Shape, gap_m: float, bend_rad: float, clearance_m: float) -> Shape | None:
    """One strand: `first`, a smooth connector `gap_m` long turning by `bend_rad`, then `second`.

    The closure of the result is the connected sum of the two. None if the knots would come
    closer than `clearance_m` (the caller tries another bend).
    """
    if len(first.strands) != 1 or len(second.strands) != 1:
        raise ValueError("only single-strand knots can be tied in series")
    exit_point = first.strands[0][-1]
    exit_direction = end_directions(first.strands[0])[1]
    arrive = rotation(bend_rad) @ exit_direction
    target = exit_point + gap_m * (rotation(0.5 * bend_rad) @ exit_direction)
    start_out = end_directions(second.strands[0])[0]
    angle = np.arctan2(-arrive[1], -arrive[0]) - np.arctan2(start_out[1], start_out[0])
    second_strand = second.strands[0] @ rotation(angle).T
    second_strand = second_strand - second_strand[0] + target
    if _min_distance(first.strands[0], second_strand) < clearance_m:
        return None
    connector = _hermite(exit_point, target, gap_m * exit_direction, gap_m * arrive, DENSE_SPACING_M)[1:-1]
    strand = np.vstack([first.strands[0], connector, second_strand])
    layers = np.concatenate([first.layers[0], np.zeros(len(connector)), second.layers[0]])
    return Shape(
        (strand,), (layers,), min(first.min_visit_gap_m, second.min_visit_gap_m), first.crossing_count + second.crossing_count
    )


def place(shape: Shape, rng: np.random.Generator, region_m: tuple[float, float, float, float], keep_out: list[tuple[np.ndarray, float]], margin_m: float) -> Shape | None:
    """Random rotation and position with the whole shape inside `region_m` (x0, x1, y0, y1).

    `keep_out` holds (centre, radius) discs of knots already placed; None if no spot was found.
    """
    for _ in range(30):
        turned = transformed(shape, rng.uniform(0, 2 * np.pi), np.zeros(2))
        points = turned.points()
        low, high = points.min(axis=0), points.max(axis=0)
        x_range = (region_m[0] + margin_m - low[0], region_m[1] - margin_m - high[0])
        y_range = (region_m[2] + margin_m - low[1], region_m[3] - margin_m - high[1])
        if x_range[0] > x_range[1] or y_range[0] > y_range[1]:
            continue
        offset = np.array([rng.uniform(*x_range), rng.uniform(*y_range)])
        centre, radius = disc(points + offset)
        if all(np.linalg.norm(centre - c) > radius + r + margin_m for c, r in keep_out):
            return transformed(turned, 0.0, offset)
    return None


def disc(points: np.ndarray) -> tuple[np.ndarray, float]:
    """A disc (bounding-box centre, farthest point) holding all points."""
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    return centre, float(np.linalg.norm(points - centre, axis=1).max())


def dense_cable(tail_before: np.ndarray, strand: np.ndarray, layers: np.ndarray, tail_after: np.ndarray) -> DenseCable:
    """Tail grown from the strand's start (reversed here), the strand, the tail from its end."""
    before = tail_before[::-1][:-1]
    after = tail_after[1:]
    points = np.vstack([before, strand, after])
    marks = np.concatenate([np.zeros(len(before)), layers, np.zeros(len(after))])
    return DenseCable(points, marks)


def vertex_chains(
    cables: list[DenseCable], segments: int, radius_m: float, drop_rank: list[int], planned_crossings: int
) -> list[np.ndarray]:
    """Each cable as the simulator's (segments + 1, 3) equal-chord chain with crossing heights.

    Raises LayoutFailed if the chain does not keep exactly the planned crossings with a clear
    order, or an unplanned crossing between cables is too shallow or too close to another.
    """
    fine = [_fine(cable) for cable in cables]
    chains = [resample_equal_chords(np.column_stack([f.points_m, np.zeros(len(f.points_m))]), segments)[:, :2] for f in fine]
    positions = [_arc_positions(f.points_m, chain) for f, chain in zip(fine, chains)]
    crossings = chain_crossings(chains)
    over_a, planned = [], []
    for c in crossings:
        layer_a = _layer_at(fine[c.chain_a], positions[c.chain_a], c.segment_a, c.t_a)
        layer_b = _layer_at(fine[c.chain_b], positions[c.chain_b], c.segment_b, c.t_b)
        if layer_a == 0 and layer_b == 0:
            if c.chain_a == c.chain_b:
                raise LayoutFailed(f"unplanned self-crossing of cable {c.chain_a}")
            over_a.append(drop_rank[c.chain_a] > drop_rank[c.chain_b])
            planned.append(False)
        elif layer_a * layer_b < 0:
            over_a.append(layer_a > 0)
            planned.append(True)
        else:
            raise LayoutFailed(f"crossing at {c.xy} has no clear over/under (layers {layer_a}, {layer_b})")
    if sum(planned) != planned_crossings:
        raise LayoutFailed(f"{sum(planned)} knot crossings survived resampling, {planned_crossings} planned")
    _check_unplanned(chains, crossings, planned, radius_m)
    heights = _heights(chains, crossings, over_a, radius_m)
    return [np.column_stack([chain, z]) for chain, z in zip(chains, heights)]


def _fine(cable: DenseCable) -> DenseCable:
    points = resample_by_arc(cable.points_m, DENSE_SPACING_M)
    nearest = np.searchsorted(arc_lengths(cable.points_m), arc_lengths(points) * arc_lengths(cable.points_m)[-1] / arc_lengths(points)[-1])
    return DenseCable(points, cable.layers[np.clip(nearest, 0, len(cable.layers) - 1)])


def _arc_positions(dense: np.ndarray, chain: np.ndarray) -> np.ndarray:
    """Arc length along `dense` of each chain vertex (the vertices lie on the dense polyline)."""
    arc = arc_lengths(dense)
    chord = float(np.linalg.norm(chain[1] - chain[0]))
    out = np.zeros(len(chain))
    for k in range(1, len(chain)):
        low = np.searchsorted(arc, out[k - 1] + 0.5 * chord) - 1
        high = min(len(dense) - 1, np.searchsorted(arc, out[k - 1] + 3.0 * chord) + 1)
        a, b = dense[max(low, 0) : high], dense[max(low, 0) + 1 : high + 1]
        step = b - a
        t = np.clip(np.einsum("ij,ij->i", chain[k] - a, step) / np.maximum(np.einsum("ij,ij->i", step, step), 1e-18), 0, 1)
        miss = np.linalg.norm(a + t[:, None] * step - chain[k], axis=1)
        best = int(np.argmin(miss))
        segment = max(low, 0) + best
        out[k] = arc[segment] + t[best] * (arc[segment + 1] - arc[segment])
    return out


def _layer_at(cable: DenseCable, positions: np.ndarray, segment: int, t: float) -> int:
    arc = positions[segment] + t * (positions[segment + 1] - positions[segment])
    index = int(np.clip(round(arc / DENSE_SPACING_M), 0, len(cable.layers) - 1))
    return int(np.sign(cable.layers[index]))


def _check_unplanned(chains, crossings: list[ChainCrossing], planned: list[bool], radius_m: float) -> None:
    if all(planned):
        return
    xy = np.array([c.xy for c in crossings])
    for index, (c, is_planned) in enumerate(zip(crossings, planned)):
        if is_planned:
            continue
        u = chains[c.chain_a][c.segment_a + 1] - chains[c.chain_a][c.segment_a]
        v = chains[c.chain_b][c.segment_b + 1] - chains[c.chain_b][c.segment_b]
        angle = np.degrees(np.arccos(min(1.0, abs(u @ v) / (np.linalg.norm(u) * np.linalg.norm(v)))))
        if angle < MIN_CROSSING_ANGLE_DEG:
            raise LayoutFailed(f"cables {c.chain_a} and {c.chain_b} cross at only {angle:.0f} degrees")
        others = np.delete(xy, index, axis=0)
        if len(others) and np.linalg.norm(others - xy[index], axis=1).min() < MIN_SEPARATION_DIAMETERS * 2 * radius_m:
            raise LayoutFailed(f"crossing of cables {c.chain_a} and {c.chain_b} at {c.xy} is too close to another")


def _heights(chains, crossings: list[ChainCrossing], over_a: list[bool], radius_m: float) -> list[np.ndarray]:
    """Lift each over strand around its crossing; raise lifts where a nearby lift raised the under strand."""
    chord = [float(np.linalg.norm(c[1] - c[0])) for c in chains]
    visits = []
    for c, a_on_top in zip(crossings, over_a):
        top = (c.chain_a, c.segment_a + c.t_a) if a_on_top else (c.chain_b, c.segment_b + c.t_b)
        bottom = (c.chain_b, c.segment_b + c.t_b) if a_on_top else (c.chain_a, c.segment_a + c.t_a)
        visits.append((top, bottom))
    amplitude = np.full(len(visits), OVER_LIFT_RADII * radius_m)
    for _ in range(4):
        heights = [np.full(len(chain), radius_m) for chain in chains]
        for (top, _), lift in zip(visits, amplitude):
            chain, position = top
            distance = np.abs(np.arange(len(chains[chain])) - position) * chord[chain]
            heights[chain] = np.maximum(heights[chain], radius_m + lift * _profile(distance, chord[chain], radius_m))
        gaps = np.array([_height(heights, top) - _height(heights, bottom) for top, bottom in visits])
        short = gaps < OVER_LIFT_RADII * radius_m - 0.05 * radius_m
        if not short.any():
            return heights
        amplitude[short] += OVER_LIFT_RADII * radius_m - gaps[short]
    if gaps.min(initial=np.inf) < MIN_GAP_RADII * radius_m:
        raise LayoutFailed(f"crossing heights {gaps.min() / radius_m:.2f} radii apart: crossings too close along a strand")
    return heights


def _profile(distance_m: np.ndarray, chord_m: float, radius_m: float) -> np.ndarray:
    """1 on a plateau around the crossing, a smooth cos^2 shoulder one chord long, then 0."""
    plateau = 0.5 * chord_m + 0.5 * radius_m
    shoulder = np.clip((distance_m - plateau) / chord_m, 0.0, 1.0)
    return np.cos(0.5 * np.pi * shoulder) ** 2


def _height(heights: list[np.ndarray], visit: tuple[int, float]) -> float:
    chain, position = visit
    k = min(int(position), len(heights[chain]) - 2)
    t = position - k
    return float((1 - t) * heights[chain][k] + t * heights[chain][k + 1])


def _hermite(p0, p1, m0, m1, spacing_m: float) -> np.ndarray:
    count = max(4, int(np.ceil(np.linalg.norm(p1 - p0) * 1.5 / spacing_m)))
    s = np.linspace(0, 1, count)[:, None]
    return (2 * s**3 - 3 * s**2 + 1) * p0 + (s**3 - 2 * s**2 + s) * m0 + (-2 * s**3 + 3 * s**2) * p1 + (s**3 - s**2) * m1


def _min_distance(a: np.ndarray, b: np.ndarray) -> float:
    a = a[:: max(1, len(a) // 300)]
    b = b[:: max(1, len(b) // 300)]
    return float(np.linalg.norm(a[:, None] - b[None], axis=2).min())
