"""Do the agent's inputs say where the socket is? Linear probes on a run's demonstrations.

    python examples/feature_probe.py runs/demo/demos runs/demo/reward_models

On a random socket the policy must find the hole from what it observes: the joint state and the
8 visual features of the reward model. This fits ``socket pan (or tilt) ~ W x + b`` by least
squares on half of the demonstration episodes and reports R^2 on the other half (0 = no better
than the mean, 1 = exact), for x = the visual features, the joint state, and both; once on the
first frame of each episode (the reset pose, where the image alone can tell the socket's pose)
and once on every frame. Reads a Minari dataset as the insertion envs' recorders write it
(``observations["image"]``, ``observations["state"]``, ``infos["socket_pose"]``).

A second table probes what the policy needs near the socket: the plug tip's offset from the
hole's axis, along the socket frame's x (towards the wrist camera's side of the plug) and y,
on the frames with the tip between 3 mm below and 20 mm above the face and within 6 mm of the
axis. The tip's place is not recorded: it is recomputed from the recorded joint positions and
socket pose through the env's kinematics (``--env``, the demos' task).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from insertion_envs.demos.offset_labels import NEAR_FACE, replayed_tips
from reward_vision import RewardEnsemble, linear_probe

INPUTS = ("visual features", "joint state", "both")
#: The frames of the offset probe: the tip near the face (``NEAR_FACE``, the offset loss's
#: frames) and at most this far off the axis (m).
NEAR_AXIS = 0.006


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


def episode_tips(env_id: str, episodes: list[dict[str, np.ndarray]]) -> list[np.ndarray]:
    """Per episode, the plug tip in the socket frame (T+1, 3; m; z above the opening's plane),
    from the recorded joint positions (the state's first 7) and socket pose."""
    import gymnasium as gym

    env = gym.make(env_id, use_camera=False).unwrapped
    env.reset(seed=0)
    tips = [replayed_tips(env, ep["state"][:, :7], ep["pan"], ep["tilt"]) for ep in episodes]
    env.close()
    return tips


def offset_probe(
    episodes: list[dict[str, np.ndarray]],
    ensemble: RewardEnsemble,
    tips: list[np.ndarray],
    test_episodes: list[int] | None = None,
) -> list[dict]:
    """R^2 rows: (target x or y offset, input) on the frames near the face and the axis; RMSE
    in metres. Even-numbered episodes fit, odd ones test, as in :func:`probe`; or, given
    ``test_episodes`` (e.g. the classifiers' held-out ones), those test and the rest fit."""
    features = np.concatenate([ensemble.features(ep["image"]) for ep in episodes])
    state = np.concatenate([ep["state"] for ep in episodes])
    tip = np.concatenate(tips)
    episode_of = np.concatenate([np.full(len(t), i) for i, t in enumerate(tips)])
    near = (
        (tip[:, 2] > NEAR_FACE[0])
        & (tip[:, 2] < NEAR_FACE[1])
        & (np.linalg.norm(tip[:, :2], axis=1) < NEAR_AXIS)
    )
    if test_episodes is None:
        train = episode_of[near] % 2 == 0
    else:
        train = ~np.isin(episode_of[near], test_episodes)
    if train.all() or not train.any():
        raise ValueError("no frames near the socket's face in the fitting or in the test episodes")
    x = {"visual features": features[near], "joint state": state[near]}
    x["both"] = np.concatenate([x["visual features"], x["joint state"]], axis=1)
    rows = []
    for k, target in enumerate(("x", "y")):
        for name in INPUTS:
            r = linear_probe(x[name], tip[near, k], train)
            rows.append({"frames": "near the face", "target": target, "input": name, **r})
    return rows


def _table(header: list[str], lines: list[list[str]]) -> str:
    rows = ["| " + " | ".join(cells) + " |" for cells in [header, *lines]]
    return "\n".join([rows[0], "|" + "---|" * len(header), *rows[1:]])


def offset_markdown(rows: list[dict]) -> str:
    header = ["target", "input", "held-out R^2", "RMSE (mm)", "spread (mm)", "frames (fit + test)"]
    return _table(header, [
        [f"{r['target']} offset", r["input"], f"{r['r2']:.2f}", f"{1e3 * r['rmse']:.2f}",
         f"{1e3 * r['chance_rmse']:.2f}", f"{r['n_train']} + {r['n_test']}"]
        for r in rows
    ])  # fmt: skip


def markdown(rows: list[dict]) -> str:
    header = ["frames", "target", "input", "held-out R^2", "RMSE (deg)", "spread (deg)"]
    return _table(header, [
        [r["frames"], r["target"], r["input"], f"{r['r2']:.2f}",
         f"{np.degrees(r['rmse']):.2f}", f"{np.degrees(r['chance_rmse']):.2f}"]
        for r in rows
    ])  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("demos", help="Minari dataset: a folder, or an id")
    parser.add_argument("reward_models", type=Path, help="folder of the reward ensemble")
    parser.add_argument("--env", default="PegInsertRandom-v0", help="the demos' task")
    parser.add_argument(
        "--classifiers-held-out", action="store_true",
        help="the offset probe tests on the classifiers' held-out episodes (config.json)",
    )  # fmt: skip
    args = parser.parse_args()
    episodes = load_episodes(args.demos)
    ensemble = RewardEnsemble.load(args.reward_models)
    rows = probe(episodes, ensemble)
    print(f"{len(episodes)} episodes; probes fit on the even ones, R^2 on the odd ones\n")
    print(markdown(rows) if rows else "the socket pose never varies in these demos")
    tips = episode_tips(args.env, episodes)
    held_out = ensemble.config.get("val_episodes") if args.classifiers_held_out else None
    split = f"tested on the classifiers' held-out episodes {held_out}" if held_out else "even / odd"
    print(
        f"\nthe tip's offset from the hole's axis, tip {-1e3 * NEAR_FACE[0]:.0f} mm below to "
        f"{1e3 * NEAR_FACE[1]:.0f} mm above the face, "
        f"within {1e3 * NEAR_AXIS:.0f} mm of the axis ({split}):\n"
    )
    print(offset_markdown(offset_probe(episodes, ensemble, tips, held_out)))


if __name__ == "__main__":
    main()
