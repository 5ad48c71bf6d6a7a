"""examples/landing_audit.py: where a saved policy puts the plug, on a state-only pipeline run."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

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
    for r in rows:
        assert 1 <= r["steps"] <= 40
        assert r["ended_by"] in {"success", "time_limit", "workspace", "orientation",
                                 "beside_socket", "unstable"}  # fmt: skip
        assert 0.0 <= r["mean_action"] <= 1.0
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
    with pytest.raises(SystemExit):
        landing_audit.main([str(paths.agent), "--noise-std", "-1"])
    with pytest.raises(FileNotFoundError):
        landing_audit.main([str(tmp_path / "nowhere")])
    with pytest.raises(ValueError, match="clip"):
        landing_audit.rollout(policy, env, 5, square_wrist=True)
    with pytest.raises(SystemExit):  # the peg has no clip to square
        landing_audit.main([str(paths.agent), "--square-wrist"])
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
