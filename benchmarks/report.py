"""Figures a reader can trust: success rates with intervals, paired comparisons, time curves."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

Z_95 = 1.959964


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % by default): honest at 0/n and n/n, unlike p +- 1.96 se."""
    if trials <= 0:
        raise ValueError(f"a success rate needs at least one trial, got {trials}")
    if not 0 <= successes <= trials:
        raise ValueError(f"successes must lie in 0..{trials}, got {successes}")
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return max(0.0, centre - half), min(1.0, centre + half)


def rate_with_interval(successes: int, trials: int) -> str:
    low, high = wilson_interval(successes, trials)
    return f"{successes}/{trials} ({100 * low:.0f}-{100 * high:.0f} %)"


def paired_counts(a: dict, b: dict) -> tuple[int, int, int, int]:
    """On the keys both ran (seed -> success): (a wins, b wins, both succeed, neither)."""
    shared = sorted(set(a) & set(b))
    return (
        sum(a[k] and not b[k] for k in shared),
        sum(b[k] and not a[k] for k in shared),
        sum(a[k] and b[k] for k in shared),
        sum(not a[k] and not b[k] for k in shared),
    )


def untangled_by_minute(session_minutes_of_successes: Sequence[float], episodes: int, minutes: Sequence[float]) -> list[float]:
    """The share of `episodes` untangled within each of `minutes` of session time."""
    return [sum(m <= t for m in session_minutes_of_successes) / episodes for t in minutes]


def plot_untangled_by_minute(curves: dict[str, dict[str, tuple[list[float], int]]], max_minutes: float, path: Path) -> Path:
    """One panel per tier, one line per system: the share untangled against session minutes.

    `curves[tier][system]` = (session minutes at which each success ended, episodes run).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tiers = list(curves)
    figure, axes = plt.subplots(1, len(tiers), figsize=(4.2 * len(tiers), 3.4), sharey=True, squeeze=False)
    grid = [max_minutes * i / 200 for i in range(201)]
    for axis, tier in zip(axes[0], tiers):
        for system, (ended, episodes) in curves[tier].items():
            axis.step(grid, [100 * v for v in untangled_by_minute(ended, episodes, grid)], where="post", label=f"{system} (n={episodes})")
        axis.set_title(tier)
        axis.set_xlabel("session minutes (robot + modelled compute)")
        axis.set_xlim(0, max_minutes)
        axis.set_ylim(0, 100)
        axis.grid(alpha=0.3)
    axes[0][0].set_ylabel("% of episodes untangled")
    axes[0][-1].legend(loc="lower right", fontsize=8)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
