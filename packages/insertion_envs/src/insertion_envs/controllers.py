"""Cartesian control of the plug tip through the arm's Jacobian.

``CartesianController`` turns a target pose of the plug tip into joint velocities (damped least
squares, scaled into the action bounds). ``PrivilegedInserter`` uses it with the true socket
pose: approach above the opening, align with the socket axis, descend. It is not a policy a
real robot could run (it reads the socket pose from the simulator); it shows the task is
physically solvable and drives the scripted demonstrators.
"""

from __future__ import annotations

import numpy as np

from insertion_envs.base_env import MAX_JOINT_VELOCITY, START_ORIENTATION, InsertionEnv
from insertion_envs.kinematics import (
    axis_angle_rotation,
    damped_least_squares,
    orientation_error,
    site_jacobian,
)

#: Damping of the least-squares solve. Near a singularity it trades tracking accuracy for
#: bounded joint speeds; 0.02 keeps the tracking error in the free workspace under 1 %.
DEFAULT_DAMPING = 0.02

#: A joint this close (rad) to a limit may only move away from it.
LIMIT_MARGIN = 0.02


def twist_to_joint_velocities(
    jacobian: np.ndarray,
    twist: np.ndarray,
    q: np.ndarray | None = None,
    joint_limits: np.ndarray | None = None,
    damping: float = DEFAULT_DAMPING,
    max_joint_velocity: float = MAX_JOINT_VELOCITY,
) -> np.ndarray:
    """Joint velocities (7,) realising ``twist`` (linear m/s, angular rad/s) within the bounds.

    Joints within ``LIMIT_MARGIN`` of a limit and commanded further into it are removed from
    the solve (their column zeroed) so the others make up for them, instead of the arm
    stalling against the limit. The result is scaled as a whole so that the largest joint
    speed is ``max_joint_velocity``: the direction of motion is kept, only slowed.
    """
    twist = np.asarray(twist, dtype=float)
    if twist.shape != (6,):
        raise ValueError(f"twist must have shape (6,) (linear, angular), got {twist.shape}")
    jac = np.array(jacobian, dtype=float)
    qdot = damped_least_squares(jac, twist, damping)
    if q is not None and joint_limits is not None:
        lo, hi = joint_limits[:, 0] + LIMIT_MARGIN, joint_limits[:, 1] - LIMIT_MARGIN
        blocked = ((q <= lo) & (qdot < 0)) | ((q >= hi) & (qdot > 0))
        if blocked.any():
            jac[:, blocked] = 0.0
            qdot = damped_least_squares(jac, twist, damping)
            qdot[blocked] = 0.0
    peak = float(np.abs(qdot).max())
    if peak > max_joint_velocity:
        qdot *= max_joint_velocity / peak
    return qdot


def aligned_orientation(socket_axis: np.ndarray, socket_x: np.ndarray | None = None) -> np.ndarray:
    """Flange orientation with the plug along ``-socket_axis``, turned as at the start; or, given
    the socket's x axis (a part that is not round, such as the clip), turned with the socket
    (the flange's x along the socket's x: the start orientation when the socket is not panned)."""
    z = -socket_axis / np.linalg.norm(socket_axis)
    reference = START_ORIENTATION[:, 0] if socket_x is None else np.asarray(socket_x)
    x = reference - z * (reference @ z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


class CartesianController:
    """Joint velocities that move the plug tip towards a target pose.

    Args:
        env: the (unwrapped) insertion env whose arm is controlled.
        gain: proportional gain (1/s) on the position error.
        rotation_gain: proportional gain (1/s) on the orientation error.
        max_speed: cap on the commanded tip speed (m/s).
        damping: damped-least-squares damping.
    """

    def __init__(
        self,
        env: InsertionEnv,
        gain: float = 4.0,
        rotation_gain: float = 5.0,
        max_speed: float = 0.03,
        damping: float = DEFAULT_DAMPING,
    ):
        self.env, self.gain, self.max_speed, self.damping = env, gain, max_speed, damping
        self.rotation_gain = rotation_gain

    def twist_to_action(self, twist: np.ndarray) -> np.ndarray:
        """Joint velocities realising a tip twist (linear m/s, angular rad/s), within bounds."""
        env = self.env
        jac = site_jacobian(env.model, env.data, env.tip_site, env.arm_dofs)
        return twist_to_joint_velocities(jac, twist, damping=self.damping).astype(np.float32)

    def action(self, target_pos: np.ndarray, target_mat: np.ndarray) -> np.ndarray:
        tip, flange = self.env.plug_tip()
        linear = self.gain * (target_pos - tip)
        speed = np.linalg.norm(linear)
        if speed > self.max_speed:
            linear *= self.max_speed / speed
        angular = self.rotation_gain * orientation_error(flange, target_mat)
        twist = np.concatenate([linear, angular])
        return self.twist_to_action(twist)


class PrivilegedInserter:
    """Inserts the plug knowing the socket pose: above the opening, aligned, then down.

    Args:
        env: the (unwrapped) insertion env.
        aim_offset: error (m, socket frame x-y) added to the believed opening position; a
            perfect controller has 0, an imperfect demonstrator a few mm.
        approach_height: height above the opening (m) of the approach waypoint.
        depth: target depth below the opening (m).
        align_tolerance: lateral error (m) under which the descent starts.
        insert_lead: during the descent the target runs this far (m) below the tip along the
            axis, so the plug goes in slowly (lead x gain m/s) while the lateral and
            orientation errors keep their full gain: it stays square to the bore (no jamming).
        aim_roll: error (rad) of the believed orientation about the socket's x axis: 0 for a
            perfect controller; for the clip it lowers one prong and raises the other.

    Parts that are not round (``env.symmetric_about_axis`` false) are turned with the socket
    about its axis; round ones keep the start orientation.
    """

    def __init__(
        self,
        env: InsertionEnv,
        aim_offset=(0.0, 0.0),
        approach_height: float = 0.01,
        depth: float = 0.022,
        align_tolerance: float = 0.0007,
        insert_lead: float = 0.002,
        aim_roll: float = 0.0,
        **controller_kwargs,
    ):
        self.env = env
        self.controller = CartesianController(env, **controller_kwargs)
        self.aim_offset = np.array([aim_offset[0], aim_offset[1], 0.0])
        self.approach_height, self.depth = approach_height, depth
        self.align_tolerance = align_tolerance
        self.insert_lead = insert_lead
        self.aim_roll = float(aim_roll)
        self.descending = False

    def reset(self) -> None:
        self.descending = False

    def __call__(self, observation=None) -> np.ndarray:
        opening, frame = self.env.socket_frame()
        axis = frame[:, 2]
        aim = opening + frame @ self.aim_offset
        keyed = not getattr(self.env, "symmetric_about_axis", True)
        target_mat = aligned_orientation(axis, frame[:, 0] if keyed else None)
        if self.aim_roll:
            target_mat = axis_angle_rotation(frame[:, 0], self.aim_roll) @ target_mat
        tip, _ = self.env.plug_tip()
        above = aim + self.approach_height * axis
        lateral = (tip - aim) - axis * ((tip - aim) @ axis)
        if not self.descending and np.linalg.norm(lateral) < self.align_tolerance:
            self.descending = True
        if self.descending:
            depth = min(-(tip - aim) @ axis + self.insert_lead, self.depth)
            return self.controller.action(aim - depth * axis, target_mat)
        return self.controller.action(above, target_mat)
