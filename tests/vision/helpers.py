"""Test helpers: ensembles with known, constant logits."""

import torch

from reward_vision import InsertionClassifier, RewardEnsemble


def constant_model(logit: float, seed: int = 0) -> InsertionClassifier:
    """A classifier whose logit is ``logit`` for every image (last layer zero, bias = logit)."""
    torch.manual_seed(seed)
    m = InsertionClassifier()
    with torch.no_grad():
        m.head[2].weight.zero_()
        m.head[2].bias.fill_(logit)
    return m.eval()


def constant_ensemble(*logits: float) -> RewardEnsemble:
    return RewardEnsemble([constant_model(lg, i) for i, lg in enumerate(logits)])
