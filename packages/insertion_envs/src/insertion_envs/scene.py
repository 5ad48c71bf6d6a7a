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
class WristCamera:
    """Camera on the hand, beside the plug, looking down along it at the tip and beyond."""

    position: tuple[float, float, float] = (0.075, 0.0, 0.13)  # flange frame
    look_at: float = 0.37  # distance along the flange axis: 6 cm beyond the plug tip
    fovy: float = 60.0
    resolution: int = 128


@dataclass(frozen=True)
class SceneConfig:
    plug_mount: float = 0.20  # distance of the held part's frame from the flange (m)
    finger_opening: float = 0.005  # each finger's stand-off from closed: rests on the part
    pan_tilt: PanTilt = field(default_factory=PanTilt)
    camera: WristCamera = field(default_factory=WristCamera)
    timestep: float = 0.001
    #: The largest frame (width, height) any camera of the model renders: every renderer of the
    #: model allocates an offscreen buffer of this size, and draws nothing beyond it.
    offscreen_size: tuple[int, int] = (640, 480)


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
    spec.visual.global_.offwidth, spec.visual.global_.offheight = config.offscreen_size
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


def _add_plug_and_camera(spec: mujoco.MjSpec, config: SceneConfig, add_plug) -> None:
    flange = spec.body(HAND_BODY)
    body = flange.add_body(name="plug", pos=[0.0, 0.0, config.plug_mount])
    body.gravcomp = 1.0
    add_plug(spec, body)
    # Touch sensor: sum of contact normal forces on the held part (tests and diagnostics).
    touch = spec.add_sensor(name="plug_touch", type=mujoco.mjtSensor.mjSENS_TOUCH)
    touch.objtype = mujoco.mjtObj.mjOBJ_SITE
    touch.objname = "plug_touch_zone"
    cam = config.camera
    eye = np.array(cam.position)
    target = np.array([0.0, 0.0, cam.look_at])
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


def build_model(add_plug, add_socket, config: SceneConfig | None = None) -> mujoco.MjModel:
    """Compile the scene. ``add_plug(spec, body)`` fills the held part's body on the flange
    (see ``plugs.py``); ``add_socket(body)`` adds the socket geoms to the pan-tilt unit's mount,
    whose frame is the socket opening (see ``sockets.py``)."""
    config = config or SceneConfig()
    spec = mujoco.MjSpec()
    spec.modelname = "insertion"
    _add_world(spec, config)
    robot = panda_spec(finger_opening=config.finger_opening)
    robot.option.timestep = config.timestep
    spec.worldbody.add_frame().attach_body(robot.body("link0"), "panda/", "")
    add_velocity_servo(spec)
    _add_plug_and_camera(spec, config, add_plug)
    _add_pan_tilt(spec, config, add_socket)
    return spec.compile()
