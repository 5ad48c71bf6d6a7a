"""Speed of reward_vision: wrapper overhead per env step, and training throughput.

Measured on the synthetic square-socket env (``reward_vision.synthetic``), CPU only, with an
untrained ensemble (speed does not depend on the weights). Writes
``benchmarks/results/vision_speed.json``:

- ``wrapper_overhead_ms``: mean wall time of the CNN part of a step (``RewardEnsemble.predict``
  plus the observation concatenation), i.e. wrapped step minus raw env step, for batch 1
  (``VisualRewardWrapper``) and for a vector env of ``--num-envs`` (``VisualRewardVectorWrapper``,
  per vector step and per sub-env step);
- ``train_images_per_second``: clean images per second through the training step (each also has a
  noisy copy, so the forward batch is twice that), at the default batch size 64.

    python benchmarks/vision_speed.py [--steps 200] [--train-steps 60] [--num-envs 8]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from reward_vision import (
    InsertionClassifier,
    RewardEnsemble,
    TrainConfig,
    VisualRewardVectorWrapper,
    VisualRewardWrapper,
)
from reward_vision.synthetic import SquareSocketEnv
from reward_vision.training import train_model

OUT = Path(__file__).resolve().parent / "results" / "vision_speed.json"


def _time_steps(env, actions, steps: int) -> float:
    env.reset(seed=0)
    for _ in range(5):
        env.step(actions)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(actions)
    return (time.perf_counter() - t0) / steps * 1000.0


def bench_wrapper(ens: RewardEnsemble, steps: int, num_envs: int) -> dict:
    # terminate_on_success=False and a huge insert radius would change nothing; zero actions keep
    # the hand at rest so that every step costs the same.
    single = SquareSocketEnv(terminate_on_success=False)
    a1 = np.zeros(2, np.float32)
    raw1 = _time_steps(single, a1, steps)
    wrapped1 = _time_steps(VisualRewardWrapper(single, ens, terminate_on_success=False), a1, steps)

    def venv():
        return gym.vector.SyncVectorEnv(
            [lambda: SquareSocketEnv(terminate_on_success=False) for _ in range(num_envs)]
        )

    an = np.zeros((num_envs, 2), np.float32)
    rawn = _time_steps(venv(), an, steps)
    wrappedn = _time_steps(VisualRewardVectorWrapper(venv(), ens), an, steps)
    images = np.zeros((num_envs, 128, 128, 3), np.uint8)
    t0 = time.perf_counter()
    for _ in range(steps):
        ens.predict(images)
    predict_n = (time.perf_counter() - t0) / steps * 1000.0
    return {
        "batch_1": {
            "raw_env_step_ms": raw1,
            "wrapped_step_ms": wrapped1,
            "overhead_ms": wrapped1 - raw1,
        },
        f"vector_{num_envs}": {
            "raw_vector_step_ms": rawn,
            "wrapped_vector_step_ms": wrappedn,
            "overhead_ms": wrappedn - rawn,
            "overhead_ms_per_sub_env": (wrappedn - rawn) / num_envs,
            "predict_only_ms": predict_n,
        },
    }


def bench_training(train_steps: int, batch_size: int) -> dict:
    rng = np.random.default_rng(0)
    images = torch.from_numpy(rng.integers(0, 256, (512, 128, 128, 3), dtype=np.uint8))
    labels = rng.random(512) < 0.4
    cfg = TrainConfig(steps=train_steps, batch_size=batch_size)
    prev = torch.get_num_threads()
    torch.set_num_threads(cfg.num_threads or prev)  # as train_ensemble does
    try:
        train_model(images, labels, TrainConfig(steps=5, batch_size=batch_size), 0, False)
        t0 = time.perf_counter()
        train_model(images, labels, cfg, seed=0, progress=False)
        dt = time.perf_counter() - t0
    finally:
        torch.set_num_threads(prev)
    return {
        "torch_threads": cfg.num_threads,
        "steps": train_steps,
        "batch_size": batch_size,
        "seconds": dt,
        "ms_per_step": dt / train_steps * 1000.0,
        "train_images_per_second": train_steps * batch_size / dt,
        "estimated_seconds_default_run_2_models": 2 * TrainConfig().steps * dt / train_steps,
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=200, help="env steps timed per setting")
    p.add_argument("--train-steps", type=int, default=60)
    p.add_argument("--batch-size", type=int, default=64)
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--out", type=Path, default=OUT)
    a = p.parse_args()
    torch.manual_seed(0)
    ens = RewardEnsemble([InsertionClassifier(), InsertionClassifier()])
    result = {
        "benchmark": "vision_speed",
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor(),
            "torch": torch.__version__,
            "torch_threads_default": torch.get_num_threads(),
            "inference_threads": 1,
        },
        "wrapper_overhead_ms": bench_wrapper(ens, a.steps, a.num_envs),
        "training": bench_training(a.train_steps, a.batch_size),
    }
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(result, indent=2) + "\n")
    w = result["wrapper_overhead_ms"]
    print(f"wrapper overhead: batch 1 {w['batch_1']['overhead_ms']:.2f} ms/step; ", end="")
    v = w[f"vector_{a.num_envs}"]
    print(
        f"vector {a.num_envs}: {v['overhead_ms']:.2f} ms/step "
        f"({v['overhead_ms_per_sub_env']:.2f} ms per sub-env)"
    )
    print(f"training: {result['training']['train_images_per_second']:.0f} images/s")
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
