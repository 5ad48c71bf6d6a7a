"""Scripted negative demonstrators: failure strategies that never insert.

The paper gives as many *negative* demonstrations as positive ones, "in which we do not solve
the task and instead probe different possible failure modes"; the critic's demonstration
classifier learns from the contrast. Each strategy here is one such failure mode, made
plausible (it touches the socket, it is near the hole, it pushes) so that the contrast teaches
something:

* ``miss_probe``: believes the hole is 3.5-6 mm off, lands there and probes around the wrong
  spot with small circles, pressing on the socket face beside the hole;
* ``stop_short``: finds the hole (as the positive demonstrator would believe it) but stops at
  2-8 mm deep and holds there, short of the 15 mm that counts as inserted;
* ``tilt_jam``: comes in tilted 0.12-0.2 rad and pushes, so the plug wedges on the rim;
* ``hover``: hesitates above the socket and never commits to touching it.

Clip strategies (one prong only, misaligned prongs) come with the clip envs.

A guard makes "never succeeds" hold by construction: it reads the true insertion depth (a
scripted demonstrator may) and, past ``GUARD_DEPTH``, pulls the plug back out. The recording
then checks the ground truth on every step anyway.
"""

from __future__ import annotations

import numpy as np

from insertion_envs.base_env import InsertionEnv
from insertion_envs.controllers import aligned_orientation
from insertion_envs.demos.scripted import PoseNoise, believed_socket, socket_basis
from insertion_envs.demos.teleop import CartesianTeleop, pose_twist
from insertion_envs.peg_env import SUCCESS_DEPTH

#: Past this true depth (m) the guard retracts: 5 mm short of counting as inserted.
GUARD_DEPTH = SUCCESS_DEPTH - 0.005


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


class NegativeDemonstrator:
    """Base of the failure strategies: a believed socket, a target each step, the guard.

    Subclasses set ``name`` and implement :meth:`target` (a point in the believed socket frame,
    z along its axis) and may override :meth:`_setup` (per-episode randomisation).
    """

    name = "negative"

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
        self.basis = socket_basis(axis)
        self.orientation = aligned_orientation(axis)
        self.phase, self.t = "approach", 0
        self._setup()

    def _setup(self) -> None:
        """Per-episode parameters of the strategy."""

    def target(self, local: np.ndarray) -> np.ndarray:
        """Next tip target (believed socket frame) given the tip there."""
        raise NotImplementedError

    def true_depth(self) -> float:
        """Ground-truth depth of the tip below the opening (m), for the guard."""
        opening, frame = self.env.socket_frame()
        tip, _ = self.env.plug_tip()
        return float(-(frame.T @ (tip - opening))[2])

    def __call__(self, observation=None) -> np.ndarray:
        tip, flange = self.env.plug_tip()
        local = self.basis.T @ (tip - self.centre)
        goal = self.target(local)
        if self.true_depth() > GUARD_DEPTH:
            self.phase = "guard"
            goal = np.array([local[0], local[1], local[2] + 0.01])
        self.t += 1
        world = self.centre + self.basis @ goal
        twist = pose_twist(tip, flange, world, self.orientation, max_speed=self.speed)
        return self.teleop(twist)

    def _approach(self, local: np.ndarray, point: np.ndarray, height: float = 0.006) -> bool:
        """Whether the tip has come within 1 mm above ``point`` (lateral, believed frame)."""
        above = np.array([point[0], point[1], height])
        return bool(np.linalg.norm(local - above) < 0.001)


class MissAndProbe(NegativeDemonstrator):
    """Lands 3.5-6 mm beside the hole and probes there in small pressing circles."""

    name = "miss_probe"

    def _setup(self) -> None:
        angle = self.rng.uniform(0.0, 2.0 * np.pi)
        self.miss = self.rng.uniform(0.0035, 0.006) * np.array([np.cos(angle), np.sin(angle)])

    def target(self, local: np.ndarray) -> np.ndarray:
        if self.phase == "approach":
            if not self._approach(local, self.miss):
                return np.array([*self.miss, 0.006])
            self.phase, self.t0 = "probe", self.t
        angle = 2.0 * np.pi * (self.t - self.t0) / 8.0
        circle = self.miss + 0.001 * np.array([np.cos(angle), np.sin(angle)])
        return np.array([*circle, -0.003])


class StopShort(NegativeDemonstrator):
    """Goes for the hole, stops 2-8 mm in (or on the rim, if it misses) and holds."""

    name = "stop_short"

    def _setup(self) -> None:
        self.stop_depth = self.rng.uniform(0.002, 0.008)

    def target(self, local: np.ndarray) -> np.ndarray:
        if self.phase == "approach":
            if not self._approach(local, np.zeros(2)):
                return np.array([0.0, 0.0, 0.006])
            self.phase = "in"
        return np.array([local[0], local[1], -self.stop_depth])


class TiltAndJam(NegativeDemonstrator):
    """Tilts the plug 0.12-0.2 rad and pushes it onto the hole, where it wedges."""

    name = "tilt_jam"

    def _setup(self) -> None:
        angle = self.rng.uniform(0.0, 2.0 * np.pi)
        lateral = self.basis @ np.array([np.cos(angle), np.sin(angle), 0.0])
        self.orientation = _rotation(lateral, self.rng.uniform(0.12, 0.2)) @ self.orientation

    def target(self, local: np.ndarray) -> np.ndarray:
        if self.phase == "approach":
            if not self._approach(local, np.zeros(2), height=0.008):
                return np.array([0.0, 0.0, 0.008])
            self.phase = "jam"
        return np.array([0.0, 0.0, -0.012])


class Hover(NegativeDemonstrator):
    """Comes near, hesitates 3-15 mm above the socket drifting about, never touches it."""

    name = "hover"

    def _setup(self) -> None:
        self.height = self.rng.uniform(0.003, 0.015)
        self.drift = self.rng.uniform(-0.004, 0.004, size=2)

    def target(self, local: np.ndarray) -> np.ndarray:
        wobble = 0.002 * np.array([np.sin(0.4 * self.t), np.cos(0.3 * self.t)])
        return np.array([*(self.drift + wobble), self.height])


#: Failure strategies per task (env id prefix), by name.
NEGATIVE_STRATEGIES: dict[str, dict[str, type[NegativeDemonstrator]]] = {
    "PegInsert": {cls.name: cls for cls in (MissAndProbe, StopShort, TiltAndJam, Hover)},
}


def strategies_for(env_id: str) -> dict[str, type[NegativeDemonstrator]]:
    """The failure strategies of the task of ``env_id`` (e.g. ``PegInsertRandom-v0``)."""
    for task, strategies in NEGATIVE_STRATEGIES.items():
        if env_id.split(":")[-1].startswith(task):
            return strategies
    raise KeyError(
        f"no negative demonstrators for {env_id}; known tasks: {list(NEGATIVE_STRATEGIES)}"
    )


def make_negative(
    env_id: str, strategy: str, env: InsertionEnv, rng: np.random.Generator | None = None
) -> NegativeDemonstrator:
    """A failure-strategy demonstrator for ``env`` (unwrapped) by name."""
    strategies = strategies_for(env_id)
    if strategy not in strategies:
        raise KeyError(
            f"unknown strategy {strategy!r} for {env_id}; choose from {list(strategies)}"
        )
    return strategies[strategy](env, rng)
