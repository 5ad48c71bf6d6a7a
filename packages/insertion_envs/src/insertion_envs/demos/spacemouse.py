"""SpaceMouse teleoperation (the paper's 6-D mouse), through the optional ``pyspacemouse``.

Install with ``pip install insertion_envs[spacemouse]``. The device's six axes (each in
[-1, 1]) are scaled to a twist; a dead band removes the drift of a puck at rest. Buttons: left
starts / stops-and-saves (toggle), right discards.
"""

from __future__ import annotations

import numpy as np


class SpaceMouseUnavailable(ImportError):
    """pyspacemouse (the ``spacemouse`` extra) is not installed."""


def _import_pyspacemouse():
    try:
        import pyspacemouse
    except ImportError as err:
        raise SpaceMouseUnavailable(
            "SpaceMouse teleoperation needs the optional extra: "
            "pip install 'insertion_envs[spacemouse]'"
        ) from err
    return pyspacemouse


def axes_to_twist(
    axes: np.ndarray, linear_speed: float = 0.015, angular_speed: float = 0.15, dead_band=0.08
) -> np.ndarray:
    """Twist (6,) from the six axes (x y z roll pitch yaw, each in [-1, 1])."""
    axes = np.clip(np.asarray(axes, dtype=float), -1.0, 1.0)
    # Rescale past the dead band so that motion starts smoothly from zero.
    magnitude = np.clip((np.abs(axes) - dead_band) / (1.0 - dead_band), 0.0, 1.0)
    scaled = np.sign(axes) * magnitude
    return np.concatenate([scaled[:3] * linear_speed, scaled[3:] * angular_speed])


class ButtonEdges:
    """Turns button states into commands on presses (edges), as the session expects."""

    def __init__(self):
        self._previous = (False, False)
        self._recording = False

    def update(self, left: bool, right: bool) -> list[str]:
        commands = []
        if left and not self._previous[0]:
            commands.append("stop" if self._recording else "start")
            self._recording = not self._recording
        if right and not self._previous[1]:
            commands.append("discard")
            self._recording = False
        self._previous = (left, right)
        return commands


class SpaceMouseDevice:
    """Reads the SpaceMouse each step (``poll``), for :func:`human.run_viewer_session`."""

    key_callback = None

    def __init__(self, **twist_kwargs):
        self._device = _import_pyspacemouse()
        if not self._device.open():
            raise OSError("no SpaceMouse found (is it plugged in and readable?)")
        self.twist_kwargs = twist_kwargs
        self.buttons = ButtonEdges()

    def poll(self) -> tuple[np.ndarray, list[str]]:
        state = self._device.read()
        axes = [state.x, state.y, state.z, state.roll, state.pitch, state.yaw]
        left, right = (bool(b) for b in (list(state.buttons) + [0, 0])[:2])
        return axes_to_twist(axes, **self.twist_kwargs), self.buttons.update(left, right)

    @staticmethod
    def help() -> str:
        return "SpaceMouse teleop: push/twist the puck; left button start/stop+save, right discard"
