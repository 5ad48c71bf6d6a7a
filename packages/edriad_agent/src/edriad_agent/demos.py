"""Demonstrations: in-memory episodes and loading from Minari datasets.

Contract (shared with the demo recorders):

- :class:`DemoEpisode` holds ``observations`` (T+1, obs_dim), ``actions`` (T, act_dim) in the
  env's units, ``rewards`` (T,), ``terminations`` (T,) bool, ``truncations`` (T,) bool and the
  episode label ``positive``. Optionally ``progress`` (T,) overrides chi.
- Progress chi of step t (0-based) of a positive episode is ``(t + 1) / T``: the fraction of the
  episode completed once the step's action has been taken (1 at the last step). Negative episodes
  get chi = 0 (L_p is masked by the positive flag anyway).
- Every demo transition has expert flag 1; positive flag = the episode's label.
- :func:`load_minari_demos` reads a Minari dataset: per-step ``infos["positive"]`` (bool,
  constant over the episode) and ``infos["progress"]`` (float) are used when present; without
  ``positive`` an episode is positive iff any reward > 0. ``observation_fn`` maps an episode's raw
  observations (an array, or a dict such as {"state": (T+1, 24), "image": (T+1, 128, 128, 3)}) to
  the (T+1, obs_dim) float array the agent sees.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

ObservationFn = Callable[[Any], np.ndarray]


@dataclass
class DemoEpisode:
    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    terminations: np.ndarray
    truncations: np.ndarray
    positive: bool
    progress: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.observations = np.asarray(self.observations, dtype=np.float32)
        self.actions = np.asarray(self.actions, dtype=np.float32)
        self.rewards = np.asarray(self.rewards, dtype=np.float32).reshape(-1)
        self.terminations = np.asarray(self.terminations, dtype=bool).reshape(-1)
        self.truncations = np.asarray(self.truncations, dtype=bool).reshape(-1)
        self.positive = bool(self.positive)
        if self.actions.ndim == 1:
            self.actions = self.actions[:, None]
        t = self.actions.shape[0]
        if self.observations.ndim != 2 or self.observations.shape[0] != t + 1:
            raise ValueError(
                f"demo observations must have shape (T+1, obs_dim) = ({t + 1}, d); "
                f"got {self.observations.shape} with {t} actions"
            )
        for name in ("rewards", "terminations", "truncations"):
            if getattr(self, name).shape != (t,):
                raise ValueError(
                    f"demo {name} must have shape ({t},), got {getattr(self, name).shape}"
                )
        if t == 0:
            raise ValueError("a demo episode needs at least one step")
        if self.progress is not None:
            self.progress = np.asarray(self.progress, dtype=np.float32).reshape(-1)
            if self.progress.shape != (t,):
                raise ValueError(f"demo progress must have shape ({t},)")
            if not np.all((self.progress >= 0.0) & (self.progress <= 1.0)):  # NaN fails too
                raise ValueError("demo progress must lie in [0, 1] (the fraction of the episode)")
        for name in ("observations", "actions", "rewards"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"demo {name} contain NaN or infinite values")

    @property
    def length(self) -> int:
        return int(self.actions.shape[0])

    def chi(self) -> np.ndarray:
        """Progress target per step: ``(t + 1) / T`` for positive episodes, 0 for negative."""
        if self.progress is not None:
            return self.progress
        if not self.positive:
            return np.zeros(self.length, dtype=np.float32)
        return positive_progress(self.length)


def positive_progress(length: int) -> np.ndarray:
    """chi of a successful episode of ``length`` steps: ``(t + 1) / T``, float32."""
    return np.arange(1, length + 1, dtype=np.float32) / np.float32(length)


def check_demos(demos: Sequence[DemoEpisode], obs_dim: int, act_dim: int) -> None:
    """Raise ``ValueError`` if any episode's shapes do not match the env's spaces."""
    for i, ep in enumerate(demos):
        if not isinstance(ep, DemoEpisode):
            raise TypeError(f"demo {i} is a {type(ep).__name__}, expected DemoEpisode")
        if ep.observations.shape[1] != obs_dim:
            raise ValueError(
                f"demo {i}: observation dim {ep.observations.shape[1]} != env's {obs_dim}"
            )
        if ep.actions.shape[1] != act_dim:
            raise ValueError(f"demo {i}: action dim {ep.actions.shape[1]} != env's {act_dim}")


def _info_array(infos: Any, key: str, t: int) -> np.ndarray | None:
    if not isinstance(infos, dict) or key not in infos:
        return None
    arr = np.asarray(infos[key]).reshape(-1)
    if arr.shape[0] == t + 1:  # Minari stores the reset info first; step t's info is [t + 1]
        arr = arr[1:]
    if arr.shape[0] != t:
        raise ValueError(f"infos[{key!r}] has {arr.shape[0]} entries for an episode of {t} steps")
    return arr


def _per_step(values: Any, t: int, name: str) -> np.ndarray:
    """(t, k) float32 of an episode's per-step ``values``; their count is checked first."""
    arr = np.asarray(values, dtype=np.float32)
    if len(arr) != t:
        raise ValueError(f"the episode has {t} rewards but {len(arr)} {name}")
    return arr.reshape(t, -1)


