"""Record a knot-tying demonstration in simulation: a scripted teacher ties a knot, each move stored relative to the trace.

    .venv/bin/python -m app.demonstrate overhand --out config/demonstrations/overhand.yaml
    .venv/bin/python -m app.demonstrate figure-eight --out config/demonstrations/figure-eight.yaml

The teacher works on the B1 cable laid straight (middle at `TEACHING_MIDDLE_M`, free end to the
right) and knows where the cable is (the simulator's vertices), as a person at the table does. Each
move is planned and run with the same primitive the tie-knot tree replays it with
(`plan_pick_and_place`); before it, the camera's picture is traced from the free end to the
adapter as the tree traces it, and the move is recorded against that trace
(`record_action`). The file is written only if the simulator's ground truth shows the knot at the
end, so a shipped demonstration is one that tied.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from config import arguments, load_config

PRESET = Path(__file__).resolve().parents[1] / "config" / "presets" / "tasks" / "tie-knot.yaml"
TEACHING_MIDDLE_M = (0.0, -0.05)
REPLAY_BY = "fraction"  # the loop moves pick at the free end, the pass under at a share of the loop: both found by fraction


@dataclass(frozen=True)
class Move:
    """One teacher's move: pick the vertex `pick(vertices)` returns, put it at `place_m`; optionally under a held strand."""

    pick: Callable[[np.ndarray], int]
    place_m: tuple[float, float]
    lift_m: float
    arm: str
    hold: Callable[[np.ndarray], int] | None = None
    hold_lift_m: float | None = None


def _near_free_end(vertices: np.ndarray) -> int:
    return len(vertices) - 2  # one chord in from the tip, so the fingers close on cable


def _crossings(vertices: np.ndarray) -> list:
    from hardware.sim.ground_truth import polyline_crossings

    crossings = polyline_crossings(vertices[:, :2])
    if not crossings:
        raise RuntimeError("the teacher's cable should show its loop's crossing, it shows none")
    return crossings


def _loop_crossing(vertices: np.ndarray):
    """The crossing that closes the loop: of the cable's crossings, the one whose first strand lies farthest from the adapter."""
    return max(_crossings(vertices), key=lambda c: c.i)


def _loop_first_side(vertices: np.ndarray) -> int:
    """A point 30 % round the loop from the cable's adapter side: the strand the free end must pass under."""
    crossings = _crossings(vertices)
    if len(crossings) != 1:
        raise RuntimeError(f"the teacher's loop should show one crossing, it shows {len(crossings)}")
    first, second = crossings[0].i, crossings[0].j
    return int(first + 0.3 * (second - first))


def _loop_middle(vertices: np.ndarray) -> int:
    return len(vertices) - 16  # 24 cm in from the free end: the tail left after the loop wraps and tucks


def _standing_part(vertices: np.ndarray) -> int:
    return _loop_crossing(vertices).i - 3  # just before the loop, on the adapter's side


def _loop_base(vertices: np.ndarray) -> int:
    return _loop_crossing(vertices).i + 6  # the loop's strand the free end leaves it under


# The overhand: three moves of the free end lay a loop with the end on top; then the end is carried
# under the loop's first side (held up by the other arm) and over its second, which is the trefoil.
SCRIPTS: dict[str, tuple[str, tuple[Move, ...]]] = {
    "overhand": (
        "3_1",
        (
            Move(_near_free_end, (0.2, 0.2), 0.1, "right"),
            Move(_near_free_end, (-0.05, 0.1), 0.1, "right"),
            Move(_near_free_end, (0.0, -0.2), 0.1, "left"),
            Move(_near_free_end, (0.02, 0.2), 0.011, "left", hold=_loop_first_side, hold_lift_m=0.09),
        ),
    ),
    # The figure-eight: three moves of a point 24 cm from the free end lay a loop with the tail on top;
    # the end is put down below the standing part, carried under it (the wrap), then over the loop's
    # side and under its base (the tuck): over, under, over, under. The holds are low (4 and 6 cm)
    # because a held strand lifted 9 cm takes up the cable the tuck needs (2026-12-23 grid: the
    # wrap held 4 cm up tied 6 of 6 variants of the tuck, 6 cm up 5, 9 cm up 3).
    "figure-eight": (
        "4_1",
        (
            Move(_loop_middle, (-0.04, 0.2), 0.1, "right"),
            Move(_loop_middle, (-0.29, 0.1), 0.1, "right"),
            Move(_loop_middle, (-0.24, -0.2), 0.1, "left"),
            Move(_near_free_end, (-0.3, -0.22), 0.1, "right"),
            Move(_near_free_end, (-0.3, 0.12), 0.011, "left", hold=_standing_part, hold_lift_m=0.04),
            Move(_near_free_end, (-0.08, -0.24), 0.011, "left", hold=_loop_base, hold_lift_m=0.06),
        ),
    ),
}


