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

With ``orientation=True`` the labels also hold how the plug is turned against the socket, on
every frame: how far it leans across the hole's axis (x, y) and, for a part that is not round
(the clip), its yaw about that axis. The policy cannot see the socket's tilt otherwise (on the
random peg socket the features' probe found none of it), and the demonstrator, which knows it,
lines the plug up with the hole before it goes in.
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
#: The orientation labels' angles enter as the sideways displacement they make over this lever
#: (m, the peg's bore depth), so that the offset loss's one scale serves both: 0.05 rad of lean
#: is 1.25 mm.
ANGLE_LEVER = 0.025


def replayed_poses(
    env: InsertionEnv, qpos: np.ndarray, pan: np.ndarray, tilt: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """For each recorded arm configuration ``qpos`` (T, 7) and socket pose (``pan``, ``tilt``,
    rad): the plug tip in the socket frame (T, 3; m; z above the opening's plane) and the
    plug's orientation against the socket (T, 2, or 3 for a part that is not round; rad): its
    lean across the hole's axis (``plug_axis_in_socket_frame`` x, y) and its yaw.
    ``env`` (unwrapped) is used for its kinematics only; its simulation state is overwritten."""
    keyed = not env.symmetric_about_axis
    tips, turns = np.empty((len(qpos), 3)), np.empty((len(qpos), 3 if keyed else 2))
    for t, q in enumerate(qpos):
        env.set_socket_pose(float(pan[t]), float(tilt[t]))
        env.data.qpos[env.arm_qpos_adr] = q
        mujoco.mj_kinematics(env.model, env.data)
        tips[t] = env.tip_in_socket_frame()
        turns[t, :2] = env.plug_axis_in_socket_frame()[:2]
        if keyed:
            turns[t, 2] = env.yaw()
    return tips, turns


def replayed_tips(
    env: InsertionEnv, qpos: np.ndarray, pan: np.ndarray, tilt: np.ndarray
) -> np.ndarray:
    """The plug tip in the socket frame (T, 3) of :func:`replayed_poses`."""
    return replayed_poses(env, qpos, pan, tilt)[0]


def hole_offsets(
    env_id: str,
    demos: minari.MinariDataset,
    near_face: tuple[float, float] = NEAR_FACE,
    orientation: bool = False,
) -> np.ndarray:
    """(N, 2) offsets (m) of the plug tip across the hole's axis, one row per recorded frame in
    the order the dataset iterates them (episodes, then steps, the reset's frame included);
    NaN where the tip is not within ``near_face`` of the opening's plane. With
    ``orientation``, (N, 4) (the clip: (N, 5)): then the plug's orientation against the socket
    on every frame (:func:`replayed_poses`), times ``ANGLE_LEVER``."""
    env = gym.make(env_id, use_camera=False).unwrapped
    env.reset(seed=0)
    try:
        rows = []
        for ep in demos.iterate_episodes():
            pose = ep.infos["socket_pose"]
            qpos = np.asarray(ep.observations["state"])[:, :7]
            tip, turn = replayed_poses(env, qpos, pose["pan"], pose["tilt"])
            near = (tip[:, 2] > near_face[0]) & (tip[:, 2] < near_face[1])
            offset = np.where(near[:, None], tip[:, :2], np.nan)
            rows.append(np.hstack([offset, ANGLE_LEVER * turn]) if orientation else offset)
        return np.concatenate(rows)
    finally:
        env.close()
