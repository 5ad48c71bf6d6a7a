"""Arm kinematics from MuJoCo: site Jacobians, damped least squares, inverse kinematics.

The same damped-least-squares map turns Cartesian twists into joint velocities for the
privileged controller, the scripted demonstrators and teleoperation.
"""

from __future__ import annotations

import mujoco
import numpy as np


def orientation_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Rotation vector (world frame, rad) that turns orientation ``current`` into ``target``;
    both 3x3 rotation matrices."""
    q_cur, q_tgt = np.zeros(4), np.zeros(4)
    mujoco.mju_mat2Quat(q_cur, np.ascontiguousarray(current).flatten())
    mujoco.mju_mat2Quat(q_tgt, np.ascontiguousarray(target).flatten())
    error = np.zeros(3)
    mujoco.mju_subQuat(error, q_tgt, q_cur)  # in the frame of q_cur
    return np.asarray(current) @ error


def axis_angle_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` (rad) about the unit vector ``axis`` (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * k @ k


def site_jacobian(model: mujoco.MjModel, data: mujoco.MjData, site: int, dofs) -> np.ndarray:
    """6 x len(dofs) Jacobian of a site: rows 0-2 linear velocity, 3-5 angular (world frame)."""
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, jacr, site)
    return np.vstack([jacp[:, dofs], jacr[:, dofs]])


def damped_least_squares(jacobian: np.ndarray, twist: np.ndarray, damping: float) -> np.ndarray:
    """Joint velocities that best realise ``twist``: J^T (J J^T + damping^2 I)^-1 twist."""
    jj = jacobian @ jacobian.T
    jj[np.diag_indices_from(jj)] += damping**2
    return jacobian.T @ np.linalg.solve(jj, twist)


def solve_ik(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    site: int,
    qpos_adr,
    dofs,
    target_pos: np.ndarray,
    target_mat: np.ndarray,
    iterations: int = 300,
    tolerance: float = 1e-6,
) -> tuple[np.ndarray, float]:
    """Joint positions placing ``site`` at the target pose, from the configuration in ``data``
    (modified in place). Returns the joints and the final pose error (norm, m and rad mixed)."""
    lo, hi = model.jnt_range[[model.dof_jntid[d] for d in dofs]].T
    error = np.inf
    for _ in range(iterations):
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        pos_err = target_pos - data.site_xpos[site]
        rot_err = orientation_error(data.site_xmat[site].reshape(3, 3), target_mat)
        twist = np.concatenate([pos_err, rot_err])
        error = float(np.linalg.norm(twist))
        if error < tolerance:
            break
        step = damped_least_squares(site_jacobian(model, data, site, dofs), twist, 1e-3)
        data.qpos[qpos_adr] = np.clip(data.qpos[qpos_adr] + step, lo, hi)
    return data.qpos[qpos_adr].copy(), error
