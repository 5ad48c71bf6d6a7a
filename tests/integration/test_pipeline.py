"""The whole pipeline on PegInsertFixed-v0 with tiny settings: scripted demos -> two reward
classifiers -> EDRIAD with the visual reward -> ground-truth evaluation -> report."""

from __future__ import annotations

import csv
import json
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))

import peg_demo  # noqa: E402
from pipeline import (  # noqa: E402
    PipelineConfig,
    RunPaths,
    agent_demos,
    demos_stage,
    make_env,
    reward_stage,
)
from training_audit import RewardAudit  # noqa: E402

import edriad_agent  # noqa: E402
from edriad_agent.runtime import native_bfloat16  # noqa: E402
from insertion_envs.demos.scripted import tilt_blind_kwargs  # noqa: E402
from reward_vision import held_rewards  # noqa: E402

#: What ``tiny_run`` made its demos and classifiers with; the stages refuse to reuse them for
#: other settings.
TINY = {
    "env_id": "PegInsertFixed-v0",
    "positive": 3,
    "negative": 2,
    "reward_steps": 20,
    "reward_offset_weight": 1.0,  # the main job's default
}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("run")
    args = ["--out", str(run), "--env", "PegInsertFixed-v0", "--env-steps", "60",
            "--positive", "3", "--negative", "2", "--reward-steps", "20",
            "--eval-episodes", "2", "--preset", "fast", "--updates-per-step", "3"]  # fmt: skip
    assert peg_demo.main(args) == 0
    return run


def test_main_job_writes_a_report_from_its_own_numbers(tiny_run):
    evaluation = json.loads((tiny_run / "evaluation.json").read_text())
    assert evaluation["env_id"] == "PegInsertFixed-v0"
    assert evaluation["env_steps"] == 60
    assert evaluation["demonstrations"] == {"positive": 3, "negative": 2}
    saved = edriad_agent.load_checkpoint(tiny_run / "agent" / "checkpoint.pt")
    assert saved["config"]["critic_layer_norm"] is True  # the main job's default
    assert saved["config"]["updates_per_step"] == evaluation["updates_per_step"] == 3
    native = native_bfloat16()
    assert saved["config"]["precision"] == ("bfloat16" if native else "float32")
    assert 0.0 <= evaluation["success_rate"] <= 1.0
    dataset = demos_stage(RunPaths(tiny_run), PipelineConfig(**TINY))
    steps = dataset.storage.metadata["collection"]["positive_mean_steps"]  # to the insertion
    assert evaluation["demonstrator_time_s"] == pytest.approx(steps * 0.2)
    report = (tiny_run / "report.md").read_text()
    # the main job deploys the actor's weight average (its default horizon)
    assert saved["config"]["policy_average_env_steps"] == peg_demo.POLICY_AVERAGE_ENV_STEPS
    assert evaluation["policy_average_env_steps"] == peg_demo.POLICY_AVERAGE_ENV_STEPS
    assert "averaged_actor" in saved["learner"]
    label = f"final policy (actor's weights averaged over ~{peg_demo.POLICY_AVERAGE_ENV_STEPS}"
    assert f"| {label} env steps) | {evaluation['success_rate']:.2f} |" in report
    assert f"3 learning updates after each (in {evaluation['precision']})" in report
    last = edriad_agent.metrics.read_csv(tiny_run / "agent" / "metrics.csv")[-1]
    assert f"the paper's metric): {last['charts/success_rate']:.2f}." in report
    assert (tiny_run / "learning_curve.png").stat().st_size > 1000
    for path in ("demos/data/metadata.json", "reward_models/config.json", "agent/metrics.csv"):
        assert (tiny_run / path).exists(), path
    # Every visually rewarded training step left its image, named by the ground truth and depth.
    frames = list((tiny_run / "agent" / "rewarded_frames").glob("*.png"))
    rows = (tiny_run / "agent" / "metrics.csv").read_text().splitlines()[1:]
    rewarded = sum(float(r.split(",")[3]) for r in rows)  # charts/episode_return
    assert len(frames) == rewarded
    name = re.compile(r"ep\d{4}_step\d{3}_(NOT_)?inserted_-?\d+\.\dmm")
    assert all(name.fullmatch(f.stem) for f in frames)
    # ... and every training episode that ended (the last may be cut by the step budget) says how
    with open(tiny_run / "agent" / "episode_ends.csv", newline="") as f:
        ends = list(csv.DictReader(f))
    assert len(rows) - 1 <= len(ends) <= len(rows)
    assert sum(e["ended_by"] == "visual_reward" for e in ends) == rewarded
    reasons = {"visual_reward", "time_limit", "workspace", "orientation", "beside_socket"}
    assert {e["ended_by"] for e in ends} <= reasons | {"unstable"}
    # ... as every greedy evaluation episode, of the final and the pretrained policy
    for policy in ("final", "pretrained"):
        with open(tiny_run / "evaluation" / policy / "episode_ends.csv", newline="") as f:
            ends = list(csv.DictReader(f))
        assert [e["episode"] for e in ends] == ["0", "1"]
        assert {e["ended_by"] for e in ends} <= reasons | {"unstable"}


