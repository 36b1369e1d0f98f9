"""A scene: a tier's promise laid out as concrete cables on the table, deterministic by seed.

Every random choice (knot, size, mirror image, rotation, position, tail shapes, which end is
vertex 0, drop order) comes from one generator seeded with the scene's seed. A draw that cannot be
laid out as planned (a tail boxed in, a crossing lost to the simulator's resolution) is thrown
away and the same generator draws again, so the result still depends on the seed alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from config import AppConfig
from hardware.sim.scenes.checks import Bend, problems
from hardware.sim.scenes.curves import arc_lengths, chain_crossings, end_directions
from hardware.sim.scenes.layout import DenseCable, LayoutFailed, Shape, dense_cable, disc, in_series, knot_shape, place, vertex_chains
from hardware.sim.scenes.tails import TailRules, grow_tail
from hardware.sim.scenes.templates import template
from hardware.sim.scenes.tiers import (
    D1_KNOTS,
    D2_KNOTS,
    DISTRACTOR_LENGTH_M,
    MULTI_CABLE_COUNT,
    MULTI_CABLE_LENGTH_M,
    TYING_CABLE_LENGTH_M,
    TierSpec,
    connected_sum_name,
    tier_spec,
)
from hardware.workspace import Workspace

MAX_DRAWS = 40
TYING_SEGMENTS = 60  # 1.5 cm chords on the 0.9 m cable, as the knot-tying demonstrations were found with
TYING_CENTRE_M = ((-0.03, 0.0), (-0.07, -0.03))  # x and y ranges of the cable's middle: its moves stay in view
TYING_TURN_RAD = 0.25  # turned up to this either way
TYING_CURVATURE_PER_M = 0.3  # bent up to this either way (3 cm of sag over the cable)
DISTRACTOR_Y_M = ((-0.31, -0.27), (0.29, 0.32))  # below, then above the cable to tie
DISTRACTOR_TURN_RAD = 0.05
TAIL_TRIES = 6
MAX_SEGMENTS = 400  # the config's upper bound on cable.segments
MIN_CHORD_DIAMETERS = 1.1  # the simulator needs chords longer than the cable's diameter
CHORD_PER_VISIT_GAP = 2.2  # at least two chords between consecutive crossings along a strand
KNOT_MARGINS_M = (0.12, 0.04)  # knots keep this far inside the view (the larger when they fit), so
# their tails have room to turn before the edge
VISIBLE_MARGIN_M = 0.03  # tails that must stay in view keep this far inside it
TABLE_MARGIN_M = 0.05
VISIBLE_TAIL_M = (0.10, 0.45)  # the tail whose end must stay in view
SERIES_GAP_M = (0.06, 0.12)
LEAD_M = 0.05  # straight start of every tail out of its knot
SPARE_LENGTH = 0.05  # tails grow this much longer; the layout trims the cable to its exact length
ADAPTER_LENGTH_M = 0.03
ADAPTER_RADII = 2.5


class SceneRejected(RuntimeError):
    """A scene could not keep its tier's promise (layout, or knot type / crossings after settling)."""

    def __init__(self, tier: str, seed: int, reason: str):
        self.tier, self.seed, self.reason = tier, seed, reason
        super().__init__(f"scene {tier} seed {seed} rejected: {reason}")


@dataclass(frozen=True, eq=False)
class Scene:
    """Initial cables of one scene in the table frame (metres) and what they must contain.

    cables_m[k] is (segments + 1, 3): the simulator's vertex chain, equal chords. expected[k] is
    the knot type of cable k's closure. knot_names lists the knots in the scene by their human
    names. adapter_ends[k] is 0 or segments for the vertex carrying cable k's adapter (None when
    it has none); radius_profiles_m[k] its per-vertex drawing radius (None when plain). bends
    records two-cable knots and the closure type of their joined cables. crossing_range, for D
    tiers, bounds the single cable's crossing count [low, high). segments is the simulator
    segment count the chains are laid out for (at least config.cable.segments; more for dense
    knots): build the world with `scene_config` / `build_scene_world`. Adapters are drawn wider
    only (2.5 radii over the last 3 cm): the renderer has no per-vertex brightness.
    """

    tier: str
    seed: int
    cables_m: tuple[np.ndarray, ...]
    expected: tuple[str, ...]
    knot_names: tuple[str, ...]
    adapter_ends: tuple[int | None, ...]
    radius_profiles_m: tuple[np.ndarray | None, ...]
    description: str
    segments: int
    bends: tuple[Bend, ...] = ()
    crossing_range: tuple[int, int] | None = None


