"""examples/policy_audit.py: a trained agent's episodes run on past the first visual reward."""

from __future__ import annotations

import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "vision"))

import policy_audit  # noqa: E402
from helpers import constant_ensemble  # noqa: E402


def test_the_episode_end_rules_the_audit_compares():
    # rewarded on steps 2, 3 and 5-7; seated on 3 and 6-8
    row = {
        "rewarded_at": 2,
        "rewarded": [0, 1, 1, 0, 1, 1, 1, 0],
        "seated": [0, 0, 1, 0, 0, 1, 1, 1],
    }
    assert [policy_audit.held_reward_success(row, k) for k in (1, 2, 3, 4)] == [
        False, True, True, None
    ]  # fmt: skip
    assert [policy_audit.settled_success(row, k) for k in (0, 1, 2, 4, 6, 7)] == [
        False, True, False, True, True, None
    ]  # fmt: skip
    assert policy_audit.settled_success({**row, "rewarded_at": None}, 0) is None


def test_reward_kinds():
    assert policy_audit.reward_kind(5, 5) == "real"
    assert policy_audit.reward_kind(5, 7) == "early"
    assert policy_audit.reward_kind(5, None) == "false"
    assert policy_audit.reward_kind(None, 9) == "missed"
    assert policy_audit.reward_kind(None, None) is None


@pytest.fixture
def clip_checkpoint(tmp_path):
    """An untrained agent for the clip's visual env (state ++ 8 features, 7 joints)."""
    from edriad_agent import DemoEpisode, Trainer, fast, save_checkpoint
    from reward_vision import VisualRewardWrapper

    env = VisualRewardWrapper(gym.make("ClipInsertFixed-v0"), constant_ensemble(-1.0, -1.0))
    rng = np.random.default_rng(0)
    demo = DemoEpisode(
        observations=rng.normal(size=(6, env.observation_space.shape[0])),
        actions=rng.uniform(-0.1, 0.1, (5, 7)),
        rewards=np.zeros(5),
        terminations=np.zeros(5, bool),
        truncations=np.eye(5, dtype=bool)[-1],
        positive=False,
    )
    trainer = Trainer(env, fast().replace(progress_bar=False), [demo])
    return save_checkpoint(tmp_path / "agent.pt", trainer.state_dict())


def test_policy_audit_runs_the_episode_past_the_first_reward(clip_checkpoint, capsys, tmp_path):
    # every frame rewarded: the first step is, 5 cm above the housing, with neither prong in
    rows = policy_audit.policy_episodes(
        clip_checkpoint, constant_ensemble(3.0, 4.0), "ClipInsertFixed-v0", 2, 7, after=3
    )
    assert [r["episode"] for r in rows] == [0, 1]
    for r in rows:
        assert r["rewarded_at"] == 1 and r["kind"] == "false" and r["seated_at"] is None
        assert r["steps"] == 4 or r["ended_by"] != "time_limit"  # 3 steps on, or a safety stop
        assert r["prongs_seated"] == (0, 0) and -60.0 < r["depth_mm"] < -40.0
        assert abs(r["roll"]) < 0.05 and abs(r["x_mm"]) < 10.0 and abs(r["y_mm"]) < 10.0
    # the peg has no prongs and no roll (the agent's spaces are the same: state ++ 8, 7 joints)
    with pytest.warns(UserWarning, match="trained on ClipInsertFixed-v0"):
        (peg,) = policy_audit.policy_episodes(
            clip_checkpoint, constant_ensemble(3.0, 4.0), "PegInsertFixed-v0", 1, 7, after=2
        )
    assert peg["kind"] == "false" and peg["prongs_seated"] == () and np.isnan(peg["roll"])
    policy_audit.print_policy_rows([peg])
    assert "  k=0: 0 of 1 (1 not seated, 0 not rewarded or stopped before)" in (
        capsys.readouterr().out.splitlines()
    )
    models = constant_ensemble(-1.0, 4.0).save(tmp_path / "models")
    policy_audit.main([str(clip_checkpoint), str(models), "--env", "ClipInsertFixed-v0",
                       "--episodes", "1"])  # fmt: skip
    lines = capsys.readouterr().out.splitlines()
    # never rewarded, never seated: it runs to its end
    assert lines[1].split()[:3] == ["0", "-", "-"]
    assert "1 episodes: 0 real, 0 early, 0 false, 0 missed" in lines
    assert "  k=2: 0 of 1 (0 not seated, 1 never held so long)" in lines