def test_evaluate_checkpoint_records_each_episode_end(tiny_run, tmp_path, capsys):
    import evaluate_checkpoint

    args = [str(tiny_run / "agent" / "checkpoint.pt"), "--models", str(tiny_run / "reward_models"),
            "--env", "PegInsertFixed-v0", "--episodes", "2", "--noise", "0", "0.1",
            "--ends-dir", str(tmp_path)]  # fmt: skip
    for _ in range(2):  # a second run writes afresh
        evaluate_checkpoint.main(args)
    assert capsys.readouterr().out.count("success") == 4
    for noise in ("noise0", "noise0.1"):
        with open(tmp_path / noise / "episode_ends.csv", newline="") as f:
            ends = list(csv.DictReader(f))
        assert [e["episode"] for e in ends] == ["0", "1"]
        assert all(float(e["pan"]) == 0.0 for e in ends)  # the fixed socket


def test_evaluate_checkpoint_means_two_actors_of_one_run(tiny_run):
    import evaluate_checkpoint

    from reward_vision import RewardEnsemble

    env = make_env(PipelineConfig(**TINY), RewardEnsemble.load(tiny_run / "reward_models"))
    final = edriad_agent.load_policy(tiny_run / "agent" / "checkpoint.pt", env)
    start = edriad_agent.load_policy(tiny_run / "agent" / "pretrained.pt", env)
    expected = [(a + b) / 2 for a, b in zip(final.actor.parameters(), start.actor.parameters(),
                                            strict=True)]  # fmt: skip
    mean = evaluate_checkpoint.mean_policy(final, start)
    for got, want in zip(mean.actor.parameters(), expected, strict=True):
        torch.testing.assert_close(got, want)
    other = edriad_agent.load_policy(tiny_run / "agent" / "pretrained.pt", env)
    other.normalizer.offset = other.normalizer.offset + 1.0  # as a policy of another run
    with pytest.raises(ValueError, match="same run"):
        evaluate_checkpoint.mean_policy(final, other)
    env.close()


def test_main_job_keeps_the_papers_updates_per_step_only_in_bfloat16_on_amx():
    paper = edriad_agent.paper().updates_per_step
    assert peg_demo.default_updates_per_step("paper", "bfloat16", on_amx=True) == paper == 40
    assert peg_demo.default_updates_per_step("paper", "bfloat16", on_amx=False) == paper // 2
    assert peg_demo.default_updates_per_step("paper", "float32", on_amx=True) == paper // 2
    fast = edriad_agent.PRESETS["fast"]().updates_per_step
    assert peg_demo.default_updates_per_step("fast", "float32", on_amx=False) == fast


