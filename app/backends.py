"""Choosing the hardware: the simulated workcell (default) or the real YuMi with its camera."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from config import AppConfig
from config.schema import FaultsConfig
from hardware.interfaces import BimanualRobot, Camera
from hardware.workspace import Workspace


class SessionSetupError(RuntimeError):
    """The session cannot start (unknown scene, robot unreachable, missing driver); says why."""


@dataclass(frozen=True)
class KnotTruth:
    """The simulator's verdict on the cables at a moment: what judges the tree's conclusion."""

    closures: tuple[str | None, ...]  # each cable's knot type: "0_1", "3_1", summands "3_1#6_3"; None if unnamed
    unknotted: bool  # no cable is knotted


@dataclass
class Backend:
    camera: Camera
    robot: BimanualRobot
    workspace: Workspace
    ground_truth: Callable[[], KnotTruth | None]  # None where no ground truth exists (the real robot)
    close: Callable[[], None]
    faults: Any = None  # hardware.sim.faults.FaultLog where faults are injected (config `faults:`), for the session record
    adapters_px: Callable[[], tuple[tuple[float, float], ...]] = tuple  # the adapters' (x, y) now, where the workcell knows them
    longest_cable_m: float | None = (
        None  # the longest cable the workcell holds, where it is known (sim: its world's; the cell: cable.length_m)
    )


def make_backend(config: AppConfig, printer=print) -> Backend:
    if config.session.backend == "sim":
        return _sim_backend(config, printer)
    return _yumi_backend(config)


def _sim_backend(config: AppConfig, printer) -> Backend:
    from hardware.sim.backend import make_sim_backend
    from hardware.sim.scenes import TIERS, SceneRejected, generate_valid_world, scene_config

    tier, seed = config.session.scene, config.session.seed
    if tier not in TIERS:
        raise SessionSetupError(f"unknown scene tier {tier!r}; known tiers: {', '.join(TIERS)}")
    printer(f"building scene {tier} seed {seed} ...")
    try:
        valid = generate_valid_world(tier, seed, config)
    except SceneRejected as rejected:
        raise SessionSetupError(f"no valid {tier} scene for seed {seed}: {rejected}") from None
    scene = valid.scene
    sim = make_sim_backend(scene_config(scene, config), valid.world, seed=seed)
    printer(f"scene: {scene.description} (closure: {', '.join(scene.expected)})")
    return backend_from_sim(sim, config.faults, seed)


def backend_from_sim(sim, faults: FaultsConfig | None = None, seed: int = 0) -> Backend:
    """A session backend over a simulated workcell (`hardware.sim.backend.SimBackend`), any world in it.

    With `faults` at any rate above 0, the camera and robot inject them (seeded by `seed`, the session's).
    """
    from hardware.sim.faults import any_faults, with_faults
    from hardware.sim.ground_truth import ground_truth

    def knot_truth() -> KnotTruth:
        truth = ground_truth(sim.world, sim.workspace)
        return KnotTruth(tuple(cable.knot_name for cable in truth.cables), not any(cable.knotted for cable in truth.cables))

    adapters = _adapter_positions(sim.world, sim.workspace)
    longest = max(sim.world.cable_length_m(index) for index in range(sim.world.cable_count))
    if faults is None or not any_faults(faults):
        return Backend(sim.camera, sim.robot, sim.workspace, knot_truth, sim.robot.close, adapters_px=adapters, longest_cable_m=longest)
    camera, robot, log = with_faults(sim.camera, sim.robot, sim.world, faults, seed)
    return Backend(camera, robot, sim.workspace, knot_truth, robot.close, faults=log, adapters_px=adapters, longest_cable_m=longest)


def _adapter_positions(world, workspace: Workspace) -> Callable[[], tuple[tuple[float, float], ...]]:
    """Each cable's adapter in pixels, from the world's thick (adapter) vertices: the world's, so faults on the camera do not hide them.

    The real cell's come from `yumi.adapters_m` instead (`_fixed_adapters`).
    """

    def positions() -> tuple[tuple[float, float], ...]:
        found = []
        for index in range(world.cable_count):
            thick = world.cable_radius_profile_m(index) > world.cable_radius_m
            if thick.any():
                x, y = workspace.table_to_pixel(world.cable_points_m(index)[thick].mean(axis=0))[0]
                found.append((float(x), float(y)))
        return tuple(found)

    return positions


def _yumi_backend(config: AppConfig) -> Backend:
    from hardware.yumi import YumiUnavailable, make_yumi_backend

    try:
        yumi = make_yumi_backend(config)
    except YumiUnavailable as error:
        raise SessionSetupError(str(error)) from None
    return Backend(
        yumi.camera,
        yumi.robot,
        yumi.workspace,
        lambda: None,
        yumi.close,
        adapters_px=_fixed_adapters(config, yumi.workspace),
        longest_cable_m=config.cable.length_m,
    )


def _fixed_adapters(config: AppConfig, workspace: Workspace) -> Callable[[], tuple[tuple[float, float], ...]]:
    """The real cell's adapters, where `yumi.adapters_m` lists them (fixed ports on the rig), in the camera's pixels."""
    adapters_m = config.yumi.adapters_m
    if not adapters_m:
        return tuple
    pixels = workspace.table_to_pixel(np.array([(x, y, 0.0) for x, y in adapters_m]))
    found = tuple((float(x), float(y)) for x, y in pixels)
    return lambda: found
