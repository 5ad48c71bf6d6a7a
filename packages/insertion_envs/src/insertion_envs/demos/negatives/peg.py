"""The peg's failure strategies (``PegInsert*``); ``hover`` and ``pull_away`` serve the clip too.

* ``miss_probe``: believes the hole is 3.5-6 mm off, lands there and probes around the wrong
  spot with small circles, pressing on the socket face beside the hole;
* ``stop_short``: finds the hole as the positive demonstrator does, but stops 2-8 mm deep and
  holds there, short of the 15 mm that counts as inserted;
* ``tilt_jam``: comes in tilted 0.12-0.2 rad and pushes, so the plug wedges on the rim;
* ``hover``: hesitates above the socket and never commits to touching it;
* ``past_the_edge``: goes down just beside the socket block, its tip below the block's face:
  from the wrist camera the tip disappears behind the block as it would into the hole (an
  agent trained without this negative found that the reward classifiers took it for inserted);
* ``pull_away``: comes down towards the socket, then rises well above it and drifts there;
* ``slide_on_face`` and ``edge_hover`` (:mod:`.face`) with the block's geometry: the plug slid
  on the face 6-13 mm off the hole, and weaving across the block's edges (an agent trained on
  the less random socket without them found that the reward classifiers took the plug resting
  on the face about 6 mm off on the camera's side, and over the block's edge, for inserted).
"""

from __future__ import annotations

import numpy as np

from insertion_envs.base_env import InsertionEnv
from insertion_envs.demos.negatives.base import NegativeDemonstrator, rotation
from insertion_envs.demos.negatives.face import EdgeHover, SlideOnFace
from insertion_envs.demos.scripted import ScriptedInserter
from insertion_envs.peg_env import HOLE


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
    """Finds the hole as the positive demonstrator does (:class:`ScriptedInserter`: approach,
    touch-down, spiral search), stops once the tip is 2-8 mm in and holds it there; where the
    search does not find the hole within the episode, it ends searching on the face, as the
    positive demonstrator's failures do.

    Aiming straight down at a believed hole, as it once did, entered in 5-6 of 20 episodes: the
    belief is off by more than the clearance, and the plug then slid across the face.
    """

    name = "stop_short"
    #: How deep (m) it stops, drawn uniformly.
    depth_range = (0.002, 0.008)
    #: Whether the inserter hands over before the drawn depth: once it has caught the hole, or
    #: where its next step, as far as its last, would pass that depth. The clip's does (in one
    #: step its push snaps the barbs in, measured: 1.2 -> 3.7 -> 4.7 mm, seated); the peg's goes
    #: on to the depth, as its push centres the plug in the bore, and backs up from an overshoot.
    hand_over_early = False

    def __init__(self, env: InsertionEnv, rng: np.random.Generator | None = None, **kwargs):
        super().__init__(env, rng, **kwargs)
        self.inserter = ScriptedInserter(env, self.rng, noise=self.noise)

    def _setup(self) -> None:
        self.stop_depth = self.rng.uniform(*self.depth_range)
        self.inserter.reset()
        self.hold: np.ndarray | None = None
        self._last_depth: float | None = None

    def __call__(self, observation=None) -> np.ndarray:
        depth = self.true_depth()
        reach = depth
        if self.hand_over_early:
            if self.inserter.phase == "insert":
                reach = np.inf
            elif self._last_depth is not None and depth > 0.0:  # in the opening already
                reach = depth + max(depth - self._last_depth, 0.0)
        self._last_depth = depth
        if self.hold is None and reach < self.stop_depth:
            self.t += 1
            return self.inserter(observation)
        # the base's slower servo takes the tip to the drawn depth (back up, where the last
        # push went past it) and holds it there, under the guard
        return super().__call__(observation)

    def target(self, local: np.ndarray) -> np.ndarray:
        if self.hold is None:
            self.phase = "hold"
            self.hold = local + np.array([0.0, 0.0, self.true_depth() - self.stop_depth])
        return self.hold


class TiltAndJam(NegativeDemonstrator):
    """Tilts the plug 0.12-0.2 rad and pushes it onto the hole, where it wedges."""

    name = "tilt_jam"

    def _setup(self) -> None:
        angle = self.rng.uniform(0.0, 2.0 * np.pi)
        lateral = self.basis @ np.array([np.cos(angle), np.sin(angle), 0.0])
        self.orientation = rotation(lateral, self.rng.uniform(0.12, 0.2)) @ self.orientation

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


class PegSlideOnFace(SlideOnFace):
    """``slide_on_face`` for the peg: 6-13 mm off the hole's centre (the plug, 10 mm across,
    overhangs the 10.5 mm hole's rim at the near end), pressing 0.5 mm, sweeping round the
    whole face (bearings within 180 degrees of +x), one sweep there and back in 40-60 steps.
    Slower than the clip's: at the clip's pace the speed limit made the tip cut across the
    circle, over the hole."""

    radius_range = (0.006, 0.013)
    sweep = np.pi
    press = 0.0005
    period_range = (40, 60)


class PegEdgeHover(EdgeHover):
    """``edge_hover`` for the peg: the plug's centre over the square block's edges, 30 mm
    from the hole, starting up to 15 mm from an edge's middle and drifting along it, ending
    1 mm below the believed face so that it touches the face over the block despite the
    belief's height error (1 mm std); beyond the edge that is still above the
    ``beside_socket`` stop (3 mm below). Every other episode takes the +x edge, the wrist
    camera's side, where the plug hides the hole from the camera: with it in one episode of
    three, classifiers whose held-out split took that episode rewarded the plug there."""

    sides = ((0, 1.0), (1, 1.0), (0, 1.0), (1, -1.0), (0, 1.0), (0, -1.0))
    along_range = (-0.015, 0.015)
    final_height = -0.001

    def edges(self) -> tuple[float, float]:
        return HOLE.half_width, HOLE.half_width
