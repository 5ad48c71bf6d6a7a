"""Kinematics of a real arm from its URDF, through yourdfpy: forward kinematics and Jacobian.

On a real Panda there is no simulator to ask for Jacobians: the teleoperation core
(:mod:`teleop`) then reads them from the arm's URDF. yourdfpy gives the link poses (forward
kinematics); the geometric Jacobian follows from them, each revolute joint ``i`` with world
axis ``z_i`` through ``p_i`` contributing the column ``(z_i x (p_tip - p_i), z_i)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yourdfpy

from insertion_envs.demos.urdf_export import SHIPPED_URDF, TIP_LINK


class UrdfKinematics:
    """Tip kinematics of a serial arm from a URDF (the :class:`teleop.Kinematics` protocol).

    Args:
        urdf: path to the URDF (default: the shipped Panda with the plug in hand).
        tip_link: the link whose motion is commanded.
        base_link: the frame twists and poses are expressed in (default: the URDF's root).
    """

    def __init__(
        self,
        urdf: str | Path = SHIPPED_URDF,
        tip_link: str = TIP_LINK,
        base_link: str | None = None,
    ):
        self.robot = yourdfpy.URDF.load(str(urdf), build_scene_graph=True, load_meshes=False)
        self.tip_link = tip_link
        self.base_link = base_link or self.robot.base_link
        self.joints = [self.robot.joint_map[name] for name in self.robot.actuated_joint_names]
        if len(self.joints) != 7:
            raise ValueError(f"expected a 7-joint arm, {urdf} has {len(self.joints)}")
        self.joint_names = [j.name for j in self.joints]
        self.joint_limits = np.array([[j.limit.lower, j.limit.upper] for j in self.joints])

    def _transform(self, link: str) -> np.ndarray:
        return self.robot.get_transform(frame_to=link, frame_from=self.base_link)

    def forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.robot.update_cfg(np.asarray(q, dtype=float))
        tf = self._transform(self.tip_link)
        return tf[:3, 3].copy(), tf[:3, :3].copy()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        self.robot.update_cfg(np.asarray(q, dtype=float))
        tip = self._transform(self.tip_link)[:3, 3]
        jac = np.zeros((6, len(self.joints)))
        for i, joint in enumerate(self.joints):
            # The child link's frame is the joint frame after its rotation, which leaves the
            # axis (given in the joint frame) and the origin unchanged.
            tf = self._transform(joint.child)
            axis = tf[:3, :3] @ np.asarray(joint.axis, dtype=float)
            axis /= np.linalg.norm(axis)
            jac[:3, i] = np.cross(axis, tip - tf[:3, 3])
            jac[3:, i] = axis
        return jac
