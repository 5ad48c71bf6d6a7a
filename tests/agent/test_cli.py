"""The ``edriad`` command line on a Gymnasium built-in env."""

from __future__ import annotations

import dataclasses
import json
import warnings

import gymnasium as gym
import numpy as np
import pytest

from edriad_agent import ReplayBuffer, evaluate, load_checkpoint, load_policy
from edriad_agent.cli import main

from .point_env import make_env, scripted_demos


def test_train_resume_and_eval_on_pendulum(tmp_path, capsys):
    out = tmp_path / "run"
    common = ["--env", "Pendulum-v1", "--preset", "fast", "--out", str(out), "--no-progress-bar"]
    assert main(["train", *common, "--total-env-steps", "200", "--updates-per-step", "1"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["env_steps"] == 200 and summary["updates"] == 200
    # continue the same run for one more episode
    args = ["train", *common, "--total-env-steps", "400", "--updates-per-step", "1", "--resume"]
    assert main(args) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["env_steps"] == 400 and summary["episodes"] == 2
    # another config refuses to resume
    with pytest.raises(ValueError, match="another config"):
        main(["train", *common, "--total-env-steps", "600", "--resume", "--critic-lr", "0.1"])
    assert main(["eval", "--checkpoint", str(out), "--episodes", "2"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert len(result["returns"]) == 2
    # seeded (default seed 12345; episode i resets with seed + i): the API's figures exactly
    expected = evaluate(load_policy(out, "Pendulum-v1"), "Pendulum-v1", episodes=2, seed=12345)
    assert result == dataclasses.asdict(expected)
    assert main(["eval", "--checkpoint", str(out), "--episodes", "2", "--seed", "7"]) == 0
    other = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    seven = evaluate(load_policy(out, "Pendulum-v1"), "Pendulum-v1", episodes=2, seed=7)
    assert other["returns"] == seven.returns != expected.returns


def test_help_and_bad_commands(capsys):
    assert main([]) == 2
    assert main(["frobnicate"]) == 2
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    assert "--actor-lr" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="unknown variant"):
        main(["train", "--env", "Pendulum-v1", "--variant", "nope"])


def test_train_and_eval_on_an_env_made_by_a_function(tmp_path, capsys):
    out = tmp_path / "run"
    make = ["--env-fn", "agent.point_env:make_env"]
    common = [*make, "--preset", "fast", "--out", str(out), "--no-progress-bar"]
    assert main(["train", *common, "--total-env-steps", "60", "--updates-per-step", "1"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["env_steps"] == 60
    assert main(["eval", "--checkpoint", str(out), *make, "--episodes", "2"]) == 0
    assert len(json.loads(capsys.readouterr().out.strip().splitlines()[-1])["returns"]) == 2
    with pytest.raises(SystemExit, match="not both"):
        main(["train", "--env", "Pendulum-v1", *make, "--out", str(tmp_path / "other")])


def test_tune_refuses_a_repeated_space_flag():
    with pytest.raises(SystemExit, match="after one --space"):
        main(["tune", "x", "--space", "critic_lr=1e-4:1e-2", "--space", "actor_lr=1e-6:1e-4"])


def with_distance(points: np.ndarray) -> np.ndarray:
    """The agent's observation of the point task here: position ++ distance to the goal (3-D)."""
    points = np.asarray(points, dtype=np.float32)
    return np.concatenate([points, np.linalg.norm(points, axis=-1, keepdims=True)], axis=-1)


def observation_fn(observations: dict) -> np.ndarray:
    """``--observation-fn``: a Minari episode's dict observations -> (T+1, 3)."""
    return with_distance(observations["pos"])


def make_distance_env() -> gym.Env:
    """``--env-fn``: the point task observed as ``with_distance`` observes it."""
    box = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
    return gym.wrappers.TransformObservation(make_env(), with_distance, box)


def _dict_point_dataset(dataset_id: str, demos) -> None:
    """The demos as a Minari dataset whose observations are a dict ``{"pos": (T+1, 2)}``."""
    import minari
    from minari.data_collector import EpisodeBuffer

    buffers = [
        EpisodeBuffer(
            id=i, observations={"pos": d.observations}, actions=d.actions,
            rewards=d.rewards.tolist(), terminations=d.terminations.tolist(),
            truncations=d.truncations.tolist(),
            infos={"positive": np.full(len(d.observations), d.positive)},
        )
        for i, d in enumerate(demos)
    ]  # fmt: skip
    env = make_env()
    with warnings.catch_warnings():  # no env spec to record: Minari says so
        warnings.simplefilter("ignore")
        minari.create_dataset_from_buffers(
            dataset_id, buffers, observation_space=gym.spaces.Dict({"pos": env.observation_space}),
            action_space=env.action_space, algorithm_name="scripted", author="edriad tests",
            author_email="tests@example.invalid", description="point demos, dict observations",
            code_permalink="https://example.invalid/edriad",
        )  # fmt: skip


def test_train_from_minari_demos_with_observation_fn_and_groups(tmp_path, monkeypatch, capsys):
    """``--demos`` (a Minari id) with ``--observation-fn``: the demos fill the replay and are
    pretrained on; ``--obs-groups 2 1 --obs-offset-groups False True`` set the normaliser as
    normalization.py documents (offset = demo mean only for the flagged group, one scale per
    group = the RMS of the offset values)."""
    pytest.importorskip("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    demos = scripted_demos(2, 1)
    _dict_point_dataset("edriadtest/dictpoint-v0", demos)
    common = [
        "--env-fn", "agent.test_cli:make_distance_env", "--demos", "edriadtest/dictpoint-v0",
        "--preset", "fast", "--total-env-steps", "30", "--updates-per-step", "1",
        "--pretrain-updates", "4", "--batch-size", "16", "--no-progress-bar",
    ]  # fmt: skip
    # dict observations cannot be loaded without --observation-fn; nothing is written then
    with pytest.raises(ValueError, match=r"dict observations with keys \['pos'\]"):
        main(["train", *common, "--out", str(tmp_path / "refused")])
    assert not (tmp_path / "refused" / "checkpoint.pt").exists()

    out = tmp_path / "run"
    groups = ["--obs-groups", "2", "1", "--obs-offset-groups", "False", "True"]
    args = [*common, "--observation-fn", "agent.test_cli:observation_fn", *groups]
    assert main(["train", *args, "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    # the 4 pretraining updates run only when there are demonstrations, then 1 per env step
    assert summary["env_steps"] == 30 and summary["updates"] == 4 + 30

    state = load_checkpoint(out)
    assert tuple(state["config"]["obs_groups"]) == (2, 1)
    assert tuple(state["config"]["obs_offset_groups"]) == (False, True)
    n_demo = sum(len(d.actions) for d in demos)
    assert state["obs_dim"] == 3 and state["num_demo_transitions"] == n_demo
    replay = ReplayBuffer.from_state_dict(state["replay"])
    assert len(replay) == n_demo + 30
    np.testing.assert_array_equal(replay.field("expert"), [1.0] * n_demo + [0.0] * 30)
    n_positive = sum(len(d.actions) for d in demos if d.positive)
    assert replay.field("positive")[:n_demo].sum() == n_positive
    # the demo observations, as observation_fn maps them, are the replay's first rows
    mapped = np.concatenate([observation_fn({"pos": d.observations})[:-1] for d in demos])
    np.testing.assert_allclose(replay.field("obs")[:n_demo], mapped, rtol=1e-6)

    every = np.concatenate([observation_fn({"pos": d.observations}) for d in demos]).astype(
        np.float64
    )
    offset = np.array([0.0, 0.0, every[:, 2].mean()])
    scale_xy = np.sqrt(np.mean(every[:, :2] ** 2))
    scale = np.array([scale_xy, scale_xy, np.sqrt(np.mean((every[:, 2] - offset[2]) ** 2))])
    np.testing.assert_allclose(state["normalizer"]["offset"], offset, rtol=1e-5)
    np.testing.assert_allclose(state["normalizer"]["scale"], scale, rtol=1e-5)
    # and the saved policy normalises with them
    policy = load_policy(out, make_distance_env())
    np.testing.assert_allclose(policy.normalizer.offset, offset, rtol=1e-5)
    np.testing.assert_allclose(policy.normalizer.scale, scale, rtol=1e-5)
