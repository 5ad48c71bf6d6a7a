"""Gymnasium MuJoCo insertion tasks of EDRIAD: peg (and clip) insertion with a Panda arm.

Importing the package registers the environments::

    import gymnasium as gym
    import insertion_envs  # noqa: F401

    env = gym.make("PegInsertRandom-v0")
"""

from __future__ import annotations

import os

# Headless rendering with no settings from the user: MuJoCo picks its GL backend on import.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

from insertion_envs.base_env import InsertionEnv  # noqa: E402
from insertion_envs.clip_env import ClipInsertEnv  # noqa: E402
from insertion_envs.peg_env import PegInsertEnv  # noqa: E402
from insertion_envs.registration import ENV_IDS, register_envs  # noqa: E402

__all__ = ["ENV_IDS", "ClipInsertEnv", "InsertionEnv", "PegInsertEnv", "register_envs"]
__version__ = "0.1.0"

register_envs()
