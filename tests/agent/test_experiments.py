"""``edriad experiment`` on local Ray: two seeds of a tiny trial, killed after the first trial
finished, then resumed to completion without redoing it; ``edriad plot`` on the result; and a
re-run that asks the same storage for other trials, refused."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip("ray.tune")

EXPERIMENTS_FILE = """
import dataclasses

import edriad_agent
from edriad_agent.experiments import Experiment


def tiny_trial(params, trial_dir, report):
    starts = trial_dir / "starts.txt"
    starts.write_text(str(int(starts.read_text()) + 1 if starts.exists() else 1))
    if params.get("fail_first") and starts.read_text() == "1":
        raise OSError("the disk went away on the first start")
    config = dataclasses.replace(
        edriad_agent.fast(), total_env_steps=60, pretrain_updates=0, updates_per_step=1,
        progress_bar=False, seed=params["seed"], noise_std=params["noise"],
    )
    out = trial_dir / "agent"
    resume = (out / "checkpoint.pt").exists()
    result = edriad_agent.Trainer("Pendulum-v1", config, [], out, resume=resume).train(
        lambda trainer, row: report({"env_steps": row["env_steps"]})
    )
    return {"env_steps": result.env_steps, "success_rate": result.success_rate}


EXPERIMENTS = {
    "tiny": Experiment(tiny_trial, {"noisy": {"noise": 0.3}}, "a test"),
    "flaky": Experiment(tiny_trial, {"once": {"noise": 0.3, "fail_first": True}}, "fails once"),
}
"""


def edriad(*args: str, **kwargs) -> subprocess.Popen:
    command = [sys.executable, "-m", "edriad_agent.cli", *args]
    return subprocess.Popen(command, start_new_session=True, **kwargs)


def test_experiment_resumes_after_a_kill_without_redoing_finished_trials(tmp_path):
    experiments = tmp_path / "experiments.py"
    experiments.write_text(EXPERIMENTS_FILE)
    storage = tmp_path / "store"
    args = ("experiment", "tiny", "--file", str(experiments), "--seeds", "2", "--first-seed", "1",
            "--storage", str(storage), "--cpus-per-trial", "2")  # fmt: skip
    trials = storage / "tiny" / "trials"
    first, second = trials / "noisy-seed1", trials / "noisy-seed2"

    with open(tmp_path / "first.log", "w") as log:
        process = edriad(*args, stdout=log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 240
        while not any((t / "result.json").exists() for t in (first, second)):
            assert process.poll() is None, (tmp_path / "first.log").read_text()[-3000:]
            assert time.monotonic() < deadline, "no trial finished in time"
            time.sleep(0.5)
        os.killpg(process.pid, signal.SIGKILL)  # the driver and the Ray it started
        process.wait()
    finished = [t for t in (first, second) if (t / "result.json").exists()]
    assert len(finished) >= 1

    resumed = edriad(*args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    output, _ = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, output[-3000:]
    for trial in (first, second):
        result = json.loads((trial / "result.json").read_text())
        assert result["env_steps"] == 60
        assert (trial / "agent" / "metrics.csv").exists()
    for trial in finished:
        assert (trial / "starts.txt").read_text() == "1", f"{trial.name} was run again"
    assert (storage / "tiny" / "tune").is_dir()  # Tune's result store

    plot = edriad("plot", str(storage / "tiny"), "--out", str(tmp_path / "plots"))
    assert plot.wait(timeout=120) == 0
    assert (tmp_path / "plots" / "success_rate.png").stat().st_size > 1000
    assert (tmp_path / "plots" / "reward_per_step.png").exists()
    assert (tmp_path / "plots" / "training_diagnostics.png").stat().st_size > 1000


def test_a_failed_trial_is_named_and_the_same_command_resumes_it(tmp_path):
    experiments = tmp_path / "experiments.py"
    experiments.write_text(EXPERIMENTS_FILE)
    storage = tmp_path / "store"
    args = ("experiment", "flaky", "--file", str(experiments), "--seeds", "1",
            "--storage", str(storage), "--cpus-per-trial", "1")  # fmt: skip
    failed = edriad(*args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _, errors = failed.communicate(timeout=300)
    assert failed.returncode == 1, errors[-3000:]
    assert "1 trial(s) of flaky failed:\n  once-seed0: " in errors
    assert "OSError: the disk went away on the first start" in errors
    assert "the same command resumes them" in errors
    assert "Traceback" not in errors.split("edriad experiment: ")[-1]

    resumed = edriad(*args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    output, _ = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, output[-3000:]
    trial = storage / "flaky" / "trials" / "once-seed0"
    assert (trial / "starts.txt").read_text() == "2"
    assert json.loads((trial / "result.json").read_text())["env_steps"] == 60


def test_other_seeds_in_the_same_storage_are_refused(tmp_path):
    from edriad_agent.experiments import run_experiment

    experiments = tmp_path / "experiments.py"
    experiments.write_text(EXPERIMENTS_FILE)
    root = tmp_path / "store" / "tiny"
    root.mkdir(parents=True)
    record = root / "trial_set.json"
    record.write_text(json.dumps({"variants": ["noisy"], "seeds": [0, 1]}))
    with pytest.raises(ValueError, match="new --storage"):
        run_experiment(experiments, "tiny", seeds=2, first_seed=2, storage=tmp_path / "store")
    assert json.loads(record.read_text())["seeds"] == [0, 1]  # the record is kept
    with pytest.raises(ValueError, match="seeds >= 1"):
        run_experiment(experiments, "tiny", seeds=0, storage=tmp_path / "other")
