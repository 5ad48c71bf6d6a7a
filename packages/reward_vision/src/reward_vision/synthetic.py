"""A small synthetic insertion task for tests, benchmarks and documentation figures.

``SquareSocketEnv`` imitates the insertion envs' interface (Dict observation with ``state`` and a
128x128x3 uint8 ``image``; ``info`` with ``is_success``, ``inserted``, ``socket_pose``) without any
physics: a wrist camera looks at a plug drawn at a fixed image position and a socket whose image
position is (socket - hand). The socket's pan and tilt (sampled at reset as in the paper's Random
variant) move it horizontally and vertically. The plug is "inserted" when the hand is within
``insert_radius`` pixels of the socket; then it is drawn sunk into the hole (smaller and darker).

``scripted_episode`` rolls out positive (insert, then hold) and negative (miss and probe around the
hole) demonstrations, and ``make_minari_dataset`` / ``make_folder_dataset`` store them in the two
formats that ``reward_vision.data`` reads. Nothing here is used by the classifier itself.
"""

from __future__ import annotations

import csv
import warnings
from pathlib import Path
from typing import Any

import cv2
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .data import DataError


class SquareSocketEnv(gym.Env):
    """Fake insertion env: move a hand (2-D velocity) until the plug sits in the socket."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        image_size: int = 128,
        state_dim: int = 6,
        pan_range: float = 0.2,
        tilt_range: float = 0.05,
        pixels_per_rad_pan: float = 150.0,
        pixels_per_rad_tilt: float = 200.0,
        max_speed: float = 4.0,
        insert_radius: float = 2.5,
        terminate_on_success: bool = True,
        pixel_noise: float = 3.0,
        socket_size: float = 0.4,
        render_mode: str | None = None,
    ) -> None:
        if state_dim < 4:
            raise ValueError("state_dim must be >= 4 (hand position and velocity)")
        self.image_size = image_size
        self.state_dim = state_dim
        self.pan_range, self.tilt_range = pan_range, tilt_range
        self.scale = np.array([pixels_per_rad_pan, pixels_per_rad_tilt])
        self.max_speed = max_speed
        self.insert_radius = insert_radius
        self.terminate_on_success = terminate_on_success
        self.pixel_noise = pixel_noise
        self.socket_size = socket_size
        self.render_mode = render_mode
        self.observation_space = spaces.Dict(
            {
                "state": spaces.Box(-np.inf, np.inf, (state_dim,), np.float32),
                "image": spaces.Box(0, 255, (image_size, image_size, 3), np.uint8),
            }
        )
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        s = image_size
        yy, xx = np.mgrid[0:s, 0:s].astype(np.float32) / s
        self._background = np.stack(
            [90 + 60 * xx, 110 + 40 * yy, 140 - 50 * xx * yy], axis=-1
        ).astype(np.float32)
        self._plug_px = np.array([s / 2, s * 0.6])
        self.hand = np.zeros(2)
        self.velocity = np.zeros(2)
        self.socket = np.zeros(2)
        self.pan = self.tilt = 0.0

    # ------------------------------------------------------------------ helpers
    @property
    def offset(self) -> np.ndarray:
        """Socket minus hand, in pixels (the plug is inserted when this is ~0)."""
        return self.socket - self.hand

    def is_inserted(self) -> bool:
        return bool(np.linalg.norm(self.offset) < self.insert_radius)

    def render_image(self) -> np.ndarray:
        s = self.image_size
        img = self._background.copy()
        if self.pixel_noise > 0:
            img += self.np_random.normal(0.0, self.pixel_noise, img.shape)
        sx, sy = self._plug_px + self.offset
        r = s * self.socket_size / 2
        cv2.rectangle(img, _pt(sx - r, sy - r), _pt(sx + r, sy + r), (170, 170, 175), -1)
        h = s * 0.04
        cv2.rectangle(img, _pt(sx - h, sy - h), _pt(sx + h, sy + h), (25, 25, 30), -1)
        px, py = self._plug_px
        if self.is_inserted():
            p, colour = s * 0.025, (120, 60, 10)
        else:
            p, colour = s * 0.035, (240, 130, 20)
        cv2.rectangle(img, _pt(px - p, py - p), _pt(px + p, py + p), colour, -1)
        cv2.line(img, _pt(px, py + p), _pt(px, s), (200, 200, 200), max(1, s // 40))
        return np.clip(img, 0, 255).astype(np.uint8)

    def _obs(self) -> dict[str, np.ndarray]:
        state = np.zeros(self.state_dim, np.float32)
        state[:2] = self.hand / 10.0
        state[2:4] = self.velocity
        return {"state": state, "image": self.render_image()}

    def _info(self) -> dict[str, Any]:
        inserted = self.is_inserted()
        return {
            "is_success": inserted,
            "inserted": inserted,
            "socket_pose": {"pan": float(self.pan), "tilt": float(self.tilt)},
        }

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        pan = self.np_random.uniform(-self.pan_range, self.pan_range)
        self.pan = float(options.get("pan", pan))
        self.tilt = float(
            options.get("tilt", self.np_random.uniform(-self.tilt_range, self.tilt_range))
        )
        self.socket = np.array([self.pan, self.tilt]) * self.scale
        self.hand = self.np_random.normal(0.0, 2.0, 2)
        self.velocity = np.zeros(2)
        return self._obs(), self._info()

    def step(self, action):
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        self.velocity = a
        self.hand = self.hand + a * self.max_speed
        obs, info = self._obs(), self._info()
        reward = 1.0 if info["inserted"] else 0.0
        terminated = bool(self.terminate_on_success and info["inserted"])
        return obs, reward, terminated, False, info

    def render(self):
        return self.render_image()


def _pt(x: float, y: float) -> tuple[int, int]:
    return int(round(x)), int(round(y))


def scripted_episode(
    env: SquareSocketEnv, positive: bool, seed: int, steps: int = 30
) -> dict[str, Any]:
    """Roll out one demo. Positive: go to the socket (with a little estimation noise), insert, hold.
    Negative: go to a point 5-12 px off the socket, then probe around it without entering.

    Returns arrays aligned with the observations (length steps + 1, the first from reset).
    """
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    states, images, infos, actions = [obs["state"]], [obs["image"]], [info], []
    speed = rng.uniform(0.3, 0.5)  # human-slow: 1.2-2 px per step
    angle = rng.uniform(0, 2 * np.pi)
    radius = 0.0 if positive else rng.uniform(5.0, 12.0)
    for t in range(steps):
        if not positive and t > steps // 2:  # probe: walk around the hole, never inside
            angle += rng.uniform(-0.6, 0.6)
        target = env.socket + radius * np.array([np.cos(angle), np.sin(angle)])
        delta = target - env.hand + rng.normal(0.0, 0.3, 2)
        action = np.clip(delta / env.max_speed, -speed, speed).astype(np.float32)
        obs, _, _, _, info = env.step(action)
        states.append(obs["state"])
        images.append(obs["image"])
        infos.append(info)
        actions.append(action)
    n = len(images)
    return {
        "state": np.stack(states),
        "image": np.stack(images),
        "action": np.stack(actions),
        "inserted": np.array([i["inserted"] for i in infos]),
        "positive": np.full(n, positive),
        "progress": np.linspace(0.0, 1.0, n, dtype=np.float32),
        "pan": np.array([i["socket_pose"]["pan"] for i in infos], np.float32),
        "tilt": np.array([i["socket_pose"]["tilt"] for i in infos], np.float32),
    }


def scripted_episodes(
    n_positive: int, n_negative: int, seed: int = 0, steps: int = 30, **env_kwargs: Any
) -> list[dict[str, Any]]:
    env = SquareSocketEnv(terminate_on_success=False, **env_kwargs)
    labels = [True] * n_positive + [False] * n_negative
    return [scripted_episode(env, p, seed * 100_003 + i, steps) for i, p in enumerate(labels)]


def make_minari_dataset(
    dataset_id: str,
    n_positive: int,
    n_negative: int,
    seed: int = 0,
    steps: int = 30,
    **env_kwargs: Any,
):
    """Write scripted demos as a Minari dataset (in MINARI_DATASETS_PATH) and return it.

    ``infos`` carries per-step ``inserted``, ``positive``, ``progress`` and ``socket_pose``
    (``pan``, ``tilt``), aligned with the observations, as the insertion envs' demos do.
    """
    import minari
    from minari.data_collector import EpisodeBuffer

    env = SquareSocketEnv(terminate_on_success=False, **env_kwargs)
    buffers = []
    for i, ep in enumerate(scripted_episodes(n_positive, n_negative, seed, steps, **env_kwargs)):
        t = len(ep["action"])
        buffers.append(
            EpisodeBuffer(
                id=i,
                observations={"state": ep["state"], "image": ep["image"]},
                actions=ep["action"],
                rewards=ep["inserted"][1:].astype(np.float64).tolist(),
                terminations=[False] * t,
                truncations=[False] * (t - 1) + [True],
                infos={
                    "inserted": ep["inserted"],
                    "positive": ep["positive"],
                    "progress": ep["progress"],
                    "socket_pose": {"pan": ep["pan"], "tilt": ep["tilt"]},
                },
            )
        )
    with warnings.catch_warnings():  # no env spec / permalink for a synthetic dataset
        warnings.simplefilter("ignore", UserWarning)
        return minari.create_dataset_from_buffers(
            dataset_id,
            buffers,
            observation_space=env.observation_space,
            action_space=env.action_space,
            algorithm_name="reward_vision.synthetic scripted demos",
            author="reward_vision",
            author_email="n/a",
            description="Synthetic square-socket insertion demos (positive and negative)",
        )


def make_folder_dataset(
    root: str | Path, n_positive: int, n_negative: int, seed: int = 0, steps: int = 30
) -> Path:
    """Write scripted demos in the real-robot folder format: images/*.png + labels.csv, into a
    new or empty folder (``DataError`` for one that holds anything: it may be a real dataset)."""
    root = Path(root)
    if root.exists() and any(root.iterdir()):
        raise DataError(f"{root} is not empty; write the synthetic dataset to a new folder")
    (root / "images").mkdir(parents=True, exist_ok=True)
    with open(root / "labels.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["file", "episode", "inserted", "pan"])
        for e, ep in enumerate(scripted_episodes(n_positive, n_negative, seed, steps)):
            for t, (img, ins, pan) in enumerate(
                zip(ep["image"], ep["inserted"], ep["pan"], strict=True)
            ):
                name = f"ep{e:03d}_{t:03d}.png"
                cv2.imwrite(str(root / "images" / name), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
                w.writerow([name, e, int(ins), f"{pan:.6f}"])
    return root
