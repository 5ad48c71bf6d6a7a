"""The deployed policy as a moving average of the actor's weights (policy_average_env_steps)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from edriad_agent import Actor, Trainer, fast, load_policy
from edriad_agent.checkpoint import load_checkpoint
from edriad_agent.metrics import read_csv
from edriad_agent.policy_average import PolicyAverage

from .point_env import make_env, scripted_demos


def cfg(**changes):
    return fast().replace(progress_bar=False, **changes)


def _constant_actor(value: float) -> Actor:
    actor = Actor(3, 2, (4,))
    with torch.no_grad():
        for p in actor.parameters():
            p.fill_(value)
    return actor


def _params(actor: Actor) -> list[torch.Tensor]:
    return [p.detach().clone() for p in actor.parameters()]


def test_average_weighs_each_env_step_by_one_over_the_horizon():
    average = PolicyAverage(_constant_actor(0.0), horizon_env_steps=10)
    average.update(_constant_actor(1.0), env_steps=3)
    expected = 1.0 - 0.9**3
    for p in average.actor.parameters():
        torch.testing.assert_close(p, torch.full_like(p, expected))
    # two episodes of 2 and 5 steps toward the same actor equal one of 7
    split, whole = PolicyAverage(_constant_actor(0.0), 10), PolicyAverage(_constant_actor(0.0), 10)
    split.update(_constant_actor(1.0), 2)
    split.update(_constant_actor(1.0), 5)
    whole.update(_constant_actor(1.0), 7)
    for a, b in zip(split.actor.parameters(), whole.actor.parameters(), strict=True):
        torch.testing.assert_close(a, b)
    # horizon 1 is no averaging at all; restart forgets the past
    latest = PolicyAverage(_constant_actor(0.0), 1)
    latest.update(_constant_actor(2.0), 1)
    assert all(torch.equal(p, torch.full_like(p, 2.0)) for p in latest.actor.parameters())
    latest.restart(_constant_actor(-1.0))
    assert all(torch.equal(p, torch.full_like(p, -1.0)) for p in latest.actor.parameters())


def test_bad_horizon_or_steps_are_refused():
    with pytest.raises(ValueError, match="horizon_env_steps"):
        PolicyAverage(_constant_actor(0.0), 0)
    with pytest.raises(ValueError, match="env_steps"):
        PolicyAverage(_constant_actor(0.0), 5).update(_constant_actor(1.0), -1)
    with pytest.raises(ValueError, match="policy_average_env_steps"):
        cfg(policy_average_env_steps=-1)
    with pytest.raises(ValueError, match="explore_with_average needs policy_average_env_steps"):
        cfg(explore_with_average=True)


def test_average_changes_what_is_deployed_not_how_the_agent_learns(tmp_path):
    """Same seed with and without the average: the same episodes and online weights; the
    average starts at the pretrained actor and is what load_policy and policies/ give."""
    config = cfg(total_env_steps=120, pretrain_updates=20, policy_every_env_steps=60)
    demos = scripted_demos(3, 1)
    plain = Trainer(make_env(), config, demos, tmp_path / "plain")
    plain.train()
    averaged = Trainer(make_env(), config.replace(policy_average_env_steps=40), demos,
                       tmp_path / "averaged")  # fmt: skip
    averaged.pretrain()
    pretrained = _params(averaged.learner.actor)
    for a, b in zip(pretrained, averaged.learner.deployed_actor.parameters(), strict=True):
        torch.testing.assert_close(a, b, atol=0, rtol=0)
    # the average recomputed from the actor after each episode's learning
    recomputed = [p.clone() for p in pretrained]

    def follow(trainer, row):
        weight = 1.0 - (1.0 - 1.0 / 40) ** int(row["charts/episode_length"])
        for mine, theirs in zip(recomputed, trainer.learner.actor.parameters(), strict=True):
            mine.lerp_(theirs.detach(), weight)

    averaged.train(on_episode_end=follow)
    for a, b in zip(recomputed, averaged.learner.deployed_actor.parameters(), strict=True):
        torch.testing.assert_close(a, b)
    assert read_csv(tmp_path / "plain" / "metrics.csv") == read_csv(
        tmp_path / "averaged" / "metrics.csv"
    )
    for a, b in zip(plain.learner.actor.parameters(), averaged.learner.actor.parameters(),
                    strict=True):  # fmt: skip
        torch.testing.assert_close(a, b, atol=0, rtol=0)
    online, deployed = _params(averaged.learner.actor), _params(averaged.learner.deployed_actor)
    assert not all(torch.equal(a, b) for a, b in zip(online, deployed, strict=True))

    obs = make_env().reset(seed=3)[0]
    expected = averaged.deployed_policy(obs)
    assert not np.array_equal(expected, averaged.policy(obs))
    np.testing.assert_array_equal(load_policy(tmp_path / "averaged", make_env())(obs), expected)
    last = tmp_path / "averaged" / "policies" / "policy_000120.pt"
    np.testing.assert_array_equal(load_policy(last, make_env())(obs), expected)
    saved = load_checkpoint(tmp_path / "averaged")["learner"]
    assert (
        "averaged_actor" in saved
        and "averaged_actor" not in load_checkpoint(tmp_path / "plain")["learner"]
    )


def test_exploring_with_the_average_acts_with_it(tmp_path):
    """With explore_with_average the episodes come from the average (plus noise): the acting
    policy is the deployed one, and the run parts from the one that explores with the actor."""
    config = cfg(total_env_steps=120, pretrain_updates=20, policy_average_env_steps=40)
    demos = scripted_demos(3, 1)
    online = Trainer(make_env(), config, demos)
    online.train()
    averaged = Trainer(make_env(), config.replace(explore_with_average=True), demos)
    assert averaged.policy.actor is averaged.learner.deployed_actor
    assert online.policy.actor is online.learner.actor
    averaged.train()
    obs = make_env().reset(seed=3)[0]
    np.testing.assert_array_equal(averaged.policy(obs), averaged.deployed_policy(obs))

    def episodes(trainer):
        return [
            (r["charts/episode_return"], r["values/q_episode_start"]) for r in trainer.logger.rows
        ]

    assert episodes(online) != episodes(averaged)
