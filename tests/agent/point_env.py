"""A small sparse-reward continuous-control task for the agent's learning tests.

A point in the square [-1, 1]^2 must reach a small disk (radius 0.1) around the centre. It starts
uniformly at random at least 0.6 away from the goal, moves by 0.1 * action per step (action in
[-1, 1]^2), and gets reward 1 with termination only inside the goal; 0 otherwise. Episodes are
truncated after 30 steps (TimeLimit). Reaching the goal takes 5-14 well-aimed steps at full speed,
so random exploration around an untrained policy essentially never finds the reward.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from edriad_agent import DemoEpisode

GOAL = np.array([0.0, 0.0])
GOAL_RADIUS = 0.1
MAX_STEPS = 30
ENV_ID = "EdriadTestPointGoal-v0"


class PointGoalEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._pos = np.zeros(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        while True:
            pos = self.np_random.uniform(-1.0, 1.0, size=2)
            if np.linalg.norm(pos - GOAL) >= 0.6:
                break
        self._pos = pos
        return self._pos.astype(np.float32), {}

    def step(self, action):
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        self._pos = np.clip(self._pos + 0.1 * a, -1.0, 1.0)
        success = bool(np.linalg.norm(self._pos - GOAL) < GOAL_RADIUS)
        return self._pos.astype(np.float32), float(success), success, False, {"is_success": success}


def register() -> str:
    if ENV_ID not in gym.registry:
        gym.register(ENV_ID, entry_point=f"{__name__}:PointGoalEnv", max_episode_steps=MAX_STEPS)
    return ENV_ID


def make_env() -> gym.Env:
    return gym.make(register())


def scripted_demos(n_pos: int = 8, n_neg: int = 4, seed: int = 0) -> list[DemoEpisode]:
    """Positive demos head for the goal (with action noise); negative ones drift away."""
    rng = np.random.default_rng(seed)
    env = make_env()
    demos = []
    for i in range(n_pos + n_neg):
        positive = i < n_pos
        obs, _ = env.reset(seed=int(rng.integers(1 << 30)))
        observations, actions, rewards, terms, truncs = [obs], [], [], [], []
        direction = rng.normal(size=2)
        done = False
        while not done:
            if positive:
                a = (GOAL - obs) / max(np.linalg.norm(GOAL - obs), 1e-6) + rng.normal(0, 0.2, 2)
            else:
                a = direction / np.linalg.norm(direction) + rng.normal(0, 0.3, 2)
            a = np.clip(a, -1, 1).astype(np.float32)
            obs, r, term, trunc, _ = env.step(a)
            observations.append(obs)
            actions.append(a)
            rewards.append(r)
            terms.append(term)
            truncs.append(trunc)
            done = term or trunc
        demos.append(
            DemoEpisode(
                observations=np.array(observations),
                actions=np.array(actions),
                rewards=np.array(rewards),
                terminations=np.array(terms),
                truncations=np.array(truncs),
                positive=positive,
            )
        )
    return demos