def record(script: str, out: Path, printer=print) -> int:
    """Run the teacher's script, recording each move; returns an exit code (0: the knot tied and the file is written)."""
    import threading

    from app.backends import backend_from_sim
    from app.wiring import CablePerception, grasp_requirements
    from hardware.sim.backend import make_sim_backend
    from hardware.sim.ground_truth import ground_truth
    from hardware.sim.scenes import TIER_SPECS, build_scene_world, scene_config
    from hardware.sim.scenes.scene import tying_scene
    from manipulation import PlanFailure, execute, plan_pick_and_place
    from manipulation.demonstration import Demonstration, save_demonstration
    from manipulation.demonstration_mapping import record_action

    knot, moves = SCRIPTS[script]
    config = load_config(PRESET)
    scene = tying_scene(TIER_SPECS["B1"], 0, config, TEACHING_MIDDLE_M, 0.0, 0.0, [])
    sim = make_sim_backend(scene_config(scene, config), build_scene_world(scene, config))
    backend = backend_from_sim(sim)
    workspace = sim.workspace
    perception = CablePerception(config, workspace, grasp_requirements(config.robot, workspace), adapters_px=backend.adapters_px)

    def look():
        observation = sim.camera.capture()
        start = workspace.table_to_pixel(sim.world.cable_points_m(0)[-1:])[0]
        adapter = backend.adapters_px()[0]
        state = perception.estimate(observation, start, [start, adapter], knot_rule="invariants", retry_from_other_end=False)
        return observation, state

    actions = []
    for number, move in enumerate(moves, start=1):
        observation, state = look()
        vertices = sim.world.cable_points_m(0)
        pick_px = workspace.table_to_pixel(vertices[move.pick(vertices)][None])[0]
        place_px = workspace.table_to_pixel(np.array([[*move.place_m, 0.0]]))[0]
        hold_px = None if move.hold is None else workspace.table_to_pixel(vertices[move.hold(vertices)][None])[0]
        actions.append(
            record_action(
                state.trace.points,
                state.crossing_positions,
                pick_px,
                place_px,
                px_per_m=workspace.px_per_m,
                arm=move.arm,
                lift_m=move.lift_m,
                crossings=state.crossing_count,
                hold_px=hold_px,
                hold_lift_m=move.hold_lift_m,
            )
        )
        plan = plan_pick_and_place(
            observation,
            workspace,
            pick_px=pick_px,
            place_px=place_px,
            robot_config=dataclasses.replace(config.robot, lift_height_m=move.lift_m),
            arm=move.arm,
            trace_px=state.trace.points,
            hold_px=hold_px,
            hold_lift_m=move.hold_lift_m,
        )
        if isinstance(plan, PlanFailure):
            printer(f"move {number}: no plan ({plan.reason}: {plan.message})")
            return 1
        result = execute(plan, sim.robot, threading.Event())
        printer(f"move {number} of {len(moves)}: {state.crossing_count} crossing(s) before; {result.message}")
        if not result.ok:
            return 1
    _, state = look()
    truth = ground_truth(sim.world, workspace).cables[0].knot_name
    printer(f"after the last move: {state.crossing_count} crossing(s) on the trace; the simulator's ground truth: {truth}")
    if truth != knot:
        printer(f"the teacher did not tie {knot}; nothing written")
        return 1
    demonstration = Demonstration(
        knot=knot,
        replay_by=REPLAY_BY,
        final_crossings=state.crossing_count,
        actions=tuple(actions),
        description=f"{script}, recorded by `python -m app.demonstrate {script}` on the straight B1 cable",
    )
    save_demonstration(demonstration, out)
    printer(f"wrote {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("script", choices=sorted(SCRIPTS), help="which knot the teacher ties")
    parser.add_argument(
        "--out", type=arguments.output_file, required=True, help="demonstration file to write (checked before the teacher's moves)"
    )
    args = parser.parse_args(argv)
    return record(args.script, args.out)


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    sys.exit(main())