@dataclass
class _Cable:
    """One cable while it is planned: its knot strand (None for a plain cable) and tail rules."""

    length_m: float
    strand: np.ndarray | None
    layers: np.ndarray | None
    expected: str
    group: int  # cables of one group must not cross each other (a bend's two cables)
    visible_ends: tuple[bool, bool]  # must the tail at the start / the end stay in view


def generate_scene(tier: str, seed: int, config: AppConfig) -> Scene:
    """The tier's scene for `seed`: identical arrays for the same seed, different ones otherwise."""
    spec = tier_spec(tier)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"scene seed must be a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(int(seed))
    workspace = Workspace.from_config(config)
    reason = "no draw"
    for _ in range(MAX_DRAWS):
        try:
            return _draw(spec, int(seed), config, workspace, rng)
        except LayoutFailed as failure:
            reason = str(failure)
    raise SceneRejected(tier, int(seed), f"no layout in {MAX_DRAWS} draws; last: {reason}")


def _draw(spec: TierSpec, seed: int, config: AppConfig, workspace: Workspace, rng: np.random.Generator) -> Scene:
    if spec.layout == "tying":
        return _tying_scene(spec, seed, config, rng)
    visible = _rectangle(config.workspace.visible_size_m, 0.0)
    plan = _plan(spec, config, rng, visible)
    shapes, cables = plan.shapes, plan.cables
    dense = _grow_tails(cables, shapes, config, rng)
    segments = _segments(shapes, cables, config)
    drop_rank = list(rng.permutation(len(cables)))
    laid = vertex_chains(
        dense, segments, config.cable.radius_m, drop_rank, sum(s.crossing_count for s in shapes), [c.length_m for c in cables]
    )
    reverse = [bool(rng.random() < 0.5) for _ in laid.chains_m]
    chains = [c[::-1].copy() if flip else c for c, flip in zip(laid.chains_m, reverse)]
    spans = [
        (segments - span[1], segments - span[0]) if flip and span is not None else span for span, flip in zip(laid.knot_spans, reverse)
    ]
    bends = tuple(
        Bend(name, pair, (spans[pair[0]], spans[pair[1]]), (not reverse[pair[0]], (not join_reversed) != reverse[pair[1]]), joined)
        for name, pair, join_reversed, joined in plan.bends
    )
    expected = tuple(c.expected for c in cables)
    found = problems(chains, expected, bends, spec.crossings, workspace)
    if found:
        raise LayoutFailed(found[0])
    multi = len(cables) > 1
    adapter_ends = tuple(int(rng.choice([0, segments])) if multi else None for _ in chains)
    profiles = tuple(_adapter_profile(c, end, config.cable.radius_m) if end is not None else None for c, end in zip(chains, adapter_ends))
    for array in chains:
        array.setflags(write=False)
    length = float(np.linalg.norm(np.diff(chains[0], axis=0), axis=1).sum())
    description = (
        f"{spec.name} seed {seed}: {spec.summary}; "
        + "; ".join(f"cable {k}: {label}" for k, label in enumerate(plan.labels))
        + f"; {len(chains)} x {length:.2f} m cable, {segments} segments"
    )
    return Scene(
        spec.name,
        seed,
        tuple(chains),
        expected,
        tuple(plan.knot_names),
        adapter_ends,
        profiles,
        description,
        segments,
        bends,
        spec.crossings,
    )


@dataclass(frozen=True, eq=False)
class _Knot:
    shape: Shape
    names: tuple[str, ...]  # human names of the knots it holds
    label: str  # for the description: names, sizes, mirror image
    expected: str  # closure type


@dataclass
class _Plan:
    shapes: list[Shape]
    cables: list[_Cable]
    labels: list[str]  # per cable
    knot_names: list[str]  # every knot in the scene, cable by cable
    bends: list[tuple[str, tuple[int, int], bool, str]]  # name, cables, join_reversed, joined type


