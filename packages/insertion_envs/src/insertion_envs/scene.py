"""Scene composition with ``mujoco.MjSpec``: table, Panda, plug in hand, wrist camera, and the
socket on a pan-tilt unit.

The pan-tilt unit is kinematic: its moving part is a mocap body placed at reset (and whenever an
option moves it), so contact never pushes the socket away, as with a real unit's stiff servos.
Frames (world, metres): the arm's base at the origin, the socket opening at ``SOCKET_OPENING``
when pan = tilt = 0, the insertion axis vertical.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from insertion_envs.robot import (
    FIXTURE_BIT,
    GROUP_SHARED,
    HAND_BODY,
    PLUG_BIT,
    ROBOT_BIT,
    add_velocity_servo,
    panda_spec,
)
from insertion_envs.sockets import HOUSING_RGBA

#: Socket opening at pan = tilt = 0 (m, world frame).
SOCKET_OPENING = np.array([0.5, 0.0, 0.2])


@dataclass(frozen=True)
class PanTilt:
    """Geometry of the pan-tilt unit. The pan axis is vertical, the tilt axis horizontal (along
    world y at zero pan), and the opening sits ``lever`` in front of the tilt axis (towards the
    robot) and ``height`` above it, so that pan moves it sideways and tilt tips its axis."""

    lever: float = 0.08
    height: float = 0.05

    @property
    def tilt_axis_position(self) -> np.ndarray:
        return SOCKET_OPENING + np.array([self.lever, 0.0, -self.height])

    def opening_pose(self, pan: float, tilt: float) -> tuple[np.ndarray, np.ndarray]:
        """World position of the socket opening and the mount's orientation (quaternion w-x-y-z)
        for the given pan and tilt (rad)."""
        q_pan = np.array([np.cos(pan / 2), 0.0, 0.0, np.sin(pan / 2)])
        q_tilt = np.array([np.cos(tilt / 2), 0.0, np.sin(tilt / 2), 0.0])
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, q_pan, q_tilt)
        offset = np.zeros(3)
        mujoco.mju_rotVecQuat(offset, np.array([-self.lever, 0.0, self.height]), quat)
        return self.tilt_axis_position + offset, quat


@dataclass(frozen=True)
class Plug:
    """A round plug held along the hand's axis. ``start`` is its distance from the arm's last
    link frame (the flange) and ``length`` how far it reaches from there."""

    radius: float = 0.005
    start: float = 0.20
    length: float = 0.11
    chamfer: float = 0.001  # 45-degree chamfer on the tip edge, as machined plugs have
    rgba: tuple[float, float, float, float] = (0.75, 0.75, 0.8, 1.0)

    @property
    def tip_offset(self) -> float:
        return self.start + self.length


@dataclass(frozen=True)
class WristCamera:
    """Camera on the hand, beside the plug, looking down along it at the tip and beyond."""

    position: tuple[float, float, float] = (0.075, 0.0, 0.13)  # flange frame
    look_at_below_tip: float = 0.06
    fovy: float = 60.0
    resolution: int = 128


@dataclass(frozen=True)
class SceneConfig:
    plug: Plug = field(default_factory=Plug)
    pan_tilt: PanTilt = field(default_factory=PanTilt)
    camera: WristCamera = field(default_factory=WristCamera)
    timestep: float = 0.001


def look_at_quat(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Quaternion of a MuJoCo camera at ``eye`` looking at ``target`` (cameras look along -z)."""
    z = eye - target
    z /= np.linalg.norm(z)
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([x, y, z]).flatten())
    return quat


def _add_world(spec: mujoco.MjSpec, config: SceneConfig) -> None:
    spec.option.timestep = config.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 1.0
    # Software rendering: no shadows, no multisampling (see DESIGN: ~0.7 ms per wrist frame).
    spec.visual.quality.shadowsize = 0
    spec.visual.quality.offsamples = 0
    spec.visual.quality.numslices = 16  # cylinders: 16 facets are plenty at 128x128
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    spec.visual.global_.offwidth = 640
    spec.visual.global_.offheight = 480
    spec.stat.center = [0.35, 0.0, 0.25]
    spec.stat.extent = 0.9

    spec.add_texture(
        name="grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.55, 0.55, 0.5],
        rgb2=[0.45, 0.45, 0.42],
        width=256,
        height=256,
    )
    grid = spec.add_material(name="table", texrepeat=[16, 16], texuniform=False)
    grid.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    world = spec.worldbody
    world.add_light(
        pos=[0.5, -0.5, 1.5], dir=[0, 0.3, -1], diffuse=[0.6, 0.6, 0.6], castshadow=False
    )
    world.add_light(
        pos=[0.2, 0.6, 1.2], dir=[0.2, -0.4, -1], diffuse=[0.4, 0.4, 0.4], castshadow=False
    )
    table = world.add_geom(
        # A box, not a plane: MuJoCo draws planes as a fine grid, costly in software rendering.
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[1.0, 1.0, 0.01],
        pos=[0.3, 0.0, -0.01],
        material="table",
    )
    table.group = GROUP_SHARED
    table.contype, table.conaffinity = FIXTURE_BIT, ROBOT_BIT | PLUG_BIT
    world.add_camera(
        name="scene",
        pos=[1.25, -0.75, 0.75],
        quat=look_at_quat(
            np.array([1.25, -0.75, 0.75]), np.array([0.4, 0.0, 0.2]), np.array([0, 0, 1.0])
        ),
        fovy=45.0,
    )


