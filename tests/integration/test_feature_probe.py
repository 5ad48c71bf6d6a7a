"""examples/feature_probe.py: linear probes of the socket pose from a run's demonstrations."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))

import feature_probe  # noqa: E402

pytest.importorskip("minari")
pytest.importorskip("h5py")


class _PanEncoder:
    """Stands in for a reward ensemble: feature 0 is the socket's pan, the rest noise."""

    def __init__(self, pans_by_image: dict[bytes, float]):
        self.pans = pans_by_image

    def features(self, images: np.ndarray) -> np.ndarray:
        rng = np.random.default_rng(0)
        pan = np.array([self.pans[img.tobytes()] for img in images])
        return np.c_[pan, rng.normal(size=(len(images), 7))]


@pytest.fixture
def dataset(tmp_path, monkeypatch):
    from reward_vision.synthetic import make_minari_dataset

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    make_minari_dataset("probe/tiny-v0", 4, 4, seed=1, steps=6)
    return os.fspath(tmp_path / "probe" / "tiny-v0")


def test_probe_finds_the_pose_in_features_that_carry_it(dataset):
    episodes = feature_probe.load_episodes(dataset)
    assert len(episodes) == 8 and episodes[0]["image"].shape[1:] == (128, 128, 3)
    pans = {
        img.tobytes(): p for ep in episodes for img, p in zip(ep["image"], ep["pan"], strict=True)
    }
    rows = feature_probe.probe(episodes, _PanEncoder(pans))
    by = {(r["frames"], r["target"], r["input"]): r for r in rows}
    assert by[("all", "pan", "visual features")]["r2"] > 0.99
    assert by[("first", "pan", "visual features")]["r2"] > 0.9
    assert "| all | pan | visual features | 1.00 |" in feature_probe.markdown(rows)


def test_too_few_episodes_is_an_error(tmp_path, monkeypatch):
    from reward_vision.synthetic import make_minari_dataset

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    make_minari_dataset("probe/two-v0", 1, 1, seed=1, steps=4)
    with pytest.raises(ValueError, match="2 episodes; a probe needs at least 4"):
        feature_probe.load_episodes(os.fspath(tmp_path / "probe" / "two-v0"))


class _OffsetEncoder:
    """Stands in for a reward ensemble: feature 0 is the tip's x offset (mm), the rest noise."""

    def features(self, images: np.ndarray) -> np.ndarray:
        rng = np.random.default_rng(0)
        return np.c_[1e3 * images[:, 0, 0, 0], rng.normal(size=(len(images), 7))]


def test_offset_probe_finds_an_offset_the_features_carry():
    rng = np.random.default_rng(0)
    episodes, tips = [], []
    for _ in range(6):
        tip = np.c_[rng.uniform(-0.005, 0.005, (20, 2)), rng.uniform(-0.002, 0.015, 20)]
        tip[-3:, 2] = 0.05  # far above the face: left out of the probe
        image = np.zeros((20, 1, 1, 1))
        image[:, 0, 0, 0] = tip[:, 0]
        episodes.append({"image": image, "state": rng.normal(size=(20, 24))})
        tips.append(tip)
    rows = feature_probe.offset_probe(episodes, _OffsetEncoder(), tips)
    by = {(r["target"], r["input"]): r for r in rows}
    assert by[("x", "visual features")]["r2"] > 0.99
    assert by[("y", "visual features")]["r2"] < 0.5
    assert by[("x", "joint state")]["n_train"] + by[("x", "joint state")]["n_test"] <= 6 * 17
    assert "| x offset | visual features | 1.00 |" in feature_probe.offset_markdown(rows)
    held_out = feature_probe.offset_probe(episodes, _OffsetEncoder(), tips, test_episodes=[5])
    near = (tips[5][:, 2] < 0.02) & (np.linalg.norm(tips[5][:, :2], axis=1) < 0.006)
    assert held_out[0]["n_test"] == int(near.sum()) and held_out[0]["r2"] > 0.99