def _plan(spec: TierSpec, config: AppConfig, rng: np.random.Generator, visible) -> _Plan:
    """Knots placed in view and the cables that carry them."""
    if spec.layout in ("single", "series"):
        knot = _single_knot(spec.knots, spec.size_m, rng) if spec.layout == "single" else _series_knot(spec, rng)
        placed = _placed(knot.shape, rng, visible, [])
        end_in_view = bool(rng.random() < 0.5)
        cable = _Cable(config.cable.length_m, placed.strands[0], placed.layers[0], knot.expected, 0, (not end_in_view, end_in_view))
        return _Plan([placed], [cable], [knot.label], list(knot.names), [])
    plan = _Plan([], [None] * MULTI_CABLE_COUNT, ["no knot"] * MULTI_CABLE_COUNT, [], [])
    keep_out: list = []
    if spec.layout == "multi_bend":
        key = str(rng.choice(spec.knots))
        bend = template(key)
        pair = tuple(int(k) for k in rng.choice(MULTI_CABLE_COUNT, size=2, replace=False))
        size = rng.uniform(*spec.size_m)
        shape = _placed(knot_shape(key, size, bool(rng.random() < 0.5)), rng, visible, keep_out)
        plan.shapes.append(shape)
        for strand, cable in enumerate(pair):
            plan.cables[cable] = _Cable(
                MULTI_CABLE_LENGTH_M, shape.strands[strand], shape.layers[strand], bend.expected[strand], -1, (True, True)
            )
            plan.labels[cable] = f"{bend.name} ({bend.strand_names[strand]}, {100 * size:.0f} cm) with cable {pair[1 - strand]}"
        plan.knot_names.append(bend.name)
        plan.bends.append((bend.name, pair, bend.join_reversed, bend.joined))
    for cable in range(MULTI_CABLE_COUNT):
        if plan.cables[cable] is not None:
            continue
        if spec.layout == "multi_none":
            plan.cables[cable] = _Cable(MULTI_CABLE_LENGTH_M, None, None, "0_1", cable, (True, True))
            continue
        knot = _single_knot(tier_spec("A2").knots, tier_spec("A2").size_m, rng)
        shape = _placed(knot.shape, rng, visible, keep_out)
        plan.shapes.append(shape)
        plan.cables[cable] = _Cable(MULTI_CABLE_LENGTH_M, shape.strands[0], shape.layers[0], knot.expected, cable, (True, True))
        plan.labels[cable] = knot.label
        plan.knot_names.extend(knot.names)
    return plan


def _placed(shape: Shape, rng, visible, keep_out: list) -> Shape:
    """Place the shape in view away from the discs in keep_out, and add its own disc there."""
    for margin in KNOT_MARGINS_M:
        placed = place(shape, rng, visible, keep_out, margin)
        if placed is not None:
            keep_out.append(disc(placed.points()))
            return placed
    raise LayoutFailed("no room left in view for another knot")


def _single_knot(knots: tuple[str, ...], size_range_m: tuple[float, float], rng) -> _Knot:
    key = str(rng.choice(knots))
    size = rng.uniform(*size_range_m)
    mirror = bool(rng.random() < 0.5)
    knot = template(key)
    label = f"{knot.name}, {100 * size:.0f} cm across{', mirrored' if mirror else ''}"
    return _Knot(knot_shape(key, size, mirror), (knot.name,), label, knot.expected[0])


def _series_knot(spec: TierSpec, rng) -> _Knot:
    """A D1 and a D2 knot (in random order) tied in series; the closure is their connected sum."""
    keys = [str(rng.choice(D1_KNOTS)), str(rng.choice(D2_KNOTS))]
    if rng.random() < 0.5:
        keys.reverse()
    sizes = [rng.uniform(*spec.size_m) for _ in keys]
    parts = [knot_shape(k, size, bool(rng.random() < 0.5)) for k, size in zip(keys, sizes)]
    names = tuple(template(k).name for k in keys)
    for _ in range(10):
        joined = in_series(parts[0], parts[1], rng.uniform(*SERIES_GAP_M), rng.uniform(-0.6, 0.6), TailRules().clearance_m)
        if joined is not None:
            label = " then ".join(f"{n} ({100 * size:.0f} cm)" for n, size in zip(names, sizes))
            return _Knot(joined, names, label, connected_sum_name([template(k).expected[0] for k in keys]))
    raise LayoutFailed(f"{' and '.join(keys)} overlap in series")


