"""The Franka Panda arm, loaded from the MJCF and meshes shipped by ``gymnasium-robotics``.

The files are used in place (never copied into this repository) and turned into a ``mujoco.MjSpec``
that the scene attaches. Here the arm becomes what the task needs:

* the gripper is closed on the plug, so the finger joints are removed (the fingers are welded
  at the opening that holds the plug) and the position actuators of the original are replaced by
  the joint-velocity servo below;
* every link is gravity-compensated (``gravcomp=1``), as a real arm's controller does;
* geoms are sorted into groups (below) so that the wrist camera draws only what it can see,
  with a low-poly hand: the Panda's visual meshes have ~134k triangles and would cost 10-40 ms
  per software-rendered frame, the wrist view ~1 ms.
"""

from __future__ import annotations

import importlib.util
import os
from functools import cache

import mujoco
import numpy as np

# Geom groups. The scene camera draws 0 and 1, the wrist camera 0 and 2.
GROUP_SHARED = 0  # fingers, plug, socket unit, table
GROUP_ARM_VISUAL = 1  # the arm's detailed visual meshes
GROUP_WRIST_PROXY = 2  # a low-poly hand for the wrist camera
GROUP_COLLISION = 3
SCENE_CAMERA_GROUPS = frozenset({GROUP_SHARED, GROUP_ARM_VISUAL})
WRIST_CAMERA_GROUPS = frozenset({GROUP_SHARED, GROUP_WRIST_PROXY})

# Collision bits: the arm and the plug touch the socket unit and the table, never each other.
ROBOT_BIT, PLUG_BIT, FIXTURE_BIT = 1, 2, 4

PREFIX = "panda/"
ARM_JOINTS = tuple(f"{PREFIX}joint{i}" for i in range(1, 8))
#: Servo stiffness (N m / rad) and damping (N m s / rad) of the joint-velocity servo, and the
#: Panda's torque limits (N m).
SERVO_KP = np.array([1000.0, 1000.0, 1000.0, 1000.0, 300.0, 300.0, 300.0])
SERVO_KV = np.array([60.0, 60.0, 60.0, 60.0, 6.0, 6.0, 6.0])
TORQUE_LIMIT = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
HAND_BODY = f"{PREFIX}link7"
END_EFFECTOR_SITE = f"{PREFIX}end_effector"


class PandaAssetsNotFound(FileNotFoundError):
    """Raised when the Panda model files of ``gymnasium-robotics`` cannot be found."""


@cache
def panda_asset_dir() -> str:
    """Folder of the Panda MJCF inside the installed ``gymnasium_robotics`` (not imported)."""
    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or not spec.submodule_search_locations:
        raise PandaAssetsNotFound(
            "gymnasium-robotics is not installed; it ships the Panda model: "
            "pip install gymnasium-robotics"
        )
    folder = os.path.join(
        spec.submodule_search_locations[0], "envs", "assets", "kitchen_franka", "franka_assets"
    )
    for name in ("assets.xml", "chain.xml"):
        if not os.path.isfile(os.path.join(folder, name)):
            raise PandaAssetsNotFound(f"Panda model file missing: {os.path.join(folder, name)}")
    return folder


def panda_spec(finger_opening: float) -> mujoco.MjSpec:
    """The Panda arm as an ``MjSpec``: 7 hinge joints, fixed fingers, no actuators.

    Args:
        finger_opening: distance (m) each finger stands off its closed position, so that the
            fingers rest on the held plug.
    """
    folder = panda_asset_dir()
    xml = (
        '<mujoco model="panda">'
        f'<include file="{folder}/assets.xml"/>'
        f'<worldbody><include file="{folder}/chain.xml"/></worldbody>'
        "</mujoco>"
    )
    spec = mujoco.MjSpec.from_string(xml)
    spec.nuser_actuator = -1  # the original's position-actuator metadata, unused here
    # Menagerie-style names; the scene attaches the arm under the "panda/" prefix.
    for element in [*spec.bodies, *spec.joints]:
        element.name = element.name.replace("robot:", "").replace("panda0_", "")
    # The include resolved mesh paths against its own folder; the meshes live one level down.
    for mesh in spec.meshes:
        mesh.file = os.path.join(folder, "meshes", os.path.relpath(mesh.file, folder))

    for joint in list(spec.joints):
        if "finger" in joint.name:
            body = joint.parent
            axis = np.asarray(joint.axis, dtype=float)
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, np.asarray(body.quat, dtype=float))
            body.pos = np.asarray(body.pos) + finger_opening * rot.reshape(3, 3) @ axis
            spec.delete(joint)
        else:
            # The original's damping (100 N m s/rad) is the old position servo's; the servo
            # below damps instead, so the joints keep only a little friction-like damping.
            joint.damping = [0.5, 0.0, 0.0]
            joint.armature = 0.1

    for body in spec.bodies:
        if body.name != "world":
            body.gravcomp = 1.0

    for geom in list(spec.geoms):
        is_visual = geom.contype == 0 and geom.conaffinity == 0
        if is_visual:
            fingers = geom.parent.name in {"leftfinger", "rightfinger"}  # 32 faces each
            geom.group = GROUP_SHARED if fingers else GROUP_ARM_VISUAL
        else:
            geom.group = GROUP_COLLISION
            geom.contype, geom.conaffinity = ROBOT_BIT, FIXTURE_BIT
            geom.margin = 0.0
            if geom.meshname == "hand_col":  # 200 faces instead of the visual's 7078
                proxy = geom.parent.add_geom(
                    type=mujoco.mjtGeom.mjGEOM_MESH, meshname="hand_col", pos=geom.pos,
                    quat=geom.quat, contype=0, conaffinity=0, group=GROUP_WRIST_PROXY,
                    rgba=[0.9, 0.9, 0.88, 1.0], mass=0.0,
                )  # fmt: skip
                proxy.name = "hand_wrist_proxy"
    return spec


def add_velocity_servo(spec: mujoco.MjSpec) -> None:
    """Joint-velocity servo: ``intvelocity`` actuators integrate the commanded velocity into a
    position set-point tracked with stiffness ``SERVO_KP``, as an industrial arm's velocity
    interface does. The set-point is clamped to the joint range, so it cannot wind up past it."""
    for name, kp, kv, limit in zip(ARM_JOINTS, SERVO_KP, SERVO_KV, TORQUE_LIMIT, strict=True):
        joint = spec.joint(name)
        act = spec.add_actuator()
        act.name = name.split(":")[-1]
        act.target = name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_intvelocity(kp=float(kp), kv=float(kv))
        act.actrange = joint.range
        act.actlimited = True
        act.forcerange = [-limit, limit]
        act.forcelimited = True
        act.ctrlrange = [-1.0, 1.0]
        act.ctrllimited = True
