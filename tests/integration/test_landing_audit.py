"""examples/landing_audit.py: where a saved policy puts the plug, on a state-only pipeline run."""

from __future__ import annotations

import dataclasses
import re
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))

import landing_audit  # noqa: E402
from pipeline import PipelineConfig, RunPaths, make_env, run_pipeline  # noqa: E402

import edriad_agent  # noqa: E402


def test_audit_of_a_state_only_run(tmp_path, capsys):
    agent = edriad_agent.fast().replace(total_env_steps=40, pretrain_updates=10, progress_bar=False)
    config = PipelineConfig(env_id="PegInsertFixed-v0", vision=False, positive=2, negative=1,
                            eval_episodes=1, agent=agent)  # fmt: skip
    paths = RunPaths(tmp_path)
    run_pipeline(paths, config)
    env = make_env(config)
    policy = edriad_agent.load_policy(paths.agent, env)
    rows = landing_audit.audit(policy, env, episodes=2, seed=5)
    assert len(rows) == 2
    for seed, r in enumerate(rows, start=5):
        # the same greedy episode, summed up here by the policy's own call (obs -> env action)
        episode = _greedy_episode(policy, env, seed)
        assert r["steps"] == episode["steps"] and r["ended_by"] == episode["ended_by"]
        assert r["mean_action"] == pytest.approx(episode["mean_action"], rel=1e-9)
        assert r["deepest_mm"] == pytest.approx(episode["deepest_mm"], rel=1e-9)
        assert r["inserted_at_step"] == episode["inserted_at_step"]
        assert r["at_face_step"] == episode["at_face_step"]
        assert r["end_mm"] == pytest.approx(episode["end_mm"], abs=0.051)  # rounded to 0.1 mm
        assert r["inserted"] == (r["ended_by"] == "success")
        assert r["inserted"] <= (r["deepest_mm"] >= 15.0)
        assert r["inserted"] == (r["inserted_at_step"] is not None)
        if r["inserted"]:
            assert 1 <= r["inserted_at_step"] <= r["steps"]
        if r["at_face_step"] is None:
            assert r["off_axis_mm"] is None and r["deepest_mm"] <= -1.0
        else:
            assert 1 <= r["at_face_step"] <= r["steps"] and r["off_axis_mm"] >= 0.0
        assert len(r["end_mm"]) == 3 and r["prongs_seated"] is None  # the peg has no prongs
        assert r["yaw_at_face"] is None and r["yaw_at_end"] is None and r["pan"] == 0.0
        assert r["tilt"] == 0.0 and len(r["lean_at_end"]) == 2
        assert (r["lean_at_face"] is None) == (r["at_face_step"] is None)
        assert -r["end_mm"][2] <= r["deepest_mm"] + 0.051  # end_mm is rounded to 0.1 mm
    # the same seed gives the same episode (a greedy policy, a seeded reset)
    assert landing_audit.rollout(policy, env, 5) == rows[0]
    assert "| 0 | " in landing_audit.markdown(rows)
    # with noise: other actions, the same ones again from the same seed
    noisy = landing_audit.rollout(policy, env, 5, noise_std=0.5)
    assert noisy["mean_action"] != rows[0]["mean_action"]
    assert landing_audit.rollout(policy, env, 5, noise_std=0.5) == noisy
    inserted = sum(r["inserted"] for r in rows)
    assert landing_audit.summary(rows).startswith(f"inserted {inserted} of 2")
    landing_audit.main([str(paths.agent), "--episodes", "1", "--noise-std", "0.1"])
    out = capsys.readouterr().out
    assert "at the face by step" in out and "noise std 0.1" in out and "inserted " in out
    with pytest.raises(SystemExit) as refused:
        landing_audit.main([str(paths.agent), "--noise-std", "-1"])
    assert refused.value.code == 2
    assert "error: --noise-std must be >= 0, got -1.0" in capsys.readouterr().err
    nowhere = tmp_path / "nowhere"
    with pytest.raises(FileNotFoundError, match=re.escape(f"no checkpoint at {nowhere}")):
        landing_audit.main([str(nowhere)])
    with pytest.raises(ValueError, match=re.escape("square_wrist needs the clip")):
        landing_audit.rollout(policy, env, 5, square_wrist=True)
    with pytest.raises(SystemExit) as refused:  # the peg has no clip to square
        landing_audit.main([str(paths.agent), "--square-wrist"])
    assert refused.value.code == 2
    message = "error: --square-wrist turns the clip; PegInsertFixed-v0 has none"
    assert message in capsys.readouterr().err
    env.close()
    # the clip has the peg's spaces: the same policy, on a turned housing, reports its yaw
    clip = make_env(dataclasses.replace(config, env_id="ClipInsertRandom-v0"))
    with pytest.warns(UserWarning, match="trained on PegInsertFixed-v0"):
        policy = edriad_agent.load_policy(paths.agent, clip)
    r = landing_audit.rollout(policy, clip, seed=3)
    assert r["pan"] == clip.unwrapped.socket_pose["pan"] != 0.0
    assert r["tilt"] == clip.unwrapped.socket_pose["tilt"]
    assert r["lean_at_end"] == pytest.approx(clip.unwrapped.plug_axis_in_socket_frame()[:2],
                                             abs=1e-4)  # fmt: skip
    assert r["yaw_at_end"] == clip.unwrapped.yaw() and r["prongs_seated"] is not None
    assert (r["yaw_at_face"] is None) == (r["at_face_step"] is None)
    assert len(r["yaw_by_step"]) == r["steps"] and r["yaw_by_step"][-1] == r["yaw_at_end"]
    assert "| " + f"{r['pan']:+.3f}" + " | " in landing_audit.markdown([r])
    # the counterfactual wrist squares the clip that the policy alone leaves turned
    squared = landing_audit.rollout(policy, clip, seed=3, square_wrist=True)
    assert abs(r["yaw_at_end"]) > 0.1 and abs(squared["yaw_at_end"]) < 0.01
    clip.close()


