"""Cartesian teleoperation core: a 6-D twist of the plug tip becomes 7 joint velocities.

The paper taught its tasks with a 6-D mouse "whose motion we interpret as Cartesian commands
which we translate to joint actions using the known kinematics of the arm". This module is that
translation, shared by every demonstrator (keyboard, SpaceMouse and the scripted ones), so a
scripted demo and a human demo reach the env through the very same map:

    qdot = J^T (J J^T + lambda^2 I)^-1 twist        (damped least squares)

then scaled down as a whole (direction kept) until every joint is within the action bound, and
zeroed for joints that would drive further into a joint limit. ``J`` is the 6 x 7 Jacobian of
the tip (rows: linear velocity, angular velocity, both in the arm's base = world frame). It
comes from a :class:`Kinematics` source: :class:`MujocoKinematics` in simulation, or
:class:`~insertion_envs.demos.urdf_kinematics.UrdfKinematics` for a real arm from its URDF.
"""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np

from insertion_envs.base_env import MAX_JOINT_VELOCITY, InsertionEnv
from insertion_envs.controllers import (  # noqa: F401  (re-exported: the teleop core)
    DEFAULT_DAMPING,
    LIMIT_MARGIN,
    twist_to_joint_velocities,
)
from insertion_envs.kinematics import orientation_error, site_jacobian


class Kinematics(Protocol):
    """Forward kinematics and Jacobian of the arm's tip at joint positions ``q`` (7,)."""

    joint_limits: np.ndarray  # (7, 2), rad

    def forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tip position (3,) and orientation (3x3) in the base frame."""
        ...

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """6 x 7 Jacobian: rows 0-2 linear velocity, 3-5 angular velocity (base frame)."""
        ...


class MujocoKinematics:
    """Kinematics of a site of a MuJoCo model, on a private ``MjData`` so that asking for the
    Jacobian at some ``q`` never disturbs the simulation.

    Args:
        model: the compiled model.
        site: id of the site whose motion is commanded (the plug tip).
        qpos_adr: qpos addresses of the seven arm joints.
        dofs: their dof (qvel / Jacobian column) indices.
    """

    def __init__(self, model: mujoco.MjModel, site: int, qpos_adr, dofs):
        self.model, self.site = model, site
        self.qpos_adr, self.dofs = np.asarray(qpos_adr), np.asarray(dofs)
        self.data = mujoco.MjData(model)
        self.joint_limits = model.jnt_range[[model.dof_jntid[d] for d in self.dofs]].copy()

    @classmethod
    def from_env(cls, env: InsertionEnv) -> MujocoKinematics:
        """The plug-tip kinematics of an (unwrapped) insertion env."""
        return cls(env.model, env.tip_site, env.arm_qpos_adr, env.arm_dofs)

    def _update(self, q: np.ndarray) -> None:
        self.data.qpos[self.qpos_adr] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._update(q)
        d = self.data
        return d.site_xpos[self.site].copy(), d.site_xmat[self.site].reshape(3, 3).copy()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        self._update(q)
        return site_jacobian(self.model, self.data, self.site, self.dofs)


def pose_twist(
    tip: np.ndarray,
    flange: np.ndarray,
    target_pos: np.ndarray,
    target_mat: np.ndarray,
    gain: float = 2.0,
    rotation_gain: float = 5.0,
    max_speed: float = 0.02,
    max_rotation_speed: float = 0.3,
) -> np.ndarray:
    """Twist that servoes the tip towards a target pose (proportional, speed-capped): what a
    scripted demonstrator "pushes on the 6-D mouse" to reach a waypoint."""
    linear = gain * (np.asarray(target_pos) - tip)
    speed = np.linalg.norm(linear)
    if speed > max_speed:
        linear *= max_speed / speed
    angular = rotation_gain * orientation_error(flange, target_mat)
    rate = np.linalg.norm(angular)
    if rate > max_rotation_speed:
        angular *= max_rotation_speed / rate
    return np.concatenate([linear, angular])


class CartesianTeleop:
    """Turns twists into env actions for one arm, reading its joints from ``joint_positions``.

    Args:
        kinematics: where the Jacobian comes from (MuJoCo or URDF).
        joint_positions: callable returning the current 7 joint positions (rad).
        damping: damped-least-squares damping.
        max_joint_velocity: the action bound (rad/s).
    """

    def __init__(
        self,
        kinematics: Kinematics,
        joint_positions,
        damping: float = DEFAULT_DAMPING,
        max_joint_velocity: float = MAX_JOINT_VELOCITY,
    ):
        self.kinematics, self.joint_positions = kinematics, joint_positions
        self.damping, self.max_joint_velocity = damping, max_joint_velocity

    @classmethod
    def for_env(cls, env: InsertionEnv, **kwargs) -> CartesianTeleop:
        """Teleoperation of a simulated arm with MuJoCo kinematics (``env`` unwrapped)."""
        return cls(
            MujocoKinematics.from_env(env), lambda: env.data.qpos[env.arm_qpos_adr].copy(), **kwargs
        )

    def __call__(self, twist: np.ndarray) -> np.ndarray:
        """Env action (float32 joint velocities) for a tip twist."""
        q = np.asarray(self.joint_positions(), dtype=float)
        qdot = twist_to_joint_velocities(
            self.kinematics.jacobian(q),
            twist,
            q,
            self.kinematics.joint_limits,
            self.damping,
            self.max_joint_velocity,
        )
        return qdot.astype(np.float32)

    def tip_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Tip position and orientation from the kinematics at the current joints."""
        return self.kinematics.forward(np.asarray(self.joint_positions(), dtype=float))
