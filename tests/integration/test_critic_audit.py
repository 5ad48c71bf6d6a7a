"""examples/critic_audit.py: the critic's Q against the returns that followed, per replay part."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import critic_audit  # noqa: E402
from agent.point_env import make_env, scripted_demos  # noqa: E402

from edriad_agent import Trainer, fast  # noqa: E402
from edriad_agent.checkpoint import load_checkpoint  # noqa: E402


def test_realised_returns_stop_at_episode_ends():
    rewards = np.array([0.0, 0.0, 1.0, 0.0, 0.0])
    ends = np.array([False, False, True, False, True])
    g = critic_audit.realised_returns(rewards, ends, 0.5)
    np.testing.assert_allclose(g, [0.25, 0.5, 1.0, 0.0, 0.0])


def test_audit_of_a_checkpoint(tmp_path):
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
    assert neg["realised"] == 0.0 and 0.0 < pos["realised"] < 1.0
    assert rows["agent, steps 0-30"]["transitions"] == 30
    assert rows["agent, steps 30-60"]["transitions"] == 30
    assert all(0.0 <= r["q"] <= 1.0 for r in rows.values())
    assert all(0.0 <= r["actor_distance"] <= 4.0 * 2 for r in rows.values())  # 2 action dims
    demo_actions = np.concatenate([d.actions for d in demos[:3]])
    assert pos["action_size"] == pytest.approx(np.abs(demo_actions).mean(), rel=1e-5)
    assert all(0.0 <= r["actor_saturated"] <= 1.0 for r in rows.values())
    assert all(0.0 <= r["actor_size"] <= 1.0 for r in rows.values())
    layers = len(config.critic_hidden)
    assert all(len(r["critic_active"]) == len(r["critic_dead"]) == layers for r in rows.values())
    assert all(
        0.0 <= v <= 1.0 for r in rows.values() for v in r["critic_active"] + r["critic_dead"]
    )
    assert "| positive demos | " in critic_audit.markdown(list(rows.values()))
    with pytest.raises(FileNotFoundError):
        load_checkpoint(tmp_path / "nowhere")


def test_dead_units_are_those_active_on_no_row():
    active = [np.array([[True, False, False], [False, False, True]]), np.ones((2, 4), bool)]
    assert critic_audit.dead_units(active) == [pytest.approx(1 / 3), 0.0]
