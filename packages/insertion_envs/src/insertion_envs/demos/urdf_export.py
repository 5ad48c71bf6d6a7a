"""Generate a URDF of the arm's kinematic chain from the MuJoCo model.

yourdfpy (the URDF kinematics a real arm uses, see :mod:`urdf_kinematics`) needs a URDF, and
gymnasium-robotics ships the Panda only as MJCF. Rather than typing one in by hand (and letting
it drift from the simulated arm), this walks the compiled model from the world to a site,
writing each body as a link and each body's joint as a URDF joint:

* a body's position and orientation relative to its parent become the joint ``<origin>``
  (URDF fixed-axis roll-pitch-yaw); a body with no joint becomes a ``fixed`` joint, one hinge a
  ``revolute`` joint with the MJCF axis, range and (from the action bound) velocity limit;
* the site (the plug tip) and, if asked, further sites become fixed child links;
* inertials (mass, centre of mass, principal inertia) are copied so the file is usable for
  dynamics too; there is no geometry (kinematics only).

Frames equal MuJoCo's world frame at the root, so Jacobians compare one to one. Regenerate the
shipped file after changing the scene (``python -m insertion_envs.demos.urdf_export``); a test
checks the shipped file still matches the current model.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from xml.etree import ElementTree as ET

import mujoco
import numpy as np

from insertion_envs.base_env import MAX_JOINT_VELOCITY

#: The URDF shipped in the package data (the peg scene's Panda with the plug in hand).
SHIPPED_URDF = Path(__file__).with_name("data") / "panda_plug.urdf"
ROOT_LINK = "world"
TIP_LINK = "plug_tip"


def _name(mj_name: str) -> str:
    return mj_name.replace("/", "_")


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def matrix_to_rpy(rot: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix."""
    cos_pitch = float(np.hypot(rot[0, 0], rot[1, 0]))
    pitch = float(np.arctan2(-rot[2, 0], cos_pitch))
    if cos_pitch > 1e-9:
        roll = float(np.arctan2(rot[2, 1], rot[2, 2]))
        yaw = float(np.arctan2(rot[1, 0], rot[0, 0]))
    else:  # gimbal lock: only roll - yaw (or roll + yaw) is defined; put it all in yaw
        roll = 0.0
        yaw = float(np.arctan2(-rot[0, 1], rot[1, 1]))
    return np.array([roll, pitch, yaw])


def _quat_to_matrix(quat) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def _origin(parent: ET.Element, pos, quat) -> None:
    ET.SubElement(parent, "origin", xyz=_fmt(pos), rpy=_fmt(matrix_to_rpy(_quat_to_matrix(quat))))


def _add_link(robot: ET.Element, model: mujoco.MjModel, name: str, body: int | None) -> None:
    link = ET.SubElement(robot, "link", name=name)
    if body is None or model.body_mass[body] <= 0:
        return
    inertial = ET.SubElement(link, "inertial")
    _origin(inertial, model.body_ipos[body], model.body_iquat[body])
    ET.SubElement(inertial, "mass", value=repr(float(model.body_mass[body])))
    ixx, iyy, izz = (float(v) for v in model.body_inertia[body])
    ET.SubElement(
        inertial, "inertia", ixx=repr(ixx), iyy=repr(iyy), izz=repr(izz), ixy="0", ixz="0", iyz="0"
    )


def _joint_effort(model: mujoco.MjModel, joint: int) -> float:
    """Torque limit (N m) of the actuator driving ``joint``; 0 (unknown) if none."""
    for act in range(model.nu):
        if model.actuator_trnid[act, 0] == joint and model.actuator_forcelimited[act]:
            return float(np.abs(model.actuator_forcerange[act]).max())
    return 0.0


def _chain(model: mujoco.MjModel, body: int) -> list[int]:
    """Bodies from the world's child down to ``body``."""
    chain = []
    while body != 0:
        chain.append(body)
        body = int(model.body_parentid[body])
    return chain[::-1]


def urdf_from_mujoco(
    model: mujoco.MjModel,
    tip_site: str = TIP_LINK,
    extra_sites: tuple[str, ...] = ("panda/end_effector",),
    robot_name: str = "panda_plug",
) -> str:
    """URDF text of the kinematic chain from the world to ``tip_site``.

    Raises:
        ValueError: for a joint the URDF chain cannot express (not a hinge, more than one per
            body, or a hinge axis off the body origin).
    """
    robot = ET.Element("robot", name=robot_name)
    robot.append(
        ET.Comment(
            " Generated from the MuJoCo model by insertion_envs.demos.urdf_export; do not edit. "
        )
    )
    _add_link(robot, model, ROOT_LINK, None)
    tip = model.site(tip_site)
    chain = _chain(model, int(tip.bodyid[0]))
    links = {0: ROOT_LINK}
    for body in chain:
        name = _name(model.body(body).name)
        links[body] = name
        _add_link(robot, model, name, body)
        n_joints = int(model.body_jntnum[body])
        if n_joints > 1:
            raise ValueError(f"body {name} has {n_joints} joints; a URDF link has one")
        if n_joints == 1:
            jnt = int(model.body_jntadr[body])
            if model.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_HINGE:
                raise ValueError(f"joint {model.joint(jnt).name} is not a hinge")
            if np.linalg.norm(model.jnt_pos[jnt]) > 1e-12:
                raise ValueError(f"joint {model.joint(jnt).name} is off its body origin")
            joint = ET.SubElement(robot, "joint", name=_name(model.joint(jnt).name))
            joint.set("type", "revolute")
            ET.SubElement(joint, "axis", xyz=_fmt(model.jnt_axis[jnt]))
            lo, hi = model.jnt_range[jnt]
            effort = _joint_effort(model, jnt)
            ET.SubElement(
                joint,
                "limit",
                lower=repr(float(lo)),
                upper=repr(float(hi)),
                effort=repr(effort),
                velocity=repr(MAX_JOINT_VELOCITY),
            )
        else:
            joint = ET.SubElement(robot, "joint", name=f"{name}_fixed", type="fixed")
        ET.SubElement(joint, "parent", link=links[int(model.body_parentid[body])])
        ET.SubElement(joint, "child", link=name)
        _origin(joint, model.body_pos[body], model.body_quat[body])
        # URDF lists <origin> first by convention; move it there.
        origin = joint.find("origin")
        joint.remove(origin)
        joint.insert(0, origin)

    for site_name in (tip_site, *extra_sites):
        site = model.site(site_name)
        body = int(site.bodyid[0])
        if body not in links:
            raise ValueError(f"site {site_name} is not on the chain to {tip_site}")
        name = _name(site_name) if site_name != tip_site else TIP_LINK
        _add_link(robot, model, name, None)
        joint = ET.SubElement(robot, "joint", name=f"{name}_fixed", type="fixed")
        _origin(joint, model.site_pos[site.id], model.site_quat[site.id])
        ET.SubElement(joint, "parent", link=links[body])
        ET.SubElement(joint, "child", link=name)
    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def peg_scene_model() -> mujoco.MjModel:
    """The compiled peg scene (the arm with the plug in hand)."""
    from insertion_envs.peg_env import PegInsertEnv

    env = PegInsertEnv(use_camera=False)
    return env.model


def main(argv: list[str] | None = None) -> None:
    """Write the URDF of the peg scene's arm (default: the shipped package-data file)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=SHIPPED_URDF)
    args = parser.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(urdf_from_mujoco(peg_scene_model()))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
