"""Speed of the insertion envs on one core: agent steps/s with the wrist camera on and off,
physics steps/s, wrist-camera renders/s. Writes benchmarks/results/env_speed.json.

    .venv/bin/python benchmarks/env_speed.py [--steps 400]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

import insertion_envs

RESULTS = Path(__file__).resolve().parent / "results" / "env_speed.json"


def agent_steps_per_second(env_id: str, use_camera: bool, steps: int) -> float:
    """Random actions, resetting when an episode ends (resets count in the time)."""
    env = gym.make(env_id, use_camera=use_camera)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    env.step(np.zeros(7))  # first render creates the GL context: not part of the rate
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(rng.uniform(-0.1, 0.1, size=7))
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - start
    env.close()
    return steps / elapsed


def physics_steps_per_second(env_id: str, steps: int) -> float:
    env = gym.make(env_id, use_camera=False).unwrapped
    env.reset(seed=0)
    start = time.perf_counter()
    mujoco.mj_step(env.model, env.data, steps)
    return steps / (time.perf_counter() - start)


def renders_per_second(env_id: str, frames: int) -> float:
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    renderer = env._camera_renderer
    start = time.perf_counter()
    for _ in range(frames):
        renderer.render(env.data)
    elapsed = time.perf_counter() - start
    env.close()
    return frames / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=400)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    results = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        "measured on 1 core (affinity), software rendering (EGL/Mesa)",
        "load_average_1min_before": round(os.getloadavg()[0], 2),
        "mujoco": mujoco.__version__,
        "insertion_envs": insertion_envs.__version__,
        "envs": {},
    }
    for env_id in insertion_envs.ENV_IDS:
        entry = {
            "agent_steps_per_s_camera": agent_steps_per_second(env_id, True, args.steps),
            "agent_steps_per_s_no_camera": agent_steps_per_second(env_id, False, args.steps),
            "physics_steps_per_s": physics_steps_per_second(env_id, 20 * args.steps),
            "wrist_renders_per_s": renders_per_second(env_id, args.steps),
        }
        results["envs"][env_id] = {k: round(v, 1) for k, v in entry.items()}
        print(env_id, results["envs"][env_id], flush=True)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
