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
* ``past_the_edge``: goes down just beside the socket block, its tip below the block's face:
  from the wrist camera the tip disappears behind the block as it would into the hole (an
  agent trained without this negative found that the reward classifiers took it for inserted).

The clip (``ClipInsert*``) keeps ``hover``, ``pull_away`` and ``tilt_jam`` as they are, and has
its own ``miss_probe`` (a wider miss: a prong is 4 mm across) and ``stop_short`` (barbs on the
lips, not past them), plus:

* ``one_prong``: rolls the clip 0.13-0.16 rad about the housing's x axis (one prong lower than
  the other), pushes until the point between the prong tips is 3.5-4.5 mm in and holds there:
  the lower prong snaps in, the higher one stays on its lip;
* ``misaligned_prongs``: the clip turned 0.25-0.4 rad about its axis against the housing, so
  the prongs land beside their holes, and pushed there;
* ``slide_on_face``: lands on the housing's face 5-13 mm off the holes and slides to and fro
  at that radius while pressing, over the face's half on the wrist camera's side (+x), where
  the clip hides the holes from the camera (an agent trained without this negative found that
  the reward classifiers took the clip resting on the face 5-11 mm off, on that side, for
  inserted);
* ``edge_hover``: goes to an edge of the housing, and weaves in and out across it while coming
  down from 6 mm above the face to its height (an agent found that the classifiers took the
  clip half over the housing's edge, just above the face, for inserted); the edge taken turns
  from episode to episode (+x, -x, +y, -y).

A guard makes "never succeeds" hold by construction: it reads the true depth (a scripted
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
from insertion_envs.peg_env import HOLE, SUCCESS_DEPTH

#: Past this true depth (m) the guard retracts: 5 mm short of counting as inserted.
GUARD_DEPTH = SUCCESS_DEPTH - 0.005
#: A clip prong is seated with its tip about 4.7 mm in (barb catch 2.5 mm above the tip, below
#: the 2 mm lip); past this depth of the *shallower* prong tip (1 mm short) the guard retracts.
CLIP_GUARD_DEPTH = HOUSING.lip_thickness + CATCH_MARGIN + CLIP.barb_height - 0.001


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
        yaw_error = float(self.rng.normal(0.0, self.noise.yaw_std)) if is_keyed(self.env) else 0.0
        socket_x = believed_socket_x(self.env, axis, yaw_error)
        self.basis = socket_basis(axis, socket_x)
        self.orientation = aligned_orientation(axis, socket_x)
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

    def guard_margin(self) -> float:
        """How much further in (m, ground truth) the plug tip may go before the guard: the
        peg's tip to ``GUARD_DEPTH``; for the clip, the shallower prong tip to
        ``CLIP_GUARD_DEPTH`` (the deeper one may be seated)."""
        if not is_keyed(self.env):
            return GUARD_DEPTH - self.true_depth()
        opening, frame = self.env.socket_frame()
        depths = [
            -(frame.T @ (self.env.data.site(f"prong_{name}_tip").xpos - opening))[2]
            for name in PRONG_SIDES
        ]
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


class MissAndProbe(NegativeDemonstrator):
    """Lands 3.5-6 mm beside the hole and probes there in small pressing circles."""

    name = "miss_probe"
    #: How far beside the hole (m) it lands, drawn uniformly.
    miss_range = (0.0035, 0.006)

    def _setup(self) -> None:
        angle = self.rng.uniform(0.0, 2.0 * np.pi)
        self.miss = self.rng.uniform(*self.miss_range) * np.array([np.cos(angle), np.sin(angle)])

    def target(self, local: np.ndarray) -> np.ndarray:
        if self.phase == "approach":
            if not self._approach(local, self.miss):
                return np.array([*self.miss, 0.006])
            self.phase, self.t0 = "probe", self.t
        angle = 2.0 * np.pi * (self.t - self.t0) / 8.0
        circle = self.miss + 0.001 * np.array([np.cos(angle), np.sin(angle)])
        return np.array([*circle, -0.003])


class PastTheEdge(NegativeDemonstrator):
    """Lowers the plug 4-15 mm outside the socket block's edge, 3-8 mm below its face (the
    env's ``beside_socket`` safety stop ends most of these episodes there: the classifiers
    still see the approach past the edge)."""

    name = "past_the_edge"
    #: Distance (m) of the tip outside the block's edge, and depth below the face.
    beyond_range = (0.004, 0.015)
    depth_range = (0.003, 0.008)

    def _setup(self) -> None:
        angle = self.rng.uniform(0.0, 2.0 * np.pi)
        direction = np.array([np.cos(angle), np.sin(angle)])
        # To the block's square edge along that direction, then beyond it.
        edge = HOLE.half_width / np.abs(direction).max()
        self.point = (edge + self.rng.uniform(*self.beyond_range)) * direction
        self.depth = self.rng.uniform(*self.depth_range)

    def target(self, local: np.ndarray) -> np.ndarray:
        if self.phase == "approach":
            if not self._approach(local, self.point):
                return np.array([*self.point, 0.006])
            self.phase = "down"
        return np.array([*self.point, -self.depth])


class StopShort(NegativeDemonstrator):
    """Goes for the hole, stops 2-8 mm in (or on the rim, if it misses) and holds."""

    name = "stop_short"
    #: How deep (m) it stops, drawn uniformly.
    depth_range = (0.002, 0.008)

    def _setup(self) -> None:
        self.stop_depth = self.rng.uniform(*self.depth_range)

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


class PullAway(NegativeDemonstrator):
    """Comes down to 10-30 mm above the socket, then rises to 60-95 mm above the opening and
    drifts up to 15 mm sideways there, never touching the socket."""

    name = "pull_away"

    def __init__(self, env, rng=None, noise=None, speed: float = 0.03):
        super().__init__(env, rng, noise, speed)

    def _setup(self) -> None:
        self.turn_height = self.rng.uniform(0.010, 0.030)
        self.top = self.rng.uniform(0.060, 0.095)
        angle = self.rng.uniform(0.0, 2.0 * np.pi)
        self.offset = self.rng.uniform(0.0, 0.015) * np.array([np.cos(angle), np.sin(angle)])

    def target(self, local: np.ndarray) -> np.ndarray:
        if self.phase == "approach":
            if local[2] > self.turn_height + 0.001:
                return np.array([0.0, 0.0, self.turn_height])
            self.phase = "away"
        wobble = 0.003 * np.array([np.sin(0.3 * self.t), np.cos(0.4 * self.t)])
        return np.array([*(self.offset + wobble), self.top])


class ClipMissAndProbe(MissAndProbe):
    """``miss_probe`` for the clip: lands 5-8 mm off (the prongs are 4 mm across, the holes
    5.4 mm across and 7 mm along the prong line) and probes there."""

    miss_range = (0.005, 0.008)


class ClipStopShort(StopShort):
    """``stop_short`` for the clip: goes for the holes and stops with the prong tips 0.5-2.5 mm
    in, the barbs on the lips or just riding them (a prong is seated with its tip ~4.7 mm in)."""

    depth_range = (0.0005, 0.0025)


class ClipTiltAndJam(TiltAndJam):
    """``tilt_jam`` for the clip: tilted 0.12-0.2 rad about the housing's y axis (the prong
    line), either way, so that both prongs lean across their holes and wedge in them. (Tilted
    about the x axis one prong goes lower than the other: that is ``one_prong``.)"""

    def _setup(self) -> None:
        tilt = self.rng.choice([-1.0, 1.0]) * self.rng.uniform(0.12, 0.2)
        self.orientation = _rotation(self.basis[:, 1], tilt) @ self.orientation


class OneProng(NegativeDemonstrator):
    """The clip rolled 0.13-0.16 rad about the housing's x axis, either way, so that one prong
    is ~2 mm lower than the other; pushed until the point between the tips is 3.5-4.5 mm in,
    then held there: the lower prong snaps in under its lip, the higher one stays on its lip
    (``info["prongs_seated"]`` tells which). Firm push, as for a positive clip insertion."""

    name = "one_prong"
    #: The prongs have 0.7 mm of play across their holes: to get one in without a search the
    #: demonstrator lines the clip up carefully (its belief within ~0.7 mm, not 2 mm).
    careful = PoseNoise(position_std=0.0004, position_max=0.0007, height_std=0.001)

    def __init__(self, env, rng=None, noise=None, speed: float = 0.02, lead: float = 0.01):
        super().__init__(env, rng, noise if noise is not None else self.careful, speed)
        self.lead = lead

    def _setup(self) -> None:
        self.roll = self.rng.choice([-1.0, 1.0]) * self.rng.uniform(0.13, 0.16)
        self.orientation = _rotation(self.basis[:, 0], self.roll) @ self.orientation
        self.depth = self.rng.uniform(0.0035, 0.0045)

    def target(self, local: np.ndarray) -> np.ndarray:
        if self.phase == "approach":
            if not self._approach(local, np.zeros(2), height=0.008):
                return np.array([0.0, 0.0, 0.008])
            self.phase = "push"
        return np.array([0.0, 0.0, max(local[2] - self.lead, -self.depth)])


class MisalignedProngs(NegativeDemonstrator):
    """The clip turned 0.25-0.4 rad about its axis, either way, against the housing (a person
    misjudging its yaw): lowered onto the believed centre and pushed, the prongs land beside
    their holes (3.5-5.5 mm off across them) on the housing's face."""

    name = "misaligned_prongs"

    def _setup(self) -> None:
        self.yaw = self.rng.choice([-1.0, 1.0]) * self.rng.uniform(0.25, 0.4)
        self.orientation = _rotation(self.basis[:, 2], self.yaw) @ self.orientation

    def target(self, local: np.ndarray) -> np.ndarray:
        if self.phase == "approach":
            if not self._approach(local, np.zeros(2), height=0.008):
                return np.array([0.0, 0.0, 0.008])
            self.phase = "push"
        return np.array([0.0, 0.0, -0.006])


class SlideOnFace(NegativeDemonstrator):
    """Lands on the housing's face 5-13 mm off the holes (the point between the prong tips
    from the believed centre), presses and slides to and fro round the centre at that radius,
    over the half of the face on the +x side of the holes (bearings -100 to +100 degrees from
    +x; one sweep there and back in 16-24 steps, 3.2-4.8 s): the prongs stay on the face. On
    that side, towards the wrist camera, the clip hides the holes from it, as when inserted."""

    name = "slide_on_face"
    radius_range = (0.005, 0.013)
    #: Half-width (rad) of the arc swept, about the socket frame's +x.
    sweep = np.radians(100.0)

    def _setup(self) -> None:
        self.radius = self.rng.uniform(*self.radius_range)
        self.phase_angle = self.rng.uniform(0.0, 2.0 * np.pi)
        self.rate = self.rng.choice([-1.0, 1.0]) * 2.0 * np.pi / self.rng.uniform(16, 24)

    def _on_arc(self) -> np.ndarray:
        bearing = self.sweep * np.sin(self.phase_angle)
        return self.radius * np.array([np.cos(bearing), np.sin(bearing)])

    def target(self, local: np.ndarray) -> np.ndarray:
        if self.phase == "approach":
            if not self._approach(local, self._on_arc()):
                return np.array([*self._on_arc(), 0.006])
            self.phase = "slide"
        self.phase_angle += self.rate
        return np.array([*self._on_arc(), -0.002])


class EdgeHover(NegativeDemonstrator):
    """At one edge of the housing (the clip's centre over the edge: across x, the block's
    side; along y, where a prong would be over the block's end), weaving across it 6 mm in and
    out every 2 s and drifting along it, while coming down from 6 mm above the face to the
    face's height over 4 s (over the block it touches the face). Each instance takes the
    edges in turn, +x first, so that a few episodes see every side."""

    name = "edge_hover"
    sides = ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))  # (axis, sign) of each edge, in turn

    def __init__(self, env, rng=None, noise=None, speed: float = 0.03):
        super().__init__(env, rng, noise, speed)
        self.episodes = 0

    def _setup(self) -> None:
        self.axis, self.sign = self.sides[self.episodes % len(self.sides)]
        self.episodes += 1
        edges = (HOUSING.half_width, HOUSING.half_length - CLIP.half_spacing)
        self.edge = edges[self.axis]
        self.along = self.rng.uniform(-0.008, 0.008)
        self.drift = self.rng.choice([-1.0, 1.0]) * 0.0005

    def _point(self, across: float, along: float) -> np.ndarray:
        point = np.zeros(2)
        point[self.axis], point[1 - self.axis] = self.sign * across, along
        return point

    def target(self, local: np.ndarray) -> np.ndarray:
        if self.phase == "approach":
            start = self._point(self.edge + 0.006, self.along)
            if not self._approach(local, start, height=0.006):
                return np.array([*start, 0.006])
            self.phase, self.t0 = "weave", self.t
        k = self.t - self.t0
        across = self.edge + 0.006 * np.cos(2.0 * np.pi * k / 10.0)
        height = 0.006 * max(0.0, 1.0 - k / 20.0)
        return np.array([*self._point(across, self.along + self.drift * k), height])


#: Failure strategies per task (env id prefix), by name. Collection takes them in turn, in this
#: order: of 25 clip negatives the first 7 strategies get 3 episodes, the last 2 get 2, so the
#: ones that guard the wrist camera's blind spots (``slide_on_face``, ``edge_hover``) come early.
NEGATIVE_STRATEGIES: dict[str, dict[str, type[NegativeDemonstrator]]] = {
    "PegInsert": {
        cls.name: cls
        for cls in (
            MissAndProbe,
            StopShort,
            TiltAndJam,
            Hover,
            PastTheEdge,
            PullAway,
        )
    },
    "ClipInsert": {
        cls.name: cls
        for cls in (
            ClipMissAndProbe,
            ClipStopShort,
            SlideOnFace,
            EdgeHover,
            ClipTiltAndJam,
            OneProng,
            MisalignedProngs,
            Hover,
            PullAway,
        )
    },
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
