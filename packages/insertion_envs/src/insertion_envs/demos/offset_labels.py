"""Where the hole was, seen from each frame of a demonstration.

The policy sees the socket only through the reward classifier's 8 visual features, and those
are trained to tell inserted from not: nothing asks them to keep which way the plug is off the
hole. On the random peg socket they kept the offset across the wrist camera's line of sight and
lost the one along it (docs/RESULTS.md), and the agent's plug stopped on the face on that side.
These labels are the targets of the classifier's optional offset loss (``reward_vision``).

A demonstration records the joint positions and the socket's pan and tilt at every frame (on a
real arm the pan-tilt unit's angles are what the experimenter set), so the plug tip's place in
the socket frame follows by the arm's kinematics. The label is its offset across the hole's axis
(socket frame x, y; +x is the wrist camera's side at reset), on the frames with the tip near the
socket's face, positive and negative demonstrations alike; NaN elsewhere.
"""

from __future__ import annotations

import gymnasium as gym
import minari
import mujoco
import numpy as np

from insertion_envs.base_env import InsertionEnv

#: Frames labelled: the tip from 3 mm below to 20 mm above the opening's plane (m), where the
#: policy must find the hole; the approach from 50 mm is left to the classification.
NEAR_FACE = (-0.003, 0.020)


def replayed_tips(
    env: InsertionEnv, qpos: np.ndarray, pan: np.ndarray, tilt: np.ndarray
) -> np.ndarray:
    """The plug tip in the socket frame (T, 3; m; z above the opening's plane) for each
    recorded arm configuration ``qpos`` (T, 7) and socket pose (``pan``, ``tilt``, rad).
    ``env`` (unwrapped) is used for its kinematics only; its simulation state is overwritten."""
    local = np.empty((len(qpos), 3))
    for t, q in enumerate(qpos):
        env.set_socket_pose(float(pan[t]), float(tilt[t]))
        env.data.qpos[env.arm_qpos_adr] = q
        mujoco.mj_kinematics(env.model, env.data)
        local[t] = env.tip_in_socket_frame()
    return local


def hole_offsets(
    env_id: str, demos: minari.MinariDataset, near_face: tuple[float, float] = NEAR_FACE
) -> np.ndarray:
    """(N, 2) offsets (m) of the plug tip across the hole's axis, one row per recorded frame in
    the order the dataset iterates them (episodes, then steps, the reset's frame included);
    NaN where the tip is not within ``near_face`` of the opening's plane."""
    env = gym.make(env_id, use_camera=False).unwrapped
    env.reset(seed=0)
    try:
        rows = []
        for ep in demos.iterate_episodes():
            pose = ep.infos["socket_pose"]
            qpos = np.asarray(ep.observations["state"])[:, :7]
            tip = replayed_tips(env, qpos, pose["pan"], pose["tilt"])
            near = (tip[:, 2] > near_face[0]) & (tip[:, 2] < near_face[1])
            rows.append(np.where(near[:, None], tip[:, :2], np.nan))
        return np.concatenate(rows)
    finally:
        env.close()