def test_reward_audit_resumes_after_the_checkpoint(tmp_path):
    """A resumed run replays the episodes after its checkpoint: what the killed run recorded for
    them goes, and the numbering goes on from the checkpoint (not from 0)."""
    import gymnasium as gym

    env = gym.make("PegInsertFixed-v0", use_camera=False)
    audit = RewardAudit(env, env, tmp_path / "rewarded_frames")
    with open(audit.ends_file, "w", newline="") as f:  # begun before x_mm and y_mm
        csv.writer(f).writerows([RewardAudit.FIELDS[:5]] + [[i, 40, "time_limit", 0, "-1.0"]
                                                            for i in range(5)])  # fmt: skip
    for i in (1, 3, 4):
        (audit.folder / f"ep{i:04d}_step012_inserted_15.5mm.png").write_bytes(b"png")
    audit.resume_at(3)  # checkpoint after 3 episodes; the killed run had finished 5
    with open(audit.ends_file, newline="") as f:
        kept = list(csv.DictReader(f))
    assert [r["episode"] for r in kept] == ["0", "1", "2"]
    assert kept[0]["depth_mm"] == "-1.0" and kept[0]["x_mm"] == kept[0]["y_mm"] == ""
    assert [p.name[:6] for p in audit.folder.glob("*.png")] == ["ep0001"]
    audit.reset(seed=0)
    assert audit.episode == 3
    for i in (10000, 10002):  # past 9999 the episode field widens
        (audit.folder / f"ep{i:04d}_step012_inserted_15.5mm.png").write_bytes(b"png")
    audit.resume_at(10001)
    assert sorted(p.name[:7] for p in audit.folder.glob("*.png")) == ["ep0001_", "ep10000"]
    env.close()


def _one_audited_episode(env_id: str, folder: Path, policy=None, **env_kwargs):
    """A state-only env with the audit, one episode of ``policy(obs)`` (a scripted one is made
    on the env and reset with it; None: zero actions): the env, its ``episode_ends.csv`` row
    and the steps' infos."""
    env = make_env(PipelineConfig(env_id=env_id, vision=False),
                   audit_dir=folder / "agent" / "rewarded_frames", **env_kwargs)  # fmt: skip
    assert env.observation_space.shape == (24,)
    act = policy(env.unwrapped) if policy is not None else lambda obs: np.zeros(7, np.float32)
    obs, _ = env.reset(seed=0)
    if policy is not None:
        act.reset()
    infos, done = [], False
    while not done:
        obs, _, terminated, truncated, info = env.step(act(obs))
        infos.append(info)
        done = terminated or truncated
    with open(folder / "agent" / "episode_ends.csv", newline="") as f:
        (end,) = list(csv.DictReader(f))
    return env, end, infos


def _one_still_episode(env_id: str, folder: Path):
    """:func:`_one_audited_episode` of zero actions: the env and its row."""
    env, end, _ = _one_audited_episode(env_id, folder)
    return env, end


def test_state_only_runs_log_how_their_episodes_ended(tmp_path):
    env, end = _one_still_episode("PegInsertFixed-v0", tmp_path)
    assert end["episode"] == "0" and end["ended_by"] == "time_limit" and end["steps"] == "40"
    opening, frame = env.unwrapped.socket_frame()
    tip = 1000.0 * (frame.T @ (env.unwrapped.plug_tip()[0] - opening))
    assert [float(end["x_mm"]), float(end["y_mm"]), float(end["depth_mm"])] == pytest.approx(
        [tip[0], tip[1], -tip[2]], abs=0.051
    )
    assert end["prongs"] == end["roll"] == end["yaw"] == ""  # the clip's alone
    assert float(end["pan"]) == float(end["tilt"]) == 0.0  # the fixed socket
    assert end["inserted_at"] == ""  # never in
    assert not (tmp_path / "agent" / "rewarded_frames").exists()  # no camera, no frames
    env.close()


