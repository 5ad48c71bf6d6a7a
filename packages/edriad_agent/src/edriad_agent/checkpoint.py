"""Checkpoints: one file with everything needed to continue a run exactly.

Contents: config, networks, targets, optimisers, replay, normaliser, step counters, metric
trackers, and the RNG states (agent numpy Generator, torch, the env's ``np_random``). Written to a
temporary file in the same folder, fsynced, then renamed over the old one: a run killed while
writing leaves the previous checkpoint intact.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

from edriad_agent.config import EDRIADConfig

FORMAT_VERSION = 1
CHECKPOINT_NAME = "checkpoint.pt"
#: Where a run keeps its policies along the way (``policy_<env steps>.pt``; ``Trainer``).
POLICY_DIR = "policies"


def save_checkpoint(path: str | os.PathLike, state: dict[str, Any]) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        torch.save({"format_version": FORMAT_VERSION, **state}, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if not path.exists():
        raise FileNotFoundError(f"no checkpoint at {path}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # pickle, zip and EOF errors alike: the file is not readable
        raise ValueError(f"{path} is not a readable checkpoint (corrupt or truncated?): {e}") from e
    if not isinstance(state, dict) or state.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path} is not an edriad_agent checkpoint (format {FORMAT_VERSION})")
    return state


def check_compatible(saved: EDRIADConfig, config: EDRIADConfig, path: Any = "") -> None:
    """Raise ``ValueError`` naming the differing fields if ``config`` cannot resume ``saved``."""
    diff = saved.differences(config)
    if diff:
        lines = ", ".join(f"{k}: checkpoint={a!r} vs given={b!r}" for k, a, b in
                          ((k, *v) for k, v in sorted(diff.items())))  # fmt: skip
        raise ValueError(f"checkpoint {path} was written with another config ({lines})")
