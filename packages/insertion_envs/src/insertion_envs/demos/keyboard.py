"""Keyboard teleoperation in the MuJoCo viewer: keys become twists and session commands.

The viewer reports key presses (GLFW key codes, repeated while a key is held). Each press of a
motion key commands its twist for the next ``hold_steps`` env steps, so holding a key moves
steadily and releasing it stops within a fraction of a second. Motion keys (tip frame =
world axes):

    W / S  +x / -x      A / D  +y / -y      R / F  +z / -z   (linear, ``linear_speed``)
    I / K  roll +/-     J / L  pitch +/-    U / O  yaw +/-   (angular, ``angular_speed``)

Speed: MINUS halves, EQUAL doubles both speeds (linear 1 mm/s to 4 cm/s). At the default 1 cm/s
a single press moves the tip 2-4 mm, more than the peg's ~1.2 mm of tolerance (chamfer plus
clearance): approach fast, then slow down to 2.5 mm/s or less to line the plug up.

Commands: SPACE start, ENTER stop and save, BACKSPACE discard, Q quit.
"""

from __future__ import annotations

import numpy as np

#: Key -> (twist component, sign). Components 0-2 linear x y z, 3-5 angular x y z.
MOTION_KEYS: dict[str, tuple[int, float]] = {
    "W": (0, 1.0), "S": (0, -1.0), "A": (1, 1.0), "D": (1, -1.0), "R": (2, 1.0), "F": (2, -1.0),
    "I": (3, 1.0), "K": (3, -1.0), "J": (4, 1.0), "L": (4, -1.0), "U": (5, 1.0), "O": (5, -1.0),
}  # fmt: skip
COMMAND_KEYS = {"SPACE": "start", "ENTER": "stop", "BACKSPACE": "discard", "Q": "quit"}
#: Key -> factor on both speeds.
SPEED_KEYS = {"MINUS": 0.5, "EQUAL": 2.0}
LINEAR_SPEED_RANGE = (0.001, 0.04)  # m/s
#: GLFW key codes of the named keys (letters are their ASCII upper case codes).
GLFW_CODES = {"SPACE": 32, "ENTER": 257, "BACKSPACE": 259, "MINUS": 45, "EQUAL": 61}


def key_name(keycode: int) -> str | None:
    """Name of a GLFW key code in the maps above, if it is one of ours."""
    for name, code in GLFW_CODES.items():
        if keycode == code:
            return name
    if 65 <= keycode <= 90:
        return chr(keycode)
    return None


def key_twist(name: str, linear_speed: float = 0.01, angular_speed: float = 0.1) -> np.ndarray:
    """The twist (6,) a motion key commands; zeros for any other key."""
    twist = np.zeros(6)
    if name in MOTION_KEYS:
        index, sign = MOTION_KEYS[name]
        twist[index] = sign * (linear_speed if index < 3 else angular_speed)
    return twist


class KeyboardDevice:
    """Collects key presses from the viewer thread; :meth:`poll` hands them to the loop.

    Args:
        linear_speed: m/s per held linear key.
        angular_speed: rad/s per held rotation key.
        hold_steps: env steps a single press keeps commanding its twist.
    """

    def __init__(self, linear_speed: float = 0.01, angular_speed: float = 0.1, hold_steps=2):
        self.linear_speed, self.angular_speed, self.hold_steps = (
            linear_speed, angular_speed, hold_steps,
        )  # fmt: skip
        self._held: dict[str, int] = {}
        self._commands: list[str] = []

    def key_callback(self, keycode: int) -> None:
        name = key_name(keycode)
        if name in MOTION_KEYS:
            self._held[name] = self.hold_steps
        elif name in COMMAND_KEYS:
            self._commands.append(COMMAND_KEYS[name])
        elif name in SPEED_KEYS:
            self.scale_speed(SPEED_KEYS[name])

    def scale_speed(self, factor: float) -> None:
        """Multiply both speeds by ``factor``, keeping the linear one in its range."""
        low, high = LINEAR_SPEED_RANGE
        linear = min(max(self.linear_speed * factor, low), high)
        self.angular_speed *= linear / self.linear_speed
        self.linear_speed = linear

    def status(self) -> str:
        return f"speed {1000 * self.linear_speed:.1f} mm/s"

    def poll(self) -> tuple[np.ndarray, list[str]]:
        """The twist for this step (sum of held keys) and the commands since the last poll."""
        twist = sum(
            (key_twist(k, self.linear_speed, self.angular_speed) for k in self._held),
            np.zeros(6),
        )
        self._held = {k: n - 1 for k, n in self._held.items() if n > 1}
        commands, self._commands = self._commands, []
        return twist, commands

    @staticmethod
    def help() -> str:
        return (
            "keyboard teleop: W/S A/D R/F move x/y/z, I/K J/L U/O rotate, -/= slower/faster; "
            "SPACE start, ENTER stop+save, BACKSPACE discard, Q quit"
        )
