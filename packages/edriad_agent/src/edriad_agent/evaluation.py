"""Evaluation of a trained policy: greedy actions (no exploration noise), fresh episodes."""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from edriad_agent.actor import Policy
from edriad_agent.checkpoint import load_checkpoint
from edriad_agent.config import EDRIADConfig
from edriad_agent.networks import Actor
from edriad_agent.normalization import ObservationNormalizer
from edriad_agent.policy_average import deployed_actor_state
from edriad_agent.training import check_spaces


@dataclass
class EvalResult:
    success_rate: float
    mean_return: float
    mean_length: float
    returns: list[float] = field(default_factory=list)
    successes: list[bool] = field(default_factory=list)


def evaluate(
    policy: Callable[[np.ndarray], np.ndarray],
    env: gym.Env | str,
    episodes: int = 10,
    seed: int | None = 12345,
) -> EvalResult:
    """Run ``episodes`` episodes with ``policy`` (obs -> env action). Success as in training:
    any ``info["is_success"]``, falling back to reward > 0."""
    if int(episodes) != episodes or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    env = gym.make(env) if isinstance(env, str) else env
    returns, lengths, successes = [], [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=None if seed is None else seed + i)
        ret, length, success, done = 0.0, 0, False, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            ret += float(reward)
            length += 1
            success = success or bool(info.get("is_success", float(reward) > 0))
            done = terminated or truncated
        returns.append(ret)
        lengths.append(length)
        successes.append(success)
    return EvalResult(
        success_rate=float(np.mean(successes)) if successes else 0.0,
        mean_return=float(np.mean(returns)) if returns else 0.0,
        mean_length=float(np.mean(lengths)) if lengths else 0.0,
        returns=returns,
        successes=successes,
    )


def load_policy(checkpoint: str | os.PathLike, env: gym.Env | str) -> Policy:
    """The greedy policy stored in a training checkpoint (file or run folder), for ``env``: the
    averaged actor where the run kept one (``policy_average_env_steps``), else the actor."""
    env = gym.make(env) if isinstance(env, str) else env
    env_dims = check_spaces(env)
    state = load_checkpoint(checkpoint)
    config = EDRIADConfig.from_dict(state["config"])
    obs_dim, act_dim = int(state["obs_dim"]), int(state["act_dim"])
    if env_dims != (obs_dim, act_dim):
        raise ValueError(f"checkpoint is for obs/act dims {(obs_dim, act_dim)}, env has {env_dims}")
    trained_on, env_id = state.get("env_id"), env.spec.id if env.spec else None
    if trained_on and env_id and trained_on != env_id:
        # the same dims do not make the same task (the peg's and the clip's envs have them)
        warnings.warn(
            f"{checkpoint} was trained on {trained_on}; its policy now runs on {env_id}",
            stacklevel=2,
        )
    actor = Actor(obs_dim, act_dim, config.actor_hidden)
    actor.load_state_dict(deployed_actor_state(state["learner"]))
    actor.eval()
    normalizer = ObservationNormalizer.from_state_dict(state["normalizer"])
    return Policy.for_env(actor, normalizer, env)
