"""Experiments at scale: many trials (variants x seeds) as Ray Tune trials.

An experiment is a name, a trial function and its variants. The trial function does one run,
``trial(params, trial_dir, report) -> dict``: ``params`` holds the variant's settings plus
``seed`` and ``variant``; ``trial_dir`` is a folder that belongs to that trial alone and survives
an interruption, so the function can continue its own work there (the insertion pipeline skips
the stages it finished and resumes the agent from its checkpoint); ``report(metrics)`` sends
intermediate metrics to Tune. Its returned dict is the trial's final result.

Experiments live in a Python file (``EXPERIMENTS = {name: Experiment(...)}``), so this package
needs nothing from the envs or the vision package: ``examples/experiments.py`` defines the
paper's experiments on the insertion tasks.

Ray is an optional extra: ``pip install 'edriad_agent[sweep]'``. By default an embedded local
Ray runs the trials, ``cpus_per_trial`` CPUs each; with ``address`` they go to an existing
cluster (``ray://host:10001`` or ``auto``). A re-run of the same experiment and storage path
restores it: finished trials are kept, unfinished and failed ones continue (a trial that
raised, or whose Ray worker died, fails the run with :class:`TrialsFailed`, which names them).
Tune restores the trial set it started with, so a re-run that asks for other seeds or variants
in the same storage is refused (``trial_set.json`` records the set); more seeds of a finished
experiment go to a new storage path with ``first_seed`` past the old ones.
"""

from __future__ import annotations

import importlib.util
import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

TrialFn = Callable[[dict[str, Any], Path, Callable[[dict[str, Any]], None]], dict[str, Any]]
RESULT_NAME = "result.json"
TRIAL_SET_NAME = "trial_set.json"


@dataclass(frozen=True)
class Experiment:
    """A named set of trials: every variant with every seed."""

    trial: TrialFn
    """One run: ``trial(params, trial_dir, report) -> final metrics``."""
    variants: dict[str, dict[str, Any]] = field(default_factory=lambda: {"default": {}})
    """Variant name -> settings passed to the trial in ``params``."""
    description: str = ""


class TrialsFailed(RuntimeError):
    """Some trials of an experiment failed; the others finished. Running the same experiment
    with the same storage again resumes the failed ones from what they saved."""

    def __init__(self, name: str, failures: dict[str, str], root: Path):
        self.failures = failures
        lines = [f"{len(failures)} trial(s) of {name} failed:"]
        lines += [f"  {trial}: {error}" for trial, error in failures.items()]
        lines.append(
            f"their folders are under {root / 'trials'}; the same command resumes them from "
            "their checkpoints (finished trials are kept)"
        )
        super().__init__("\n".join(lines))


def _last_line(error: BaseException) -> str:
    """An error's last non-empty line: a worker's error carries its whole traceback."""
    lines = [line for line in str(error).splitlines() if line.strip()]
    return lines[-1].strip() if lines else type(error).__name__


