"""The held reward: a visual reward paid only once it has held ``hold_steps`` steps in a row.

Not in the paper, which pays the first rewarded image (``hold_steps=1``, the default). On the
clip, classifiers that reward the clip a step before its second prong seats paid an agent for
stopping there; a reward that must hold is paid after the prong has seated, or not at all if
the agent stops short.

``RewardHold`` applies the rule step by step (``VisualRewardWrapper`` uses it in
interaction); ``held_rewards`` applies the same object to a whole episode's rewards, for
demonstrations and for audits of recorded episodes, so both read one rule.
"""

from __future__ import annotations

from numbers import Integral

import numpy as np


class RewardHold:
    """Counts the steps in a row the reward has been positive; pays it from the k-th on."""

    def __init__(self, hold_steps: int = 1) -> None:
        if isinstance(hold_steps, bool) or not isinstance(hold_steps, Integral) or hold_steps < 1:
            raise ValueError(f"hold_steps must be a whole number of steps >= 1, got {hold_steps!r}")
        self.hold_steps = int(hold_steps)
        self.held = 0  # steps in a row the reward has been positive

    def reset(self) -> None:
        self.held = 0

    def __call__(self, reward: float) -> float:
        """The reward to pay for this step: ``reward`` once held long enough, else 0."""
        self.held = self.held + 1 if reward > 0.0 else 0
        return float(reward) if self.held >= self.hold_steps else 0.0


def held_rewards(rewards: np.ndarray, hold_steps: int = 1) -> np.ndarray:
    """An episode's per-step rewards (1-D) as ``RewardHold(hold_steps)`` pays them."""
    rewards = np.asarray(rewards, np.float32)
    if rewards.ndim != 1:
        raise ValueError(f"rewards must be one episode's 1-D array, got shape {rewards.shape}")
    hold = RewardHold(hold_steps)
    return np.array([hold(r) for r in rewards], np.float32)
