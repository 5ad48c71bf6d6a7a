"""Plugs: the parts held in the hand. Each builder fills a body on the flange (z along the arm's
last axis, outwards) and adds two sites the env relies on: ``plug_tip`` (the point that goes
in first) and ``plug_touch_zone`` (a volume whose contacts the touch sensor sums)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from insertion_envs.robot import FIXTURE_BIT, GROUP_SHARED, PLUG_BIT

PLUG_RGBA = (0.75, 0.75, 0.8, 1.0)
PLUG_FRICTION = (0.5, 0.005, 0.0001)


@dataclass(frozen=True)
class RoundPlug:
    radius: float = 0.005  # 10 mm diameter
    length: float = 0.11  # from the mount on the flange to the tip
    chamfer: float = 0.001  # 45-degree chamfer on the tip edge, as machined plugs have


def add_plug_geom(body: mujoco.MjsBody, **attributes) -> mujoco.MjsGeom:
    """A geom of the held part: drawn by both cameras, colliding with the fixtures only."""
    geom = body.add_geom(**attributes)
    geom.rgba = attributes.get("rgba", PLUG_RGBA)
    geom.group = GROUP_SHARED
    geom.contype, geom.conaffinity = PLUG_BIT, FIXTURE_BIT
    geom.friction = PLUG_FRICTION
    geom.margin = 0.0
    return geom


def add_touch_zone(body: mujoco.MjsBody, **attributes) -> None:
    zone = body.add_site(name="plug_touch_zone", rgba=[0, 0, 0, 0], **attributes)
    zone.group = 5


def add_round_plug(spec: mujoco.MjSpec, body: mujoco.MjsBody, plug: RoundPlug) -> None:
    """A cylinder with a chamfered tip (a convex mesh frustum; MuJoCo has no cone primitive)."""
    shaft = plug.length - plug.chamfer
    angles = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False)
    rim = np.column_stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)])
    tip_radius = plug.radius - plug.chamfer
    vertices = np.vstack([rim * plug.radius, rim * tip_radius + [0.0, 0.0, plug.chamfer]])
    spec.add_mesh(name="plug_tip", uservert=vertices.flatten().tolist())
    add_plug_geom(
        body,
        name="plug",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        fromto=[0, 0, 0, 0, 0, shaft],
        size=[plug.radius, 0, 0],
        mass=0.05,
    )
    add_plug_geom(
        body,
        name="plug_tip",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname="plug_tip",
        pos=[0.0, 0.0, shaft],
        mass=0.001,
    )
    body.add_site(name="plug_tip", pos=[0.0, 0.0, plug.length], size=[0.002, 0, 0])
    add_touch_zone(
        body,
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0, 0, 0, 0, 0, plug.length],
        size=[plug.radius + 0.002, 0, 0],
    )
