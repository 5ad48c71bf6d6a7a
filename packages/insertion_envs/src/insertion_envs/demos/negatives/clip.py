"""The clip's failure strategies (``ClipInsert*``): its own ``miss_probe`` (a wider miss: a
prong is 4 mm across), ``stop_short`` (barbs on the lips, not past them) and ``tilt_jam``, plus:

* ``one_prong``: rolls the clip 0.13-0.16 rad about the housing's x axis (one prong lower than
  the other), pushes until the point between the prong tips is 3.5-4.5 mm in and holds there:
  the lower prong snaps in, the higher one stays on its lip;
* ``rolled_jab_right`` and ``rolled_jab_left``: the clip rolled 0.17-0.22 rad about the
  housing's x axis, the right or the left prong lower, and jabbed in fast to the holes' floor:
  the lower prong goes to the floor, but the higher one's barb stays on its lip or slips past
  it without catching under it (an agent trained without them was paid by the classifiers for
  this state more often than for insertions); one strategy per way, as the two look different
  from the wrist camera;
* ``misaligned_prongs``: the clip turned 0.25-0.4 rad about its axis against the housing, so
  the prongs land beside their holes, and pushed there;
* ``slide_on_face`` and ``edge_hover`` (:mod:`.face`) with the housing's geometry: the clip
  slid on the face 5-12 mm off the holes on the wrist camera's side, and weaving across the
  housing's edges (agents trained without them found that the reward classifiers took the clip
  resting on the face 5-11 mm off on that side, and half over an edge just above the face,
  for inserted).

The clip also takes the peg's ``hover`` and ``pull_away`` as they are.
"""

from __future__ import annotations

import numpy as np

from insertion_envs.clip_env import CATCH_MARGIN, CLIP, HOUSING
from insertion_envs.clip_parts import PRONG_SIDES
from insertion_envs.demos.negatives.base import NegativeDemonstrator, rotation
from insertion_envs.demos.negatives.face import EdgeHover, SlideOnFace
from insertion_envs.demos.negatives.peg import MissAndProbe, StopShort, TiltAndJam
from insertion_envs.demos.scripted import PoseNoise


class ClipMissAndProbe(MissAndProbe):
    """``miss_probe`` for the clip: lands 5-8 mm off (the prongs are 4 mm across, the holes
    5.4 mm across and 7 mm along the prong line) and probes there."""

    miss_range = (0.005, 0.008)


class ClipStopShort(StopShort):
    """``stop_short`` for the clip: searches for the holes and stops with the prong tips
    0.5-2.5 mm in, the barbs on the lips or just riding them (a prong is seated with its tip
    ~4.7 mm in); it takes over from the search early, before a push could snap them in."""

    depth_range = (0.0005, 0.0025)
    hand_over_early = True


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


class RolledJab(NegativeDemonstrator):
    """The clip rolled 0.17-0.22 rad about the housing's x axis, the right prong lower (the
    left with :class:`RolledJabLeft`), lined up as carefully as for ``one_prong``, then jabbed
    in (80 mm/s, a 20 mm lead) until it stops on the holes' floor, and held there. Pushed
    slowly, the higher prong's barb stops on its lip (``one_prong``); jabbed, the lower prong
    goes to the floor (9-10 mm in) and the point between the tips 6-7 mm in, while the higher
    prong's barb stays on its lip or slips past its edge bent inwards without catching: one
    prong seated or none. From the wrist camera this is near an insertion but for the roll.
    Rolled less, the holes' floor ramps turn the jab into an insertion (measured on
    ``ClipInsertRandom-v0``: 26 of 30 jabs rolled 0.12-0.17 rad either way seated both
    prongs, none of 30 at 0.17-0.22).

    The two ways look different from the wrist camera (classifiers shown only one way were
    fooled by the other), hence two strategies, each of which a split of the demonstrations
    keeps in training.

    The depth guard of the other strategies would stop this short of the lips, so here it acts
    only while both barbs stand out over their lips far enough to catch (within 0.05 mm of
    the seated margin); a barb further in cannot be seated, and the recorder drops any episode
    that is inserted all the same.
    """

    name = "rolled_jab_right"
    #: Sign of the roll about the housing's x axis: +1 puts the right prong lower.
    roll_sign = 1.0
    careful = OneProng.careful
    #: How close (m) to the seated margin a barb may come before the depth guard acts.
    guard_slack = 0.00005

    def __init__(self, env, rng=None, noise=None, speed: float = 0.08, lead: float = 0.02):
        super().__init__(env, rng, noise if noise is not None else self.careful, speed)
        self.lead = lead

    def draw_roll(self) -> float:
        """This episode's roll (rad) about the housing's x axis."""
        return self.roll_sign * self.rng.uniform(0.17, 0.22)

    def _setup(self) -> None:
        self.roll = self.draw_roll()
        self.orientation = rotation(self.basis[:, 0], self.roll) @ self.orientation

    def guard_margin(self) -> float:
        # a barb is seated at outer_edge + CATCH_MARGIN or more out (and deep enough)
        could_catch = HOUSING.outer_edge + CATCH_MARGIN - self.guard_slack
        if min(self.env.barb_catch(name)[1] for name in PRONG_SIDES) >= could_catch:
            return super().guard_margin()
        return HOUSING.depth  # one barb inside its lip's edge: the clip may go to the floor

    def target(self, local: np.ndarray) -> np.ndarray:
        if self.phase == "approach":
            if not self._approach(local, np.zeros(2), height=0.008):
                return np.array([0.0, 0.0, 0.008])
            self.phase = "push"
        return np.array([0.0, 0.0, local[2] - self.lead])


class RolledJabLeft(RolledJab):
    """``rolled_jab_right`` rolled the other way: the left prong lower."""

    name = "rolled_jab_left"
    roll_sign = -1.0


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


class ClipSlideOnFace(SlideOnFace):
    """``slide_on_face`` for the clip: pressing 2 mm, over bearings -75 to +75 degrees from
    +x, one sweep there and back in 16-24 steps (3.2-4.8 s), while the distance off the holes
    (the point between the prong tips) swings between 5 and 12 mm and back at 0.62 times that
    pace: the prongs stay on the face.

    The distance swings, rather than being drawn once per episode as the peg's is, because
    the classifiers learn the face on the camera's side from two or three of these episodes
    (the held-out split may take one): an agent on classifiers that had two, each at one
    distance, was rewarded for the clip on the face 5-11.5 mm off along +x."""

    radius_range = (0.005, 0.012)
    sweep = np.radians(75.0)
    press = 0.002
    period_range = (16, 24)
    #: Pace of the distance's swing, as a share of the bearing's (not a simple ratio: the
    #: path does not retrace itself within an episode).
    radial_pace = 0.62

    def _setup(self) -> None:
        super()._setup()  # its one drawn radius goes unused here: _radius swings instead
        self.radial_start = self.rng.uniform(0.0, 2.0 * np.pi)

    def _radius(self) -> float:
        near, far = self.radius_range
        swing = 0.5 * (1.0 - np.cos(self.radial_pace * self.phase_angle + self.radial_start))
        return near + (far - near) * swing


class ClipEdgeHover(EdgeHover):
    """``edge_hover`` for the clip: across x, over the housing's side; along y, where a prong
    would be over the block's end."""

    def edges(self) -> tuple[float, float]:
        return HOUSING.half_width, HOUSING.half_length - CLIP.half_spacing