def test_episode_ends_record_the_first_step_the_plug_was_in(tmp_path):
    """Training counts an episode a success if the plug was in at any step: the row says when,
    also for an episode that goes on past it to the time limit."""
    from insertion_envs.demos import ScriptedInserter

    def demonstrator(env):
        return ScriptedInserter(env, np.random.default_rng(0))

    env, end, infos = _one_audited_episode(
        "PegInsertFixed-v0", tmp_path, demonstrator, terminate_on_success=False
    )
    steps = len(infos)
    first_in = next((i + 1 for i, info in enumerate(infos) if info["is_success"]), None)
    assert first_in is not None and first_in < steps
    assert end["ended_by"] == "time_limit" and end["inserted_at"] == str(first_in)
    env.close()


def test_clip_episode_ends_record_its_prongs_roll_and_yaw(tmp_path):
    env, end = _one_still_episode("ClipInsertFixed-v0", tmp_path)
    # held 5 cm above the housing: neither prong in, the clip upright to the joints' noise
    assert end["prongs"] == "00" and end["inserted"] == "0"
    assert float(end["roll"]) == pytest.approx(env.unwrapped.roll(), abs=5e-4)
    assert float(end["yaw"]) == pytest.approx(env.unwrapped.yaw(), abs=5e-4)
    assert abs(float(end["roll"])) < 0.05 and abs(float(end["yaw"])) < 0.05
    env.close()


def test_agent_demos_carry_visual_features_and_visual_rewards(tiny_run):
    config = PipelineConfig(**TINY)
    dataset = demos_stage(RunPaths(tiny_run), config)
    ensemble = reward_stage(RunPaths(tiny_run), config)
    demos = agent_demos(dataset, config, ensemble)
    env = make_env(config, ensemble)
    assert env.observation_space.shape == (32,)
    assert all(d.observations.shape[1] == 32 for d in demos)
    episode = next(iter(dataset.iterate_episodes()))  # a positive demo
    inserted_at = int(np.flatnonzero(episode.infos["inserted"])[0])
    assert inserted_at < len(episode.actions), "the demo holds the plug in after inserting"
    images = np.asarray(episode.observations["image"])
    rewards = ensemble.reward(images)[1:]
    rewarded = np.flatnonzero(rewards > 0)
    # The agent's demo ends at the first visual reward, as its own episodes do.
    end = int(rewarded[0]) + 1 if len(rewarded) else len(episode.actions)
    first = demos[0]
    assert first.positive and len(first.actions) == end
    assert first.terminations[-1] == bool(len(rewarded)) and not first.terminations[:-1].any()
    np.testing.assert_allclose(first.observations[:, 24:], ensemble.features(images[: end + 1]))
    np.testing.assert_array_equal(first.rewards, rewards[:end])
    # Ground truth never ends the agent's episodes: only the visual reward does.
    assert env.unwrapped.terminate_on_success is False and env.terminate_on_success is True
    assert sum(d.positive for d in demos) == 3


def test_agent_demos_end_where_a_held_reward_is_first_paid(tiny_run):
    config = PipelineConfig(**TINY, reward_hold_steps=2)
    dataset = demos_stage(RunPaths(tiny_run), config)
    ensemble = reward_stage(RunPaths(tiny_run), config)
    assert make_env(config, ensemble).hold_steps == 2
    demos = agent_demos(dataset, config, ensemble)
    for episode, demo in zip(dataset.iterate_episodes(), demos, strict=True):
        paid = held_rewards(ensemble.reward(np.asarray(episode.observations["image"]))[1:], 2)
        end = int(np.flatnonzero(paid)[0]) + 1 if paid.any() else len(episode.actions)
        assert len(demo.actions) == end
        np.testing.assert_array_equal(demo.rewards, paid[:end])
        assert demo.terminations[-1] == bool(paid.any())


