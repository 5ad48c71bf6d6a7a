"""Is the visual reward fooled? Checks of a reward ensemble against the ground truth.

``rescore``: the rewarded training frames an agent run saved (``<trial>/agent/rewarded_frames``,
named ``..._inserted_...png`` or ``..._NOT_inserted_...png`` by the ground truth), scored again by
an ensemble (for instance one retrained with more negatives): how many of the real and of the
false insertions it still rewards, and of the false ones those 2 mm or more in the hole.

    python examples/reward_audit.py rescore <new>/reward_models <trial>/agent/rewarded_frames

``face``: the plug held pressed on the socket's face beside the hole (or ``--height`` mm above
it), at each given distance off the hole in 8 directions (``--directions``; 8: the x and y of
the socket's own frame, along the block's sides, +x towards the wrist camera, and the
diagonals), one episode each: the share of the held frames that the
ensemble rewards (none should be) and the largest of its per-frame lowest logit (the reward
needs every logit above the threshold, 2.0 by default). ``--frames DIR`` saves each position's
last held wrist-camera frame there (``face_<x>_<y>mm.png``, in the audit's frame) to look at.

    python examples/reward_audit.py face \\
        <experiment>/shared/ClipInsertRandom-v0-vision/reward_models --offsets 5 8 11

``roll`` (the clip): the clip rolled by each given angle about the housing's x axis, either
way, and jabbed in as ``rolled_jab_right`` and ``_left`` do, without their guard, then held;
over the frames with the clip down (``--depth`` mm or more in), how many were inserted (both
prongs seated: the floor ramps seat most jabs rolled up to 0.17 rad) and how many of the
inserted and of the others the ensemble rewards. The false ones should not be rewarded, the
real ones should.
``--frames DIR`` saves each jab's last wrist-camera frame there (``roll_<angle>.png``).

    python examples/reward_audit.py roll <reward_models> --rolls 0 0.05 0.1 0.15 0.2

When the reward is right on each frame but comes too soon in an agent's episode, see
``policy_audit.py``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

import insertion_envs  # noqa: F401  (registers the envs)
from insertion_envs.clip_env import HOUSING
from insertion_envs.demos.negatives import NegativeDemonstrator
from insertion_envs.demos.negatives.clip import RolledJab
from reward_vision import RewardEnsemble

#: Default height (mm) of the held plug's tip above the face: 1 mm below it, pressing on it.
PRESS_HEIGHT = -1.0
#: Depth (mm) from which ``rescore`` counts a false insertion as down in the hole rather than
#: on the face.
DOWN_MM = 2.0


class HoldOnFace(NegativeDemonstrator):
    """Takes the plug's tip to ``offset`` (m, believed socket frame) at ``height`` (m) above
    the face and holds it there; below the face's height it presses on the face (the guard of
    every negative demonstrator keeps it from inserting)."""

    name = "hold_on_face"
    square_to_socket = True

    def __init__(self, env, rng, offset: np.ndarray, height: float = 1e-3 * PRESS_HEIGHT):
        super().__init__(env, rng)
        self.offset = np.asarray(offset, dtype=float)
        self.height = float(height)

    def target(self, local: np.ndarray) -> np.ndarray:
        if self.phase == "approach":
            if not self._approach(local, self.offset):
                return np.array([*self.offset, 0.006])
            self.phase = "hold"
        return np.array([*self.offset, self.height])


def face(
    ensemble: RewardEnsemble,
    env_id: str,
    offsets_mm: list[float],
    seed: int,
    directions: int = 8,
    height_mm: float = PRESS_HEIGHT,
    frames_dir: Path | None = None,
) -> list[dict]:
    """One episode per offset and direction: where the plug was held and what was rewarded
    (and, with ``frames_dir``, the last held frame saved there)."""
    env = gym.make(env_id)
    if frames_dir is not None:
        frames_dir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    rows = []
    for radius in offsets_mm:
        for k in range(directions):
            angle = 2.0 * np.pi * k / directions
            offset = 1e-3 * radius * np.array([np.cos(angle), np.sin(angle)])
            obs, _ = env.reset(seed=seed + k)
            demo = HoldOnFace(env.unwrapped, rng, offset, 1e-3 * height_mm)
            demo.reset()
            lowest, inserted, done = [], 0, False
            while not done:
                obs, _, terminated, truncated, info = env.step(demo(obs))
                done = terminated or truncated
                if demo.phase == "hold":
                    lowest.append(float(ensemble.logits(obs["image"][None])[0].min()))
                    inserted += bool(info["inserted"])
            low = np.array(lowest)
            if frames_dir is not None and lowest:
                from PIL import Image

                x, y = 1e3 * offset
                Image.fromarray(obs["image"]).save(frames_dir / f"face_{x:+.1f}_{y:+.1f}mm.png")
            rows.append({
                "offset_mm": (1e3 * offset).round(1).tolist(),
                "held": len(lowest),
                "inserted": inserted,
                "rewarded": float(np.mean(low > ensemble.threshold_logit)) if lowest else 0.0,
                "max_low_logit": float(low.max()) if lowest else float("nan"),
            })  # fmt: skip
    env.close()
    return rows


class UnguardedRolledJab(RolledJab):
    """``rolled_jab_right`` at a given roll (rad, either sign) and without the guard: it may
    insert."""

    def __init__(self, env, rng, roll: float):
        super().__init__(env, rng)
        self.given_roll = float(roll)

    def draw_roll(self) -> float:
        return self.given_roll

    def guard_margin(self) -> float:
        return HOUSING.depth


def roll(
    ensemble: RewardEnsemble,
    env_id: str,
    rolls: list[float],
    seed: int,
    depth_mm: float,
    frames_dir: Path | None = None,
) -> list[dict]:
    """One jab per roll and side: the frames with the clip ``depth_mm`` or more in, inserted
    or not, and rewarded or not (and, with ``frames_dir``, each jab's last frame saved there)."""
    env = gym.make(env_id, terminate_on_success=False)
    if frames_dir is not None:
        frames_dir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    rows = []
    for i, angle in enumerate(a * side for a in rolls for side in (1.0, -1.0) if a or side > 0):
        obs, _ = env.reset(seed=seed + i)
        demo = UnguardedRolledJab(env.unwrapped, rng, angle)
        demo.reset()
        real, false, done = [], [], False
        while not done:
            obs, _, terminated, truncated, info = env.step(demo(obs))
            done = terminated or truncated
            if info["insertion_depth"] >= 1e-3 * depth_mm:
                rewarded = bool(ensemble.reward(obs["image"][None])[0])
                (real if info["inserted"] else false).append(rewarded)
        if frames_dir is not None:
            from PIL import Image

            Image.fromarray(obs["image"]).save(frames_dir / f"roll_{angle:+.2f}.png")
        rows.append({
            "roll": angle,
            "end_depth_mm": 1e3 * float(info["insertion_depth"]),
            "prongs_seated": int(sum(info["prongs_seated"])),
            "real": len(real),
            "real_rewarded": int(sum(real)),
            "false": len(false),
            "false_rewarded": int(sum(false)),
        })  # fmt: skip
    env.close()
    return rows


def rescore(ensemble: RewardEnsemble, folder: Path) -> dict[str, int]:
    """How many of the saved real and false insertions ``ensemble`` rewards; of the false ones,
    also those down in the hole (``DOWN_MM`` or more in, by the frame's name)."""
    from PIL import Image

    files = sorted(folder.glob("*.png"))
    if not files:
        raise SystemExit(f"{folder}: no rewarded frames (*.png) there")
    real = np.array(["_NOT_inserted_" not in f.name for f in files])
    down = ~real & np.array([_depth_mm(f.name) >= DOWN_MM for f in files])
    images = np.stack([np.asarray(Image.open(f).convert("RGB")) for f in files])
    rewarded = ensemble.reward(images).astype(bool)
    return {
        "real": int(real.sum()),
        "real_rewarded": int(rewarded[real].sum()),
        "false": int((~real).sum()),
        "false_rewarded": int(rewarded[~real].sum()),
        "false_down": int(down.sum()),
        "false_down_rewarded": int(rewarded[down].sum()),
    }


def _depth_mm(name: str) -> float:
    """The insertion depth a rewarded frame's name ends with (``..._-0.2mm.png``)."""
    try:
        return float(name.rsplit("_", 1)[1].removesuffix(".png").removesuffix("mm"))
    except (IndexError, ValueError):
        raise SystemExit(f"{name}: not a rewarded frame's name (..._<depth>mm.png)") from None


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    r = commands.add_parser("rescore", help="score saved rewarded frames with an ensemble")
    r.add_argument("models", type=Path, help="reward model folder")
    r.add_argument("folders", type=Path, nargs="+", help="rewarded_frames folders")
    f = commands.add_parser("face", help="hold the plug on the socket's face beside the hole")
    f.add_argument("models", type=Path, help="reward model folder")
    f.add_argument("--env", default="ClipInsertRandom-v0")
    f.add_argument("--offsets", type=float, nargs="+", default=[5.0, 8.0, 11.0], help="mm")
    f.add_argument("--seed", type=int, default=4000)
    f.add_argument("--directions", type=int, default=8)
    f.add_argument(
        "--height", type=float, default=PRESS_HEIGHT,
        help="mm above the face (default -1: pressed onto it)",
    )  # fmt: skip
    f.add_argument("--frames", type=Path, help="save each position's last held frame here")
    o = commands.add_parser("roll", help="jab the clip in rolled about the housing's x axis")
    o.add_argument("models", type=Path, help="reward model folder")
    o.add_argument("--env", default="ClipInsertRandom-v0")
    o.add_argument("--rolls", type=float, nargs="+", default=[0.0, 0.05, 0.1, 0.15, 0.2])
    o.add_argument("--seed", type=int, default=4500)
    o.add_argument("--depth", type=float, default=6.0, help="mm in: the clip counts as down")
    o.add_argument("--frames", type=Path, help="save each jab's last frame here")
    args = parser.parse_args(argv)
    ensemble = RewardEnsemble.load(args.models)
    if args.command == "rescore":
        for folder in args.folders:
            n = rescore(ensemble, folder)
            print(
                f"{folder}: still rewarded: {n['real_rewarded']} of {n['real']} real "
                f"insertions, {n['false_rewarded']} of {n['false']} false ones (of those "
                f"{n['false_down_rewarded']} of {n['false_down']} {DOWN_MM:g} mm or more in "
                "the hole, the rest on or above the face)"
            )
        return
    if args.command == "roll":
        header = f"{'roll':>6} {'end mm':>6} {'seated':>6} {'inserted: rewarded':>18}"
        print(f"{header} {'not: rewarded':>14}")
        for r in roll(ensemble, args.env, args.rolls, args.seed, args.depth, args.frames):
            print(
                f"{r['roll']:+6.2f} {r['end_depth_mm']:6.1f} {r['prongs_seated']:6d} "
                f"{r['real_rewarded']:>9d} of {r['real']:<6d} "
                f"{r['false_rewarded']:>5d} of {r['false']:<6d}"
            )
        return
    print(f"{'offset (mm)':>14} {'held':>5} {'inserted':>8} {'rewarded':>8} {'max low logit':>13}")
    rows = face(
        ensemble, args.env, args.offsets, args.seed, args.directions, args.height, args.frames
    )
    for r in rows:
        where = "{:+5.1f} {:+5.1f}".format(*r["offset_mm"])
        print(
            f"{where:>14} {r['held']:5d} {r['inserted']:8d} {r['rewarded']:8.2f} "
            f"{r['max_low_logit']:13.1f}"
        )


if __name__ == "__main__":
    main()
