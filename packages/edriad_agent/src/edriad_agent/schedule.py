"""The loss schedule of the paper's "Summary of losses", as functions of S = env steps so far.

``L_critic = L_TD + demo_weight(S) (L_c + L_p)`` and
``L_actor = ac_weight(S) L_AC + demo_weight(S) L_BC``.

The paper prints the actor-critic weight as ``max(S^2 / lambda_AC, 1)``; that is >= 1 from the
start and unbounded, contradicting the text ("a scaled down version of this gradient at the
beginning of training, increased over time"). The default ramp is ``min((S / lambda_AC)^2, 1)``:
0 during pretraining (S = 0), 1 from S = lambda_AC on. ``paper_literal`` keeps the printed form.
"""

from __future__ import annotations

import math


def demo_weight(env_steps: float, lambda_e: float, floor: float = 0.0) -> float:
    """exp(-S / lambda_e): decay of the demonstration losses L_c, L_p and L_BC, never below
    ``floor`` (0 in the paper)."""
    if lambda_e <= 0:
        return floor
    return max(math.exp(-float(env_steps) / lambda_e), floor)


def ac_weight(env_steps: float, lambda_ac: float, ramp: str = "quadratic") -> float:
    """Weight of the actor-critic loss L_AC at S = ``env_steps``."""
    s = float(env_steps)
    if ramp == "constant":
        return 1.0
    if ramp == "paper_literal":
        return max(s * s / lambda_ac, 1.0)
    if lambda_ac <= 0:
        return 1.0
    if ramp == "quadratic":
        return min((s / lambda_ac) ** 2, 1.0)
    if ramp == "linear":
        return min(s / lambda_ac, 1.0)
    raise ValueError(f"unknown ac_ramp {ramp!r}")
