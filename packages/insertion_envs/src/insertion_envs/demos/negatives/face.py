"""Failure strategies on the socket's face, shared by the peg and the clip.

The wrist camera looks past the plug at the socket: with the plug resting on the face beside
the hole, on the camera's side, or hanging over an edge of the block, the hole is hidden as it
is when the plug is in. Agents trained without these negatives found exactly those poses and
were paid for them by the reward classifiers (the clip first, then the peg on the less random
socket). Each task gives the geometry in a subclass:

* ``slide_on_face``: lands on the face some mm off the hole, presses lightly and slides to and
  fro round it at that radius over an arc centred on the camera's side (+x of the socket); the
  clip's swings the radius in and out as it goes;
* ``edge_hover``: goes to an edge of the block and weaves in and out across it while coming
  down from 6 mm above the face to its height; the edge taken turns from episode to episode,
  the camera's side (+x) first (for the peg, every other episode).

Both work in the socket's own frame, its x along the block's side, also for the round peg,
whose scripted demonstrators otherwise take any lateral frame: a person sees the block's edges.
"""

from __future__ import annotations

import numpy as np

from insertion_envs.demos.negatives.base import NegativeDemonstrator


class SlideOnFace(NegativeDemonstrator):
    """Lands on the face ``radius_range`` off the believed centre, presses ``press`` into it
    and slides to and fro round the centre at that radius, over bearings within ``sweep`` of
    the socket's +x (one sweep there and back in ``period_range`` steps of 0.2 s)."""

    name = "slide_on_face"
    square_to_socket = True
    radius_range: tuple[float, float]
    #: Half-width (rad) of the arc swept, about the socket frame's +x.
    sweep: float
    #: Target depth (m) below the believed face while sliding: enough to keep contact.
    press: float
    period_range: tuple[float, float]

    def _setup(self) -> None:
        self.radius = self.rng.uniform(*self.radius_range)
        self.phase_angle = self.rng.uniform(0.0, 2.0 * np.pi)
        sense = self.rng.choice([-1.0, 1.0])
        self.rate = sense * 2.0 * np.pi / self.rng.uniform(*self.period_range)

    def _radius(self) -> float:
        """The distance (m) off the centre at the current point of the slide."""
        return self.radius

    def _on_arc(self) -> np.ndarray:
        bearing = self.sweep * np.sin(self.phase_angle)
        return self._radius() * np.array([np.cos(bearing), np.sin(bearing)])

    def target(self, local: np.ndarray) -> np.ndarray:
        if self.phase == "approach":
            if not self._approach(local, self._on_arc()):
                return np.array([*self._on_arc(), 0.006])
            self.phase = "slide"
        self.phase_angle += self.rate
        return np.array([*self._on_arc(), -self.press])


class EdgeHover(NegativeDemonstrator):
    """At one edge of the block (the plug's centre over it), weaving across it 6 mm in and
    out every 2 s and drifting along it, while coming down from 6 mm above the face to
    ``final_height`` over 4 s (over the block it then touches the face). Each instance takes
    the edges in ``sides`` in turn, +x first."""

    name = "edge_hover"
    square_to_socket = True
    sides = ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))  # (axis, sign) of each edge, in turn
    #: Where along the edge (m from its middle) the weave starts, drawn uniformly; it then
    #: drifts 0.5 mm per step along it, either way.
    along_range = (-0.008, 0.008)
    #: Target height (m) above the believed face at the end of the descent.
    final_height = 0.0

    def __init__(self, env, rng=None, noise=None, speed: float = 0.03):
        super().__init__(env, rng, noise, speed)
        self.episodes = 0

    def edges(self) -> tuple[float, float]:
        """Where (m from the centre, along x and along y) the plug's centre is over an edge."""
        raise NotImplementedError

    def _setup(self) -> None:
        self.axis, self.sign = self.sides[self.episodes % len(self.sides)]
        self.episodes += 1
        self.edge = self.edges()[self.axis]
        self.along = self.rng.uniform(*self.along_range)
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
        height = self.final_height + (0.006 - self.final_height) * max(0.0, 1.0 - k / 20.0)
        return np.array([*self._point(across, self.along + self.drift * k), height])