def test_recorded_demos_give_the_classifiers_their_strategies(tiny_run):
    from reward_vision import load_data

    data = load_data(str(tiny_run / "demos"))
    by_episode = {int(e): str(data.strategy[data.episodes == e][0]) for e in data.episode_ids}
    assert sorted(by_episode.values()) == sorted(["insert"] * 3 + ["miss_probe", "slide_on_face"])


def test_reward_stage_with_and_without_the_offset_loss(tiny_run, tmp_path):
    """With ``reward_offset_weight`` (the main job's default) the classifiers get the offset head
    and the first one trains its term on the demos' labels; with 0 they are the paper's."""
    saved = json.loads((tiny_run / "reward_models" / "config.json").read_text())
    assert saved["architecture"]["offset_outputs"] == 2
    assert saved["training"]["loss"]["offset"] == 1.0
    # the first model's features carry it; the second keeps the paper's loss and its veto
    assert saved["training"]["offset_models"] == [0]
    assert ["offset" in losses for losses in saved["final_losses"]] == [True, False]
    shared = tmp_path / "shared"
    shared.mkdir()
    (shared / "demos").symlink_to(tiny_run / "demos")
    config = PipelineConfig(**{**TINY, "reward_steps": 3, "reward_offset_weight": 0.0})
    ensemble = reward_stage(RunPaths(tmp_path / "run", shared=shared), config)
    assert ensemble.arch.offset_outputs == 0
    plain = json.loads((shared / "reward_models" / "config.json").read_text())
    assert plain["training"]["loss"]["offset"] == 0.0
    assert not any("offset" in losses for losses in plain["final_losses"])


def test_reward_stage_with_orientation_labels(tiny_run, tmp_path):
    """``reward_offset_orientation`` adds the plug's lean (x, y) to the offset head's outputs."""
    shared = tmp_path / "shared"
    shared.mkdir()
    (shared / "demos").symlink_to(tiny_run / "demos")
    config = PipelineConfig(**{**TINY, "reward_steps": 3}, reward_offset_orientation=True)
    ensemble = reward_stage(RunPaths(tmp_path / "run", shared=shared), config)
    assert ensemble.arch.offset_outputs == 4
    with pytest.raises(ValueError, match="set reward_offset_weight"):
        PipelineConfig(reward_offset_orientation=True)


def test_main_job_takes_the_clip_headlines_reward_settings():
    args = peg_demo.argument_parser().parse_args(
        ["--env", "ClipInsertRandom-v0", "--reward-steps", "2000", "--reward-hold-steps", "3",
         "--reward-offset-weight", "1", "--reward-offset-orientation"]
    )  # fmt: skip
    config = peg_demo.pipeline_config(args)
    assert (config.env_id, config.reward_steps, config.reward_hold_steps) == (
        "ClipInsertRandom-v0", 2000, 3)  # fmt: skip
    assert config.reward_offset_weight == 1.0 and config.reward_offset_orientation
    default = peg_demo.pipeline_config(peg_demo.argument_parser().parse_args([]))
    assert (default.reward_offset_weight, default.reward_hold_steps) == (1.0, 3)
    assert default.reward_hold_steps == peg_demo.REWARD_HOLD_STEPS
    paper = peg_demo.argument_parser().parse_args(["--reward-hold-steps", "1"])
    assert peg_demo.pipeline_config(paper).reward_hold_steps == 1


