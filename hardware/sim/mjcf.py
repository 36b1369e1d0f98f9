"""The workcell as MJCF text: table, straight flexcomp rods, and per arm a gripper mocap with its cage.

Every rod is built straight along x; `SimWorld` then moves its vertices onto the scene's polyline,
because a curved `direct` rod would take the curve (and so the knot) as its rest shape.
Names here are the contract between this file and `world.py`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from config import AppConfig
from hardware.interfaces import ARMS, Arm

# Collision bits: the table touches only cables; a cage ring touches only cables (and only while
# caging, see `world.py`), so a ring that dips below the table surface around a lying cable is fine.
TABLE_BITS = 1
CAGE_BITS = 2
CABLE_BITS = TABLE_BITS | CAGE_BITS

# Cage geometry, in cable radii: 8 capsules on a ring of 4 r (16 mm around a 4 mm cable), each
# 0.75 r thick and 5 r long; the cable has 4 r - 0.75 r - r of free play and cannot pass between
# neighbouring capsules (gap 2 * 4 r * sin(pi / 8) - 1.5 r ~ 1.56 r < 2 r).
CAGE_CAPSULES = 8
CAGE_RING_RADII = 4.0
CAGE_CAPSULE_RADII = 0.75
CAGE_CAPSULE_LENGTH_RADII = 5.0
CAGE_FRICTION = 0.02  # low, and given priority over the cable's friction, so the cable slides
CAGE_MASS_KG = 0.02  # gravity-compensated; only its inertia against the weld matters

TABLE_THICKNESS_M = 0.3  # thick, so a strand pressed into the table top is pushed back up, never out the bottom
# Pinch and cage welds as quick as the cable's edges (solref 2 dt) and nearly hard (impedance up to
# 0.99): MuJoCo's default soft equality let a lifted pinch sag ~1 cm under the hanging cable.
GRIP_SOLIMP = "0.95 0.99 0.001"
# Edge impedance rises from sim.edge_impedance's dmin to its dmax over this much stretch (MuJoCo's
# default width). Edges' solref is 2 dt, the stiffest MuJoCo allows, so a longer step softens them;
# a harder impedance gives that stiffness back (see config/defaults.yaml, BENCHMARKS.md).
EDGE_IMPEDANCE_WIDTH_M = 0.001


def cable_name(index: int) -> str:
    return f"cable{index}"


def vertex_body_name(cable: int, vertex: int) -> str:
    """flexcomp names its vertex bodies `<name>_<k>`."""
    return f"{cable_name(cable)}_{vertex}"


def gripper_body_name(arm: Arm) -> str:
    return f"gripper_{arm}"


def cage_body_name(arm: Arm) -> str:
    return f"cage_{arm}"


def pinch_equality_name(arm: Arm) -> str:
    return f"pinch_{arm}"


def cage_equality_name(arm: Arm) -> str:
    return f"cage_weld_{arm}"


@dataclass(frozen=True)
class RodSpec:
    """One straight rod: `segments` edges of `spacing_m`, and its mass."""

    segments: int
    spacing_m: float
    mass_kg: float


def build_mjcf(config: AppConfig, rods: list[RodSpec], park_positions_m: dict) -> str:
    """The whole model; `park_positions_m[arm]` is where each gripper (and its cage) starts."""
    if not rods:
        raise ValueError("a workcell needs at least one cable")
    dt = config.sim.timestep_s
    half_x, half_y = config.sim.table_size_m[0] / 2, config.sim.table_size_m[1] / 2
    friction = config.cable.friction
    table = (
        f'<geom name="table" type="box" pos="0 0 {-TABLE_THICKNESS_M / 2}" '
        f'size="{half_x} {half_y} {TABLE_THICKNESS_M / 2}" friction="{friction}" '
        f'contype="{TABLE_BITS}" conaffinity="{TABLE_BITS}"/>'
    )
    grippers = "\n".join(_gripper_xml(arm, park_positions_m[arm], config.cable.radius_m) for arm in ARMS)
    cables = "\n".join(_rod_xml(index, rod, config) for index, rod in enumerate(rods))
    grip = f'solref="{2 * dt:.9g} 1" solimp="{GRIP_SOLIMP}"'
    equalities = "\n".join(
        f'<connect name="{pinch_equality_name(arm)}" body1="{gripper_body_name(arm)}" '
        f'body2="{vertex_body_name(0, 0)}" anchor="0 0 0" active="false" {grip}/>\n'
        f'<weld name="{cage_equality_name(arm)}" body1="{gripper_body_name(arm)}" body2="{cage_body_name(arm)}" '
        f'relpose="0 0 0 1 0 0 0" {grip}/>'
        for arm in ARMS
    )
    return f"""<mujoco model="workcell">
  <option timestep="{dt}" integrator="discrete" solver="Newton"/>
  <worldbody>
    {table}
    {grippers}
    {cables}
  </worldbody>
  <equality>
    {equalities}
  </equality>
</mujoco>"""


def _rod_xml(index: int, rod: RodSpec, config: AppConfig) -> str:
    cable, dt = config.cable, config.sim.timestep_s
    dmin, dmax = config.sim.edge_impedance
    if not 0 < dmin < 1 or not 0 < dmax < 1:
        raise ValueError(f"sim.edge_impedance must be two values in (0, 1), got {list(config.sim.edge_impedance)}")
    return f"""<flexcomp name="{cable_name(index)}" type="grid" dim="1" count="{rod.segments + 1} 1 1"
        spacing="{rod.spacing_m:.9g} 1 1" radius="{cable.radius_m}" mass="{rod.mass_kg:.9g}">
      <edge equality="true" solref="{2 * dt:.9g} 1" solimp="{dmin:.9g} {dmax:.9g} {EDGE_IMPEDANCE_WIDTH_M}"/>
      <elasticity young="{cable.young_pa:.9g}" damping="{cable.damping:.9g}"/>
      <contact selfcollide="auto" friction="{cable.friction}" contype="{CABLE_BITS}" conaffinity="{CABLE_BITS}"/>
    </flexcomp>"""


def _gripper_xml(arm: Arm, park_m, cable_radius_m: float) -> str:
    """A geometry-free mocap (it can never hit the cable) and a ring body welded to it."""
    x, y, z = (float(v) for v in park_m)
    ring_r = CAGE_RING_RADII * cable_radius_m
    half_len = CAGE_CAPSULE_LENGTH_RADII * cable_radius_m / 2
    capsule_r = CAGE_CAPSULE_RADII * cable_radius_m
    mass = CAGE_MASS_KG / CAGE_CAPSULES
    capsules = "".join(
        f'<geom type="capsule" fromto="{-half_len:.6g} {ring_r * np.cos(a):.6g} {ring_r * np.sin(a):.6g} '
        f'{half_len:.6g} {ring_r * np.cos(a):.6g} {ring_r * np.sin(a):.6g}" size="{capsule_r:.6g}" '
        f'mass="{mass:.6g}" friction="{CAGE_FRICTION}" priority="1" contype="0" conaffinity="0"/>'
        for a in np.linspace(0.0, 2 * np.pi, CAGE_CAPSULES, endpoint=False)
    )
    return (
        f'<body name="{gripper_body_name(arm)}" mocap="true" pos="{x} {y} {z}"/>\n'
        f'    <body name="{cage_body_name(arm)}" pos="{x} {y} {z}" gravcomp="1"><freejoint/>{capsules}</body>'
    )