def _greedy_episode(policy, env, seed: int) -> dict:
    """One greedy episode from a seeded reset, summed up as the audit documents its row: the
    mean |action| (agent units), steps, how it ended, the deepest tip depth and the end tip
    (mm), and the first step inserted and at the face's height (``FACE_DEPTH``)."""
    obs, _ = env.reset(seed=seed)
    sizes, depths, inserted_at, at_face, done = [], [], None, None, False
    while not done:
        sizes.append(np.abs(policy.agent_action(obs)).mean())
        obs, _, terminated, truncated, info = env.step(policy(obs))
        done = terminated or truncated
        depths.append(info["insertion_depth"])
        if inserted_at is None and info["is_success"]:
            inserted_at = len(depths)
        if at_face is None and info["insertion_depth"] > landing_audit.FACE_DEPTH:
            at_face = len(depths)
    return {
        "steps": len(depths),
        "ended_by": info["terminated_by"] or ("time_limit" if truncated else "reward"),
        "mean_action": float(np.mean(sizes)),
        "deepest_mm": 1000.0 * max(depths),
        "end_mm": list(1000.0 * env.unwrapped.tip_in_socket_frame()),
        "inserted_at_step": inserted_at,
        "at_face_step": at_face,
    }


def test_turn_per_pan_is_the_slope_of_the_clips_turn():
    def row(pan, yaw_face, yaw_end):
        return {"pan": pan, "yaw_at_face": yaw_face, "yaw_at_end": yaw_end, "yaw_by_step": [],
                "inserted": False, "inserted_at_step": None}  # fmt: skip

    # half turned by the face (yaw = -pan / 2), square by the end (yaw 0)
    rows = [row(pan, -pan / 2, 0.0) for pan in (-0.2, -0.05, 0.1, 0.18)] + [row(0.1, None, 0.0)]
    assert landing_audit.turn_per_pan(rows, "face") == pytest.approx(0.5)
    assert landing_audit.turn_per_pan(rows, "end") == pytest.approx(1.0)
    assert "turned 0.50 of the housing's pan by the face, 1.00 by the end" in (
        landing_audit.summary(rows)
    )
    assert "after steps" not in landing_audit.summary(rows)  # no steps recorded
    # turning 0.1 of the pan a step for 5 steps, then stopping; a small pan is left out
    steps = [{**row(pan, None, None), "yaw_by_step": [-pan + pan * min(t, 5) / 10
                                                      for t in range(1, 13)]}
             for pan in (0.15, -0.2, 0.05)]  # fmt: skip
    profile = landing_audit.turn_profile(steps)
    assert profile == pytest.approx([0.1, 0.2, 0.3, 0.4] + [0.5] * 8)
    assert landing_audit.turn_profile(steps, min_pan=0.3) == []
    peg = [{**r, "yaw_at_face": None, "yaw_at_end": None} for r in rows]
    assert landing_audit.turn_per_pan(peg, "end") is None
    assert "turned" not in landing_audit.summary(peg)
