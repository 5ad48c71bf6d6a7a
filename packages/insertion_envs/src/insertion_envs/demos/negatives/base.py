"""The base of the scripted negative demonstrators: a believed socket, a target each step, and
the guard that makes "never succeeds" hold by construction. It reads the true depth (a scripted
demonstrator may) and, past a per-task limit (the peg tip ``GUARD_DEPTH`` in; the clip's
shallower prong tip ``CLIP_GUARD_DEPTH`` in, 1 mm before its barb would catch), pulls the plug
back out. The recording then checks the ground truth on every step anyway.
"""

from __future__ import annotations

import numpy as np

from insertion_envs.base_env import InsertionEnv
from insertion_envs.clip_env import CATCH_MARGIN, CLIP, HOUSING
from insertion_envs.clip_parts import PRONG_SIDES
from insertion_envs.controllers import aligned_orientation
from insertion_envs.demos.scripted import (
    PoseNoise,
    believed_socket,
    believed_socket_x,
    is_keyed,
    socket_basis,
)
from insertion_envs.demos.teleop import CartesianTeleop, pose_twist
from insertion_envs.peg_env import SUCCESS_DEPTH

#: Past this true depth (m) the guard retracts: 5 mm short of counting as inserted.
GUARD_DEPTH = SUCCESS_DEPTH - 0.005
#: A clip prong is seated with its tip about 4.7 mm in (barb catch 2.5 mm above the tip, below
#: the 2 mm lip); past this depth of the *shallower* prong tip (1 mm short) the guard retracts.
CLIP_GUARD_DEPTH = HOUSING.lip_thickness + CATCH_MARGIN + CLIP.barb_height - 0.001


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """The rotation by ``angle`` (rad) about ``axis`` (Rodrigues' formula)."""
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


class NegativeDemonstrator:
    """Base of the failure strategies: a believed socket, a target each step, the guard.

    Subclasses set ``name`` and implement :meth:`target` (a point in the believed socket frame,
    z along its axis) and may override :meth:`_setup` (per-episode randomisation).
    """

    name = "negative"
    #: Whether the believed frame's x is the socket's own (the block's side) also for a round
    #: plug, whose frame is otherwise any lateral one: for strategies placed by the block's edges.
    square_to_socket = False

    def __init__(
        self,
        env: InsertionEnv,
        rng: np.random.Generator | None = None,
        noise: PoseNoise | None = None,
        speed: float = 0.02,
    ):
        self.env = env
        self.rng = rng if rng is not None else np.random.default_rng()
        self.noise = noise if noise is not None else PoseNoise()
        self.teleop = CartesianTeleop.for_env(env)
        self.speed = speed
        self.phase = "approach"

    def reset(self) -> None:
        """Draw this episode's belief and strategy parameters (call after ``env.reset``)."""
        position_error, axis_error = self.noise.sample(self.rng)
        self.centre, axis = believed_socket(self.env, position_error, axis_error)
        yaw_error = float(self.rng.normal(0.0, self.noise.yaw_std)) if is_keyed(self.env) else 0.0
        socket_x = believed_socket_x(self.env, axis, yaw_error)
        self.orientation = aligned_orientation(axis, socket_x)
        if socket_x is None and self.square_to_socket:
            socket_x = self.env.socket_frame()[1][:, 0]
        self.basis = socket_basis(axis, socket_x)
        self.phase, self.t = "approach", 0
        self._setup()

    def _setup(self) -> None:
        """Per-episode parameters of the strategy."""

    def target(self, local: np.ndarray) -> np.ndarray:
        """Next tip target (believed socket frame) given the tip there."""
        raise NotImplementedError

    def true_depth(self) -> float:
        """Ground-truth depth of the tip below the opening (m), for the guard."""
        return float(-self.env.tip_in_socket_frame()[2])

    def guard_margin(self) -> float:
        """How much further in (m, ground truth) the plug tip may go before the guard: the
        peg's tip to ``GUARD_DEPTH``; for the clip, the shallower prong tip to
        ``CLIP_GUARD_DEPTH`` (the deeper one may be seated)."""
        if not is_keyed(self.env):
            return GUARD_DEPTH - self.true_depth()
        depths = [-self.env.prong_tip(name)[2] for name in PRONG_SIDES]
        return CLIP_GUARD_DEPTH - float(min(depths))

    def guard_tripped(self) -> bool:
        """Whether the plug is past the guard (ground truth): it is then pulled back out."""
        return self.guard_margin() < 0.0

    def __call__(self, observation=None) -> np.ndarray:
        tip, flange = self.env.plug_tip()
        local = self.basis.T @ (tip - self.centre)
        goal = self.target(local)
        margin = self.guard_margin()
        if margin < 0.0:
            self.phase = "guard"
            goal = np.array([local[0], local[1], local[2] + 0.01])
        self.t += 1
        world = self.centre + self.basis @ goal
        # Never aim past the guard either: a firm push covers several mm in one 0.2 s step,
        # enough to snap a clip in between two checks.
        opening, frame = self.env.socket_frame()
        axis = frame[:, 2]
        floor = -(tip - opening) @ axis + margin  # deepest allowed tip depth, true frame
        depth = -(world - opening) @ axis
        if depth > floor:
            world = world + (depth - floor) * axis
        twist = pose_twist(tip, flange, world, self.orientation, max_speed=self.speed)
        return self.teleop(twist)

    def _approach(self, local: np.ndarray, point: np.ndarray, height: float = 0.006) -> bool:
        """Whether the tip has come within 1 mm above ``point`` (lateral, believed frame)."""
        above = np.array([point[0], point[1], height])
        return bool(np.linalg.norm(local - above) < 0.001)
