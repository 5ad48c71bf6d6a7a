"""Scripted pushes shared by the peg and clip physics tests."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from insertion_envs.controllers import CartesianController


def push_steps(env, steps: int = 12, beside: tuple[float, float] = (0.01, 0.0)):
    """On a reset ``env`` (unwrapped): the held part at ``beside`` (m, socket frame x, y) from
    the opening, just above the socket's face, then a push at full joint speed towards a point
    3 cm below the face. Yields each push step's (obs, info)."""
    controller = CartesianController(env)
    opening, frame = env.socket_frame()
    start = opening + frame @ np.array([*beside, 0.003])
    for _ in range(15):
        env.step(controller.action(start, env.plug_tip()[1]))
    below = start - 0.03 * frame[:, 2]
    for _ in range(steps):
        action = controller.action(below, env.plug_tip()[1])
        action *= 0.1 / np.abs(action).max()  # full speed
        obs, _, terminated, _, info = env.step(action)
        assert not terminated, info["terminated_by"]
        yield obs, info


def push_peaks(
    env_id: str, compliance: float, steps: int = 12, beside: tuple[float, float] = (0.01, 0.0)
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`push_steps` on a fresh env (seed 0): each step's peak contact force (N) and peak
    joint torque (N m, ``info["max_joint_torque"]``)."""
    env = gym.make(env_id, use_camera=False, compliance=compliance).unwrapped
    env.reset(seed=0)
    peaks = [
        (info["max_contact_force"], info["max_joint_torque"])
        for _, info in push_steps(env, steps, beside)
    ]
    forces, torques = np.array(peaks).T
    return forces, torques


def move_away_at_full_speed(env_id: str) -> tuple[bool, float, dict]:
    """Straight up, away from the socket, at full joint speed, until the episode ends (or
    39 steps). Returns (terminated, last reward, last info)."""
    env = gym.make(env_id, use_camera=False)
    env.reset(seed=0)
    controller = CartesianController(env.unwrapped)
    for _ in range(39):
        action = controller.twist_to_action(np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]))
        _, reward, terminated, _, info = env.step(action)
        if terminated:
            break
    return terminated, reward, info


def tilt_wrist_at_full_speed(env_id: str, max_tilt: float = 0.1) -> tuple[bool, dict]:
    """Wrist pitch (joint 6) at full speed, which tilts the held part about a point close to
    its tip, until the episode ends (or 40 steps). Returns (terminated, last info)."""
    env = gym.make(env_id, use_camera=False, max_tilt=max_tilt)
    env.reset(seed=0)
    action = np.zeros(7)
    action[5] = 0.1
    for _ in range(40):
        _, _, terminated, _, info = env.step(action)
        if terminated:
            break
    return terminated, info
