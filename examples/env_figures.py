"""Pictures of the insertion envs for the docs: the scene, the wrist camera's view, and where the
socket opening lands over 100 seeded resets of each variant.

    .venv/bin/python examples/env_figures.py [--out docs/images]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import imageio.v3 as iio
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import insertion_envs  # noqa: E402


def scene_and_wrist_view(env_id: str, out: Path) -> None:
    env = gym.make(env_id, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    stem = env_id.removesuffix("-v0").lower()
    iio.imwrite(out / f"{stem}_scene.png", env.render())
    wrist = np.repeat(np.repeat(obs["image"], 3, axis=0), 3, axis=1)  # 384 px, nearest
    iio.imwrite(out / f"{stem}_wrist.png", wrist)
    env.close()


def socket_randomisation(task: str, out: Path, resets: int = 100) -> None:
    fig, (top, side) = plt.subplots(1, 2, figsize=(10, 4))
    for variant, colour in (("Random", "C0"), ("LessRandom", "C1"), ("Fixed", "C3")):
        env = gym.make(f"{task}{variant}-v0", use_camera=False)
        points = np.array([env.reset(seed=s)[1]["socket_pose"]["position"] for s in range(resets)])
        span = np.linalg.norm(points[:, None] - points[None], axis=-1).max()
        label = f"{variant}: total range {span * 100:.1f} cm"
        top.scatter(points[:, 1] * 100, points[:, 0] * 100, s=12, c=colour, label=label)
        side.scatter(points[:, 1] * 100, points[:, 2] * 100, s=12, c=colour)
    top.set(xlabel="y (cm)", ylabel="x (cm)", title="seen from above")
    side.set(xlabel="y (cm)", ylabel="z (cm)", title="seen from the robot")
    top.legend(loc="lower left", fontsize=8)
    fig.suptitle(f"{task}: socket opening (world frame) over {resets} seeded resets")
    fig.tight_layout()
    fig.savefig(out / f"{task.lower()}_socket_randomisation.png", dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("docs/images"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    tasks = sorted({i.removesuffix("Fixed-v0") for i in insertion_envs.ENV_IDS if "Fixed" in i})
    for task in tasks:
        scene_and_wrist_view(f"{task}Random-v0", args.out)
        socket_randomisation(task, args.out)
    print(f"wrote figures to {args.out}")


if __name__ == "__main__":
    main()