def episode_from_minari(episode: Any, observation_fn: ObservationFn | None = None) -> DemoEpisode:
    """Convert one ``minari.EpisodeData`` to a :class:`DemoEpisode`."""
    raw = episode.observations
    if observation_fn is not None:
        obs = np.asarray(observation_fn(raw), dtype=np.float32)
    elif isinstance(raw, dict):
        raise ValueError(
            f"episode {getattr(episode, 'id', '?')} has dict observations with keys "
            f"{sorted(raw)}; pass observation_fn to map them to a flat (T+1, obs_dim) array"
        )
    else:
        obs = np.asarray(raw, dtype=np.float32).reshape(len(raw), -1)
    rewards = np.asarray(episode.rewards, dtype=np.float32)
    t = rewards.shape[0]
    positive_arr = _info_array(episode.infos, "positive", t)
    positive = bool(positive_arr.any()) if positive_arr is not None else bool((rewards > 0).any())
    progress = _info_array(episode.infos, "progress", t)
    return DemoEpisode(
        observations=obs,
        actions=_per_step(episode.actions, t, "actions"),
        rewards=rewards,
        terminations=np.asarray(episode.terminations),
        truncations=np.asarray(episode.truncations),
        positive=positive,
        progress=None if progress is None or not positive else progress.astype(np.float32),
    )


def load_minari_demos(
    dataset_or_path: Any, observation_fn: ObservationFn | None = None
) -> list[DemoEpisode]:
    """Load every episode of a Minari dataset (an object, a local dataset id, or a path)."""
    try:
        import minari
    except ImportError as exc:  # pragma: no cover - depends on the extra
        raise ImportError(
            "loading Minari demos needs the extra: pip install 'edriad_agent[minari]'"
        ) from exc
    dataset = dataset_or_path
    if not isinstance(dataset_or_path, str | os.PathLike):
        return [episode_from_minari(ep, observation_fn) for ep in dataset.iterate_episodes()]
    path = os.fspath(dataset_or_path)
    try:
        if os.path.isdir(path):
            data = os.path.join(path, "data")
            dataset = minari.MinariDataset(data if os.path.isdir(data) else path)
        else:
            dataset = minari.load_dataset(path)
        episodes = list(dataset.iterate_episodes())
    except FileNotFoundError:
        raise
    except Exception as e:  # Minari's own checks are bare asserts and h5py errors
        detail = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
        raise ValueError(f"{path} is not a readable Minari dataset ({detail})") from e
    return [episode_from_minari(ep, observation_fn) for ep in episodes]
