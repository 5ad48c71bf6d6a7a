"""Benchmark: collect 25 + 25 peg and clip demonstrations with images; time, size on disk,
demo stats.

Also measures the scripted positive demonstrator's success rate and mean time to insert on
every peg and clip variant (state only, 60 episodes each), and what the clip's negative
strategies end with (prongs seated). Notes the machine load (the CPUs are shared). Writes
benchmarks/results/demo_collection.json.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import gymnasium as gym
import numpy as np

import insertion_envs  # noqa: F401
from insertion_envs.demos.collect import collect_demos, run_episode
from insertion_envs.demos.negatives import strategies_for
from insertion_envs.demos.recording import dataset_size_bytes
from insertion_envs.demos.scripted import ScriptedInserter
from insertion_envs.registration import ENV_IDS

RESULTS = Path(__file__).resolve().parent / "results" / "demo_collection.json"


def demonstrator_stats(env_id: str, episodes: int = 60) -> dict:
    env = gym.make(env_id, use_camera=False)
    demo = ScriptedInserter(env.unwrapped, np.random.default_rng(0))
    runs = [run_episode(env, demo, None, seed=10_000 + i) for i in range(episodes)]
    env.close()
    steps = [r["steps"] for r in runs if r["success"]]
    return {
        "episodes": episodes,
        "success_rate": float(np.mean([r["success"] for r in runs])),
        "mean_steps_to_insert": float(np.mean(steps)),
        "mean_seconds_to_insert": float(np.mean(steps)) * 0.2,
    }


def negative_stats(env_id: str, episodes: int = 20) -> dict:
    """Per strategy: episodes that ever reached ``inserted`` (must be 0) and, for the clip, how
    many prongs were seated at the end."""
    env = gym.make(env_id, use_camera=False)
    stats = {}
    for name, cls in strategies_for(env_id).items():
        demo = cls(env.unwrapped, np.random.default_rng(3))
        ever, seated = 0, Counter()
        for i in range(episodes):
            obs, info = env.reset(seed=20_000 + i)
            demo.reset()
            terminated = truncated = False
            while not (terminated or truncated):
                obs, _, terminated, truncated, info = env.step(demo(obs))
                ever += bool(info["inserted"])
            seated[int(sum(info.get("prongs_seated", (False,))))] += 1
        stats[name] = {"episodes": episodes, "steps_inserted": ever,
                       "prongs_seated_at_end": dict(sorted(seated.items()))}  # fmt: skip
    env.close()
    return stats


def main() -> int:
    results: dict = {
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs",
        "python": sys.version,
        "load_average_at_start": os.getloadavg(),
    }
    with tempfile.TemporaryDirectory() as tmp:
        os.environ.setdefault("MINARI_DATASETS_PATH", str(Path(tmp) / "minari"))
        runs = [("peg", "PegInsertRandom-v0", "gzip"), ("peg", "PegInsertRandom-v0", "jpeg"),
                ("clip", "ClipInsertRandom-v0", "gzip")]  # fmt: skip
        for task, env_id, compression in runs:
            out = Path(tmp) / f"{task}-{compression}"
            start = time.perf_counter()
            demos = collect_demos(env_id, 25, 25, out=out, progress=False,
                                  image_compression=compression)  # fmt: skip
            seconds = time.perf_counter() - start
            key = f"collect_25_25_images_{compression}" + ("" if task == "peg" else f"_{task}")
            results[key] = {
                "seconds": round(seconds, 2),
                "episodes": demos.total_episodes,
                "steps": demos.total_steps,
                "size_bytes": dataset_size_bytes(out),
                "size_mb": round(dataset_size_bytes(out) / 1e6, 2),
                "collection": demos.storage.metadata.get("collection"),
            }
            print(key, results[key], flush=True)
    frames = results["collect_25_25_images_gzip"]["steps"] + 50
    results["raw_image_bytes"] = frames * 128 * 128 * 3
    frames = results["collect_25_25_images_gzip_clip"]["steps"] + 50
    results["raw_image_bytes_clip"] = frames * 128 * 128 * 3
    results["demonstrator"] = {env_id: demonstrator_stats(env_id) for env_id in ENV_IDS}
    print(json.dumps(results["demonstrator"], indent=1))
    results["negatives"] = {env_id: negative_stats(env_id) for env_id in
                            ("PegInsertRandom-v0", "ClipInsertRandom-v0")}  # fmt: skip
    print(json.dumps(results["negatives"], indent=1))
    results["load_average_at_end"] = os.getloadavg()
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
