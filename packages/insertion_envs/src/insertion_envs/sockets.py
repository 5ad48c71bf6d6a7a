"""Sockets: the parts mounted on the pan-tilt unit that the plug goes into.

Each builder adds geoms to a body whose frame sits at the centre of the socket opening with its
z axis along the insertion axis, pointing out of the socket. Collision geoms get the fixture
collision bit and the stiff contact parameters under which a 0.5 mm-clearance fit is stable at a
1 ms timestep (solref 0.002, solimp 0.95/0.99/0.0005, elliptic cones).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

from insertion_envs.robot import FIXTURE_BIT, GROUP_SHARED, PLUG_BIT, ROBOT_BIT

CONTACT_SOLREF = (0.002, 1.0)
CONTACT_SOLIMP = (0.95, 0.99, 0.0005, 0.5, 2.0)
SOCKET_RGBA = (0.85, 0.45, 0.1, 1.0)
HOUSING_RGBA = (0.3, 0.3, 0.35, 1.0)


@dataclass(frozen=True)
class RoundHole:
    """A round hole in a square block, modelled as a ring of boxes (MuJoCo has no concave
    primitives; 32 flat faces tangent to the bore keep the clearance exact at every face)."""

    radius: float = 0.00525  # 10 mm plug + 0.5 mm diametral clearance
    depth: float = 0.025
    wall: float = 0.012
    half_width: float = 0.03  # the square block around the ring (6 cm wide)
    segments: int = 32


def add_fixture_geom(body: mujoco.MjsBody, **attributes) -> mujoco.MjsGeom:
    """A geom of the socket unit: visible to both cameras and colliding with the
    arm and plug, with the stiff contact parameters."""
    geom = body.add_geom(**attributes)
    geom.group = GROUP_SHARED
    geom.contype = FIXTURE_BIT
    geom.conaffinity = ROBOT_BIT | PLUG_BIT
    geom.solref = CONTACT_SOLREF
    geom.solimp = CONTACT_SOLIMP
    geom.friction = (0.5, 0.005, 0.0001)
    return geom


def add_round_hole(body: mujoco.MjsBody, hole: RoundHole) -> None:
    """Ring of boxes around the bore, a square housing around the ring, and a floor."""
    r, d, n = hole.radius, hole.depth, hole.segments
    # Each box's inner face is tangent to the bore; the half-width is wide enough that
    # neighbouring boxes close the ring without any corner entering the bore.
    tangential = (r + hole.wall) * math.tan(math.pi / n)
    for i in range(n):
        angle = 2.0 * math.pi * i / n
        centre = r + hole.wall / 2.0
        add_fixture_geom(
            body,
            name=f"bore_{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[hole.wall / 2.0, tangential, d / 2.0],
            pos=[centre * math.cos(angle), centre * math.sin(angle), -d / 2.0],
            quat=[math.cos(angle / 2.0), 0.0, 0.0, math.sin(angle / 2.0)],
            rgba=SOCKET_RGBA,
        )
    # Square housing: four slabs from just inside the ring's outer edge to the block edge.
    inner = r + hole.wall * 0.8
    w = hole.half_width
    slab = (w - inner) / 2.0
    for i, (sx, sy) in enumerate(((1, 0), (-1, 0), (0, 1), (0, -1))):
        along = [slab, w, d / 2.0] if sx else [w, slab, d / 2.0]
        add_fixture_geom(
            body,
            name=f"housing_{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=along,
            pos=[sx * (inner + slab), sy * (inner + slab), -d / 2.0],
            rgba=SOCKET_RGBA,
        )
    add_fixture_geom(
        body,
        name="bore_floor",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[w, w, 0.004],
        pos=[0.0, 0.0, -d - 0.004],
        rgba=HOUSING_RGBA,
    )
