"""``edriad tune``: Optuna's GP sampler proposing hyperparameter sets that Ray Tune scores by a
tiny trial averaged over seeds; and the search-space parsing."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from edriad_agent.tuning import Range

EXPERIMENTS_FILE = """
import dataclasses

import edriad_agent
from edriad_agent.experiments import Experiment


def tiny_trial(params, trial_dir, report):
    config = dataclasses.replace(
        edriad_agent.fast(), total_env_steps=40, pretrain_updates=0, updates_per_step=1,
        progress_bar=False, seed=params["seed"], **params["agent_overrides"],
    )
    result = edriad_agent.Trainer("Pendulum-v1", config, [], trial_dir / "agent").train()
    rows = result.rows
    return {"total_reward": sum(r["charts/episode_return"] for r in rows),
            "critic_lr": config.critic_lr}


EXPERIMENTS = {"tiny": Experiment(tiny_trial, {"default": {}}, "a test")}
"""


def test_range_parsing_and_errors():
    assert Range.parse("critic_lr=1e-4:1e-2") == ("critic_lr", Range(1e-4, 1e-2, "log"))
    assert Range.parse("noise_std=0:0.3:linear") == ("noise_std", Range(0.0, 0.3, "linear"))
    cases = [
        ("critic_lr", r"expected name=low:high\[:log\|linear\], got 'critic_lr'"),  # no '='
        ("critic_lr=1", r"expected name=low:high.*got 'critic_lr=1'"),  # no high
        ("critic_lr=a:1", r"expected name=low:high.*got 'critic_lr=a:1'"),  # not a number
        ("critic_lr=1:0", r"bad range 'critic_lr=1:0': need low < high"),
        ("critic_lr=1:1:linear", r"bad range 'critic_lr=1:1:linear': need low < high"),
        ("critic_lr=0:1:log", r"bad range 'critic_lr=0:1:log'.*low > 0 for log"),
        ("x=1:2:cubic", r"bad range 'x=1:2:cubic': scale 'cubic' is not log or linear"),
    ]
    for bad, message in cases:
        with pytest.raises(ValueError, match=message):
            Range.parse(bad)


def test_tune_runs_end_to_end_on_local_ray(tmp_path):
    pytest.importorskip("ray.tune")
    pytest.importorskip("optuna")
    experiments = tmp_path / "experiments.py"
    experiments.write_text(EXPERIMENTS_FILE)
    storage = tmp_path / "tuning"
    command = [sys.executable, "-m", "edriad_agent.cli", "tune", "tiny", "--file",
               str(experiments), "--space", "critic_lr=1e-4:1e-2:log", "--num-samples", "3",
               "--seeds", "2", "--storage", str(storage), "--cpus-per-trial", "1"]  # fmt: skip
    result = subprocess.run(command, capture_output=True, text=True, timeout=400)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    summary = json.loads((storage / "tiny" / "best.json").read_text())
    assert summary["seeds"] == 2 and len(summary["trials"]) == 3
    lrs = [row["params"]["critic_lr"] for row in summary["trials"]]
    assert all(1e-4 <= lr <= 1e-2 for lr in lrs) and len(set(lrs)) == 3
    assert summary["best"]["total_reward"] == max(r["total_reward"] for r in summary["trials"])
    assert len(list((storage / "tiny" / "trials").glob("*-seed1/result.json"))) == 3
    # The proposal reached the trial: each run used its set's critic learning rate.
    for path in (storage / "tiny" / "trials").glob("*/result.json"):
        lr = json.loads(path.read_text())["critic_lr"]
        assert any(abs(lr - x) < 1e-12 for x in lrs)


def test_unknown_field_is_refused(tmp_path):
    from edriad_agent.tuning import tune_experiment

    pytest.importorskip("ray.tune")
    experiments = tmp_path / "experiments.py"
    experiments.write_text(EXPERIMENTS_FILE)
    with pytest.raises(ValueError, match="not EDRIADConfig fields"):
        tune_experiment(experiments, "tiny", {"learning_rate": Range(1e-4, 1e-2)})