def _add_plug_and_camera(spec: mujoco.MjSpec, config: SceneConfig) -> None:
    plug, cam = config.plug, config.camera
    flange = spec.body(HAND_BODY)
    body = flange.add_body(name="plug", pos=[0.0, 0.0, plug.start])
    shaft = plug.length - plug.chamfer
    angles = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False)
    rim = np.column_stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)])
    tip_radius = plug.radius - plug.chamfer
    vertices = np.vstack([rim * plug.radius, rim * tip_radius + [0.0, 0.0, plug.chamfer]])
    spec.add_mesh(name="plug_tip", uservert=vertices.flatten().tolist())
    shaft_geom = body.add_geom(
        name="plug",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        fromto=[0, 0, 0, 0, 0, shaft],
        size=[plug.radius, 0, 0],
        mass=0.05,
    )
    tip_geom = body.add_geom(
        name="plug_tip",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname="plug_tip",
        pos=[0.0, 0.0, shaft],
        mass=0.001,
    )
    for geom in (shaft_geom, tip_geom):
        geom.rgba = plug.rgba
        geom.group = GROUP_SHARED
        geom.contype, geom.conaffinity = PLUG_BIT, FIXTURE_BIT
        geom.friction = (0.5, 0.005, 0.0001)
        geom.margin = 0.0
    body.gravcomp = 1.0
    body.add_site(name="plug_tip", pos=[0.0, 0.0, plug.length], size=[0.002, 0, 0])
    # Touch sensor: sum of contact normal forces on the plug (for tests and diagnostics).
    zone = body.add_site(
        name="plug_touch_zone",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0, 0, 0, 0, 0, plug.length],
        size=[plug.radius + 0.002, 0, 0],
        rgba=[0, 0, 0, 0],
    )
    zone.group = 5
    touch = spec.add_sensor(name="plug_touch", type=mujoco.mjtSensor.mjSENS_TOUCH)
    touch.objtype = mujoco.mjtObj.mjOBJ_SITE
    touch.objname = "plug_touch_zone"
    eye = np.array(cam.position)
    target = np.array([0.0, 0.0, plug.tip_offset + cam.look_at_below_tip])
    flange.add_camera(
        name="wrist",
        pos=eye,
        quat=look_at_quat(eye, target, up=np.array([1.0, 0.0, 0.0])),
        fovy=cam.fovy,
    )


def _add_pan_tilt(spec: mujoco.MjSpec, config: SceneConfig, add_socket) -> None:
    pt = config.pan_tilt
    axis = pt.tilt_axis_position
    base = spec.worldbody.add_geom(
        name="pan_tilt_base",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        fromto=[axis[0], axis[1], 0.0, axis[0], axis[1], axis[2] - 0.03],
        size=[0.03, 0, 0],
        rgba=HOUSING_RGBA,
    )
    base.group = GROUP_SHARED
    base.contype, base.conaffinity = FIXTURE_BIT, ROBOT_BIT | PLUG_BIT
    position, quat = pt.opening_pose(0.0, 0.0)
    mount = spec.worldbody.add_body(name="socket", mocap=True, pos=position, quat=quat)
    # A bracket from the tilt axis to the socket, drawn only (it sits under the socket).
    bracket = mount.add_geom(
        name="bracket",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[pt.lever / 2 + 0.02, 0.02, 0.005],
        pos=[pt.lever / 2, 0.0, -pt.height],
        rgba=HOUSING_RGBA,
        contype=0,
        conaffinity=0,
    )
    bracket.group = GROUP_SHARED
    mount.add_site(name="socket_opening", size=[0.002, 0, 0])
    add_socket(mount)


def build_model(add_socket, config: SceneConfig | None = None) -> mujoco.MjModel:
    """Compile the scene; ``add_socket(body)`` adds the socket geoms to the mocap mount, whose
    frame is the socket opening."""
    config = config or SceneConfig()
    spec = mujoco.MjSpec()
    spec.modelname = "insertion"
    _add_world(spec, config)
    robot = panda_spec(finger_opening=config.plug.radius)
    robot.option.timestep = config.timestep
    spec.worldbody.add_frame().attach_body(robot.body("link0"), "panda/", "")
    add_velocity_servo(spec)
    _add_plug_and_camera(spec, config)
    _add_pan_tilt(spec, config, add_socket)
    return spec.compile()
