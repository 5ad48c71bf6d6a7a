"""What the training episodes did, kept for audits: the wrist frames the visual reward paid for
and how each episode ended (``episode_ends.csv``). Written by the pipeline's training env
(``pipeline.make_env(..., audit_dir=...)``); read by ``training_blocks.py``,
``timeout_audit.py``, ``headline.py``, ``critic_audit.py`` and ``reward_audit.py rescore``.
"""

from __future__ import annotations

import csv
from pathlib import Path

import gymnasium as gym


def run_file(path: Path, name: str) -> Path:
    """A run's ``name`` (``metrics.csv``, ``episode_ends.csv``): ``path`` itself, or in it, or
    in its ``agent/``."""
    path = Path(path)
    for candidate in (path, path / name, path / "agent" / name):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"no {name} at {path} (nor in it, nor in its agent/)")


class RewardAudit(gym.Wrapper):
    """Saves the wrist image of every visually rewarded step, named by the ground truth and the
    true insertion depth (``ep0012_step017_inserted_16.2mm.png`` or
    ``..._NOT_inserted_11.8mm.png``; negative depths are above the opening): the classifiers'
    false positives that the agent finds are then there to look at, and a plug rewarded short
    of the success depth is told from one beside the socket.

    It also appends one row per finished episode to ``episode_ends.csv`` beside that folder: how
    the episode ended (``visual_reward``, ``time_limit``, or the env's stop: ``success`` where
    the env itself ends on the ground truth, or a safety stop: ``workspace``, ``orientation``,
    ``beside_socket``, ``unstable``), its steps, whether the plug was truly in and how deep
    (mm), and where the plug tip ended (``x_mm``, ``y_mm``: off the hole's axis, socket frame;
    +x is the wrist camera's side), so the safety stops and the misses of a run can be told
    apart; for the clip also its prongs seated (``prongs``: left then right, ``10`` for the left
    alone), its roll about the housing's x axis and its yaw about the housing's z axis
    (``roll``, ``yaw``, rad; all three empty for the peg); and the socket's pose that episode
    (``pan``, ``tilt``, rad), so misses can be told by where the socket was; and the first step
    the plug was truly in (``inserted_at``, empty if never: training and evaluation count an
    episode a success if it was in at any step, ``inserted`` is only its last one). With
    ``camera=None`` (the state-only agent, rewarded by the ground truth) only that file is
    written."""

    FIELDS = (
        "episode", "steps", "ended_by", "inserted", "depth_mm", "x_mm", "y_mm", "prongs", "roll",
        "yaw", "pan", "tilt", "inserted_at",
    )  # fmt: skip

    def __init__(self, env: gym.Env, camera: gym.Env | None, folder: Path):
        super().__init__(env)
        self.camera, self.folder, self.episode = camera, Path(folder), -1
        self.folder.parent.mkdir(parents=True, exist_ok=True)
        if camera is not None:
            self.folder.mkdir(exist_ok=True)
        self.ends_file = self.folder.parent / "episode_ends.csv"

    def resume_at(self, episodes: int) -> None:
        """Continue a resumed run after its checkpoint's ``episodes``: what the killed run
        recorded past them (it replays those episodes) is dropped, rows and frames."""
        self.episode = episodes - 1
        if self.ends_file.exists():
            with open(self.ends_file, newline="") as f:
                rows = list(csv.reader(f))
            # a file begun before the tip's place (or the clip's prongs, its yaw, the socket's
            # pose, the first step in) was recorded: those rows leave it empty
            width = len(self.FIELDS)
            kept = [list(self.FIELDS)] + [
                r + [""] * (width - len(r)) for r in rows[1:] if int(r[0]) < episodes
            ]
            with open(self.ends_file, "w", newline="") as f:
                csv.writer(f).writerows(kept)
        for frame in self.folder.glob("ep*_step*.png"):
            # ``step`` pads the episode to 4 digits; past 9999 it writes more.
            if int(frame.name[2:].split("_", 1)[0]) >= episodes:
                frame.unlink()

    def reset(self, **kwargs):
        self.episode, self.steps, self.inserted_at = self.episode + 1, 0, None
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        if self.inserted_at is None and info["is_success"]:
            self.inserted_at = self.steps
        visual = self.camera is not None
        if reward > 0 and visual:
            import imageio.v3 as iio

            label = "inserted" if info["is_success"] else "NOT_inserted"
            depth = 1000.0 * float(info["insertion_depth"])
            name = f"ep{self.episode:04d}_step{self.steps:03d}_{label}_{depth:.1f}mm.png"
            iio.imwrite(self.folder / name, self.camera.last_image)
        if terminated or truncated:
            if reward > 0 and visual:
                ended_by = "visual_reward"
            elif terminated:
                ended_by = str(info.get("terminated_by"))
            else:
                ended_by = "time_limit"
            self._log_end(ended_by, info)
        return obs, reward, terminated, truncated, info

    def _log_end(self, ended_by: str, info: dict) -> None:
        env = self.env.unwrapped
        x, y, _ = 1000.0 * env.tip_in_socket_frame()
        inserted, depth = bool(info["is_success"]), float(info["insertion_depth"])
        prongs = (
            "".join(str(int(p)) for p in info["prongs_seated"]) if "prongs_seated" in info else ""
        )
        roll = f"{env.roll():.3f}" if hasattr(env, "roll") else ""
        yaw = f"{env.yaw():.3f}" if hasattr(env, "yaw") else ""
        pan, tilt = env.socket_pose["pan"], env.socket_pose["tilt"]
        new = not self.ends_file.exists()
        with open(self.ends_file, "a", newline="") as f:
            writer = csv.writer(f)
            if new:
                writer.writerow(self.FIELDS)
            writer.writerow([
                self.episode, self.steps, ended_by, int(inserted), f"{1000 * depth:.1f}",
                f"{x:.1f}", f"{y:.1f}", prongs, roll, yaw, f"{pan:.4f}", f"{tilt:.4f}",
                "" if self.inserted_at is None else self.inserted_at,
            ])  # fmt: skip


class LastImage(gym.Wrapper):
    """Keeps the last wrist image (for ``RewardAudit``)."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.last_image = obs["image"]
        return obs, info

    def step(self, action):
        obs, *rest = self.env.step(action)
        self.last_image = obs["image"]
        return (obs, *rest)
