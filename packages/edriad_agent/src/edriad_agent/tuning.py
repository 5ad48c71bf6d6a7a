"""Hyperparameter search as the paper did it: a Gaussian-process optimiser over hyperparameters,
each set scored by a metric of its runs averaged over several seeds (the paper: total reward
within 6000 steps over 8 seeds, with Vizier). Here Optuna's GP sampler proposes the sets and
Ray Tune runs them, one Tune trial per set (its seeds run one after the other inside it).

The trial function is an experiment's (see :mod:`edriad_agent.experiments`): it receives the
proposed values in ``params["agent_overrides"]`` (``EDRIADConfig`` field -> value) and must
return the metric in its result dict.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from edriad_agent.experiments import RESULT_NAME, load_experiments, trial_name


@dataclass(frozen=True)
class Range:
    """A search dimension: ``low`` to ``high``, on a log or a linear scale."""

    low: float
    high: float
    scale: Literal["log", "linear"] = "log"

    @classmethod
    def parse(cls, text: str) -> tuple[str, Range]:
        """``name=low:high[:log|linear]``, e.g. ``critic_lr=1e-4:1e-2:log``."""
        try:
            name, bounds = text.split("=", 1)
            parts = bounds.split(":")
            low, high = float(parts[0]), float(parts[1])
            scale = parts[2] if len(parts) > 2 else "log"
        except (ValueError, IndexError) as exc:
            raise ValueError(f"expected name=low:high[:log|linear], got {text!r}") from exc
        if scale not in ("log", "linear"):
            raise ValueError(f"bad range {text!r}: scale {scale!r} is not log or linear")
        if not low < high or (scale == "log" and low <= 0):
            raise ValueError(f"bad range {text!r}: need low < high (and low > 0 for log)")
        return name, cls(low, high, scale)


def _check_fields(space: dict[str, Range]) -> None:
    from edriad_agent.config import EDRIADConfig

    fields = EDRIADConfig.__dataclass_fields__
    unknown = sorted(set(space) - set(fields))
    if unknown:
        raise ValueError(f"not EDRIADConfig fields: {unknown}")


def _point_trainable(config: dict[str, Any]) -> None:
    """One proposed set: every seed of the experiment's trial, then the mean metric."""
    from ray import tune

    experiment = load_experiments(config["experiments_file"])[config["experiment"]]
    overrides = {k: config[k] for k in config["space_keys"]}
    point = "-".join(f"{k}={v:.4g}" for k, v in sorted(overrides.items()))
    scores = []
    for seed in range(config["seeds"]):
        trial_dir = Path(config["trials_root"]) / trial_name(point, seed)
        trial_dir.mkdir(parents=True, exist_ok=True)
        done = trial_dir / RESULT_NAME
        if done.exists():
            result = json.loads(done.read_text())
        else:
            params = {**experiment.variants[config["variant"]], "variant": config["variant"],
                      "seed": seed, "agent_overrides": overrides}  # fmt: skip
            result = experiment.trial(params, trial_dir, lambda metrics: None)
            done.write_text(json.dumps(result, indent=2, default=float) + "\n")
        scores.append(float(result[config["metric"]]))
    tune.report({config["metric"]: sum(scores) / len(scores), "seeds": len(scores)})


def tune_experiment(
    experiments_file: str | os.PathLike,
    name: str,
    space: dict[str, Range],
    num_samples: int = 20,
    seeds: int = 8,
    metric: str = "total_reward",
    variant: str | None = None,
    storage: str | os.PathLike = "runs/tuning",
    address: str | None = None,
    cpus_per_trial: float = 2.0,
    seed: int = 0,
) -> dict[str, Any]:
    """Search ``space`` with Optuna's GP sampler on Ray Tune; returns the best set, its score
    and every set's score (also written to ``<storage>/<name>/best.json``)."""
    try:
        import optuna
        import ray
        from ray import tune
        from ray.tune.search.optuna import OptunaSearch
    except ImportError as exc:
        raise ImportError(
            "tuning runs on Ray Tune and Optuna: pip install 'edriad_agent[sweep]'"
        ) from exc
    _check_fields(space)
    experiments_file = Path(experiments_file).resolve()
    experiment = load_experiments(experiments_file)[name]
    variant = variant or next(iter(experiment.variants))
    root = Path(storage).resolve() / name
    dims = {
        key: (tune.loguniform if r.scale == "log" else tune.uniform)(r.low, r.high)
        for key, r in space.items()
    }
    param_space = {
        **dims,
        "experiments_file": str(experiments_file), "experiment": name, "variant": variant,
        "seeds": seeds, "metric": metric, "space_keys": sorted(space),
        "trials_root": str(root / "trials"),
    }  # fmt: skip
    searcher = OptunaSearch(metric=metric, mode="max", sampler=optuna.samplers.GPSampler(seed=seed))
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False,
                 configure_logging=False)  # fmt: skip
    tuner = tune.Tuner(
        tune.with_resources(_point_trainable, {"cpu": cpus_per_trial}),
        param_space=param_space,
        tune_config=tune.TuneConfig(search_alg=searcher, num_samples=num_samples),
        run_config=tune.RunConfig(name="tune", storage_path=str(root), verbose=1),
    )
    results = tuner.fit()
    rows = [
        {"params": {k: r.config[k] for k in space}, metric: r.metrics.get(metric)}
        for r in results
        if r.error is None and r.metrics.get(metric) is not None
    ]
    if not rows:
        raise RuntimeError(f"no tuning trial of {name} finished; see {root / 'tune'}")
    best = max(rows, key=lambda row: row[metric])
    summary = {"metric": metric, "seeds": seeds, "best": best, "trials": rows}
    (root / "best.json").write_text(json.dumps(summary, indent=2, default=float) + "\n")
    return summary
