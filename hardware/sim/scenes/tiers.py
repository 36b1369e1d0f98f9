"""The tiers of the HANDLOOM experiments: which knots, how big, how many crossings, how many cables.

D (untangling): one 3 m cable. D1 overhand / figure-eight / overhand honda, <= 6 crossings; D2
bowline / linked overhand / figure-eight honda, 6-9 crossings; D3 one knot of each in series,
10-14 crossings (the paper's half-open ranges [6, 10) and [10, 15)). Knots 12-20 cm across
(D3: 12-18 cm each), the paper's "upward of 10 cm".
C (knot detection): one 3 m cable with any of the six knots, C1 loose (35-40 cm across), C2 dense
(7-10 cm: the paper says 5-10 cm, but with our 8 mm cable and chords just over a diameter long a
6-crossing knot under 7 cm cannot keep its strands apart); C3 fake knots (closure 0_1) that look
knotted.
A (multi-cable inspection): three 1.5 m cables of identical look, each with an adapter at one end
and lying wholly inside the camera's view (the paper's cable of interest never leaves and
re-enters it); cables are dropped one after another, so a later cable lies on top where two
cross. A1 no knots; A2 one knot per cable (the six, 8-12 cm across: the paper says 5-10 cm; three
dense knots rarely all fit the simulator's resolution, see C2); A3 a two-cable bend (square knot,
sheet bend, carrick bend, 8-12 cm) joining two cables, and a single knot (as A2) on the third.
B (knot tying): one 0.9 m cable lying nearly straight across the middle of the view, an adapter at
its left end, its free end to the right, turned, shifted and bent a little by seed (a new
configuration for each replay of a demonstration); B1 alone, B2 and B3 with one and two 0.7 m
distractor cables lying loose above and below it, clear of the moves a demonstration makes.
"""

from __future__ import annotations

from dataclasses import dataclass

SINGLE_KNOTS = ("overhand", "figure_eight", "overhand_honda", "bowline", "linked_overhand", "figure_eight_honda")
D1_KNOTS = ("overhand", "figure_eight", "overhand_honda")
D2_KNOTS = ("bowline", "linked_overhand", "figure_eight_honda")
FAKE_KNOTS = (
    "fake_overhand",
    "fake_figure_eight",
    "fake_overhand_honda",
    "fake_figure_eight_honda",
    "fake_bowline",
    "fake_linked_overhand",
)
BENDS = ("square_knot", "sheet_bend", "carrick_bend")

MULTI_CABLE_COUNT = 3
MULTI_CABLE_LENGTH_M = 1.5
TYING_CABLE_LENGTH_M = 0.9
DISTRACTOR_LENGTH_M = 0.7


@dataclass(frozen=True)
class TierSpec:
    """What a tier promises. `layout` picks the generator: single, series, multi (none/single/bend)."""

    name: str
    layout: str
    knots: tuple[str, ...]
    size_m: tuple[float, float]
    crossings: tuple[int, int] | None  # [low, high) total crossings of the single cable, checked after settling
    summary: str
    distractors: int = 0  # B tiers: loose cables beside the one to tie


TIER_SPECS: dict[str, TierSpec] = {
    "D1": TierSpec("D1", "single", D1_KNOTS, (0.12, 0.20), (0, 7), "one D1 knot, <= 6 crossings"),
    "D2": TierSpec("D2", "single", D2_KNOTS, (0.12, 0.20), (6, 10), "one D2 knot, 6-9 crossings"),
    "D3": TierSpec("D3", "series", D1_KNOTS + D2_KNOTS, (0.12, 0.18), (10, 15), "a D1 and a D2 knot in series, 10-14 crossings"),
    "C1": TierSpec("C1", "single", SINGLE_KNOTS, (0.35, 0.40), None, "one loose knot, 35-40 cm across"),
    "C2": TierSpec("C2", "single", SINGLE_KNOTS, (0.07, 0.10), None, "one dense knot, 7-10 cm across"),
    "C3": TierSpec("C3", "single", FAKE_KNOTS, (0.10, 0.22), None, "a fake knot: looks knotted, closure 0_1"),
    "A1": TierSpec("A1", "multi_none", (), (0.0, 0.0), None, "three cables with adapters, no knots"),
    "A2": TierSpec("A2", "multi_single", SINGLE_KNOTS, (0.08, 0.12), None, "three cables with adapters, one knot each"),
    "A3": TierSpec("A3", "multi_bend", BENDS, (0.08, 0.12), None, "a two-cable bend and a knot on the third cable"),
    "B1": TierSpec("B1", "tying", (), (0.0, 0.0), None, "a straight cable with an adapter, to tie a knot in"),
    "B2": TierSpec("B2", "tying", (), (0.0, 0.0), None, "a straight cable with an adapter and one distractor cable", 1),
    "B3": TierSpec("B3", "tying", (), (0.0, 0.0), None, "a straight cable with an adapter and two distractor cables", 2),
}
TIERS: tuple[str, ...] = ("D1", "D2", "D3", "C1", "C2", "C3", "A1", "A2", "A3", "B1", "B2", "B3")


def tier_spec(tier: str) -> TierSpec:
    if tier not in TIER_SPECS:
        raise ValueError(f"unknown scene tier {tier!r}; known tiers: {', '.join(TIERS)}")
    return TIER_SPECS[tier]


def connected_sum_name(names: list[str]) -> str:
    """Closure name of knots in series, in the topology module's order (crossings, then index)."""
    prime = [n for n in names if n != "0_1"]
    if not prime:
        return "0_1"
    return "#".join(sorted(prime, key=lambda n: tuple(int(part) for part in n.split("_"))))
