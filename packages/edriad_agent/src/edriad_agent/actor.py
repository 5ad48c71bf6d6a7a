"""Acting: the deterministic policy, exploration noise, and the env-facing :class:`Policy`.

Exploration is not specified by the paper. The default is i.i.d. Gaussian noise with standard
deviation ``noise_std`` (0.1) times the action half-range, added to the actor's output in the
agent's [-1, 1] action units and clipped to [-1, 1] (so the env always receives an action inside
its Box). ``noise="ou"`` gives Ornstein-Uhlenbeck noise (``dx = -theta x + sigma N(0, 1)`` per
step, stationary std ``noise_std``), reset at each episode start; ``noise="none"`` acts greedily.
Noise draws come from the agent's numpy Generator, which the checkpoint stores.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import torch

from edriad_agent.networks import ActionScaler, Actor
from edriad_agent.normalization import ObservationNormalizer


class ExplorationNoise:
    def __init__(self, kind: str, std: float, act_dim: int, theta: float = 0.15):
        if kind not in ("gaussian", "ou", "none"):
            raise ValueError(f"unknown noise kind {kind!r}")
        self.kind, self.std, self.act_dim, self.theta = kind, float(std), act_dim, float(theta)
        self.state = np.zeros(act_dim)

    def reset(self) -> None:
        self.state = np.zeros(self.act_dim)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        if self.kind == "none" or self.std == 0.0:
            return np.zeros(self.act_dim)
        if self.kind == "gaussian":
            return rng.normal(0.0, self.std, size=self.act_dim)
        # OU with stationary std = self.std
        sigma = self.std * math.sqrt(1.0 - (1.0 - self.theta) ** 2)
        self.state = (1.0 - self.theta) * self.state + sigma * rng.normal(size=self.act_dim)
        return self.state.copy()


def check_obs(obs: np.ndarray, where: str) -> np.ndarray:
    if isinstance(obs, dict):
        raise TypeError(
            f"{where}: a dict observation ({sorted(obs)}); the agent takes a flat array (wrap "
            "the env so that its observations are a Box)"
        )
    arr = np.asarray(obs, dtype=np.float32).reshape(-1)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{where}: observation contains NaN or infinite values: {arr}")
    return arr


class Policy:
    """pi(s) on raw env observations, returning actions in the env's Box."""

    def __init__(
        self,
        actor: Actor,
        normalizer: ObservationNormalizer,
        scaler: ActionScaler,
        action_dtype: np.dtype | type = np.float32,
    ):
        self.actor, self.normalizer, self.scaler = actor, normalizer, scaler
        self.action_dtype = action_dtype

    def agent_action(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic action in the agent's [-1, 1] units."""
        arr = check_obs(obs, "policy input")
        if arr.size != self.normalizer.dim:
            raise ValueError(
                f"policy input: {arr.size} values (shape {np.shape(obs)}), the policy takes "
                f"{self.normalizer.dim}"
            )
        x = torch.from_numpy(self.normalizer(arr)[None])
        with torch.no_grad():
            return self.actor(x)[0].double().numpy()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.scaler.to_env(self.agent_action(obs)).astype(self.action_dtype)

    def perturbed(self, obs: np.ndarray, noise: np.ndarray) -> np.ndarray:
        """The action with ``noise`` (agent units) added as exploration adds it, clipped to
        [-1, 1] there, in the env's Box."""
        action = np.clip(self.agent_action(obs) + noise, -1.0, 1.0)
        return self.scaler.to_env(action).astype(self.action_dtype)

    @classmethod
    def for_env(cls, actor: Actor, normalizer: ObservationNormalizer, env: gym.Env) -> Policy:
        space = env.action_space
        return cls(actor, normalizer, ActionScaler(space.low, space.high), space.dtype)
