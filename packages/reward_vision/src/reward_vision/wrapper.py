"""Gymnasium wrappers that replace an env's reward with the visual reward.

``VisualRewardWrapper(env, model_dir)`` takes an env whose observation space is
``Dict({"state": Box(n,), "image": Box(0, 255, (128, 128, 3), uint8)})`` and returns

- observations ``Box(-inf, inf, (n + 8,), float32)`` = state ++ features of model 1 (index 0);
- reward 1.0 only when both models give p > 0.88 (logit > 2), else 0.0 (the env's reward is
  dropped: the agent learns from the visual reward only); with ``hold_steps=k`` only once
  the images have looked rewarded k steps in a row (not in the paper: k=1, the default);
- ``terminated`` also set on visual success when ``terminate_on_success`` (the paper's behaviour,
  default); ``truncated`` unchanged;
- ``info`` exactly as the env returned it (ground truth for evaluation only). The last visual
  prediction is kept on the wrapper as ``last_prediction`` (features, logits, reward).

The CNN runs once per ``reset`` and ``step``. ``VisualRewardVectorWrapper`` does the same for a
``gymnasium.vector.VectorEnv`` with one batched forward for all sub-envs; it cannot end a sub-env's
episode on visual success (a vector env resets only sub-envs that terminated by themselves), so it
requires ``terminate_on_success=False``: for the paper's behaviour in a vector env, wrap each
sub-env with ``VisualRewardWrapper`` (``gym.make_vec(..., wrappers=[...])``) at one forward each.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import VectorEnv, VectorWrapper

from .ensemble import Prediction, RewardEnsemble
from .hold import RewardHold


def _as_ensemble(model: str | Path | RewardEnsemble) -> RewardEnsemble:
    return RewardEnsemble.load(model) if isinstance(model, str | Path) else model


def _check_dict_space(
    space: gym.Space, state_key: str, image_key: str, ensemble: RewardEnsemble
) -> spaces.Box:
    if not isinstance(space, spaces.Dict) or not {state_key, image_key} <= set(space.spaces):
        raise ValueError(
            f"VisualRewardWrapper needs a Dict observation space with {state_key!r} and "
            f"{image_key!r}, got {space}"
        )
    state, image = space[state_key], space[image_key]
    s = ensemble.arch.image_size
    if not isinstance(image, spaces.Box) or image.shape != (s, s, 3) or image.dtype != np.uint8:
        raise ValueError(f"image space must be Box(0, 255, ({s}, {s}, 3), uint8), got {image}")
    if not isinstance(state, spaces.Box) or len(state.shape) != 1:
        raise ValueError(f"state space must be a 1-D Box, got {state}")
    return state


def _output_space(state: spaces.Box, k: int) -> spaces.Box:
    return spaces.Box(-np.inf, np.inf, (state.shape[0] + k,), np.float32)


class VisualRewardWrapper(gym.Wrapper):
    """State ++ visual features as observation, the two-model visual reward as reward.

    ``terminate_on_success`` ends the episode on a visual reward. ``env_terminates_on_failure``
    says that the wrapped env ends episodes only on failure (the insertion envs made with
    ``terminate_on_success=False`` end them only on a safety stop): a step on which it does
    gets no reward, whatever the image looks like, so that an agent is never paid for the
    state that stopped it.

    ``hold_steps`` (not in the paper, which pays the first rewarded image: 1) pays the reward
    only once it has held that many steps in a row (``reward_vision.hold``); the steps before
    it get 0 and do not end the episode."""

    def __init__(
        self,
        env: gym.Env,
        model: str | Path | RewardEnsemble,
        terminate_on_success: bool = True,
        state_key: str = "state",
        image_key: str = "image",
        env_terminates_on_failure: bool = False,
        hold_steps: int = 1,
    ) -> None:
        super().__init__(env)
        self.hold = RewardHold(hold_steps)
        self.env_terminates_on_failure = env_terminates_on_failure
        self.ensemble = _as_ensemble(model)
        self.state_key, self.image_key = state_key, image_key
        self.terminate_on_success = terminate_on_success
        state = _check_dict_space(env.observation_space, state_key, image_key, self.ensemble)
        self.observation_space = _output_space(state, self.ensemble.feature_dim)
        self.last_prediction: Prediction | None = None

    @property
    def hold_steps(self) -> int:
        return self.hold.hold_steps

    def _visual(self, obs: dict[str, np.ndarray]) -> tuple[np.ndarray, float]:
        pred = self.ensemble.predict(np.asarray(obs[self.image_key])[None])
        self.last_prediction = pred
        state = np.asarray(obs[self.state_key], np.float32)
        return np.concatenate([state, pred.features[0]]), float(pred.reward[0])

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        out, _ = self._visual(obs)
        self.hold.reset()
        return out, info

    def step(self, action):
        obs, _env_reward, terminated, truncated, info = self.env.step(action)
        out, reward = self._visual(obs)
        if terminated and self.env_terminates_on_failure:
            reward = 0.0
        reward = self.hold(reward)
        if self.terminate_on_success and reward > 0.0:
            terminated = True
        return out, reward, terminated, truncated, info


class VisualRewardVectorWrapper(VectorWrapper):
    """``VisualRewardWrapper`` for vector envs: one batched CNN forward per vector step."""

    def __init__(
        self,
        env: VectorEnv,
        model: str | Path | RewardEnsemble,
        terminate_on_success: bool = False,
        state_key: str = "state",
        image_key: str = "image",
    ) -> None:
        super().__init__(env)
        if terminate_on_success:
            raise ValueError(
                "VisualRewardVectorWrapper cannot end one sub-env's episode (the vector env "
                "autoresets only sub-envs that terminate themselves); wrap each sub-env with "
                "VisualRewardWrapper for terminate_on_success=True"
            )
        self.ensemble = _as_ensemble(model)
        self.state_key, self.image_key = state_key, image_key
        state = _check_dict_space(env.single_observation_space, state_key, image_key, self.ensemble)
        self.single_observation_space = _output_space(state, self.ensemble.feature_dim)
        self.observation_space = gym.vector.utils.batch_space(
            self.single_observation_space, self.num_envs
        )
        self.last_prediction: Prediction | None = None

    def _visual(self, obs: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        pred = self.ensemble.predict(np.asarray(obs[self.image_key]))
        self.last_prediction = pred
        state = np.asarray(obs[self.state_key], np.float32)
        return np.concatenate([state, pred.features], axis=1), pred.reward.astype(np.float64)

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        out, _ = self._visual(obs)
        return out, info

    def step(self, actions):
        obs, _env_rewards, terminated, truncated, info = self.env.step(actions)
        out, rewards = self._visual(obs)
        return out, rewards, terminated, truncated, info
