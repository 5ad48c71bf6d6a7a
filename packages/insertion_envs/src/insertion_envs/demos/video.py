"""Episode replay to a GIF (Pillow, always present through Minari) or a video (imageio).

Each frame is the recorded wrist image, upscaled, with a bar along the bottom that turns
green on the observations where the plug is inserted (ground truth) so a viewer sees the
label and the moment of insertion at a glance.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def episode_frames(episode, scale: int = 2) -> list[np.ndarray]:
    """RGB frames (uint8) of an episode with the inserted-flag bar."""
    images = np.asarray(episode.observations["image"])
    inserted = np.asarray(episode.infos["inserted"], dtype=bool)
    frames = []
    for image, flag in zip(images, inserted, strict=True):
        frame = np.repeat(np.repeat(image, scale, axis=0), scale, axis=1)
        bar = np.zeros((4 * scale, frame.shape[1], 3), np.uint8)
        bar[:] = (40, 200, 60) if flag else (120, 120, 120)
        frames.append(np.concatenate([frame, bar], axis=0))
    return frames


def write_episode_video(episode, out: str | os.PathLike, fps: float = 5.0, scale: int = 2):
    """Write an episode's images to ``out`` (.gif with Pillow; other suffixes via imageio)."""
    out = Path(out)
    frames = episode_frames(episode, scale)
    if out.suffix.lower() == ".gif":
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        duration = int(round(1000.0 / fps))
        images[0].save(out, save_all=True, append_images=images[1:], duration=duration, loop=0)
        return out
    try:
        import imageio.v2 as imageio
    except ImportError as err:
        raise ImportError(f"writing {out.suffix} needs imageio (pip install imageio)") from err
    imageio.mimwrite(out, frames, fps=fps)
    return out
