"""Where the hole was, seen from each frame of a positive demonstration.

A positive demonstration ends with the plug in the hole, so its last pose says where the
hole's axis is: through the plug tip, along the plug. Each earlier frame's offset from that axis
follows from the recorded joint positions by the arm's kinematics. Nothing else is needed (not
the socket's pose), so on a real arm the same labels come from the joint encoders alone. They
are the targets of the reward classifier's optional offset loss (``reward_vision``), which
keeps in the visual features how far, and which way, the plug is off the hole.

Offsets are in the last frame's flange axes (x, y across the plug; at reset the flange's x is
the socket's x, the wrist camera's side), in metres. Negative demonstrations end anywhere, so
their frames get NaN.
"""

from __future__ import annotations

import gymnasium as gym
import minari
import mujoco
import numpy as np


def hole_offsets(env_id: str, demos: minari.MinariDataset) -> np.ndarray:
    """(N, 2) offsets of the plug tip from the hole's axis, one row per recorded frame in the
    order the dataset iterates them (episodes, then steps; N counts every observation,
    the reset's included); NaN on the negative demonstrations' frames."""
    env = gym.make(env_id, use_camera=False).unwrapped
    env.reset(seed=0)
    try:
        rows = []
        for ep in demos.iterate_episodes():
            qpos = np.asarray(ep.observations["state"])[:, :7]
            if not bool(ep.infos["positive"][0]):
                rows.append(np.full((len(qpos), 2), np.nan))
                continue
            tips, flange = _tip_positions(env, qpos)
            rows.append((tips - tips[-1]) @ flange[:, :2])
        return np.concatenate(rows)
    finally:
        env.close()


def _tip_positions(env, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The plug tip (T, 3) at each joint configuration, and the flange's axes at the last."""
    tips = np.empty((len(qpos), 3))
    for t, q in enumerate(qpos):
        env.data.qpos[env.arm_qpos_adr] = q
        mujoco.mj_kinematics(env.model, env.data)
        tips[t], flange = env.plug_tip()
    return tips, flange
