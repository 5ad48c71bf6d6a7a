"""Registration of the environment ids with Gymnasium."""

from __future__ import annotations

import gymnasium as gym

MAX_EPISODE_STEPS = 40  # 8 s at 5 Hz, as in the paper

#: Socket randomisation of each variant: pan and tilt ranges (rad).
VARIANTS = {
    "Fixed": {"pan_range": (0.0, 0.0), "tilt_range": (0.0, 0.0)},
    "LessRandom": {"pan_range": (-0.1, 0.1), "tilt_range": (-0.05, 0.05)},
    "Random": {"pan_range": (-0.2, 0.2), "tilt_range": (-0.05, 0.05)},
}
TASKS = {
    "PegInsert": "insertion_envs.peg_env:PegInsertEnv",
    "ClipInsert": "insertion_envs.clip_env:ClipInsertEnv",
}
ENV_IDS = tuple(f"{task}{variant}-v0" for task in TASKS for variant in VARIANTS)


def register_envs() -> None:
    for task, entry_point in TASKS.items():
        for variant, kwargs in VARIANTS.items():
            env_id = f"{task}{variant}-v0"
            if env_id in gym.registry:
                continue
            gym.register(
                id=env_id,
                entry_point=entry_point,
                max_episode_steps=MAX_EPISODE_STEPS,
                kwargs=dict(kwargs),
            )
