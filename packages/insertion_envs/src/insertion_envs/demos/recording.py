"""Recording demonstrations to Minari datasets, and loading them back.

The contract other packages read (one Minari dataset per collection), per episode of T steps:

* ``observations``: ``{"state": (T+1, 24) float64, "image": (T+1, 128, 128, 3) uint8}``;
* ``actions`` (T, 7); ``rewards``, ``terminations``, ``truncations`` (T,), the env's;
* ``infos``: arrays aligned with the observations (length T+1, the first from reset):
  ``inserted`` (bool, ground truth for that observation), ``positive`` (bool, the episode's
  label, constant), ``progress`` (i / T for observation i of a positive episode, 0 for a
  negative one), ``socket_pose`` with ``pan`` and ``tilt`` (rad), ``insertion_depth`` (m).

The label is the ground truth: an episode is positive when its last observation is inserted.
An intended positive that fails is **dropped** (the collection retries with a new episode),
and so is an intended negative that inserts (the negative strategies are guarded so that it
cannot happen); the episode metadata keeps the strategy name and the intended label.

Images: Minari 0.5.4 stores HDF5 (its arrow format needs pyarrow, not a dependency here) and
offers JPEG encoding of image spaces, which is lossy. The default here is lossless instead:
each episode's image dataset is created gzip-compressed (one chunk per frame) before Minari
appends the frames to it, so readers (``minari.load_dataset``, h5py) decompress transparently.
``image_compression="jpeg"`` selects Minari's JPEG, ``"none"`` raw arrays.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import gymnasium as gym
import h5py
import minari
import numpy as np
from minari.data_collector import EpisodeBuffer
from minari.dataset.minari_storage import MinariStorage

ImageCompression = Literal["gzip", "jpeg", "none"]
MAIN_FILE = "main_data.hdf5"
#: Keys every recorded episode's infos hold (checked by :func:`load_demos`).
INFO_KEYS = ("inserted", "positive", "progress", "socket_pose")


class DemoDatasetError(RuntimeError):
    """A demonstration dataset that is missing, truncated, corrupt or not in the contract."""


@dataclass
class _Episode:
    observations: list[dict[str, np.ndarray]] = field(default_factory=list)
    infos: list[dict[str, Any]] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    terminations: list[bool] = field(default_factory=list)
    truncations: list[bool] = field(default_factory=list)


def dataset_data_path(location: str | os.PathLike) -> Path:
    """The folder holding ``metadata.json``: ``location/data`` (Minari's layout), or
    ``location`` itself if it is already that folder."""
    location = Path(location)
    return location if (location / "metadata.json").exists() else location / "data"


def dataset_size_bytes(location: str | os.PathLike) -> int:
    """Bytes on disk of a dataset folder (all files under it)."""
    return sum(p.stat().st_size for p in Path(location).rglob("*") if p.is_file())


def new_dataset_folder(out: str | os.PathLike | None, dataset_id: str = "edriad/demos-v0") -> Path:
    """Where a new dataset goes (``out``, else Minari's folder for ``dataset_id``); raises
    ``FileExistsError`` where that folder holds anything, which is never written over."""
    # Minari resolves relative paths against its own folder: resolved here, against ours
    root = Path(minari.storage.get_dataset_path(dataset_id) if out is None else out).resolve()
    if root.exists() and any(root.iterdir()):
        raise FileExistsError(f"dataset folder {root} exists and is not empty")
    return root


class DemoRecorder:
    """Writes episodes one at a time into a new Minari dataset (so an interrupted collection
    keeps what it has). ``begin`` after ``env.reset``, ``step`` after each ``env.step``, then
    ``finish`` (keep, labelled from the ground truth) or ``discard``.

    Args:
        env: the (wrapped) env the demos come from; its spec and spaces go in the metadata.
        out: dataset folder (created; must not exist). Default: Minari's local folder for
            ``dataset_id`` (``$MINARI_DATASETS_PATH``), so ``minari.load_dataset`` finds it.
        dataset_id: the Minari id, ``namespace/name-vN`` style.
        image_compression: ``"gzip"`` (lossless, default), ``"jpeg"`` (Minari's) or ``"none"``.
        description: free text stored in the metadata.
    """

    def __init__(
        self,
        env: gym.Env,
        out: str | os.PathLike | None = None,
        dataset_id: str = "edriad/demos-v0",
        image_compression: ImageCompression = "gzip",
        description: str = "EDRIAD insertion demonstrations (insertion_envs.demos)",
    ):
        if image_compression not in ("gzip", "jpeg", "none"):
            raise ValueError(f"image_compression must be gzip, jpeg or none: {image_compression}")
        root = new_dataset_folder(out, dataset_id)
        root.mkdir(parents=True, exist_ok=True)
        self.root, self.dataset_id = root, dataset_id
        self.compression = image_compression
        self.storage = MinariStorage.new(
            root / "data",
            observation_space=env.observation_space,
            action_space=env.action_space,
            env_spec=env.spec,
            jpeg_encoding=image_compression == "jpeg",
        )
        self.storage.update_metadata(
            {
                "dataset_id": dataset_id,
                "minari_version": minari.__version__,
                "description": description,
                "algorithm_name": "insertion_envs.demos",
                "image_compression": image_compression,
            }
        )
        self.has_image = "image" in getattr(env.observation_space, "spaces", {})
        self.episodes_written = 0
        self._episode: _Episode | None = None

    # recording ------------------------------------------------------------------------------

    @property
    def recording(self) -> bool:
        return self._episode is not None

    def begin(self, observation: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        """Start an episode from the reset observation and info."""
        self._episode = _Episode(observations=[_copy_obs(observation)], infos=[_info(info)])

    def step(self, action, observation, reward, terminated, truncated, info) -> None:
        ep = self._episode
        if ep is None:
            raise RuntimeError("step() before begin()")
        ep.actions.append(np.asarray(action, dtype=np.float32))
        ep.observations.append(_copy_obs(observation))
        ep.infos.append(_info(info))
        ep.rewards.append(float(reward))
        ep.terminations.append(bool(terminated))
        ep.truncations.append(bool(truncated))

    def discard(self) -> None:
        self._episode = None

    def finish(self, intended_positive: bool | None = None, **metadata: Any) -> bool | None:
        """Write the episode if its ground truth matches ``intended_positive`` (any label when
        None). Returns the label written, or None when dropped (or empty)."""
        ep, self._episode = self._episode, None
        if ep is None or not ep.actions:
            return None
        positive = bool(ep.infos[-1]["inserted"])
        if intended_positive is not None and positive != intended_positive:
            return None
        if not positive and any(i["inserted"] for i in ep.infos):
            return None  # touched inserted then came out: neither a clean positive nor negative
        if not ep.truncations[-1] and not ep.terminations[-1]:
            ep.truncations[-1] = True  # stopped by the user: a truncation, not a termination
        self._write(ep, positive, metadata)
        return positive

    def _write(self, ep: _Episode, positive: bool, metadata: dict[str, Any]) -> None:
        n_obs = len(ep.observations)
        steps = n_obs - 1
        progress = np.arange(n_obs) / steps if positive else np.zeros(n_obs)
        observations = {
            key: np.stack([o[key] for o in ep.observations]) for key in ep.observations[0]
        }
        infos = {
            "inserted": np.array([i["inserted"] for i in ep.infos], dtype=bool),
            "positive": np.full(n_obs, positive, dtype=bool),
            "progress": progress.astype(np.float64),
            "insertion_depth": np.array([i["insertion_depth"] for i in ep.infos]),
            "socket_pose": {
                "pan": np.array([i["pan"] for i in ep.infos]),
                "tilt": np.array([i["tilt"] for i in ep.infos]),
            },
        }
        episode_id = self.episodes_written
        if self.compression == "gzip" and "image" in observations:
            self._prepare_compressed_images(episode_id, observations["image"].shape[1:])
        buffer = EpisodeBuffer(
            id=episode_id,
            observations=observations,
            actions=np.stack(ep.actions),
            rewards=list(ep.rewards),
            terminations=list(ep.terminations),
            truncations=list(ep.truncations),
            infos=infos,
        )
        self.storage.update_episodes([buffer])
        meta = {"positive": positive, "total_steps": steps, **metadata}
        self.storage.update_episode_metadata([meta], [episode_id])
        self.episodes_written += 1

    def _prepare_compressed_images(self, episode_id: int, frame_shape: tuple[int, ...]) -> None:
        """Create the episode's image dataset gzip-compressed and empty; Minari then appends
        the frames into it (its path for episodes written in several parts)."""
        with h5py.File(self.storage.data_path / MAIN_FILE, "a", track_order=True) as file:
            group = file.require_group(f"episode_{episode_id}").require_group("observations")
            group.create_dataset(
                "image",
                shape=(0, *frame_shape),
                maxshape=(None, *frame_shape),
                dtype=np.uint8,
                chunks=(1, *frame_shape),
                compression="gzip",
                compression_opts=4,
            )

    def close(self) -> minari.MinariDataset:
        """The dataset written so far (an unfinished episode is dropped)."""
        self._episode = None
        return minari.MinariDataset(self.storage.data_path)


def _copy_obs(observation: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {key: np.array(value, copy=True) for key, value in observation.items()}


def _info(info: dict[str, Any]) -> dict[str, Any]:
    pose = info["socket_pose"]
    return {
        "inserted": bool(info.get("inserted", info["is_success"])),
        "insertion_depth": float(info.get("insertion_depth", np.nan)),
        "pan": float(pose["pan"]),
        "tilt": float(pose["tilt"]),
    }


# loading ------------------------------------------------------------------------------------


def load_demos(dataset: str | os.PathLike, check_episodes: bool = True) -> minari.MinariDataset:
    """Open a demonstration dataset by folder (as written by ``collect --out``, or its ``data``
    folder) or by Minari id (looked up under ``$MINARI_DATASETS_PATH``).

    Args:
        dataset: folder or id.
        check_episodes: also read every episode's infos, so a damaged file fails here rather
            than in the middle of training.

    Raises:
        DemoDatasetError: the dataset is missing, its metadata or HDF5 file is truncated or
            corrupt, or its episodes lack the contract's infos.
    """
    location = Path(dataset)
    if not location.exists():
        by_id = Path(minari.storage.get_dataset_path(str(dataset)))
        if not by_id.exists():
            raise DemoDatasetError(
                f"no demonstration dataset at {location} (not a folder, nor a Minari id under "
                f"{by_id.parent})"
            )
        location = by_id
    data = dataset_data_path(location)
    meta_file = data / "metadata.json"
    if not meta_file.is_file():
        raise DemoDatasetError(f"{location} is not a Minari dataset: no {meta_file}")
    try:
        metadata = json.loads(meta_file.read_text())
    except (OSError, ValueError) as err:
        raise DemoDatasetError(f"corrupt dataset metadata {meta_file}: {err}") from err
    main = data / MAIN_FILE
    try:
        with h5py.File(main, "r") as file:
            n_file = sum(1 for key in file if key.startswith("episode_"))
    except OSError as err:
        raise DemoDatasetError(
            f"cannot read {main} (truncated or corrupt HDF5 file?): {err}"
        ) from err
    expected = int(metadata.get("total_episodes", n_file))
    if n_file != expected:
        raise DemoDatasetError(f"{main} holds {n_file} episodes, its metadata says {expected}")
    try:
        demos = minari.MinariDataset(data)
        if check_episodes:
            for episode in demos.iterate_episodes():
                missing = [k for k in INFO_KEYS if k not in episode.infos]
                if missing:
                    raise DemoDatasetError(f"episode {episode.id} of {data} lacks infos {missing}")
    except DemoDatasetError:
        raise
    except Exception as err:  # h5py and Minari raise many kinds on damaged data
        raise DemoDatasetError(f"damaged dataset {data}: {type(err).__name__}: {err}") from err
    return demos


def episode_labels(demos: minari.MinariDataset) -> np.ndarray:
    """Positive (True) / negative label of each episode, from the per-step infos."""
    return np.array([bool(ep.infos["positive"][0]) for ep in demos.iterate_episodes()])


def collect_demos(*args, **kwargs) -> minari.MinariDataset:
    """Collect scripted demonstrations; see :func:`insertion_envs.demos.collect.collect_demos`."""
    from insertion_envs.demos.collect import collect_demos as _collect

    return _collect(*args, **kwargs)
