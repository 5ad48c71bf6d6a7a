"""examples/critic_audit.py: the critic's Q against the returns that followed, per replay part."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import critic_audit  # noqa: E402
from agent.point_env import make_env, scripted_demos  # noqa: E402

from edriad_agent import Trainer, fast, load_policy  # noqa: E402
from edriad_agent.checkpoint import CHECKPOINT_NAME, load_checkpoint  # noqa: E402


def test_realised_returns_stop_at_episode_ends():
    rewards = np.array([0.0, 0.0, 1.0, 0.0, 0.0])
    ends = np.array([False, False, True, False, True])
    g = critic_audit.realised_returns(rewards, ends, 0.5)
    np.testing.assert_allclose(g, [0.25, 0.5, 1.0, 0.0, 0.0])


def _discounted_returns(rewards: np.ndarray, discount: float) -> list[float]:
    """G_t of one episode, summed forwards from each step."""
    return [sum(r * discount**k for k, r in enumerate(rewards[t:])) for t in range(len(rewards))]


def test_audit_of_a_checkpoint(tmp_path, monkeypatch, capsys):
    demos = scripted_demos(3, 2)
    config = fast().replace(progress_bar=False, total_env_steps=60, pretrain_updates=20)
    trainer = Trainer(make_env(), config, demos, tmp_path)
    trainer.train()
    state = load_checkpoint(tmp_path)
    ends = critic_audit.episode_ends(trainer.replay)
    assert ends.sum() == len(demos) + trainer.episodes  # each episode found, none split
    rows = {r["group"]: r for r in critic_audit.audit(state, block=30)}
    pos, neg = rows["positive demos"], rows["negative demos"]
    assert pos["episodes"] == 3 and neg["episodes"] == 2
    assert pos["transitions"] == sum(d.length for d in demos[:3])
    assert pos["rewarded_steps"] == 3 and neg["rewarded_steps"] == 0
    assert rows["agent, steps 0-30"]["transitions"] == 30
    assert rows["agent, steps 30-60"]["transitions"] == 30
    assert all(0.0 <= r["q"] <= 1.0 for r in rows.values())
    # recomputed from the demos themselves: the returns that followed each step, and the
    # actor's actions there through the deployed policy (fast(): no weight average, so the
    # actor as trained; the point env's actions are already in the agent's [-1, 1] units)
    policy = load_policy(tmp_path, make_env())
    for group, episodes in (("positive demos", demos[:3]), ("negative demos", demos[3:])):
        row = rows[group]
        realised = [g for d in episodes for g in _discounted_returns(d.rewards, config.discount)]
        assert row["realised"] == pytest.approx(np.mean(realised), rel=1e-5)
        obs = np.concatenate([d.observations[:-1] for d in episodes])
        actions = np.concatenate([d.actions for d in episodes])
        pi = np.array([policy.agent_action(o) for o in obs])
        assert row["action_size"] == pytest.approx(np.abs(actions).mean(), rel=1e-5)
        assert row["actor_size"] == pytest.approx(np.abs(pi).mean(), rel=1e-5)
        assert row["actor_distance"] == pytest.approx(((pi - actions) ** 2).sum(1).mean(), rel=1e-5)
        assert row["actor_saturated"] == pytest.approx(np.mean(np.abs(pi) > 0.95))
    assert neg["realised"] == 0.0 and pos["realised"] > 0.0
    layers = len(config.critic_hidden)
    assert all(len(r["critic_active"]) == len(r["critic_dead"]) == layers for r in rows.values())
    # a unit dead on all of a part's rows is active on none of them: the share active per row
    # is at most the share of units left alive
    for r in rows.values():
        for active, dead in zip(r["critic_active"], r["critic_dead"], strict=True):
            assert active <= 1.0 - dead + 1e-9, r["group"]
    table = critic_audit.markdown(list(rows.values()))
    assert "| positive demos | " in table
    # the script: the checkpoint's numbers, then the same table
    monkeypatch.setattr(sys, "argv", ["critic_audit.py", str(tmp_path), "--block", "30"])
    critic_audit.main()
    out = capsys.readouterr().out
    path = tmp_path / CHECKPOINT_NAME
    steps = config.total_env_steps
    assert out.startswith(f"{path}: {steps} env steps, {trainer.episodes} episodes\n")
    assert table in out
    nowhere = tmp_path / "nowhere"
    monkeypatch.setattr(sys, "argv", ["critic_audit.py", str(nowhere)])
    with pytest.raises(FileNotFoundError, match=re.escape(f"no checkpoint at {nowhere}")):
        critic_audit.main()


def test_dead_units_are_those_active_on_no_row():
    active = [np.array([[True, False, False], [False, False, True]]), np.ones((2, 4), bool)]
    assert critic_audit.dead_units(active) == [pytest.approx(1 / 3), 0.0]
