"""Human teleoperation sessions: record, stop, discard, with live feedback of success.

A person drives the arm with an input device (keyboard in the MuJoCo viewer, or a SpaceMouse)
whose readings are twists; :class:`~insertion_envs.demos.teleop.CartesianTeleop` turns them into
joint velocities. :class:`RecordingSession` is the device-independent logic: the episode
state machine, the recorder calls and the feedback line, so it is tested without a display;
:func:`run_viewer_session` is the thin loop around the MuJoCo viewer.

Commands: ``start`` (reset the env and record), ``stop`` (end the episode and save it,
labelled by the ground truth: inserted -> positive), ``discard`` (drop it), ``quit``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from insertion_envs.demos.recording import DemoRecorder
from insertion_envs.demos.teleop import CartesianTeleop


@dataclass
class RecordingSession:
    """Episode state machine of a teleoperation session.

    Args:
        env: the (wrapped) env being driven.
        recorder: where kept episodes go; None to drive without recording.
        seed: first reset seed (incremented per episode).
    """

    env: gym.Env
    recorder: DemoRecorder | None = None
    seed: int = 0
    state: str = "idle"  # idle -> recording -> idle ...
    saved: dict[str, int] = field(default_factory=lambda: {"positive": 0, "negative": 0})
    discarded: int = 0
    steps: int = 0
    last_info: dict[str, Any] = field(default_factory=dict)
    message: str = "press start to record an episode"

    def __post_init__(self):
        self.teleop = CartesianTeleop.for_env(self.env.unwrapped)
        self.observation: dict[str, np.ndarray] | None = None

    def start(self) -> None:
        """Reset the env and start recording (an episode in progress is discarded)."""
        if self.state == "recording":
            self.discard()
        self.observation, info = self.env.reset(seed=self.seed)
        self.seed += 1
        self.steps, self.last_info, self.state = 0, info, "recording"
        if self.recorder is not None:
            self.recorder.begin(self.observation, info)
        self.message = "recording"

    def stop(self) -> bool | None:
        """End the episode and save it; returns its label (None: nothing saved)."""
        if self.state != "recording":
            return None
        self.state = "idle"
        label = self.recorder.finish() if self.recorder is not None else None
        if label is None:
            self.message = "episode not saved (empty, or inserted then pulled out)"
        else:
            self.saved["positive" if label else "negative"] += 1
            self.message = f"saved as {'POSITIVE' if label else 'negative'}"
        return label

    def discard(self) -> None:
        if self.state != "recording":
            return
        self.state = "idle"
        self.discarded += 1
        if self.recorder is not None:
            self.recorder.discard()
        self.message = "episode discarded"

    def step(self, twist: np.ndarray) -> None:
        """Apply a twist for one env step (only while recording); an episode that ends
        (success, safety or the time limit) is stopped and saved automatically."""
        if self.state != "recording":
            return
        action = self.teleop(np.asarray(twist, dtype=float))
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        self.observation, self.last_info = obs, info
        if self.recorder is not None:
            self.recorder.step(action, obs, reward, terminated, truncated, info)
        if terminated or truncated:
            self.stop()

    def feedback(self) -> str:
        """One status line: state, step, live ground truth and the tally so far."""
        info = self.last_info
        inserted = "INSERTED" if info.get("inserted") else "not inserted"
        depth = 1000.0 * float(info.get("insertion_depth", np.nan))
        return (
            f"[{self.state}] step {self.steps} | {inserted} (depth {depth:.1f} mm) | "
            f"saved +{self.saved['positive']} / -{self.saved['negative']}, "
            f"discarded {self.discarded} | {self.message}"
        )

    def command(self, name: str) -> None:
        """Dispatch a command by name (``start``, ``stop``, ``discard``)."""
        {"start": self.start, "stop": self.stop, "discard": self.discard}[name]()


def run_viewer_session(
    session: RecordingSession,
    device,
    max_episodes: int | None = None,
    on_open: Callable[[], None] | None = None,
):
    """Drive ``session`` from ``device`` in the MuJoCo passive viewer until it is closed.

    ``device`` provides ``key_callback(keycode)`` (or None), ``poll() -> (twist, commands)``,
    ``help()``, and optionally ``status()`` (shown after the session's feedback line).
    ``on_open()`` runs once the viewer is open, before the first step.
    """
    import time

    import mujoco.viewer

    env = session.env.unwrapped
    key_callback = getattr(device, "key_callback", None)
    with mujoco.viewer.launch_passive(env.model, env.data, key_callback=key_callback) as viewer:
        if on_open is not None:
            on_open()
        print(device.help())
        while viewer.is_running():
            tick = time.monotonic()
            twist, commands = device.poll()
            for name in commands:
                if name == "quit":
                    return session
                session.command(name)
            session.step(twist)
            viewer.sync()
            status = device.status() if hasattr(device, "status") else ""
            line = f"{session.feedback()} | {status}" if status else session.feedback()
            print("\r" + line.ljust(130), end="", flush=True)
            if max_episodes is not None and sum(session.saved.values()) >= max_episodes:
                return session
            time.sleep(max(0.0, env.dt - (time.monotonic() - tick)))
    return session