def _grow_tails(cables: list[_Cable], shapes: list[Shape], config: AppConfig, rng) -> list[DenseCable]:
    """Tails for every cable: none may cross a knot, its own cable or a cable of its group; other
    cables may be crossed steeply, away from the crossings already there.

    Every tail starts with a short straight lead out of its knot, all leads reserved before any
    tail grows, so an early tail cannot wrap across the exit of a later one.
    """
    rules = TailRules()
    in_view = _rectangle(config.workspace.visible_size_m, VISIBLE_MARGIN_M)
    on_table = _rectangle(config.sim.table_size_m, TABLE_MARGIN_M)
    cores = np.vstack([s.points() for s in shapes]) if shapes else np.zeros((0, 2))
    leads = {
        (index, end): point + np.linspace(0, LEAD_M, int(round(LEAD_M / rules.step_m)) + 1)[:, None] * direction
        for index, cable in enumerate(cables)
        if cable.strand is not None
        for end, (point, direction) in enumerate(zip((cable.strand[0], cable.strand[-1]), end_directions(cable.strand)))
    }
    grown: dict[int, list[np.ndarray]] = {}
    dense: list[DenseCable | None] = [None] * len(cables)
    for index in sorted(range(len(cables)), key=lambda k: cables[k].group):
        cable = cables[index]
        group = [t for k, tails in grown.items() if cables[k].group == cable.group for t in tails]
        others = [t for k, tails in grown.items() if cables[k].group != cable.group for t in tails]
        obstacles = np.vstack([cores, *group, *_crossing_points(others)])
        crossable = _with_tangents(others)
        reserved = [lead for key, lead in leads.items() if key[0] != index]
        if cable.strand is None:
            tail = _tail_from_anywhere(
                cable.length_m * (1 + SPARE_LENGTH), np.vstack([obstacles, *reserved]), in_view, rng, rules, crossable
            )
            grown[index] = [tail]
            dense[index] = DenseCable(tail, np.zeros(len(tail)))
            continue
        lengths = _tail_lengths(cable, arc_lengths(cable.strand)[-1], rng)
        if min(lengths) <= LEAD_M:
            raise LayoutFailed(f"a {min(lengths):.2f} m tail is shorter than its lead")
        tails = []
        for end, direction in enumerate(end_directions(cable.strand)):
            lead = leads[(index, end)]
            bounds = in_view if cable.visible_ends[end] else on_table
            blocked = np.vstack([obstacles, *reserved, *tails, leads[(index, 1 - end)]])
            tail = _tail(lead[-1], direction, lengths[end] - LEAD_M, blocked, bounds, rng, rules, crossable)
            tails.append(np.vstack([lead, tail[1:]]))
        grown[index] = tails
        dense[index] = dense_cable(tails[0], cable.strand, cable.layers, tails[1], LEAD_M)
    return dense


def _tail_lengths(cable: _Cable, strand_m: float, rng) -> tuple[float, float]:
    rest = cable.length_m * (1 + SPARE_LENGTH) - strand_m
    if rest < 0.1:
        raise LayoutFailed(f"the knot takes {strand_m:.2f} m of a {cable.length_m:.2f} m cable")
    if all(cable.visible_ends):
        share = rng.uniform(0.3, 0.7)
        return share * rest, (1 - share) * rest
    short = min(rng.uniform(*VISIBLE_TAIL_M), 0.5 * rest)
    return (short, rest - short) if cable.visible_ends[0] else (rest - short, short)


def _tail(point, direction, length_m, obstacles, bounds, rng, rules, crossable) -> np.ndarray:
    for _ in range(TAIL_TRIES):
        tail = grow_tail(point, direction, length_m, obstacles, bounds, rng, rules, crossable, ignore_near_start_m=0.0)
        if tail is not None:
            return tail
    raise LayoutFailed(f"a {length_m:.2f} m tail got boxed in {TAIL_TRIES} times")


def _tail_from_anywhere(length_m, obstacles, bounds, rng, rules, crossable) -> np.ndarray:
    """A plain cable: one tail from a random free spot in view, in a random direction."""
    for _ in range(TAIL_TRIES):
        start = np.array([rng.uniform(bounds[0], bounds[1]), rng.uniform(bounds[2], bounds[3])])
        if len(obstacles) and np.linalg.norm(obstacles - start, axis=1).min() < 2 * rules.clearance_m:
            continue
        angle = rng.uniform(0, 2 * np.pi)
        tail = grow_tail(start, np.array([np.cos(angle), np.sin(angle)]), length_m, obstacles, bounds, rng, rules, crossable)
        if tail is not None:
            return tail
    raise LayoutFailed(f"a plain {length_m:.2f} m cable found no room")


def _with_tangents(tails: list[np.ndarray]) -> np.ndarray:
    rows = []
    for tail in tails:
        tangent = np.gradient(tail, axis=0)
        rows.append(np.column_stack([tail, tangent / np.linalg.norm(tangent, axis=1, keepdims=True)]))
    return np.vstack(rows) if rows else np.zeros((0, 4))


def _crossing_points(tails: list[np.ndarray]) -> list[np.ndarray]:
    """Where the other cables already cross each other: a new tail keeps clear of those spots."""
    if len(tails) < 2:
        return []
    return [np.array([c.xy for c in chain_crossings(tails)]).reshape(-1, 2)]


