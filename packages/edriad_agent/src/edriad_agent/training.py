"""The EDRIAD training loop, readable top to bottom (paper, DDPG Details and Appendix).

    load demonstrations into replay (expert, positive, progress flags)
    normalise observations with the demonstrations' statistics
    pretrain: ``pretrain_updates`` (1000) learning updates on the demonstrations, S = 0
    repeat until S = total_env_steps:
        reset the env; act with the actor (or its average, ``explore_with_average``) plus
        exploration noise until terminated or truncated
        (or S reaches total_env_steps), storing every 1-step transition (S += 1 per step)
        learn: ``updates_per_step`` (40) updates per step of the episode, after it ended;
        targets copied every ``target_update_period`` (10) updates
        average the actor's weights into the deployed policy, if ``policy_average_env_steps``
        log metrics; checkpoint every ``checkpoint_every_episodes`` episodes; the greedy policy
        alone every ``policy_every_env_steps`` (1000) env steps (``policies/``)

Gymnasium semantics: ``terminated`` ends the return (no bootstrap); ``truncated`` (e.g. a
TimeLimit) ends the episode but the TD target still bootstraps from the next observation, unless
``bootstrap_truncated=False`` (then a truncated step ends the return too).

Each episode's row also compares the critic's belief with what happened: ``values/q_episode_start``
is Q(s_0, a_0) as the agent acted, ``charts/discounted_return`` the return it then got
(sum_t gamma^t r_t); a persistent gap between the two is the critic's overestimation.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tqdm.auto import tqdm

from edriad_agent.actor import ExplorationNoise, Policy, check_obs
from edriad_agent.checkpoint import (
    CHECKPOINT_NAME,
    POLICY_DIR,
    check_compatible,
    load_checkpoint,
    save_checkpoint,
)
from edriad_agent.config import EDRIADConfig
from edriad_agent.demos import DemoEpisode, check_demos
from edriad_agent.learning import METRIC_NAMES, Learner
from edriad_agent.metrics import MetricsLogger, SuccessTracker
from edriad_agent.networks import ActionScaler
from edriad_agent.normalization import ObservationNormalizer
from edriad_agent.replay import ReplayBuffer
from edriad_agent.runtime import set_torch_threads


def check_spaces(env: gym.Env) -> tuple[int, int]:
    """(obs_dim, act_dim) of an env with Box observations and Box actions; else ``TypeError``."""
    obs_space, act_space = env.observation_space, env.action_space
    if not isinstance(obs_space, gym.spaces.Box):
        raise TypeError(
            f"edriad_agent needs a Box observation space, got {type(obs_space).__name__} "
            f"({obs_space}); flatten it first (e.g. gymnasium.wrappers.FlattenObservation, or "
            "a wrapper that computes features)"
        )
    if not isinstance(act_space, gym.spaces.Box):
        raise TypeError(
            f"edriad_agent needs a Box action space (continuous control), got "
            f"{type(act_space).__name__} ({act_space})"
        )
    ActionScaler(act_space.low.reshape(-1), act_space.high.reshape(-1))  # finite bounds check
    return int(np.prod(obs_space.shape)), int(np.prod(act_space.shape))


def _env_rng_state(env: gym.Env) -> dict:
    return env.unwrapped.np_random.bit_generator.state


def _set_env_rng_state(env: gym.Env, state: dict) -> None:
    bit_gen = getattr(np.random, state["bit_generator"])()
    bit_gen.state = state
    env.unwrapped.np_random = np.random.Generator(bit_gen)


@dataclass
class TrainResult:
    env_steps: int
    episodes: int
    updates: int
    success_rate: float
    rows: list[dict[str, float]] = field(default_factory=list)
    checkpoint: Path | None = None


class Trainer:
    """One EDRIAD run on one env. ``resume=True`` continues from ``out_dir/checkpoint.pt``
    (replay, demonstrations included, comes from the checkpoint; ``demos`` is then ignored)."""

    def __init__(
        self,
        env: gym.Env | str,
        config: EDRIADConfig,
        demos: Sequence[DemoEpisode] | None = None,
        out_dir: str | os.PathLike | None = None,
        resume: bool = False,
    ):
        self.env = gym.make(env) if isinstance(env, str) else env
        self.config = config
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.obs_dim, self.act_dim = check_spaces(self.env)
        self.threads = set_torch_threads(config.torch_threads)
        ckpt_path = self.out_dir / CHECKPOINT_NAME if self.out_dir is not None else None

        if resume:
            if ckpt_path is None:
                raise ValueError("resume needs out_dir (where the checkpoint is)")
            self._restore(load_checkpoint(ckpt_path))
        else:
            if ckpt_path is not None and ckpt_path.exists():
                raise FileExistsError(
                    f"{ckpt_path} exists: pass resume=True (--resume) to continue that run, or "
                    "choose another output folder; nothing was overwritten"
                )
            self._fresh(list(demos or []))
        self.scaler = ActionScaler(
            self.env.action_space.low.reshape(-1), self.env.action_space.high.reshape(-1)
        )
        acting = self.learner.deployed_actor if config.explore_with_average else self.learner.actor
        self.policy = Policy(acting, self.normalizer, self.scaler, self.env.action_space.dtype)
        # what evaluation and load_policy get: the same, or the actor's weight average
        self.deployed_policy = Policy(self.learner.deployed_actor, self.normalizer, self.scaler,
                                      self.env.action_space.dtype)  # fmt: skip
        self.noise = ExplorationNoise(config.noise, config.noise_std, self.act_dim, config.ou_theta)
        self.logger = MetricsLogger(self.out_dir, config.tensorboard)
        # Rows past the checkpoint are episodes this run replays; a fresh start in a folder
        # with no checkpoint replays those of a run killed before its first one.
        self.logger.truncate(self.episodes)

    # -- construction ----------------------------------------------------------------------------
    def _fresh(self, demos: list[DemoEpisode]) -> None:
        c = self.config
        torch.manual_seed(c.seed)
        self.rng = np.random.default_rng(c.seed)
        check_demos(demos, self.obs_dim, self.act_dim)
        if not c.use_negative_demos:
            demos = [d for d in demos if d.positive]
        if demos:
            all_obs = np.concatenate([d.observations for d in demos])
            self.normalizer = ObservationNormalizer.from_observations(
                all_obs, c.obs_groups, c.obs_offset_groups, clip=c.obs_clip
            )
        else:
            self.normalizer = ObservationNormalizer.identity(self.obs_dim, c.obs_clip)
        self.learner = Learner(
            self.obs_dim, self.act_dim, c,
            torch.from_numpy(self.normalizer.offset), torch.from_numpy(self.normalizer.scale),
        )  # fmt: skip
        self.replay = ReplayBuffer(self.obs_dim, self.act_dim)
        scaler = ActionScaler(
            self.env.action_space.low.reshape(-1), self.env.action_space.high.reshape(-1)
        )
        for d in demos:
            actions = np.clip(scaler.to_agent(d.actions), -1.0, 1.0)
            ends = d.terminations if c.bootstrap_truncated else d.terminations | d.truncations
            self.replay.add_batch(
                d.observations[:-1], actions, d.rewards, d.observations[1:], ends,
                expert=1.0, positive=float(d.positive), progress=d.chi(),
            )  # fmt: skip
        self.num_demo_transitions = len(self.replay)
        self.env_steps = 0
        self.episodes = 0
        self.pretrained = False
        self.tracker = SuccessTracker(500)
        self._env_rng: dict | None = None

    def _restore(self, state: dict[str, Any]) -> None:
        saved = EDRIADConfig.from_dict(state["config"])
        check_compatible(saved, self.config, self.out_dir)
        if (state["obs_dim"], state["act_dim"]) != (self.obs_dim, self.act_dim):
            raise ValueError(
                f"checkpoint is for obs/act dims {(state['obs_dim'], state['act_dim'])}, "
                f"env has {(self.obs_dim, self.act_dim)}"
            )
        self.normalizer = ObservationNormalizer.from_state_dict(state["normalizer"])
        self.learner = Learner(self.obs_dim, self.act_dim, self.config)
        self.learner.load_state_dict(state["learner"])
        self.replay = ReplayBuffer.from_state_dict(state["replay"])
        self.num_demo_transitions = int(state["num_demo_transitions"])
        self.env_steps = int(state["env_steps"])
        self.episodes = int(state["episodes"])
        self.pretrained = bool(state["pretrained"])
        self.tracker = SuccessTracker(500)
        self.tracker.load_state_dict(state["tracker"])
        self.rng = np.random.default_rng()
        self.rng.bit_generator.state = state["rng"]
        torch.set_rng_state(state["torch_rng"])
        self._env_rng = state["env_rng"]

    def _policy_header(self) -> dict[str, Any]:
        """What ``load_policy`` needs beside the actor: the config, the spaces, the normaliser."""
        return {
            "config": self.config.to_dict(),
            "env_id": getattr(self.env.spec, "id", None) if self.env.spec else None,
            "obs_dim": self.obs_dim,
            "act_dim": self.act_dim,
            "normalizer": self.normalizer.state_dict(),
        }

    def state_dict(self) -> dict[str, Any]:
        return {
            **self._policy_header(),
            "learner": self.learner.state_dict(),
            "replay": self.replay.state_dict(),
            "num_demo_transitions": self.num_demo_transitions,
            "env_steps": self.env_steps,
            "episodes": self.episodes,
            "pretrained": self.pretrained,
            "tracker": self.tracker.state_dict(),
            "rng": self.rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            "env_rng": _env_rng_state(self.env) if self.episodes > 0 else None,
        }

    def save(self) -> Path | None:
        if self.out_dir is None:
            return None
        return save_checkpoint(self.out_dir / CHECKPOINT_NAME, self.state_dict())

    def save_policy(self) -> Path | None:
        """The greedy policy alone, as ``policies/policy_<env steps>.pt`` (a checkpoint that
        ``load_policy`` reads, without the critics, optimisers and replay: ~1 MB)."""
        if self.out_dir is None:
            return None
        state = {
            **self._policy_header(),
            "learner": {"actor": self.learner.deployed_actor.state_dict()},
            "env_steps": self.env_steps,
        }
        name = f"policy_{self.env_steps:06d}.pt"
        return save_checkpoint(self.out_dir / POLICY_DIR / name, state)

    # -- the algorithm ---------------------------------------------------------------------------
    def _learn(self, num_updates: int) -> np.ndarray:
        """``num_updates`` learning updates at the current S; returns the mean metric vector."""
        total = torch.zeros(len(METRIC_NAMES))
        if num_updates == 0 or len(self.replay) == 0:
            return total.numpy()
        for _ in range(num_updates):
            batch = self.replay.sample(self.config.batch_size, self.rng)
            total += self.learner.update(batch, self.env_steps)
        return (total / num_updates).numpy()

    def pretrain(self) -> None:
        """Learning updates on the demonstrations before any interaction (S = 0)."""
        if self.pretrained:
            return
        if self.config.use_pretraining and self.num_demo_transitions > 0:
            self._learn(self.config.pretrain_updates)
        if self.learner.policy_average is not None:
            self.learner.policy_average.restart(self.learner.actor)  # averages from S = 0
        self.pretrained = True

    def run_episode(self) -> dict[str, float]:
        """Reset, act until the episode ends, then learn; returns the episode's metrics row."""
        c = self.config
        env = self.env
        if self.episodes == 0:
            obs, info = env.reset(seed=c.seed)
        else:
            if self._env_rng is not None:  # resumed: continue the env's random stream
                _set_env_rng_state(env, self._env_rng)
                self._env_rng = None
            obs, info = env.reset()
        obs = check_obs(obs, "env.reset")
        self.noise.reset()
        first_row = len(self.replay)
        ep_return, discounted, length, success = 0.0, 0.0, 0, False
        while True:
            action = self.policy.agent_action(obs) + self.noise.sample(self.rng)
            action = np.clip(action, -1.0, 1.0)
            if length == 0:
                q_start = float(
                    self.learner.q_value(
                        torch.from_numpy(obs[None]), torch.from_numpy(action[None])
                    )[0]
                )
            env_action = self.scaler.to_env(action).astype(env.action_space.dtype)
            next_obs, reward, terminated, truncated, info = env.step(
                env_action.reshape(env.action_space.shape)
            )
            next_obs = check_obs(next_obs, "env.step")
            reward = float(reward)
            ends = terminated or (truncated and not c.bootstrap_truncated)
            self.replay.add(obs, action, reward, next_obs, bool(ends))
            discounted += c.discount**length * reward
            self.env_steps += 1
            length += 1
            ep_return += reward
            self.tracker.add_step(reward)
            success = success or bool(info.get("is_success", reward > 0))
            obs = next_obs
            if terminated or truncated or self.env_steps >= c.total_env_steps:
                break
        self.episodes += 1
        finished = terminated or truncated  # else the step budget cut it short
        self.tracker.end_episode(self.env_steps, success, finished)
        # The agent knows its reward, not the ground truth: a rewarded episode is imitated.
        if c.self_imitation and ep_return > 0:
            self.replay.mark_positive_demo(first_row, len(self.replay))
        losses = self._learn(c.updates_per_step * length)
        if self.learner.policy_average is not None:
            self.learner.policy_average.update(self.learner.actor, length)
        w_demo, w_ac = self.learner.weights(self.env_steps)
        # on the episode's own transitions: no replay sample, so the random stream is untouched
        episode_obs = torch.from_numpy(self.replay.field("obs")[first_row:].copy())
        episode_action = torch.from_numpy(self.replay.field("action")[first_row:].copy())
        active = self.learner.critic.active_units(
            self.learner.normalize(episode_obs), episode_action
        )
        row = {
            "env_steps": self.env_steps,
            "episode": self.episodes,
            "updates": self.learner.num_updates,
            "charts/episode_return": ep_return,
            "charts/episode_length": length,
            "charts/episode_success": float(success),
            "charts/episode_finished": float(finished),
            "charts/success_rate": self.tracker.success_rate,
            "charts/reward_per_step": self.tracker.reward_per_step,
            "charts/discounted_return": discounted,
            "values/q_episode_start": q_start,
            "values/critic_active_units": min(active),
            "schedule/demo_weight": w_demo,
            "schedule/ac_weight": w_ac,
        }
        row.update({k: float(v) for k, v in zip(METRIC_NAMES, losses, strict=True)})
        return row

    def train(
        self, on_episode_end: Callable[[Trainer, dict[str, float]], None] | None = None
    ) -> TrainResult:
        c = self.config
        self.pretrain()
        bar = tqdm(total=c.total_env_steps, initial=self.env_steps, disable=not c.progress_bar,
                   desc="edriad", unit="step")  # fmt: skip
        try:
            while self.env_steps < c.total_env_steps:
                before = self.env_steps
                row = self.run_episode()
                self.logger.log(row)
                bar.update(self.env_steps - before)
                bar.set_postfix(success=f"{row['charts/success_rate']:.2f}")
                every = c.checkpoint_every_episodes
                if every > 0 and self.episodes % every == 0:
                    self.save()
                steps = c.policy_every_env_steps
                if steps > 0 and self.env_steps // steps > before // steps:
                    self.save_policy()
                if on_episode_end is not None:
                    on_episode_end(self, row)
            path = self.save()
        finally:
            bar.close()
            self.logger.close()
        return TrainResult(
            env_steps=self.env_steps,
            episodes=self.episodes,
            updates=self.learner.num_updates,
            success_rate=self.tracker.success_rate,
            rows=list(self.logger.rows),
            checkpoint=path,
        )


def train(
    env: gym.Env | str,
    config: EDRIADConfig,
    demos: Sequence[DemoEpisode] | None = None,
    out_dir: str | os.PathLike | None = None,
    resume: bool = False,
) -> TrainResult:
    """Train EDRIAD on ``env`` (an env or a registered id) from ``demos``; see :class:`Trainer`."""
    return Trainer(env, config, demos, out_dir, resume).train()
