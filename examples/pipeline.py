"""The EDRIAD pipeline on an insertion env: demonstrations -> reward classifiers -> agent ->
evaluation on ground truth. Each stage writes into one run folder and is skipped when its output
is already there, so an interrupted run continues where it stopped.

    run/                (``RunPaths``; demos and reward models may live in a shared folder)
      demos/            Minari dataset: scripted positive and negative demos, images included
      reward_models/    the two-model classifier ensemble (visual setting only)
      agent/            EDRIAD checkpoint, metrics.csv, TensorBoard events
      evaluation.json   ground-truth success and insertion times of the learned policy

Used by ``examples/peg_demo.py`` (the README's ``make demo``) and the integration tests.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from training_audit import LastImage, RewardAudit

import edriad_agent
import insertion_envs  # noqa: F401  (registers the envs)
from edriad_agent.runtime import update_precision
from insertion_envs.demos import collect_demos, load_demos, tilt_blind_kwargs
from insertion_envs.demos.recording import episode_labels

#: The agent's input groups for state (24) ++ features (8): joint positions, velocities,
#: torques, end-effector position, visual features. Positions are offset to zero mean (paper,
#: DDPG Details); every group is scaled to a similar range.
VISION_GROUPS = (7, 7, 7, 3, 8)
VISION_OFFSETS = (True, False, False, True, False)
STATE_GROUPS = (7, 7, 7, 3)
STATE_OFFSETS = (True, False, False, True)
CONTROL_DT = 0.2  # s per env step (5 Hz)
#: Exploration noise for the insertion tasks (the paper does not give one): std 0.03 of the
#: action half-range. With the agent's generic default (0.1) the pretrained policy's success
#: on PegInsertRandom fell from 0.42 to 0.25; with 0.03 it kept 0.42 (docs/RESULTS.md).
INSERTION_NOISE_STD = 0.03


def insertion_agent_config() -> edriad_agent.EDRIADConfig:
    """The paper's hyperparameters, with this task's exploration noise."""
    return dataclasses.replace(edriad_agent.paper(), noise_std=INSERTION_NOISE_STD)


PRETRAINED_NAME = "pretrained.pt"


@dataclass
class PipelineConfig:
    """One pipeline run. ``agent`` holds the EDRIAD hyperparameters (paper's by default)."""

    env_id: str = "PegInsertRandom-v0"
    """Registered insertion env."""
    vision: bool = True
    """Visual features and visual reward (the paper's setting); False: state only, with the
    env's ground-truth sparse reward (the paper's no-vision comparison)."""
    positive: int = 25
    """Successful scripted demonstrations."""
    negative: int = 25
    """Unsuccessful scripted demonstrations."""
    demos_tilt_blind: bool = False
    """Not in the paper: the positive demonstrator cannot see the socket's tilt, as the policy
    cannot: it takes the socket as level and turns the plug with the twist it feels in the
    bore (``ScriptedInserter(**tilt_blind_kwargs())``),
    where the default one lines the plug up with the tilted hole before it goes in."""
    reward_steps: int = 1000
    """Optimiser steps per reward classifier."""
    reward_offset_weight: float = 0.0
    """Not in the paper: weight of the classifiers' offset loss, which keeps in the features
    the plug's offset from the hole near the socket's face (labels from the demos' recorded
    joints and socket pose, ``insertion_envs.demos.hole_offsets``); 0, the paper's
    classifiers, has none."""
    reward_offset_orientation: bool = False
    """Not in the paper: the offset loss's labels also hold the plug's orientation against the
    socket on every frame (its lean across the hole's axis and, for the clip, its yaw), so that
    the features keep the socket's tilt too; needs ``reward_offset_weight``."""
    reward_hold_steps: int = 1
    """Not in the paper (1: paid on the first rewarded image): steps in a row the visual
    reward must hold before it is paid and ends the episode (``VisualRewardWrapper``'s
    ``hold_steps``); the agent's demos end where it would first be paid."""
    eval_episodes: int = 20
    """Greedy episodes of the final policy, scored on ground truth."""
    seed: int = 0
    """Seed of the agent and the evaluation, and of the demos unless ``demo_seed`` is given."""
    demo_seed: int | None = None
    """Seed of the demos where it is not the run's: an experiment's trials of every seed share
    one teaching, made with demo seed 0."""
    agent: edriad_agent.EDRIADConfig = field(default_factory=insertion_agent_config)
    """Agent hyperparameters; ``total_env_steps`` sets the schedule's length."""

    def __post_init__(self):
        # everything the stages would refuse is refused here, before any demo is collected
        try:
            gym.spec(self.env_id)
        except gym.error.Error as error:
            raise ValueError(f"env_id {self.env_id!r}: {error}") from None
        for name, least in (("positive", 1), ("negative", 0), ("eval_episodes", 1)):
            value = getattr(self, name)
            if int(value) != value or value < least:
                raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
        if self.reward_offset_orientation and not self.reward_offset_weight:
            raise ValueError(
                "reward_offset_orientation adds labels to the offset loss: "
                "set reward_offset_weight as well"
            )
        if not self.reward_offset_weight >= 0:
            raise ValueError(f"reward_offset_weight must be >= 0, got {self.reward_offset_weight}")
        from reward_vision import RewardHold, TrainConfig

        RewardHold(self.reward_hold_steps)
        TrainConfig(steps=self.reward_steps)


@dataclass(frozen=True)
class RunPaths:
    """Where a run keeps its artifacts. Demos and reward models may be shared between runs
    (an experiment's trials of one env reuse them): give ``shared``."""

    root: Path
    shared: Path | None = None

    @property
    def demos(self) -> Path:
        return (self.shared or self.root) / "demos"

    @property
    def reward_models(self) -> Path:
        return (self.shared or self.root) / "reward_models"

    @property
    def agent(self) -> Path:
        return self.root / "agent"

    @property
    def evaluation(self) -> Path:
        """The greedy evaluation's episodes: ``final/`` and ``pretrained/``, each with its
        ``episode_ends.csv`` and ``rewarded_frames/``."""
        return self.root / "evaluation"


def log(message: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {message}", flush=True)


# -- stages --------------------------------------------------------------------------------------


def refuse_other_settings(folder: Path, made: dict[str, Any], wanted: dict[str, Any]) -> None:
    """Demos or classifiers already in a run folder, made with other settings than the run
    asks for, are refused: reusing them would quietly mix two runs. Settings the folder does not
    record (absent or None: made by older code) are not compared."""
    differ = {k: (made[k], v) for k, v in wanted.items() if made.get(k) not in (None, v)}
    if differ:
        said = ", ".join(f"{k}={was!r} (this run: {now!r})" for k, (was, now) in differ.items())
        raise ValueError(
            f"{folder} was made with {said}; give the run another folder, or remove {folder}"
        )


def _recorded(path: Path) -> dict[str, Any]:
    """A JSON record's contents, or {} where it cannot be read (its loader then says why)."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def demos_stage(paths: RunPaths, config: PipelineConfig):
    out = paths.demos
    metadata = out / "data" / "metadata.json"
    seed = config.seed if config.demo_seed is None else config.demo_seed
    inserter = tilt_blind_kwargs() if config.demos_tilt_blind else {}
    if metadata.exists():
        recorded = _recorded(metadata)
        if recorded and "collection" not in recorded:
            # the dataset's metadata is written first, its collection record last
            raise ValueError(
                f"{out} holds a demo collection that did not finish (its metadata records no "
                f"collection); remove {out} to collect the demos again"
            )
        made = recorded.get("collection", {})
        wanted = {"env_id": config.env_id, "positive": config.positive,
                  "negative": config.negative, "seed": seed, "inserter": inserter}  # fmt: skip
        refuse_other_settings(out, made, wanted)
    else:
        log(f"collecting {config.positive} + {config.negative} demos on {config.env_id}")
        collect_demos(
            config.env_id, positive=config.positive, negative=config.negative, out=out,
            seed=seed, use_camera=config.vision, inserter_kwargs=inserter,
        )  # fmt: skip
    return load_demos(out)


def reward_stage(paths: RunPaths, config: PipelineConfig):
    from reward_vision import RewardEnsemble, TrainConfig, load_data, train_ensemble

    out = paths.reward_models
    if (out / "config.json").exists():
        training = _recorded(out / "config.json").get("training", {})
        loss, arch = training.get("loss"), training.get("arch")
        made = {
            "reward_steps": training.get("steps"),
            "reward_offset_weight": loss.get("offset", 0.0) if loss else None,
            # an offset head with more than the offset's 2 outputs holds the orientation too
            "reward_offset_orientation": arch.get("offset_outputs", 0) > 2 if arch else None,
        }
        wanted = {"reward_steps": config.reward_steps,
                  "reward_offset_weight": config.reward_offset_weight,
                  "reward_offset_orientation": config.reward_offset_orientation}  # fmt: skip
        refuse_other_settings(out, made, wanted)
    else:
        log(f"training the two reward classifiers ({config.reward_steps} steps each)")
        data = load_data(str(paths.demos))
        train = TrainConfig(steps=config.reward_steps)
        if config.reward_offset_weight:
            from insertion_envs.demos import hole_offsets
            from reward_vision import ArchitectureConfig, LossWeights

            offsets = hole_offsets(
                config.env_id, load_demos(paths.demos), orientation=config.reward_offset_orientation
            )
            data = dataclasses.replace(data, offset=offsets)  # checks one row per image
            # the agent's features are the first model's; the second keeps the paper's loss
            # and its veto on the reward (with the term in both, the plug held above the
            # socket block's corners was rewarded, and an agent found it)
            train = dataclasses.replace(
                train,
                loss=LossWeights(offset=config.reward_offset_weight),
                arch=ArchitectureConfig(offset_outputs=offsets.shape[1]),
                offset_models=(0,),
            )
        _, report = train_ensemble(data, train, out_dir=out)
        log(f"reward classifiers: held-out metrics {_ensemble_summary(report.val_metrics)}")
    return RewardEnsemble.load(out)


def _ensemble_summary(metrics: dict[str, Any]) -> dict[str, Any]:
    ensemble = metrics.get("ensemble", metrics)
    keys = ("accuracy", "false_positive_rate", "false_negative_rate")
    return {k: round(float(ensemble[k]), 4) for k in keys if k in ensemble}


def make_env(
    config: PipelineConfig, ensemble=None, audit_dir: Path | None = None, **env_kwargs
) -> gym.Env:
    """The agent's env: state ++ features with the visual reward, or the state alone.

    With vision the episode ends on the visual reward (the paper's behaviour), never on the
    ground truth: the env is made with ``terminate_on_success=False``, and ``info`` still
    reports ``is_success`` for evaluation; a step on which the env ends the episode (a safety
    stop, such as ``beside_socket``) gets no reward. (Ending on the ground truth would cut
    episodes at the exact moment the plug reaches the success depth, before the classifiers see
    it in.) With ``audit_dir`` the env is wrapped in :class:`RewardAudit` (rewarded frames there
    with vision, ``episode_ends.csv`` beside it either way)."""
    if config.vision:
        from reward_vision import VisualRewardWrapper

        env = gym.make(config.env_id, terminate_on_success=False, **env_kwargs)
        camera = LastImage(env) if audit_dir is not None else env
        # the env now ends episodes only on safety stops: those steps are never rewarded
        visual = VisualRewardWrapper(
            camera,
            ensemble,
            terminate_on_success=True,
            env_terminates_on_failure=True,
            hold_steps=config.reward_hold_steps,
        )
        return visual if audit_dir is None else RewardAudit(visual, camera, audit_dir)
    state = _StateOnly(gym.make(config.env_id, use_camera=False, **env_kwargs))
    return state if audit_dir is None else RewardAudit(state, None, audit_dir)


class _StateOnly(gym.ObservationWrapper):
    """The ``state`` entry of the insertion env's observation, as a Box."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        box = env.observation_space["state"]
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, box.shape, np.float32)

    def observation(self, observation):
        return np.asarray(observation["state"], np.float32)


def agent_demos(dataset, config: PipelineConfig, ensemble=None) -> list[edriad_agent.DemoEpisode]:
    """Demos as the agent sees them: observations through the same features, rewards from
    the same visual classifiers as in interaction (the agent never sees ground truth).

    A positive demo ends where the agent's episode would have: at the first visual reward paid
    (or, without vision, the insertion); the steps the demonstrator held the plug in
    afterwards are classifier data, not agent transitions."""
    episodes = []
    for episode in dataset.iterate_episodes():
        # Where the agent's episode would have ended: at the first visual reward paid
        # (vision) or the first ground-truth insertion (state only).
        positive = bool(np.asarray(episode.infos["positive"])[0])
        state = np.asarray(episode.observations["state"], np.float32)
        if config.vision:
            from reward_vision import held_rewards

            features, visual_reward = ensemble.features_and_reward(
                np.asarray(episode.observations["image"])
            )
            observations = np.concatenate([state, features], axis=1)
            rewards = held_rewards(visual_reward[1:], config.reward_hold_steps)
            ends = np.flatnonzero(rewards > 0)
        else:
            observations = state
            rewards = np.asarray(episode.rewards, np.float32)
            ends = np.flatnonzero(np.asarray(episode.infos["inserted"])[1:])
        end = int(ends[0]) + 1 if len(ends) else len(episode.actions)  # transitions kept
        observations, rewards = observations[: end + 1], rewards[:end]
        terminations = np.asarray(episode.terminations[:end], bool)
        truncations = np.asarray(episode.truncations[:end], bool)
        if len(ends):
            terminations[-1], truncations[-1] = True, False
        elif positive:  # in, but never rewarded: the agent's episode would have run on
            terminations[:], truncations[-1] = False, True
        episodes.append(
            edriad_agent.DemoEpisode(
                observations=observations,
                actions=np.asarray(episode.actions[:end], np.float32),
                rewards=rewards,
                terminations=terminations,
                truncations=truncations,
                positive=positive,
            )
        )
    return episodes


def agent_config(config: PipelineConfig) -> edriad_agent.EDRIADConfig:
    if config.vision:
        groups, offsets = VISION_GROUPS, VISION_OFFSETS
    else:
        groups, offsets = STATE_GROUPS, STATE_OFFSETS
    return dataclasses.replace(
        config.agent, obs_groups=groups, obs_offset_groups=offsets, seed=config.seed
    )


def agent_stage(
    paths: RunPaths,
    config: PipelineConfig,
    ensemble,
    demos,
    on_episode_end: Callable | None = None,
) -> edriad_agent.TrainResult:
    out = paths.agent
    resume = (out / "checkpoint.pt").exists()
    agent = agent_config(config)
    env = make_env(config, ensemble, audit_dir=out / "rewarded_frames")
    log(
        ("resuming" if resume else "training") + f" EDRIAD for {agent.total_env_steps} env steps "
        f"({agent.pretrain_updates} pretraining updates, {agent.updates_per_step} per step)"
    )
    try:
        trainer = edriad_agent.Trainer(env, agent, None if resume else demos, out, resume=resume)
        env.resume_at(trainer.episodes)
        if not resume:
            # Keep the pretrained start, to show how far interaction takes the policy from it.
            trainer.pretrain()
            edriad_agent.save_checkpoint(out / PRETRAINED_NAME, trainer.state_dict())
        return trainer.train(on_episode_end)
    finally:
        env.close()


def evaluation_stage(paths: RunPaths, config: PipelineConfig, ensemble, dataset) -> dict[str, Any]:
    """Greedy episodes of the final policy on fresh seeds, success by ground truth, beside the
    demonstrator's insertion time and a pretrained-only policy (the start of interaction).
    How each episode ended is in ``paths.evaluation`` (``examples/timeout_audit.py`` reads it)."""
    seed = 10_000 + config.seed  # not a training seed
    results = {}
    for name, checkpoint in (("final", paths.agent), ("pretrained", paths.agent / PRETRAINED_NAME)):
        # each episode's end recorded as in training (``episode_ends.csv``), afresh each time
        shutil.rmtree(paths.evaluation / name, ignore_errors=True)
        env = make_env(config, ensemble, audit_dir=paths.evaluation / name / "rewarded_frames")
        policy = edriad_agent.load_policy(checkpoint, env)
        results[name] = _rollouts(policy, env, config.eval_episodes, seed)
        env.close()
    final, pretrained = results["final"], results["pretrained"]
    positives = episode_labels(dataset)
    lengths = [  # steps to the insertion (positive demos hold the plug in afterwards)
        int(np.flatnonzero(np.asarray(ep.infos["inserted"]))[0])
        for ep, p in zip(dataset.iterate_episodes(), positives, strict=True)
        if p
    ]
    report = {
        "env_id": config.env_id,
        "vision": config.vision,
        "env_steps": _trained_steps(paths),
        "updates_per_step": config.agent.updates_per_step,
        "precision": update_precision(config.agent.precision),  # "auto" resolved, as it ran
        "policy_average_env_steps": config.agent.policy_average_env_steps,
        "eval_episodes": config.eval_episodes,
        "success_rate": final["success_rate"],
        "insertion_time_s": final["insertion_time_s"],
        "pretrained_success_rate": pretrained["success_rate"],
        "pretrained_insertion_time_s": pretrained["insertion_time_s"],
        "demonstrator_time_s": float(np.mean(lengths)) * CONTROL_DT if lengths else None,
        "demonstrations": {"positive": int(positives.sum()), "negative": int((~positives).sum())},
    }
    (paths.root / "evaluation.json").write_text(json.dumps(report, indent=2) + "\n")
    return report


def _rollouts(policy, env: gym.Env, episodes: int, seed: int) -> dict[str, Any]:
    successes, times = [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        done, steps, inserted_at = False, 0, None
        while not done:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            steps += 1
            if inserted_at is None and info["is_success"]:
                inserted_at = steps  # ground truth; the episode ends on the visual reward
            done = terminated or truncated
        successes.append(inserted_at is not None)
        if inserted_at is not None:
            times.append(inserted_at * CONTROL_DT)
    return {
        "success_rate": float(np.mean(successes)),
        "insertion_time_s": float(np.mean(times)) if times else None,
    }


def _trained_steps(paths: RunPaths) -> int:
    rows = read_metrics(paths.agent / "metrics.csv")
    return int(rows["env_steps"][-1]) if len(rows["env_steps"]) else 0


def read_metrics(path: Path) -> dict[str, np.ndarray]:
    """A metrics.csv's columns; ``{"env_steps": []}`` while it has no rows."""
    from edriad_agent.plotting import read_columns

    return read_columns(path) or {"env_steps": []}


def run_pipeline(
    paths: RunPaths, config: PipelineConfig, on_episode_end: Callable | None = None
) -> dict[str, Any]:
    """Every stage in order (those already done are skipped); returns the evaluation."""
    paths.root.mkdir(parents=True, exist_ok=True)
    dataset = demos_stage(paths, config)
    ensemble = reward_stage(paths, config) if config.vision else None
    demos = agent_demos(dataset, config, ensemble)
    agent_stage(paths, config, ensemble, demos, on_episode_end)
    log("evaluating the pretrained start and the final policy on ground truth")
    return evaluation_stage(paths, config, ensemble, dataset)