def _segments(shapes: list[Shape], cables, config: AppConfig) -> int:
    """Enough chords that consecutive crossings along a strand are >= 2 chords apart, but at least
    config.cable.segments and no more than the simulator takes (chords over a diameter long)."""
    shortest, longest = min(c.length_m for c in cables), max(c.length_m for c in cables)
    gaps = [s.min_visit_gap_m for s in shapes if s.crossing_count]
    needed = int(np.ceil(longest * CHORD_PER_VISIT_GAP / min(gaps))) if gaps else 0
    cap = min(MAX_SEGMENTS, int(shortest / (MIN_CHORD_DIAMETERS * 2 * config.cable.radius_m)))
    return int(max(min(needed, cap), config.cable.segments))


def _tying_scene(spec: TierSpec, seed: int, config: AppConfig, rng: np.random.Generator) -> Scene:
    """The B tiers: the cable to tie where the seed puts it, and loose distractors above and below."""
    centre = (rng.uniform(*TYING_CENTRE_M[0]), rng.uniform(*TYING_CENTRE_M[1]))
    turn, curvature = rng.uniform(-TYING_TURN_RAD, TYING_TURN_RAD), rng.uniform(-TYING_CURVATURE_PER_M, TYING_CURVATURE_PER_M)
    distractors = [
        ((rng.uniform(-0.05, 0.05), rng.uniform(*DISTRACTOR_Y_M[k])), rng.uniform(-DISTRACTOR_TURN_RAD, DISTRACTOR_TURN_RAD))
        for k in range(spec.distractors)
    ]
    return tying_scene(spec, seed, config, centre, turn, curvature, distractors)


def tying_scene(
    spec: TierSpec, seed: int, config: AppConfig, centre_m, turn_rad: float, curvature_per_m: float, distractors: list
) -> Scene:
    """A knot-tying scene laid out as given: the cable to tie (adapter at vertex 0, free end last) and
    straight distractors, each `((x, y) middle, turn)`. Demonstrations are recorded on one such scene."""
    radius = config.cable.radius_m
    chains = [_arc_chain(np.asarray(centre_m, dtype=float), TYING_CABLE_LENGTH_M, turn_rad, curvature_per_m, radius)]
    chains += [_arc_chain(np.asarray(middle, dtype=float), DISTRACTOR_LENGTH_M, turn, 0.0, radius) for middle, turn in distractors]
    for array in chains:
        array.setflags(write=False)
    others = (None,) * len(distractors)
    description = (
        f"{spec.name} seed {seed}: {spec.summary}; a {TYING_CABLE_LENGTH_M} m cable turned {np.degrees(turn_rad):.0f} deg, "
        f"bent {curvature_per_m:.2f} /m, middle at ({centre_m[0]:.2f}, {centre_m[1]:.2f}) m; {TYING_SEGMENTS} segments"
    )
    profiles = (_adapter_profile(chains[0], 0, radius),) + others
    return Scene(spec.name, seed, tuple(chains), ("0_1",) * len(chains), (), (0,) + others, profiles, description, TYING_SEGMENTS)


def _arc_chain(middle_m: np.ndarray, length_m: float, turn_rad: float, curvature_per_m: float, radius_m: float) -> np.ndarray:
    """A circular arc of `length_m` through `middle_m`, heading `turn_rad` from +x there, as TYING_SEGMENTS equal chords on the table."""
    s = np.linspace(-length_m / 2, length_m / 2, TYING_SEGMENTS + 1)
    heading = turn_rad + curvature_per_m * s
    step = length_m / TYING_SEGMENTS
    xy = np.cumsum(np.column_stack([np.cos(heading), np.sin(heading)]) * step, axis=0)
    xy -= xy[TYING_SEGMENTS // 2] - middle_m
    return np.column_stack([xy, np.full(len(xy), radius_m)])


def _adapter_profile(chain: np.ndarray, end: int, radius_m: float) -> np.ndarray:
    from_end = arc_lengths(chain[::-1] if end else chain)
    if end:
        from_end = from_end[::-1]
    return np.where(from_end <= ADAPTER_LENGTH_M, ADAPTER_RADII * radius_m, radius_m)


def _rectangle(size_m, margin_m: float) -> tuple[float, float, float, float]:
    half_x, half_y = size_m[0] / 2 - margin_m, size_m[1] / 2 - margin_m
    return (-half_x, half_x, -half_y, half_y)
