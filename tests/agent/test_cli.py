"""The ``edriad`` command line on a Gymnasium built-in env."""

from __future__ import annotations

import dataclasses
import json

import pytest

from edriad_agent import evaluate, load_policy
from edriad_agent.cli import main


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