def load_experiments(path: str | os.PathLike) -> dict[str, Experiment]:
    """The ``EXPERIMENTS`` dict of a Python file."""
    path = Path(path).resolve()
    if not path.is_file():
        raise FileNotFoundError(f"experiments file not found: {path}")
    spec = importlib.util.spec_from_file_location(f"edriad_experiments_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    experiments = getattr(module, "EXPERIMENTS", None)
    if not isinstance(experiments, dict):
        raise ValueError(f"{path} defines no EXPERIMENTS dict (name -> Experiment)")
    return experiments


def trial_name(variant: str, seed: int) -> str:
    return f"{variant}-seed{seed}"


def trial_variant(name: str) -> str:
    """The variant of a trial folder's name (``trial_name``'s inverse, less the seed)."""
    return name.rsplit("-seed", 1)[0]


def _check_trial_set(path: Path, wanted: dict[str, list]) -> None:
    """Refuse a re-run whose trials differ from those the storage already holds: Tune would
    silently restore the old set."""
    if not path.is_file():
        return
    try:
        recorded = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(
            f"{path} is not valid JSON ({exc}); it records this storage's trials"
        ) from exc
    if recorded != wanted:
        raise ValueError(
            f"{path.parent} holds the trials {recorded}, not {wanted}: a re-run here resumes "
            "those. Give other seeds or variants a new --storage (and --first-seed past the "
            "seeds already run)."
        )


def _trainable(config: dict[str, Any]) -> None:
    """Runs inside a Ray worker: load the experiment from its file and run one trial."""
    from ray import tune

    experiment = load_experiments(config["experiments_file"])[config["experiment"]]
    variant, seed = config["variant"], int(config["seed"])
    trial_dir = Path(config["trials_root"]) / trial_name(variant, seed)
    trial_dir.mkdir(parents=True, exist_ok=True)
    done = trial_dir / RESULT_NAME
    if done.exists():  # finished before an interruption that Tune's state did not record
        tune.report({**json.loads(done.read_text()), "done": True})
        return
    params = {**experiment.variants[variant], "variant": variant, "seed": seed}
    result = experiment.trial(params, trial_dir, tune.report)
    tmp = done.with_suffix(".tmp")
    tmp.write_text(json.dumps(result, indent=2, default=float) + "\n")
    tmp.replace(done)
    tune.report({**result, "done": True})


def run_experiment(
    experiments_file: str | os.PathLike,
    name: str,
    seeds: int = 4,
    storage: str | os.PathLike = "runs/experiments",
    address: str | None = None,
    cpus_per_trial: float = 2.0,
    variants: list[str] | None = None,
    first_seed: int = 0,
) -> Path:
    """Run (or resume) experiment ``name`` of ``experiments_file`` with seeds ``first_seed`` ..
    ``first_seed + seeds - 1``; returns its folder, which holds ``trials/<variant>-seed<k>/``
    (each trial's own files and ``result.json``) and Tune's result store under ``tune/``."""
    try:
        import ray
        from ray import tune
    except ImportError as exc:
        raise ImportError("experiments run on Ray Tune: pip install 'edriad_agent[sweep]'") from exc
    experiments_file = Path(experiments_file).resolve()
    experiments = load_experiments(experiments_file)
    if name not in experiments:
        raise ValueError(
            f"no experiment {name!r} in {experiments_file}; have {sorted(experiments)}"
        )
    experiment = experiments[name]
    if seeds < 1 or first_seed < 0:
        raise ValueError(f"need seeds >= 1 and first_seed >= 0, got {seeds} and {first_seed}")
    chosen = variants or list(experiment.variants)
    unknown = sorted(set(chosen) - set(experiment.variants))
    if unknown:
        raise ValueError(f"unknown variants {unknown}; {name} has {sorted(experiment.variants)}")
    root = Path(storage).resolve() / name
    trial_set = {"variants": chosen, "seeds": list(range(first_seed, first_seed + seeds))}
    _check_trial_set(root / TRIAL_SET_NAME, trial_set)
    (root / "trials").mkdir(parents=True, exist_ok=True)
    (root / TRIAL_SET_NAME).write_text(json.dumps(trial_set) + "\n")
    param_space = {
        "experiments_file": str(experiments_file),
        "experiment": name,
        "trials_root": str(root / "trials"),
        "variant": tune.grid_search(chosen),
        "seed": tune.grid_search(trial_set["seeds"]),
    }
    trainable = tune.with_resources(_trainable, {"cpu": cpus_per_trial})
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False,
                 configure_logging=False)  # fmt: skip
    tune_dir = root / "tune"
    if tune.Tuner.can_restore(str(tune_dir)):
        tuner = tune.Tuner.restore(
            str(tune_dir), trainable, resume_unfinished=True, resume_errored=True,
            param_space=param_space,
        )  # fmt: skip
    else:
        tuner = tune.Tuner(
            trainable,
            param_space=param_space,
            run_config=tune.RunConfig(name="tune", storage_path=str(root), verbose=1),
        )
    results = tuner.fit()
    failures = {
        trial_name(r.config["variant"], int(r.config["seed"])): _last_line(r.error)
        for r in results
        if r.error is not None
    }
    if failures:
        raise TrialsFailed(name, failures, root)
    return root
