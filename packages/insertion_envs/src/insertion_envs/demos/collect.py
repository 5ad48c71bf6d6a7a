"""Collecting scripted demonstrations: N positive and M negative episodes into one dataset.

Positive episodes come from :class:`~insertion_envs.demos.scripted.ScriptedInserter`; an attempt
that fails is dropped and retried on a new episode (see :mod:`recording`), up to
``max_attempts`` per requested episode. Negative episodes cycle through the task's failure
strategies (:mod:`negatives`) so that each is represented about equally.
"""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import minari
import numpy as np

import insertion_envs  # noqa: F401  (registers the env ids)
from insertion_envs.demos.negatives import NegativeDemonstrator, strategies_for
from insertion_envs.demos.recording import DemoRecorder, ImageCompression
from insertion_envs.demos.scripted import ScriptedInserter


def run_episode(
    env: gym.Env,
    demonstrator,
    recorder: DemoRecorder | None,
    seed: int,
    hold_after_success: int = 0,
) -> dict:
    """Roll out one episode of ``demonstrator`` (reset after ``env.reset``), recording it.

    With ``hold_after_success`` > 0 (and an env made with ``terminate_on_success=False``) the
    demonstrator goes on for that many steps once the plug is in, as a person would hold it
    there: the reward classifiers then see more than one inserted image per demo. The last
    recorded step is marked terminated, as the episode would have been at the insertion."""
    obs, info = env.reset(seed=seed)
    demonstrator.reset()
    if recorder is not None:
        recorder.begin(obs, info)
    steps, ever_inserted, first_inserted = 0, bool(info["inserted"]), None
    while True:
        action = demonstrator(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        ever_inserted |= bool(info["inserted"])
        if first_inserted is None and info["inserted"]:
            first_inserted = steps
        held = first_inserted is not None and steps - first_inserted >= hold_after_success
        terminated = terminated or (held and bool(info["inserted"]))
        if recorder is not None:
            recorder.step(action, obs, reward, terminated, truncated, info)
        if terminated or truncated:
            break
    return {
        "success": bool(info["is_success"]),
        "steps": steps,
        "ever_inserted": ever_inserted,
        "first_inserted": first_inserted,
    }


def _chosen_strategies(
    env_id: str, names: Sequence[str] | None
) -> dict[str, type[NegativeDemonstrator]]:
    strategies = strategies_for(env_id)
    if names is None:
        return strategies
    if isinstance(names, str):  # one name, not its letters
        names = [names]
    unknown = [name for name in names if name not in strategies]
    if unknown or not names:
        raise ValueError(
            f"negative_strategies {list(names)} for {env_id}: "
            + (f"unknown {unknown}; " if unknown else "none given; ")
            + f"choose from {list(strategies)}"
        )
    return {name: strategies[name] for name in dict.fromkeys(names)}


def collect_demos(
    env_id: str = "PegInsertRandom-v0",
    positive: int = 25,
    negative: int = 25,
    out: str | os.PathLike | None = None,
    dataset_id: str | None = None,
    seed: int = 0,
    use_camera: bool = True,
    image_compression: ImageCompression = "gzip",
    max_attempts: int = 4,
    progress: bool = True,
    env_kwargs: dict[str, Any] | None = None,
    hold_after_success: int = 8,
    inserter_kwargs: dict[str, Any] | None = None,
    negative_strategies: Sequence[str] | None = None,
) -> minari.MinariDataset:
    """Collect ``positive`` + ``negative`` scripted demonstrations of ``env_id`` into a new
    Minari dataset at ``out`` (or under ``$MINARI_DATASETS_PATH`` by ``dataset_id``).

    The dataset metadata gains ``collection`` stats: attempts, dropped episodes, success rate
    and mean steps (to the insertion) of the positive demonstrator. Positive demos hold the
    plug in for ``hold_after_success`` steps after the insertion (see :func:`run_episode`);
    ``infos["inserted"]`` tells where the insertion happened. ``inserter_kwargs`` go to the
    positive demonstrator (:class:`ScriptedInserter`, e.g. ``sees_tilt=False,
    turn_compliance=0.5``) and into the stats as ``inserter``. Negatives take the task's
    failure strategies in turn (``negative_strategies``: names of :data:`NEGATIVE_STRATEGIES`,
    default all, in their order), and the stats record which. Raises ``ValueError`` for an
    unknown strategy, before anything is written, and ``RuntimeError`` when too many positive
    attempts fail (``max_attempts`` per requested positive).
    """
    from tqdm import tqdm

    strategies = _chosen_strategies(env_id, negative_strategies)
    kwargs = {"terminate_on_success": hold_after_success == 0, **(env_kwargs or {})}
    env = gym.make(env_id, use_camera=use_camera, **kwargs)
    dataset_id = dataset_id or f"edriad/{env_id.split(':')[-1].lower()}-demos-v0"
    recorder = DemoRecorder(env, out, dataset_id, image_compression)
    rng = np.random.default_rng(seed)
    unwrapped = env.unwrapped
    inserter = ScriptedInserter(unwrapped, rng, **(inserter_kwargs or {}))
    negatives = [cls(unwrapped, rng) for cls in strategies.values()]
    bar = tqdm(total=positive + negative, desc=f"demos {env_id}", disable=not progress)
    episode_seed = seed * 100_000
    attempts, kept_steps, dropped = 0, [], Counter()
    try:
        while len(kept_steps) < positive:
            if attempts >= max_attempts * max(positive, 1):
                raise RuntimeError(
                    f"only {len(kept_steps)} of {positive} positive demos after {attempts} "
                    "attempts; the scripted inserter is failing on this env"
                )
            attempts += 1
            result = run_episode(env, inserter, recorder, episode_seed, hold_after_success)
            episode_seed += 1
            if recorder.finish(True, strategy=inserter.name, seed=episode_seed - 1) is None:
                dropped["positive_failed"] += 1
            else:
                kept_steps.append(result["first_inserted"])
                bar.update()
        kept_negative = 0
        while kept_negative < negative:
            demo = negatives[kept_negative % len(negatives)]
            run_episode(env, demo, recorder, episode_seed)
            episode_seed += 1
            if recorder.finish(False, strategy=demo.name, seed=episode_seed - 1) is None:
                dropped[f"negative_{demo.name}_inserted"] += 1
                if sum(dropped.values()) > 10 * max(negative, 1):
                    raise RuntimeError("negative demonstrators keep inserting")
                continue
            kept_negative += 1
            bar.update()
    finally:
        bar.close()
        env.close()
    stats = {
        "env_id": env_id,
        "positive": positive,
        "negative": negative,
        "positive_attempts": attempts,
        "positive_success_rate": positive / attempts if attempts else None,
        "positive_mean_steps": float(np.mean(kept_steps)) if kept_steps else None,
        "hold_after_success": hold_after_success,
        "inserter": dict(inserter_kwargs or {}),
        "negative_strategies": list(strategies),
        "dropped": dict(dropped),
        "seed": seed,
    }
    recorder.storage.update_metadata({"collection": stats})
    return recorder.close()
