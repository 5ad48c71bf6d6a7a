"""The classifier's loss (section "Visual Features and Rewards"), one pure function per term.

    L = L_ce(g(f(x)), delta+)                       soft_target_cross_entropy  (targets .999/.001)
      + lambda_r     L2(weights)                    weight_l2                  (lambda_r = 1e-3)
      + lambda_mu    |E_b f(x)|^2                   feature_mean_loss          (lambda_mu = 1e-2)
      + lambda_Sigma |E_b f(x) f(x)^T - I|^2        feature_covariance_loss    (lambda_Sigma = 1)
      + lambda_sigma |f(x) - f(nu(x))|^2            noise_invariance_loss      (lambda_sigma = 1)
      + lambda_o     |h(f(x)) - o|^2 / s^2          offset_loss                (not the paper's; 0)

The last term is ours and off by default: a linear head h predicts the plug's offset o across
the hole's axis (m, scaled by s = 2 mm) on the images where it is known (for the insertion
tasks, the demos' frames near the socket's face), so that the features keep where the hole is.
Its targets may hold more columns (the insertion tasks can add the plug's orientation against
the socket), each known on its own images: unknown entries are NaN and left out.

``total_loss`` adds them with the weights of ``LossWeights``. Conventions where the paper is terse:
- the cross-entropy is the binary one on the single logit, averaged over the batch;
- L2 is the sum of squares of every weight matrix / kernel (biases excluded);
- |.|^2 is the squared Euclidean / Frobenius norm; E_b f f^T is the batch second moment, exactly as
  printed (with a zero mean it is the covariance);
- the noise term is the per-image squared distance averaged over the batch, gradients through both.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
import torch.nn.functional as F
from torch import nn

SOFT_POSITIVE = 0.999
SOFT_NEGATIVE = 0.001


@dataclass(frozen=True)
class LossWeights:
    """The paper's lambdas and soft targets."""

    soft_positive: float = SOFT_POSITIVE
    """delta+ for the correct class is this; the other class gets 1 - this (0.001)."""
    l2: float = 1e-3
    mean: float = 1e-2
    covariance: float = 1.0
    noise: float = 1.0
    offset: float = 0.0
    """lambda_o of the offset term (not in the paper; needs a classifier with an offset head)."""
    offset_scale: float = 0.002
    """s: metres per unit of the offset term's squared error."""

    def to_dict(self) -> dict:
        return asdict(self)


def soft_targets(labels: torch.Tensor, soft_positive: float = SOFT_POSITIVE) -> torch.Tensor:
    """Boolean/0-1 labels -> soft targets (0.999 inserted, 0.001 not)."""
    lab = labels.to(torch.float32)
    return lab * soft_positive + (1.0 - lab) * (1.0 - soft_positive)


def soft_target_cross_entropy(
    logits: torch.Tensor, labels: torch.Tensor, soft_positive: float = SOFT_POSITIVE
) -> torch.Tensor:
    """Mean binary cross-entropy of sigmoid(logits) against the soft targets.

    Its minimum for one image is at logit = +-log(soft_positive / (1 - soft_positive)) = +-6.91.
    """
    return F.binary_cross_entropy_with_logits(
        logits, soft_targets(labels, soft_positive).to(logits.dtype)
    )


def weight_l2(module: nn.Module) -> torch.Tensor:
    """Sum of squares of all weight tensors (conv kernels and linear matrices; no biases)."""
    terms = [p.pow(2).sum() for n, p in module.named_parameters() if n.endswith("weight")]
    return torch.stack(terms).sum()


def feature_mean_loss(features: torch.Tensor) -> torch.Tensor:
    """|E_b f|^2: squared norm of the batch mean of the features (B, k)."""
    return features.mean(0).pow(2).sum()


def feature_covariance_loss(features: torch.Tensor) -> torch.Tensor:
    """|E_b f f^T - I|^2: squared Frobenius distance of the batch second moment to identity."""
    b, k = features.shape
    second = features.T @ features / b
    return (second - torch.eye(k, dtype=features.dtype, device=features.device)).pow(2).sum()


def noise_invariance_loss(features: torch.Tensor, noisy_features: torch.Tensor) -> torch.Tensor:
    """E_b |f(x) - f(nu(x))|^2: mean over the batch of the per-image squared distance."""
    return (features - noisy_features).pow(2).sum(-1).mean()


def offset_loss(
    predicted: torch.Tensor, offset: torch.Tensor, scale: float = 0.002
) -> torch.Tensor:
    """Mean over the rows with any known (finite) entry of |predicted - offset / scale|^2 summed
    over that row's known entries (so, when whole rows are known or not, the mean over the
    known rows); 0 when no entry is known (a batch of negative demos' images)."""
    known = torch.isfinite(offset)
    if not known.any():
        return predicted.sum() * 0.0
    target = torch.where(known, offset, 0.0).to(predicted.dtype) / scale
    squared = (predicted - target).pow(2) * known
    return squared.sum() / known.any(-1).sum()


def total_loss(
    model: nn.Module,
    logits: torch.Tensor,
    labels: torch.Tensor,
    features: torch.Tensor,
    noisy_features: torch.Tensor,
    weights: LossWeights | None = None,
    offset: torch.Tensor | None = None,
) -> tuple[torch.Tensor, dict[str, float]]:
    """The weighted sum of the terms, and each (unweighted) term for logging. ``offset`` (B, 2),
    NaN where unknown, is needed when the offset term's weight is not 0."""
    w = weights or LossWeights()
    terms = {
        "ce": soft_target_cross_entropy(logits, labels, w.soft_positive),
        "l2": weight_l2(model),
        "mean": feature_mean_loss(features),
        "covariance": feature_covariance_loss(features),
        "noise": noise_invariance_loss(features, noisy_features),
    }
    total = (
        terms["ce"]
        + w.l2 * terms["l2"]
        + w.mean * terms["mean"]
        + w.covariance * terms["covariance"]
        + w.noise * terms["noise"]
    )
    if w.offset:
        if offset is None:
            raise ValueError("the offset term's weight is set, but no offsets were given")
        predicted = model.offset_from_features(features)
        terms["offset"] = offset_loss(predicted, offset, w.offset_scale)
        total = total + w.offset * terms["offset"]
    return total, {k: float(v.detach()) for k, v in terms.items()}
