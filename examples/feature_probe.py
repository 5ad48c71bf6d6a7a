"""Do the agent's inputs say where the socket is? Linear probes on a run's demonstrations.

    python examples/feature_probe.py runs/demo/demos runs/demo/reward_models

On a random socket the policy must find the hole from what it observes: the joint state and the
8 visual features of the reward model. This fits ``socket pan (or tilt) ~ W x + b`` by least
squares on half of the demonstration episodes and reports R^2 on the other half (0 = no better
than the mean, 1 = exact), for x = the visual features, the joint state, and both; once on the
first frame of each episode (the reset pose, where the image alone can tell the socket's pose)
and once on every frame. Reads a Minari dataset as the insertion envs' recorders write it
(``observations["image"]``, ``observations["state"]``, ``infos["socket_pose"]``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from reward_vision import RewardEnsemble, linear_probe

INPUTS = ("visual features", "joint state", "both")


def load_episodes(dataset: str | Path) -> list[dict[str, np.ndarray]]:
    """Per episode: ``image`` (T+1, 128, 128, 3), ``state`` (T+1, d), ``pan``, ``tilt`` (T+1,)."""
    import minari

    path = Path(dataset)
    if (path / "data" / "metadata.json").is_file():
        path = path / "data"
    ds = minari.MinariDataset(path) if (path / "metadata.json").is_file() else None
    if ds is None:
        ds = minari.load_dataset(str(dataset))
    episodes = []
    for ep in ds.iterate_episodes():
        obs, infos = ep.observations, ep.infos
        if not isinstance(obs, dict) or "socket_pose" not in infos:
            raise ValueError(
                f"episode {ep.id}: needs dict observations (image, state) and infos['socket_pose']"
            )
        pose = infos["socket_pose"]
        episodes.append(
            {
                "image": np.asarray(obs["image"]),
                "state": np.asarray(obs["state"], np.float64),
                "pan": np.asarray(pose["pan"], np.float64),
                "tilt": np.asarray(pose["tilt"], np.float64),
            }
        )
    if len(episodes) < 4:
        raise ValueError(f"{dataset}: {len(episodes)} episodes; a probe needs at least 4")
    return episodes


def probe(episodes: list[dict[str, np.ndarray]], ensemble: RewardEnsemble) -> list[dict]:
    """R^2 rows: (frames, target, input) -> held-out R^2 and RMSE (radians). Even-numbered
    episodes fit the probe, odd ones test it, so positives and negatives fall in both halves."""
    features = [ensemble.features(ep["image"]) for ep in episodes]
    rows = []
    for frames in ("first", "all"):
        take = (lambda a: a[:1]) if frames == "first" else (lambda a: a)
        episode_of = np.concatenate([np.full(len(take(f)), i) for i, f in enumerate(features)])
        train = episode_of % 2 == 0
        x = {
            "visual features": np.concatenate([take(f) for f in features]),
            "joint state": np.concatenate([take(ep["state"]) for ep in episodes]),
        }
        x["both"] = np.concatenate([x["visual features"], x["joint state"]], axis=1)
        for target in ("pan", "tilt"):
            y = np.concatenate([take(ep[target]) for ep in episodes])
            if np.allclose(y, y[0]):
                continue  # a fixed socket: nothing to predict
            for name in INPUTS:
                r = linear_probe(x[name], y, train)
                rows.append({"frames": frames, "target": target, "input": name, **r})
    return rows


def markdown(rows: list[dict]) -> str:
    lines = [
        "| frames | target | input | held-out R^2 | RMSE (deg) | spread (deg) |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['frames']} | {r['target']} | {r['input']} | {r['r2']:.2f} | "
            f"{np.degrees(r['rmse']):.2f} | {np.degrees(r['chance_rmse']):.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("demos", help="Minari dataset: a folder, or an id")
    parser.add_argument("reward_models", type=Path, help="folder of the reward ensemble")
    args = parser.parse_args()
    episodes = load_episodes(args.demos)
    rows = probe(episodes, RewardEnsemble.load(args.reward_models))
    if not rows:
        raise SystemExit("the socket pose never varies in these demos: nothing to probe")
    print(f"{len(episodes)} episodes; probes fit on the even ones, R^2 on the odd ones\n")
    print(markdown(rows))


if __name__ == "__main__":
    main()
