"""Command line: ``edriad train``, ``eval``, ``experiment``, ``plot`` and ``tune``.

    edriad train --env Pendulum-v1 --preset fast --total-env-steps 400 --out runs/pendulum
    edriad train --env-fn mymodule:make_env --demos <minari id|path> --observation-fn ...
    edriad train ... --resume                      # continue a killed run in --out
    edriad eval --checkpoint runs/pendulum --episodes 10
    edriad experiment peg_random --file examples/experiments.py --seeds 4 [--address ray://...]
    edriad plot runs/experiments/peg_random
    edriad tune peg_random --file examples/experiments.py --space critic_lr=1e-4:1e-2 --seeds 8

Every field of :class:`edriad_agent.config.EDRIADConfig` is an option (``--actor-lr``,
``--no-use-bc``, ``--obs-groups 7 7 7 3 8`` ...). ``--preset`` (paper|fast) and ``--variant``
(edriad, bc_only, baseline, no_bc, ...) choose the defaults that the other options then override.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import tyro

from edriad_agent.config import PRESETS, VARIANTS, EDRIADConfig, paper, with_variant


@dataclass
class TrainArgs:
    env: str = ""
    """Gymnasium env id (Box observations and actions)."""
    env_module: str | None = None
    """Module to import before ``gym.make`` (e.g. ``insertion_envs``, which registers envs)."""
    env_fn: str | None = None
    """Instead of ``--env``: ``module:function`` returning the env, for one that needs wrapping
    to have Box observations (the insertion envs' are a dict of joint state and image)."""
    demos: str | None = None
    """Demonstrations: a local Minari dataset id or a dataset folder."""
    observation_fn: str | None = None
    """``module:function`` mapping a Minari episode's raw observations to (T+1, obs_dim)."""
    out: Path = Path("runs/edriad")
    """Output folder: metrics.csv, tensorboard/, checkpoint.pt."""
    resume: bool = False
    """Continue the run whose checkpoint is in ``--out``."""
    preset: Literal["paper", "fast"] = "paper"
    """Hyperparameter preset that the other options override."""
    variant: str = "edriad"
    """Method variant: edriad, bc_only, baseline, or a single ablation (no_bc, ...)."""
    config: EDRIADConfig = field(default_factory=paper)


@dataclass
class EvalArgs:
    checkpoint: Path = Path("runs/edriad")
    """Checkpoint file or run folder."""
    episodes: int = 10
    """Number of evaluation episodes."""
    env: str | None = None
    """Env id (default: the one recorded in the checkpoint)."""
    env_module: str | None = None
    """Module to import before ``gym.make``."""
    env_fn: str | None = None
    """Instead of ``--env``: ``module:function`` returning the env (as for ``edriad train``)."""
    seed: int = 12345
    """Seed of the first evaluation episode (episode i uses seed + i)."""


def _scan(argv: Sequence[str], name: str, default: str) -> str:
    for i, a in enumerate(argv):
        if a == f"--{name}" and i + 1 < len(argv):
            return argv[i + 1]
        if a.startswith(f"--{name}="):
            return a.split("=", 1)[1]
    return default


def _resolve(spec: str):
    module, _, attr = spec.partition(":")
    if not attr:
        raise ValueError(f"expected 'module:function', got {spec!r}")
    return getattr(importlib.import_module(module), attr)


def _make_env(env: str | None, env_fn: str | None, command: str):
    """The env id, or the env that ``env_fn`` makes (None if neither is given); not both."""
    if env and env_fn:
        raise SystemExit(f"edriad {command}: give --env or --env-fn, not both")
    return _resolve(env_fn)() if env_fn else (env or None)


def _train(argv: Sequence[str]) -> int:
    preset = _scan(argv, "preset", "paper")
    variant = _scan(argv, "variant", "edriad")
    if preset not in PRESETS:
        raise SystemExit(f"unknown preset {preset!r}; choose one of {sorted(PRESETS)}")
    if variant not in VARIANTS:
        raise SystemExit(f"unknown variant {variant!r}; choose one of {sorted(VARIANTS)}")
    default = TrainArgs(config=with_variant(PRESETS[preset](), variant))
    args = tyro.cli(
        TrainArgs, args=list(argv), default=default, prog="edriad train",
        config=(tyro.conf.OmitArgPrefixes,),
    )  # fmt: skip
    if args.env_module:
        importlib.import_module(args.env_module)
    env = _make_env(args.env, args.env_fn, "train")
    if env is None:
        raise SystemExit("edriad train: --env (or --env-fn) is required")
    from edriad_agent.training import Trainer

    demos = None
    if args.demos and not args.resume:
        from edriad_agent.demos import load_minari_demos

        fn = _resolve(args.observation_fn) if args.observation_fn else None
        demos = load_minari_demos(args.demos, observation_fn=fn)
    trainer = Trainer(env, args.config, demos, args.out, resume=args.resume)
    result = trainer.train()
    summary = {k: v for k, v in dataclasses.asdict(result).items() if k != "rows"}
    summary["checkpoint"] = str(result.checkpoint)
    print(json.dumps(summary))
    return 0


def _eval(argv: Sequence[str]) -> int:
    args = tyro.cli(EvalArgs, args=list(argv), prog="edriad eval")
    if args.env_module:
        importlib.import_module(args.env_module)
    from edriad_agent.checkpoint import load_checkpoint
    from edriad_agent.evaluation import evaluate, load_policy

    env = _make_env(args.env, args.env_fn, "eval")
    if env is None:
        env = load_checkpoint(args.checkpoint).get("env_id")
    if env is None:
        raise SystemExit("edriad eval: the checkpoint records no env id; pass --env or --env-fn")
    policy = load_policy(args.checkpoint, env)
    result = evaluate(policy, env, episodes=args.episodes, seed=args.seed)
    print(json.dumps(dataclasses.asdict(result)))
    return 0


@dataclass
class ExperimentArgs:
    name: tyro.conf.Positional[str]
    """Experiment name (a key of the file's ``EXPERIMENTS``)."""
    file: Path = Path("examples/experiments.py")
    """Python file defining ``EXPERIMENTS = {name: Experiment(...)}``."""
    seeds: int = 4
    """Seeds per variant (seed first_seed .. first_seed + seeds - 1)."""
    first_seed: int = 0
    """First seed (more seeds of an experiment already run: past its last, in a new storage)."""
    variants: tuple[str, ...] = ()
    """Run only these variants (default: all of the experiment's)."""
    storage: Path = Path("runs/experiments")
    """Root of the results: ``<storage>/<name>/trials/<variant>-seed<k>/`` and ``tune/``."""
    address: str | None = None
    """An existing Ray cluster (``ray://host:10001`` or ``auto``); default: a local Ray."""
    cpus_per_trial: float = 2.0
    """CPUs reserved per trial (one training run is one process on 2 CPUs)."""


@dataclass
class PlotArgs:
    root: tyro.conf.Positional[Path]
    """Experiment folder (or any folder holding metrics.csv files)."""
    out: Path | None = None
    """Where to write the PNGs (default: the experiment folder)."""
    title: str | None = None


@dataclass
class TuneArgs:
    name: tyro.conf.Positional[str]
    """Experiment whose trial function scores each hyperparameter set."""
    space: tuple[str, ...] = ("critic_lr=1e-4:1e-2:log", "actor_lr=1e-6:1e-4:log")
    """Search dimensions, ``field=low:high[:log|linear]`` (EDRIADConfig fields)."""
    file: Path = Path("examples/experiments.py")
    """Python file defining ``EXPERIMENTS``."""
    num_samples: int = 20
    """Hyperparameter sets to try."""
    seeds: int = 8
    """Runs per set, averaged (the paper: 8)."""
    metric: str = "total_reward"
    """Key of the trial's result to maximise (the paper: total reward within 6000 steps)."""
    variant: str | None = None
    """Variant of the experiment (default: its first)."""
    storage: Path = Path("runs/tuning")
    address: str | None = None
    """An existing Ray cluster; default: a local Ray."""
    cpus_per_trial: float = 2.0
    seed: int = 0
    """Seed of the GP sampler."""


def _tune(argv: Sequence[str]) -> int:
    if sum(a == "--space" or a.startswith("--space=") for a in argv) > 1:
        # a repeated flag would keep only its last dimensions, silently
        raise SystemExit("edriad tune: give every dimension after one --space (--space a=.. b=..)")
    args = tyro.cli(TuneArgs, args=list(argv), prog="edriad tune")
    from edriad_agent.tuning import Range, tune_experiment

    space = dict(Range.parse(text) for text in args.space)
    summary = tune_experiment(
        args.file, args.name, space, num_samples=args.num_samples, seeds=args.seeds,
        metric=args.metric, variant=args.variant, storage=args.storage, address=args.address,
        cpus_per_trial=args.cpus_per_trial, seed=args.seed,
    )  # fmt: skip
    print(json.dumps(summary["best"], default=float))
    return 0


def _experiment(argv: Sequence[str]) -> int:
    args = tyro.cli(ExperimentArgs, args=list(argv), prog="edriad experiment")
    from edriad_agent.experiments import TrialsFailed, run_experiment

    try:
        root = run_experiment(
            args.file, args.name, seeds=args.seeds, storage=args.storage, address=args.address,
            cpus_per_trial=args.cpus_per_trial, variants=list(args.variants) or None,
            first_seed=args.first_seed,
        )  # fmt: skip
    except TrialsFailed as exc:
        print(f"edriad experiment: {exc}", file=sys.stderr)
        return 1
    print(f"experiment {args.name}: results in {root}")
    return 0


def _plot(argv: Sequence[str]) -> int:
    args = tyro.cli(PlotArgs, args=list(argv), prog="edriad plot")
    from edriad_agent.plotting import plot_experiment

    for path in plot_experiment(args.root, args.out, args.title):
        print(path)
    return 0


COMMANDS = {
    "train": _train,
    "eval": _eval,
    "experiment": _experiment,
    "plot": _plot,
    "tune": _tune,
}


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    usage = f"usage: edriad {{{','.join(COMMANDS)}}} [options]  (edriad train --help)"
    if not argv or argv[0] in ("-h", "--help"):
        print(usage)
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    if command in COMMANDS:
        return COMMANDS[command](rest)
    print(f"unknown command {command!r}; {usage}", file=sys.stderr)
    return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
