"""The paper's losses as pure functions of tensors (no modules, no state).

Every loss returns the mean over the batch of its per-transition value; masks (expert, positive)
multiply the per-transition value, so a batch with no expert transition contributes 0, as in the
paper's formulas (the mean is over the whole batch, not over the masked subset).

Paper term -> function:

- ``Phi(r_t + gamma_t Z^target)`` -> :func:`categorical_projection`
- ``L_TD = KL(Phi(...) || Q(s, a))`` -> :func:`distributional_td_loss` (plain TD ablation:
  :func:`scalar_td_loss`)
- ``L_c = lambda_c delta^e CE(C^c(s, a), delta^c)`` -> :func:`classification_loss`
- ``L_p = lambda_p delta^c |C^p(s, a) - chi|^2`` -> :func:`progress_loss`
- ``L_BC = lambda_BC delta^e delta^c |pi(s) - a|^2`` -> :func:`bc_loss`
- ``L_AC = -Q(s, pi(s))`` -> :func:`actor_critic_loss` with :func:`expected_q`
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor


def categorical_projection(
    next_probs: Tensor, rewards: Tensor, discounts: Tensor, atoms: Tensor
) -> Tensor:
    """Project the distribution ``r + discount * Z`` onto the fixed, evenly spaced ``atoms``.

    ``next_probs`` (B, N): probabilities of Z on ``atoms`` (N,); ``rewards``, ``discounts`` (B,).
    For a 1-step target ``discounts = gamma * (1 - terminated)``: a terminal transition's target
    is the point mass at r; a truncated one bootstraps. Values outside [atoms[0], atoms[-1]] are
    clipped to the ends; the mass at a value between two atoms is split linearly between them
    (Bellemare et al. 2017, Algorithm 1). Returns (B, N) probabilities summing to the input mass.
    """
    n = atoms.shape[0]
    v_min, v_max = float(atoms[0]), float(atoms[-1])  # Python floats: no 0-d tensor ops
    delta = (v_max - v_min) / (n - 1)
    tz = (rewards[:, None] + discounts[:, None] * atoms[None, :]).clamp(v_min, v_max)
    b = (tz - v_min) / delta
    lower = b.floor().clamp(0, n - 2)
    upper_w = b - lower  # in [0, 1]; 1 only at the top atom
    lower_w = 1.0 - upper_w
    lower_i = lower.long()
    out = torch.zeros_like(next_probs)
    out.scatter_add_(1, lower_i, next_probs * lower_w)
    out.scatter_add_(1, lower_i + 1, next_probs * upper_w)
    return out


def distributional_td_loss(logits: Tensor, target_probs: Tensor) -> Tensor:
    """KL(target || softmax(logits)), averaged over the batch.

    ``target_probs`` is the projected 1-step target (no gradient flows into it). The
    target-entropy term is included so the value is a true KL (>= 0, 0 at a perfect fit); its
    gradient is that of the cross-entropy.
    """
    log_p = F.log_softmax(logits, dim=-1)
    kl = (torch.xlogy(target_probs, target_probs) - target_probs * log_p).sum(-1)
    return kl.mean()


def scalar_td_loss(q: Tensor, target: Tensor) -> Tensor:
    """Squared 1-step TD error (the "plain TD" ablation: scalar critic, no distribution)."""
    return (q - target).pow(2).mean()


def classification_loss(
    logits: Tensor, positive: Tensor, expert: Tensor, lambda_c: float = 100.0
) -> Tensor:
    """L_c: ``lambda_c * expert * CE(sigmoid(logit), positive)``, mean over the batch."""
    ce = F.binary_cross_entropy_with_logits(logits, positive, reduction="none")
    return lambda_c * (expert * ce).mean()


def progress_loss(
    prediction: Tensor, progress: Tensor, positive: Tensor, lambda_p: float = 1000.0
) -> Tensor:
    """L_p: ``lambda_p * positive * (C^p(s, a) - chi)^2``, mean over the batch.

    ``positive`` (delta^c) is 1 only on transitions of positive demonstrations.
    """
    return lambda_p * (positive * (prediction - progress).pow(2)).mean()


def bc_loss(
    policy_actions: Tensor,
    demo_actions: Tensor,
    expert: Tensor,
    positive: Tensor,
    lambda_bc: float = 5.0,
) -> Tensor:
    """L_BC: ``lambda_BC * expert * positive * |pi(s) - a|_2^2``, mean over the batch.

    Actions are in the agent's normalised units ([-1, 1] per dimension).
    """
    sq = (policy_actions - demo_actions).pow(2).sum(-1)
    return lambda_bc * (expert * positive * sq).mean()


def expected_q(logits: Tensor, atoms: Tensor) -> Tensor:
    """Mean of the critic's distribution: ``sum_i softmax(logits)_i z_i``."""
    return F.softmax(logits, dim=-1) @ atoms


def actor_critic_loss(q: Tensor) -> Tensor:
    """L_AC = -Q(s, pi(s)), mean over the batch (the DDPG policy gradient)."""
    return -q.mean()
