"""Labelled image sequences: loaders for Minari demo datasets and image folders, episode split.

Two sources, one in-memory form (``LabelledImages``):

- A Minari dataset (id in ``MINARI_DATASETS_PATH`` or a path to the dataset folder): each episode's
  ``observations["image"]`` (T+1, H, W, 3) uint8 and ``infos["inserted"]`` (T+1,) bool, the label of
  each observation's image; ``infos["socket_pose"]["pan"]`` is read when present, and so is the
  episode metadata's ``strategy`` (the demonstrator's failure mode or way of teaching). Needs the
  ``[minari]`` extra.
- A folder for a real robot: ``images/*.png`` (RGB, any name) plus ``labels.csv`` with header
  ``file,episode,inserted`` (``file`` relative to ``images/``, ``episode`` an integer id that groups
  the images of one sequence, ``inserted`` 0/1 or true/false) and optionally a ``pan`` column.

Validation holds out whole episodes (consecutive images are near duplicates, so a per-image split
would leak), stratified so that both episodes with and without insertion are held out; where the
episodes have strategies, none is held out whole (a classifier never shown a failure mode in
training cannot learn to refuse it).
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np


class DataError(ValueError):
    """The data could not be read or is not usable for training."""


@dataclass
class LabelledImages:
    """Images with per-image insertion labels and episode ids (and optionally pan)."""

    images: np.ndarray
    """(N, H, W, 3) uint8 RGB."""
    inserted: np.ndarray
    """(N,) bool ground-truth label of each image."""
    episodes: np.ndarray
    """(N,) int64 episode id of each image."""
    pan: np.ndarray | None = None
    """(N,) float32 socket pan angle, where the source has it."""
    source: str = ""
    offset: np.ndarray | None = None
    """(N, 2) float32 offset of the plug from the hole's axis (m), NaN where it is not known;
    the target of the (optional) offset loss. The caller fills it (the task knows how)."""
    strategy: np.ndarray | None = None
    """(N,) str: the strategy of each image's episode (a Minari episode's ``strategy``
    metadata), where the source records it; the split keeps each one in training."""

    def __post_init__(self) -> None:
        n = len(self.images)
        if self.images.ndim != 4 or self.images.shape[-1] != 3 or self.images.dtype != np.uint8:
            raise DataError(
                f"images must be (N, H, W, 3) uint8, got {self.images.shape} {self.images.dtype}"
            )
        if len(self.inserted) != n or len(self.episodes) != n:
            raise DataError("images, inserted and episodes must have the same length")
        if self.pan is not None and len(self.pan) != n:
            raise DataError("pan must have one entry per image")
        if self.offset is not None and (self.offset.ndim != 2 or len(self.offset) != n):
            raise DataError(f"offset must be (N, k) with N = {n} images, got {self.offset.shape}")
        if self.strategy is not None and len(self.strategy) != n:
            raise DataError("strategy must have one entry per image")

    def __len__(self) -> int:
        return len(self.images)

    @property
    def episode_ids(self) -> np.ndarray:
        return np.unique(self.episodes)

    def select_episodes(self, ids) -> LabelledImages:
        mask = np.isin(self.episodes, np.asarray(list(ids)))
        return LabelledImages(
            self.images[mask],
            self.inserted[mask],
            self.episodes[mask],
            None if self.pan is None else self.pan[mask],
            self.source,
            None if self.offset is None else self.offset[mask],
            None if self.strategy is None else self.strategy[mask],
        )


def _resolve_minari_path(data: str) -> Path | None:
    """A dataset folder (the one holding ``data/``), its ``data/`` folder, or None for an id."""
    p = Path(data).expanduser()
    if (p / "data" / "metadata.json").is_file():
        return p / "data"
    if (p / "metadata.json").is_file():
        return p
    return None


def load_minari(data: str) -> LabelledImages:
    """Read images and ``inserted`` labels (and pan, if present) from a Minari dataset."""
    try:
        import minari
        from minari import MinariDataset
    except ImportError as e:  # pragma: no cover - depends on the install
        raise DataError(
            "reading Minari datasets needs the extra: pip install 'reward_vision[minari]'"
        ) from e
    path = _resolve_minari_path(data)
    try:
        ds = MinariDataset(path) if path is not None else minari.load_dataset(data)
    except (FileNotFoundError, ValueError, KeyError) as e:
        root = os.environ.get("MINARI_DATASETS_PATH", "~/.minari/datasets")
        raise DataError(f"no Minari dataset {data!r} (path, or id under {root}): {e}") from e
    images, inserted, episodes, pans, strategies = [], [], [], [], []
    have_pan = True
    metadata = {int(m["id"]): m for m in ds.storage.get_episode_metadata(ds.episode_indices)}
    for ep in ds.iterate_episodes():
        obs = ep.observations
        if not isinstance(obs, dict) or "image" not in obs:
            raise DataError(f"episode {ep.id}: observations have no 'image' entry")
        img = np.asarray(obs["image"])
        infos = ep.infos or {}
        if "inserted" not in infos:
            raise DataError(f"episode {ep.id}: infos have no per-step 'inserted' label")
        lab = np.asarray(infos["inserted"]).astype(bool).reshape(-1)
        if len(lab) != len(img):
            raise DataError(f"episode {ep.id}: {len(lab)} 'inserted' labels for {len(img)} images")
        pose = infos.get("socket_pose")
        if isinstance(pose, dict) and "pan" in pose and len(pose["pan"]) == len(img):
            pans.append(np.asarray(pose["pan"], np.float32).reshape(-1))
        else:
            have_pan = False
        if img.dtype != np.uint8:
            # a cast would turn images in [0, 1] black, silently
            raise DataError(f"episode {ep.id}: images are {img.dtype}, expected uint8 RGB")
        if images and img.shape[1:] != images[0].shape[1:]:
            raise DataError(
                f"episode {ep.id}: images are {img.shape[1:]}, the first episode's "
                f"{images[0].shape[1:]}"
            )
        images.append(img)
        inserted.append(lab)
        episodes.append(np.full(len(img), ep.id, np.int64))
        strategies.append(metadata.get(int(ep.id), {}).get("strategy"))
    if not images:
        raise DataError(f"Minari dataset {data!r} has no episodes")
    have_strategy = all(isinstance(k, str) for k in strategies)
    return LabelledImages(
        np.concatenate(images),
        np.concatenate(inserted),
        np.concatenate(episodes),
        np.concatenate(pans) if have_pan else None,
        source=f"minari:{data}",
        strategy=np.repeat(strategies, [len(i) for i in images]) if have_strategy else None,
    )


def _parse_bool(v: str) -> bool:
    s = v.strip().lower()
    if s in ("1", "true", "yes", "y", "t"):
        return True
    if s in ("0", "false", "no", "n", "f", ""):
        return False
    raise DataError(f"cannot read {v!r} as an inserted flag (use 0/1 or true/false)")


def load_folder(root: str | Path) -> LabelledImages:
    """Read ``images/*.png`` and ``labels.csv`` (columns ``file,episode,inserted[,pan]``)."""
    root = Path(root)
    labels_path = root / "labels.csv"
    if not labels_path.is_file():
        raise DataError(f"{labels_path} not found (expected images/ and labels.csv)")
    with open(labels_path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise DataError(f"{labels_path} has no rows")
    missing = {"file", "episode", "inserted"} - set(rows[0])
    if missing:
        raise DataError(f"{labels_path} lacks columns {sorted(missing)}")
    have_pan = "pan" in rows[0]
    images, inserted, episodes, pans = [], [], [], []
    for r in rows:
        path = root / "images" / r["file"]
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise DataError(f"cannot read image {path}")
        img = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        if images and img.shape != images[0].shape:
            raise DataError(f"{path} is {img.shape}, the first image is {images[0].shape}")
        images.append(img)
        try:
            inserted.append(_parse_bool(r["inserted"]))
            episodes.append(int(r["episode"]))
            if have_pan:
                pans.append(float(r["pan"]))
        except (DataError, TypeError, ValueError) as e:
            raise DataError(f"{labels_path}, the row of {r['file']}: {e}") from None
    return LabelledImages(
        np.stack(images),
        np.array(inserted, bool),
        np.array(episodes, np.int64),
        np.array(pans, np.float32) if have_pan else None,
        source=f"folder:{root}",
    )


def load_data(data: str, kind: str = "auto") -> LabelledImages:
    """Load a Minari dataset (id or path) or an image folder; ``kind`` is auto/minari/folder."""
    if kind == "folder" or (kind == "auto" and (Path(data) / "labels.csv").is_file()):
        return load_folder(data)
    if kind in ("auto", "minari"):
        return load_minari(data)
    raise DataError(f"unknown data kind {kind!r} (auto, minari, folder)")


def split_episodes(
    data: LabelledImages, val_fraction: float = 0.2, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Episode ids (train, validation): whole episodes held out, stratified by whether the
    episode contains an inserted image; at least one episode of each present kind is held out.
    Where the data has strategies, a strategy held out whole swaps one of its episodes with a
    training episode of the same kind from a strategy that keeps others in training."""
    if not 0.0 < val_fraction < 1.0:
        raise DataError("val_fraction must be in (0, 1)")
    rng = np.random.default_rng(seed)
    ids = data.episode_ids
    has_pos = np.array([data.inserted[data.episodes == e].any() for e in ids])
    train, val = [], []
    for group in (ids[has_pos], ids[~has_pos]):
        group = rng.permutation(group)
        if len(group) == 0:
            continue
        n_val = max(1, int(round(val_fraction * len(group)))) if len(group) > 1 else 0
        val += group[:n_val].tolist()
        train += group[n_val:].tolist()
    if not train or not val:
        raise DataError(f"need at least 2 episodes to hold some out, got {len(ids)}")
    if data.strategy is not None:
        strategy = {int(e): str(data.strategy[np.argmax(data.episodes == e)]) for e in ids}
        kind = {int(e): bool(p) for e, p in zip(ids, has_pos, strict=True)}
        train, val = _keep_each_strategy_in_training(train, val, strategy, kind, rng)
    return np.sort(np.array(train, np.int64)), np.sort(np.array(val, np.int64))


def _keep_each_strategy_in_training(
    train: list[int], val: list[int], strategy: dict, kind: dict, rng: np.random.Generator
) -> tuple[list[int], list[int]]:
    """Swap an episode of each strategy held out whole with a training episode of the same kind
    whose strategy keeps another in training (none such: that strategy stays held out)."""
    train, val = list(train), list(val)
    for name in sorted({strategy[e] for e in val}):
        if any(strategy[e] == name for e in train):
            continue
        held = sorted(e for e in val if strategy[e] == name)
        episode = held[int(rng.integers(len(held)))]
        counts = {s: sum(strategy[e] == s for e in train) for s in set(strategy.values())}
        spare = sorted(e for e in train if kind[e] == kind[episode] and counts[strategy[e]] >= 2)
        if not spare:
            continue
        swap = spare[int(rng.integers(len(spare)))]
        train[train.index(swap)], val[val.index(episode)] = episode, swap
    return train, val
