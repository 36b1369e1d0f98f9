"""Cable tails: long, smooth, random curves that leave a knot without adding crossings.

A tail grows in small steps. Its curvature wanders (a mean-reverting random process, bounded by
the tightest bend a real cable takes), and before each step it looks ahead: it keeps a clearance
from everything it must not cross (the knots, the other tails, its own earlier stretch) and from
the edge of its allowed rectangle, turning away when needed. A tail that gets boxed in is given
up (None); the caller draws again.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TailRules:
    step_m: float = 0.01
    clearance_m: float = 0.03  # to anything the tail must not cross: ~4 cable diameters
    min_bend_radius_m: float = 0.05
    curvature_sd_per_m: float = 5.0  # spread of the wandering curvature (a 20 cm radius is typical)
    curvature_memory_m: float = 0.12  # how long a turn persists
    look_ahead: float = 3.0  # probe this many clearances ahead for walls and obstacles
    headings: int = 15  # candidate headings tried per step


def grow_tail(
    start_m: np.ndarray,
    direction: np.ndarray,
    length_m: float,
    obstacles_m: np.ndarray,
    bounds_m: tuple[float, float, float, float],
    rng: np.random.Generator,
    rules: TailRules = TailRules(),
) -> np.ndarray | None:
    """(M, 2) points from `start_m` (included) along `direction`, `length_m` long, or None if boxed in.

    `bounds_m` is (x_min, x_max, y_min, y_max). Obstacles within one clearance of the start are
    ignored: they are the knot the tail is attached to.
    """
    if length_m <= 0:
        raise ValueError(f"tail length must be positive, got {length_m}")
    start = np.asarray(start_m, dtype=float)
    heading = float(np.arctan2(direction[1], direction[0]))
    obstacles = np.asarray(obstacles_m, dtype=float).reshape(-1, 2)
    obstacles = obstacles[np.linalg.norm(obstacles - start, axis=1) > rules.clearance_m]
    steps = max(1, int(np.ceil(length_m / rules.step_m)))
    step = length_m / steps
    max_turn = step / rules.min_bend_radius_m
    memory = np.exp(-step / rules.curvature_memory_m)
    own_gap = int(np.ceil(2.0 * rules.clearance_m / step))
    points = [start]
    curvature = 0.0
    probes = np.array([1.0, 0.5 * rules.look_ahead * rules.clearance_m / step, rules.look_ahead * rules.clearance_m / step]) * step
    for _ in range(steps):
        curvature = memory * curvature + np.sqrt(1 - memory**2) * rules.curvature_sd_per_m * rng.standard_normal()
        curvature = float(np.clip(curvature, -1 / rules.min_bend_radius_m, 1 / rules.min_bend_radius_m))
        desired = heading + curvature * step
        candidates = heading + np.clip(desired - heading + np.linspace(-max_turn, max_turn, rules.headings), -max_turn, max_turn)
        near = np.vstack([obstacles, np.array(points[:-own_gap])]) if len(points) > own_gap else obstacles
        near = near[np.linalg.norm(near - points[-1], axis=1) <= probes[-1] + rules.clearance_m]
        room = _room(points[-1], candidates, probes, near, bounds_m)
        safe = room >= rules.clearance_m
        if safe.any():
            choice = int(np.argmin(np.where(safe, np.abs(candidates - desired), np.inf)))
        else:
            choice = int(np.argmax(room))
            if room[choice] < 0.8 * rules.clearance_m:
                return None
            curvature = 0.0
        heading = float(candidates[choice])
        points.append(points[-1] + step * np.array([np.cos(heading), np.sin(heading)]))
    return np.array(points)


def _room(position: np.ndarray, headings: np.ndarray, probes_m: np.ndarray, near: np.ndarray, bounds_m) -> np.ndarray:
    """Per heading: the smallest distance from the probes ahead to an obstacle or the bounds' edge.

    The far probe needs only half the clearance, so the tail turns early toward open space
    without shying away from every obstacle in the distance.
    """
    directions = np.stack([np.cos(headings), np.sin(headings)], axis=1)
    probes = position[None, None, :] + probes_m[None, :, None] * directions[:, None, :]
    x_min, x_max, y_min, y_max = bounds_m
    wall = np.minimum.reduce([probes[..., 0] - x_min, x_max - probes[..., 0], probes[..., 1] - y_min, y_max - probes[..., 1]])
    if len(near):
        gaps = np.linalg.norm(probes[:, :, None, :] - near[None, None, :, :], axis=3).min(axis=2)
    else:
        gaps = np.full(wall.shape, np.inf)
    room = np.minimum(gaps, wall)
    return np.minimum(room[:, :-1].min(axis=1), 2.0 * room[:, -1])