@pytest.mark.parametrize(
    "bad, message",
    [(["--reward-offset-weight", "0", "--reward-offset-orientation"],
      "reward_offset_orientation adds labels to the offset loss: set reward_offset_weight as well"),
     (["--reward-hold-steps", "0"], "hold_steps must be a whole number of steps >= 1, got 0"),
     (["--reward-offset-weight", "-1"], "reward_offset_weight must be >= 0, got -1.0"),
     (["--policy-average-steps", "-1"], "policy_average_env_steps must be >= 0, got -1"),
     (["--env", "PegInsertNowhere-v0"], "env_id 'PegInsertNowhere-v0': "),
     (["--positive", "0"], "positive must be an integer >= 1, got 0"),
     (["--eval-episodes", "0"], "eval_episodes must be an integer >= 1, got 0"),
     (["--reward-steps", "0"], "steps must be a positive integer, got 0")],
)  # fmt: skip
def test_main_job_refuses_bad_settings_before_it_starts(bad, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as refused:
        peg_demo.main(["--out", str(tmp_path / "run"), *bad])
    assert refused.value.code == 2  # argparse's usage error
    # the refusal's own message, not the usage line (which names every option)
    assert f"error: {message}" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()  # nothing collected, nothing written


@pytest.mark.parametrize(
    "stage, change, said",
    [("demos", {"positive": 4}, "positive=3 (this run: 4)"),
     ("demos", {"seed": 1}, "seed=0 (this run: 1)"),
     ("demos", {"demos_tilt_blind": True}, f"inserter={{}} (this run: {tilt_blind_kwargs()!r})"),
     ("reward_models", {"reward_steps": 30}, "reward_steps=20 (this run: 30)"),
     ("reward_models", {"reward_offset_weight": 0.0}, "reward_offset_weight=1.0 (this run: 0.0)")],
)  # fmt: skip
def test_stages_refuse_a_folder_made_with_other_settings(tiny_run, stage, change, said):
    """Each stage refuses its own folder made with other settings, and only its own."""
    config, paths = PipelineConfig(**{**TINY, **change}), RunPaths(tiny_run)
    before = sorted(p.name for p in tiny_run.rglob("*"))
    refusing, accepting = {"demos": (demos_stage, reward_stage),
                           "reward_models": (reward_stage, demos_stage)}[stage]  # fmt: skip
    folder = getattr(paths, stage)
    with pytest.raises(ValueError, match=re.escape(f"{folder} was made with {said}; ")):
        refusing(paths, config)
    assert accepting(paths, config) is not None  # the other stage's folder still fits
    assert sorted(p.name for p in tiny_run.rglob("*")) == before  # nothing lost or added


def test_demos_stage_refuses_a_collection_that_did_not_finish(tiny_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(tiny_run / "demos", run / "demos")
    metadata = run / "demos" / "data" / "metadata.json"
    recorded = json.loads(metadata.read_text())
    metadata.write_text(json.dumps({k: v for k, v in recorded.items() if k != "collection"}))
    with pytest.raises(ValueError, match="did not finish"):
        demos_stage(RunPaths(run), PipelineConfig(**TINY))
    assert (run / "demos" / "data" / "metadata.json").exists()  # left as found


def test_an_experiment_trial_of_another_seed_reuses_the_shared_demos(tiny_run, tmp_path):
    """Every seed's trial trains on the experiment's one teaching (demo seed 0)."""
    from experiments import insertion_trial, shared_name

    params = {"env_id": TINY["env_id"], "seed": 1, "preset": "fast", "env_steps": 20,
              "positive": 3, "negative": 2, "reward_steps": 20, "reward_offset_weight": 1.0,
              "eval_episodes": 1, "agent_overrides": {"updates_per_step": 1}}  # fmt: skip
    shared = tmp_path / "shared" / shared_name(PipelineConfig(**TINY))
    shared.mkdir(parents=True)
    for stage in ("demos", "reward_models"):
        shutil.copytree(tiny_run / stage, shared / stage)
    made = sorted(p.name for p in shared.rglob("*"))
    result = insertion_trial(params, tmp_path / "trials" / "tiny-seed1", report=lambda _: None)
    assert result["demonstrations"] == {"positive": 3, "negative": 2}
    assert sorted(p.name for p in shared.rglob("*") if p.name != ".lock") == made  # none made
