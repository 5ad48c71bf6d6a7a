"""The clip's failure strategies (``ClipInsert*``): its own ``miss_probe`` (a wider miss: a
prong is 4 mm across), ``stop_short`` (barbs on the lips, not past them) and ``tilt_jam``, plus:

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

The clip also takes the peg's ``hover`` and ``pull_away`` as they are.
"""

from __future__ import annotations

import numpy as np

from insertion_envs.clip_env import CLIP, HOUSING
from insertion_envs.demos.negatives.base import NegativeDemonstrator, rotation
from insertion_envs.demos.negatives.peg import MissAndProbe, StopShort, TiltAndJam
from insertion_envs.demos.scripted import PoseNoise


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
        self.orientation = rotation(self.basis[:, 1], tilt) @ self.orientation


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
        self.orientation = rotation(self.basis[:, 0], self.roll) @ self.orientation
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
        self.orientation = rotation(self.basis[:, 2], self.yaw) @ self.orientation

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
