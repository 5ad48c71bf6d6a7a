"""Each loss term on known inputs, and the weighted total."""

import math

import pytest
import torch
from torch import nn

from reward_vision.losses import (
    LossWeights,
    feature_covariance_loss,
    feature_mean_loss,
    noise_invariance_loss,
    offset_loss,
    soft_target_cross_entropy,
    soft_targets,
    total_loss,
    weight_l2,
)
from reward_vision.model import ArchitectureConfig, InsertionClassifier


def test_soft_targets():
    assert soft_targets(torch.tensor([True, False])).tolist() == pytest.approx([0.999, 0.001])


def test_cross_entropy_known_values():
    ce0 = soft_target_cross_entropy(torch.zeros(4), torch.tensor([1, 0, 1, 0]))
    assert ce0.item() == pytest.approx(math.log(2))
    # at the optimum logit +-ln(999) the loss is the entropy of (0.999, 0.001)
    opt = math.log(999)
    h = -(0.999 * math.log(0.999) + 0.001 * math.log(0.001))
    ce = soft_target_cross_entropy(torch.tensor([opt, -opt]), torch.tensor([True, False]))
    assert ce.item() == pytest.approx(h, rel=1e-4)


def test_cross_entropy_minimum_is_at_log_999():
    logit = torch.tensor([math.log(999)], requires_grad=True)
    soft_target_cross_entropy(logit, torch.tensor([True])).backward()
    assert abs(logit.grad.item()) < 1e-6


def test_weight_l2_counts_weights_not_biases():
    m = nn.Sequential(nn.Linear(3, 2), nn.ReLU(), nn.Linear(2, 1))
    with torch.no_grad():
        for p in m.parameters():
            p.fill_(2.0)
    assert weight_l2(m).item() == pytest.approx(4.0 * (3 * 2 + 2 * 1))


def test_weight_l2_covers_every_layer_of_the_classifier():
    m = InsertionClassifier()
    expected = sum(p.pow(2).sum() for n, p in m.named_parameters() if "weight" in n)
    assert len([n for n, _ in m.named_parameters() if n.endswith("weight")]) == 6
    assert weight_l2(m).item() == pytest.approx(expected.item())


def test_feature_mean_loss():
    f = torch.tensor([[1.0, 2.0], [3.0, 4.0]])  # mean (2, 3)
    assert feature_mean_loss(f).item() == pytest.approx(13.0)


def test_feature_covariance_loss():
    s2 = math.sqrt(2.0)
    assert feature_covariance_loss(torch.tensor([[s2, 0.0], [0.0, s2]])).item() == pytest.approx(
        0.0
    )
    assert feature_covariance_loss(torch.zeros(5, 3)).item() == pytest.approx(3.0)
    # E f f^T = ones(2, 2): distance to I is the two off-diagonal ones
    assert feature_covariance_loss(torch.ones(4, 2)).item() == pytest.approx(2.0)


def test_noise_invariance_loss():
    f = torch.tensor([[0.0, 0.0], [1.0, 1.0]])
    fn = torch.tensor([[1.0, 0.0], [1.0, 3.0]])
    assert noise_invariance_loss(f, fn).item() == pytest.approx(2.5)
    assert noise_invariance_loss(f, f).item() == 0.0


def test_total_loss_is_the_weighted_sum():
    torch.manual_seed(0)
    model = InsertionClassifier()
    logits, labels = torch.randn(6), torch.tensor([1, 0, 1, 0, 0, 1])
    f, fn = torch.randn(6, 8), torch.randn(6, 8)
    w = LossWeights(l2=0.1, mean=0.2, covariance=0.3, noise=0.4)
    total, terms = total_loss(model, logits, labels, f, fn, w)
    expected = (
        terms["ce"]
        + 0.1 * terms["l2"]
        + 0.2 * terms["mean"]
        + 0.3 * terms["covariance"]
        + 0.4 * terms["noise"]
    )
    assert total.item() == pytest.approx(expected, rel=1e-5)
    default = LossWeights()
    assert (default.l2, default.mean, default.covariance, default.noise) == (1e-3, 1e-2, 1, 1)
    assert default.soft_positive == 0.999


def test_offset_loss_counts_the_known_offsets_only():
    predicted = torch.tensor([[1.0, 2.0], [0.0, 0.0], [5.0, 5.0]], requires_grad=True)
    offset = torch.tensor([[0.01, 0.0], [0.0, -0.02], [float("nan"), float("nan")]])
    # in units of 1 cm: (1-1)^2 + (2-0)^2 = 4 and 0 + (0+2)^2 = 4; the NaN row left out
    loss = offset_loss(predicted, offset, scale=0.01)
    assert float(loss.detach()) == pytest.approx(4.0)
    loss.backward()
    assert predicted.grad[2].abs().sum() == 0.0 and predicted.grad[0, 1] > 0
    unknown = torch.full((2, 2), float("nan"))
    none_known = offset_loss(predicted[:2], unknown)
    assert float(none_known.detach()) == 0.0 and none_known.requires_grad


def test_offset_loss_leaves_out_unknown_entries_of_a_row():
    predicted = torch.tensor([[1.0, 2.0, 3.0], [0.0, 0.0, 1.0]], requires_grad=True)
    nan = float("nan")
    # row 0: all known, errors 0, 4, 1; row 1: only its last entry, error 1
    offset = torch.tensor([[0.01, 0.0, 0.02], [nan, nan, 0.0]])
    loss = offset_loss(predicted, offset, scale=0.01)
    assert float(loss.detach()) == pytest.approx((0 + 4 + 1 + 1) / 2)
    loss.backward()
    assert predicted.grad[1, :2].abs().sum() == 0.0 and predicted.grad[1, 2] > 0


def test_total_loss_adds_the_offset_term_only_when_weighted():
    torch.manual_seed(0)
    model = InsertionClassifier(ArchitectureConfig(offset_outputs=2))
    x = torch.rand(4, 3, 128, 128)
    f, logits = model(x)
    labels = torch.tensor([True, False, True, False])
    offset = torch.tensor([[0.003, -0.001], [float("nan")] * 2, [0.0, 0.002], [float("nan")] * 2])
    plain, terms = total_loss(model, logits, labels, f, f, LossWeights())
    assert "offset" not in terms
    w = LossWeights(offset=0.5)
    total, terms = total_loss(model, logits, labels, f, f, w, offset)
    expected = offset_loss(model.offset_from_features(f), offset, w.offset_scale)
    assert terms["offset"] == pytest.approx(expected.item())
    assert total.item() == pytest.approx(plain.item() + 0.5 * expected.item(), rel=1e-6)
    with pytest.raises(ValueError, match="no offsets were given"):
        total_loss(model, logits, labels, f, f, w)
    with pytest.raises(ValueError, match="no offset head"):
        total_loss(InsertionClassifier(), logits, labels, f, f, w, offset)
