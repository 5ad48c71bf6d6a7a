"""Training the classifiers of the ensemble from labelled image sequences.

One run, top to bottom (``train_ensemble``): split episodes into train / held-out validation; for
each seed, build a fresh ``InsertionClassifier`` and take ``steps`` Adam steps on batches of clean
images x and their noisy copies nu(x) (one forward of both), minimising ``losses.total_loss``; then
wrap the models in a ``RewardEnsemble`` and (optionally) save it with the settings in config.json.

Choices the paper leaves open, made here and recorded in config.json:
- optimiser Adam, lr 1e-3, batch 64, 1000 steps per model (lr 3e-3 learnt the label faster
  but lost the socket position from the features: linear-probe R^2 0.00 against 0.63);
- batches are class-balanced (half inserted images) because inserted frames are a minority of a
  demo; set ``balanced=False`` for uniform sampling;
- both models see the same training episodes and differ by seed (initialisation, batch order and
  noise draws), so the held-out episodes are held out from both.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm.auto import tqdm

from .data import DataError, LabelledImages, split_episodes
from .ensemble import DEFAULT_THRESHOLD_LOGIT, RewardEnsemble
from .losses import LossWeights, total_loss
from .model import ArchitectureConfig, InsertionClassifier, images_to_tensor
from .noise import image_noise


@dataclass
class TrainConfig:
    """Settings of one ensemble training run."""

    steps: int = 1000
    """Optimiser steps per model."""
    batch_size: int = 64
    """Clean images per batch (the noisy copies double the forward batch)."""
    lr: float = 1e-3
    """Adam learning rate (not given by the paper)."""
    seeds: tuple[int, ...] = (0, 1)
    """One model per seed; the first model's features are the agent's."""
    val_fraction: float = 0.2
    """Fraction of episodes (of each kind) held out for validation."""
    split_seed: int = 0
    """Seed of the episode split."""
    balanced: bool = True
    """Sample half of each batch from inserted images."""
    threshold_logit: float = DEFAULT_THRESHOLD_LOGIT
    """Reward when every model's logit exceeds this (2.0 = p 0.88)."""
    loss: LossWeights = field(default_factory=LossWeights)
    """The paper's loss weights and soft targets."""
    offset_models: tuple[int, ...] | None = None
    """Indices (into ``seeds``) of the models whose loss has the offset term (when its weight
    is set); None: every model. The reward needs every model's vote, so a model left on the
    paper's loss guards the reward against what the term may open: on the random peg, with
    the term in both, the plug held above the socket block's corners was rewarded."""
    arch: ArchitectureConfig = field(default_factory=ArchitectureConfig)
    """The paper's architecture."""
    log_every: int = 50
    """Steps between progress-bar updates of the loss terms."""
    num_threads: int | None = 1
    """Torch threads while training (restored afterwards); None keeps torch's setting. One thread
    was 2-3x faster than two on this project's shared 2-core machine (145-200 ms against 380-520
    ms per step with other jobs running)."""

    def __post_init__(self) -> None:
        for name in ("steps", "batch_size"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if not self.lr > 0:
            raise ValueError(f"lr must be > 0, got {self.lr!r}")
        if not self.seeds:
            raise ValueError("seeds must name at least one model")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["seeds"] = list(self.seeds)
        d["offset_models"] = None if self.offset_models is None else list(self.offset_models)
        d["loss"] = self.loss.to_dict()
        d["arch"] = self.arch.to_dict()
        return d


@dataclass
class TrainReport:
    """What a run did: split, per-model loss history, timing."""

    train_episodes: list[int]
    val_episodes: list[int]
    history: list[list[dict[str, float]]]
    seconds: float
    images_per_second: float
    val_metrics: dict[str, Any] = field(default_factory=dict)


def _sampler(labels: np.ndarray, batch: int, balanced: bool, rng: np.random.Generator):
    pos, neg = np.flatnonzero(labels), np.flatnonzero(~labels)
    if balanced and len(pos) and len(neg):
        half = batch // 2
        while True:
            yield np.concatenate([rng.choice(pos, half), rng.choice(neg, batch - half)])
    else:
        while True:
            yield rng.integers(0, len(labels), batch)


def train_model(
    images: torch.Tensor,
    labels: np.ndarray,
    config: TrainConfig,
    seed: int,
    progress: bool = True,
    desc: str = "model",
    offsets: np.ndarray | None = None,
) -> tuple[InsertionClassifier, list[dict[str, float]]]:
    """Train one classifier on (N, H, W, 3) uint8 images with boolean labels (and, for the
    offset term, (N, 2) offsets, NaN where unknown)."""
    if config.loss.offset and not config.arch.offset_outputs:
        raise ValueError("the offset term needs a classifier with an offset head (offset_outputs)")
    if config.loss.offset and offsets is None:
        raise DataError("the offset term's weight is set, but the data have no offsets")
    offsets_t = None if offsets is None else torch.from_numpy(np.asarray(offsets, np.float32))
    torch.manual_seed(seed)
    model = InsertionClassifier(config.arch).to(memory_format=torch.channels_last)
    opt = torch.optim.Adam(model.parameters(), lr=config.lr)
    gen = torch.Generator().manual_seed(seed)
    batches = _sampler(labels, config.batch_size, config.balanced, np.random.default_rng(seed))
    labels_t = torch.from_numpy(labels)
    history: list[dict[str, float]] = []
    bar = tqdm(range(config.steps), desc=desc, disable=not progress, leave=False)
    model.train()
    for step in bar:
        idx = torch.from_numpy(next(batches))
        x = images_to_tensor(images[idx])
        xn = image_noise(x, gen)
        f_all, logits_all = model(torch.cat([x, xn]))
        b = len(idx)
        offset = None if offsets_t is None else offsets_t[idx]
        loss, terms = total_loss(
            model, logits_all[:b], labels_t[idx], f_all[:b], f_all[b:], config.loss, offset
        )
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if step % config.log_every == 0 or step == config.steps - 1:
            terms["total"] = float(loss.detach())
            terms["step"] = step
            history.append(terms)
            bar.set_postfix(loss=f"{terms['total']:.3f}", ce=f"{terms['ce']:.3f}")
    model.eval()
    return model, history


def train_ensemble(
    data: LabelledImages,
    config: TrainConfig | None = None,
    out_dir: str | Path | None = None,
    progress: bool = True,
) -> tuple[RewardEnsemble, TrainReport]:
    """Train one model per seed on the training episodes; save to ``out_dir`` if given."""
    from .evaluation import evaluate  # local: evaluation imports the ensemble

    config = config or TrainConfig()
    s = config.arch.image_size
    if data.images.shape[1:] != (s, s, 3):
        raise DataError(f"images are {data.images.shape[1:]}, the model expects ({s}, {s}, 3)")
    train_ids, val_ids = split_episodes(data, config.val_fraction, config.split_seed)
    train = data.select_episodes(train_ids)
    if not train.inserted.any() or train.inserted.all():
        raise DataError("training episodes need both inserted and not-inserted images")
    images = torch.from_numpy(train.images)
    prev_threads = torch.get_num_threads()
    if config.num_threads:
        torch.set_num_threads(config.num_threads)
    t0 = time.perf_counter()
    models, history = [], []
    try:
        for k, seed in enumerate(config.seeds):
            desc = f"model {k + 1}/{len(config.seeds)} (seed {seed})"
            model_config = config
            if config.offset_models is not None and k not in config.offset_models:
                model_config = replace(config, loss=replace(config.loss, offset=0.0))
            model, hist = train_model(
                images, train.inserted, model_config, seed, progress, desc, train.offset
            )
            models.append(model)
            history.append(hist)
    finally:
        torch.set_num_threads(prev_threads)
    seconds = time.perf_counter() - t0
    n_images = len(config.seeds) * config.steps * config.batch_size * 2
    ensemble = RewardEnsemble(models, config.threshold_logit)
    val_metrics = evaluate(ensemble, data.select_episodes(val_ids), perturbations=False)
    report = TrainReport(
        train_ids.tolist(), val_ids.tolist(), history, seconds, n_images / seconds, val_metrics
    )
    if out_dir is not None:
        ensemble.save(
            out_dir,
            {
                "training": config.to_dict(),
                "seeds": list(config.seeds),
                "data_source": data.source,
                "train_episodes": report.train_episodes,
                "val_episodes": report.val_episodes,
                "train_seconds": round(seconds, 2),
                "train_images_per_second": round(report.images_per_second, 1),
                "final_losses": [h[-1] for h in history],
                "val_metrics": _summary(val_metrics),
            },
        )
    return ensemble, report


def _summary(metrics: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in metrics.items() if k in ("ensemble", "models", "n_images")}
