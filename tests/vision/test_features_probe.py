"""The paper's claim that detector features can serve as control features.

A linear probe from model 1's 8 features recovers the socket's pan angle on held-out images much
better than chance. Measured on the synthetic square-socket env (``reward_vision.synthetic``), not
on the insertion envs: there the socket's pan moves it horizontally in the wrist-camera image, as
the pan-tilt unit does in the paper's scene. The held-out images are reset frames (arm at its start
pose, so the image position of the socket is set by pan and tilt) of episodes never seen in
training. Chance is R^2 = 0 (predicting the training mean).

Note: on this simple scene features of an untrained network of the same architecture also carry
pan linearly (R^2 about 0.6 measured once); the probe checks that training keeps that information
in the 8 features the agent gets, not that the losses create it.
"""

import numpy as np
import pytest
import torch

from reward_vision import LabelledImages, RewardEnsemble, TrainConfig, linear_probe, train_ensemble
from reward_vision.synthetic import SquareSocketEnv, scripted_episodes


def reset_images(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    env = SquareSocketEnv()
    images, pans = [], []
    for i in range(n):
        obs, info = env.reset(seed=seed + i)
        images.append(obs["image"])
        pans.append(info["socket_pose"]["pan"])
    return np.stack(images), np.array(pans)


def episodes_data(n: int, seed: int, steps: int) -> LabelledImages:
    eps = scripted_episodes(n, n, seed=seed, steps=steps)
    return LabelledImages(
        np.concatenate([e["image"] for e in eps]),
        np.concatenate([e["inserted"] for e in eps]),
        np.concatenate([np.full(len(e["image"]), i) for i, e in enumerate(eps)]),
    )


def probe(ens: RewardEnsemble) -> dict:
    images, pans = reset_images(300, seed=50_000)
    train = np.arange(300) < 200
    return linear_probe(ens.features(images), pans, train)


#: Classifier seeds of the probe. One small model's R^2 depends much on its seed: 0.14-0.78
#: over seeds 0-9 (mean 0.50), so that a single seed's pass depended on the CPU's rounding
#: (seed 0 gave above 0.4 on one machine, 0.21 on another). The mean over 5 seeds is steady.
PROBE_SEEDS = (0, 1, 2, 3, 4)


@pytest.fixture(scope="module")
def small_models():
    torch.set_num_threads(1)
    data = episodes_data(8, seed=5, steps=20)
    configs = [TrainConfig(steps=400, batch_size=32, seeds=(seed,)) for seed in PROBE_SEEDS]
    return [train_ensemble(data, config, progress=False)[0] for config in configs]


def test_linear_probe_recovers_pan(small_models):
    results = [probe(ens) for ens in small_models]
    assert all(r["n_test"] == 100 for r in results)
    assert np.mean([r["r2"] for r in results]) > 0.3  # chance: 0
    assert np.mean([r["rmse"] / r["chance_rmse"] for r in results]) < 0.85


def test_linear_probe_known_answer():
    rng = np.random.default_rng(0)
    f = rng.normal(size=(200, 8))
    target = f @ np.arange(8) + 3.0
    r = linear_probe(f, target, np.arange(200) < 150)
    assert r["r2"] == pytest.approx(1.0, abs=1e-6)
    r = linear_probe(f, rng.normal(size=200), np.arange(200) < 150)
    assert r["r2"] < 0.1


@pytest.mark.slow
def test_synthetic_accuracy_and_probe_with_default_training():
    """Default training on 25 + 25 synthetic demos: the issue's accuracy bar, on synthetic data."""
    data = episodes_data(25, seed=0, steps=30)
    ens, report = train_ensemble(data, TrainConfig(), progress=False)
    e = report.val_metrics["ensemble"]
    assert e["accuracy"] >= 0.99 and e["false_positive_rate"] <= 0.005
    assert probe(ens)["r2"] > 0.4
