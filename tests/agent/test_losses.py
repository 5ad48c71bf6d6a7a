"""Losses, the categorical projection and the schedule, against hand-computed values."""

from __future__ import annotations

import math

import pytest
import torch

from edriad_agent import losses
from edriad_agent.schedule import ac_weight, demo_weight

ATOMS3 = torch.tensor([0.0, 0.5, 1.0])


def project(p, r, d, atoms=ATOMS3):
    return losses.categorical_projection(
        torch.tensor([p], dtype=torch.float32),
        torch.tensor([r], dtype=torch.float32),
        torch.tensor([d], dtype=torch.float32),
        atoms,
    )[0]


def test_projection_terminal_is_point_mass_at_reward_split_between_atoms():
    # terminal: discount 0, r = 0.25 lies halfway between atoms 0 and 0.5
    out = project([0.1, 0.2, 0.7], 0.25, 0.0)
    torch.testing.assert_close(out, torch.tensor([0.5, 0.5, 0.0]))


def test_projection_shrinks_and_lands_on_an_atom():
    # r = 0, discount 0.5: mass at z = 1 moves to 0.5 exactly (atom 1)
    out = project([0.0, 0.0, 1.0], 0.0, 0.5)
    torch.testing.assert_close(out, torch.tensor([0.0, 1.0, 0.0]))


def test_projection_clips_above_v_max():
    out = project([0.2, 0.3, 0.5], 1.0, 0.95)
    torch.testing.assert_close(out, torch.tensor([0.0, 0.0, 1.0]))


def test_projection_hand_computed_split():
    # Tz = 0.1 + 0.5 z = [0.1, 0.35, 0.6]; b = [0.2, 0.7, 1.2]
    # atom 0 (p 0.5): 0.4 -> 0, 0.1 -> 1; atom 1 (p 0.5): 0.15 -> 0, 0.35 -> 1; atom 2: p 0
    out = project([0.5, 0.5, 0.0], 0.1, 0.5)
    torch.testing.assert_close(out, torch.tensor([0.55, 0.45, 0.0]))


def test_projection_terminated_vs_truncated_60_atoms():
    atoms = torch.linspace(0, 1, 60)
    gamma = 0.95
    p = torch.zeros(60)
    p[-1] = 1.0  # next state's value is surely 1
    # terminated: target = r = 0 -> all mass on atom 0
    term = project(p.tolist(), 0.0, gamma * (1 - 1.0), atoms)
    expected = torch.zeros(60)
    expected[0] = 1.0
    torch.testing.assert_close(term, expected)
    # truncated (TimeLimit): bootstraps, target = 0.95 -> b = 0.95 * 59 = 56.05
    trunc = project(p.tolist(), 0.0, gamma * (1 - 0.0), atoms)
    expected = torch.zeros(60)
    expected[56], expected[57] = 0.95, 0.05
    torch.testing.assert_close(trunc, expected, atol=1e-5, rtol=0)


def test_projection_matches_hat_function_reference_and_conserves_mass():
    g = torch.Generator().manual_seed(0)
    atoms = torch.linspace(0, 1, 60)
    p = torch.softmax(torch.randn(64, 60, generator=g), -1)
    r = torch.rand(64, generator=g) * 1.5 - 0.25
    d = 0.95 * (torch.rand(64, generator=g) > 0.3).float()
    out = losses.categorical_projection(p, r, d, atoms)
    tz = (r[:, None] + d[:, None] * atoms).clamp(0, 1)
    hat = (1 - (tz[:, None, :] - atoms[None, :, None]).abs() / (1 / 59)).clamp(min=0)
    ref = (hat * p[:, None, :]).sum(-1)
    torch.testing.assert_close(out, ref, atol=1e-5, rtol=0)
    torch.testing.assert_close(out.sum(-1), torch.ones(64), atol=1e-5, rtol=0)


def test_distributional_td_loss_is_kl():
    logits = torch.zeros(1, 2)
    assert losses.distributional_td_loss(logits, torch.tensor([[1.0, 0.0]])).item() == (
        pytest.approx(math.log(2))
    )
    probs = torch.tensor([[0.3, 0.7]])
    assert losses.distributional_td_loss(probs.log(), probs).item() == pytest.approx(0, abs=1e-6)


def test_scalar_td_loss():
    assert losses.scalar_td_loss(torch.tensor([1.0, 0.0]), torch.tensor([0.0, 0.0])).item() == 0.5


def test_classification_loss_masks_non_expert():
    logit = torch.zeros(2)
    positive = torch.ones(2)
    expert = torch.tensor([1.0, 0.0])
    got = losses.classification_loss(logit, positive, expert, 100.0).item()
    assert got == pytest.approx(100 * math.log(2) / 2)
    # a confident correct negative label
    got = losses.classification_loss(torch.tensor([-20.0]), torch.tensor([0.0]), torch.ones(1))
    assert got.item() == pytest.approx(0, abs=1e-5)


def test_progress_loss_masked_by_positive():
    pred, chi = torch.tensor([0.5, 0.5]), torch.tensor([1.0, 1.0])
    assert losses.progress_loss(pred, chi, torch.tensor([1.0, 1.0]), 1000).item() == 250
    assert losses.progress_loss(pred, chi, torch.tensor([1.0, 0.0]), 1000).item() == 125


def test_bc_loss_only_on_positive_expert():
    pi = torch.zeros(3, 2)
    a = torch.ones(3, 2)
    expert = torch.tensor([1.0, 1.0, 0.0])
    positive = torch.tensor([1.0, 0.0, 0.0])
    # only the first row counts: 5 * |(1, 1)|^2 = 10, mean over 3 rows
    assert losses.bc_loss(pi, a, expert, positive, 5.0).item() == pytest.approx(10 / 3)


def test_actor_critic_loss_and_expected_q():
    atoms = torch.tensor([0.0, 1.0])
    q = losses.expected_q(torch.tensor([[0.0, 0.0], [0.0, math.log(3)]]), atoms)
    torch.testing.assert_close(q, torch.tensor([0.5, 0.75]))
    assert losses.actor_critic_loss(q).item() == pytest.approx(-0.625)


def test_schedule():
    assert demo_weight(0, 500) == 1.0
    assert demo_weight(500, 500) == pytest.approx(math.exp(-1))
    assert demo_weight(500, 500, floor=0.2) == pytest.approx(math.exp(-1))
    assert demo_weight(5000, 500, floor=0.2) == 0.2  # exp(-10) would be 4.5e-5
    assert ac_weight(0, 500) == 0.0  # starts at 0: pretraining has no actor-critic gradient
    assert ac_weight(250, 500) == pytest.approx(0.25)
    assert ac_weight(500, 500) == 1.0
    assert ac_weight(5000, 500) == 1.0
    assert ac_weight(250, 500, "linear") == 0.5
    assert ac_weight(0, 500, "constant") == 1.0
    # the paper's printed formula, kept for reference: >= 1 from the start, unbounded
    assert ac_weight(0, 500, "paper_literal") == 1.0
    assert ac_weight(100, 500, "paper_literal") == 20.0
    with pytest.raises(ValueError):
        ac_weight(1, 500, "nope")
