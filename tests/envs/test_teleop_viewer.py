"""Keyboard teleoperation through the real MuJoCo viewer: ``insertion-envs teleop`` under a
virtual X display (Xvfb), with key presses sent by xdotool as a person's would be.

Slow (the viewer renders in software) and needs ``Xvfb`` and ``xdotool`` (Debian: ``apt-get
install xvfb xdotool``); skipped without them.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from insertion_envs.demos.recording import episode_labels, load_demos

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not (shutil.which("Xvfb") and shutil.which("xdotool")), reason="needs Xvfb and xdotool"
    ),
]
CLI = Path(sys.executable).parent / "insertion-envs"


@pytest.fixture
def display():
    """A fresh Xvfb server; yields its DISPLAY string."""
    read, write = os.pipe()
    server = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write), "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
        pass_fds=(write,),
        stderr=subprocess.DEVNULL,
    )
    os.close(write)
    with os.fdopen(read) as f:
        number = f.readline().strip()
    yield f":{number}"
    server.terminate()
    server.wait(timeout=10)


def _window(env: dict, timeout: float = 60.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = subprocess.run(
            ["xdotool", "search", "--name", "MuJoCo"], env=env, capture_output=True, text=True
        ).stdout.split()
        if found:
            return found[0]
        time.sleep(0.5)
    raise TimeoutError("the MuJoCo viewer window did not appear")


def _read_all(stream, chunks: list[str]) -> None:
    for chunk in iter(lambda: stream.read(64), ""):
        chunks.append(chunk)


def _wait_for(chunks: list[str], text: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while text not in "".join(chunks):
        if time.monotonic() > deadline:
            raise TimeoutError(f"{text!r} not in the session's output: {''.join(chunks)[-500:]}")
        time.sleep(0.2)


def test_keyboard_session_moves_records_discards_and_quits(display, tmp_path):
    env = {**os.environ, "DISPLAY": display, "MUJOCO_GL": "egl"}
    out = tmp_path / "mine"
    session = subprocess.Popen(
        [
            str(CLI),
            "teleop",
            "--env",
            "PegInsertFixed-v0",
            "--out",
            str(out),
            "--max-episode-steps",
            "100",
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    chunks: list[str] = []
    reader = threading.Thread(target=_read_all, args=(session.stdout, chunks), daemon=True)
    reader.start()
    try:
        window = _window(env)
        _wait_for(chunks, "[idle]")  # the session loop runs: key presses are heard

        def press(key: str, times: int = 1, gap: float = 0.1) -> None:
            for _ in range(times):
                subprocess.run(["xdotool", "key", "--window", window, key], env=env, check=True)
                time.sleep(gap)

        press("space", gap=1.0)  # start
        press("f", times=15)  # down at 1 cm/s
        press("Return", gap=1.0)  # stop and save: not inserted -> negative
        press("space", gap=1.0)
        press("w", times=5)
        press("BackSpace", gap=1.0)  # discard
        press("q")
        session.wait(timeout=60)
        reader.join(timeout=10)
    finally:
        if session.poll() is None:
            session.kill()
    output = "".join(chunks)
    assert session.returncode == 0, output[-2000:]
    final = output.strip().splitlines()[-1].split("\r")[-1]
    assert "saved +0 / -1, discarded 1" in final, final
    demos = load_demos(out)
    assert demos.total_episodes == 1
    assert not episode_labels(demos)[0]
    episode = next(demos.iterate_episodes())
    depth = np.asarray(episode.infos["insertion_depth"])
    assert len(episode) >= 5
    assert depth[-1] - depth[0] > 0.005  # F moved the plug down (towards the socket)
