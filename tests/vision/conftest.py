"""Shared fixtures for the reward_vision tests: tiny synthetic datasets and ensembles.

The fake env is ``reward_vision.synthetic.SquareSocketEnv``: a coloured square plug and a grey
socket drawn into a 128x128 image, "inserted" when the hand is within 2.5 px of the socket, the
socket's pan moving it horizontally. It has the insertion envs' Dict observation and info keys.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch

from reward_vision import TrainConfig, train_ensemble
from reward_vision.data import load_minari


def _need_minari():
    pytest.importorskip("minari")
    pytest.importorskip("h5py", reason="Minari's HDF5 storage needs reward_vision[minari]")


@pytest.fixture(scope="session")
def minari_root(tmp_path_factory):
    _need_minari()
    root = tmp_path_factory.mktemp("minari")
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    yield root
    if old is None:
        os.environ.pop("MINARI_DATASETS_PATH", None)
    else:
        os.environ["MINARI_DATASETS_PATH"] = old


@pytest.fixture(scope="session")
def tiny_dataset_id(minari_root):
    """4 positive + 4 negative scripted episodes of 12 steps, as a Minari dataset."""
    import warnings

    from reward_vision.synthetic import make_minari_dataset

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        make_minari_dataset("test/tiny-v0", 4, 4, seed=3, steps=12)
    return "test/tiny-v0"


@pytest.fixture(scope="session")
def tiny_data(tiny_dataset_id):
    return load_minari(tiny_dataset_id)


@pytest.fixture(scope="session")
def tiny_model_dir(tiny_data, tmp_path_factory):
    """An ensemble trained for a few steps only (for format and plumbing, not accuracy)."""
    out = tmp_path_factory.mktemp("model")
    torch.set_num_threads(1)
    train_ensemble(tiny_data, TrainConfig(steps=8, batch_size=8), out, progress=False)
    return out


@pytest.fixture
def images():
    rng = np.random.default_rng(0)
    return rng.integers(0, 256, (5, 128, 128, 3), dtype=np.uint8)
