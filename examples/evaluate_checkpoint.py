"""Success rate of a saved EDRIAD policy on an insertion env, greedy or with the training
exploration noise (Gaussian, std as a fraction of the action half-range), on ground truth.

    .venv/bin/python examples/evaluate_checkpoint.py runs/demo1/agent/pretrained.pt \\
        --models runs/demo1/reward_models --noise 0 0.1 0.3 --episodes 12

``--mean-with OTHER`` evaluates the policy whose actor weights are the element-wise mean of the
checkpoint's and OTHER's (e.g. a run's final actor and one from ``policies/``; the normaliser
is the checkpoint's, so both must come from one run). ``--ends-dir DIR`` records how each
episode ended (``DIR/noise<std>/episode_ends.csv``, as the pipeline's training and evaluation
do; ``timeout_audit.py`` and ``pose_audit.py`` read it).
Greedy, with ``--episodes 50 --seed 10000`` (10000 + the trial's seed) and the run's
``--hold``, it replays the pipeline's evaluation of a trial's final policy.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from pipeline import PipelineConfig, make_env  # noqa: E402

import edriad_agent  # noqa: E402


def success_rate(policy, env, episodes: int, noise: float, seed: int) -> float:
    rng = np.random.default_rng(seed)
    successes = 0
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        done, success = False, False
        while not done:
            action = policy.perturbed(obs, rng.normal(0.0, noise, policy.actor.act_dim))
            obs, _, terminated, truncated, info = env.step(action)
            success = success or bool(info["is_success"])
            done = terminated or truncated
        successes += success
    return successes / episodes


def mean_policy(policy, other):
    """``policy`` with its actor's weights replaced by their mean with ``other``'s actor's."""
    a, b = policy.normalizer, other.normalizer
    if not (np.array_equal(a.offset, b.offset) and np.array_equal(a.scale, b.scale)):
        raise ValueError("--mean-with needs a policy of the same run (its normaliser differs)")
    with torch.no_grad():
        for mine, theirs in zip(policy.actor.parameters(), other.actor.parameters(), strict=True):
            mine.lerp_(theirs, 0.5)
    return policy


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--models", type=Path, required=True, help="reward model folder")
    parser.add_argument("--env", default="PegInsertRandom-v0")
    parser.add_argument("--noise", type=float, nargs="+", default=[0.0])
    parser.add_argument("--episodes", type=int, default=12)
    parser.add_argument("--seed", type=int, default=500)
    parser.add_argument("--hold", type=int, default=1, help="the run's reward_hold_steps")
    parser.add_argument("--ends-dir", type=Path, help="record each episode's end here")
    parser.add_argument(
        "--mean-with", type=Path,
        help="evaluate the mean of this policy's actor weights and the checkpoint's",
    )  # fmt: skip
    args = parser.parse_args(argv)
    from reward_vision import RewardEnsemble

    config = PipelineConfig(env_id=args.env, reward_hold_steps=args.hold)
    ensemble = RewardEnsemble.load(args.models)
    for noise in args.noise:
        audit = None if args.ends_dir is None else args.ends_dir / f"noise{noise:g}"
        if audit is not None:
            shutil.rmtree(audit, ignore_errors=True)  # afresh, as the pipeline's evaluation
        env = make_env(config, ensemble, audit_dir=None if audit is None else audit / "frames")
        policy = edriad_agent.load_policy(args.checkpoint, env)
        if args.mean_with is not None:
            policy = mean_policy(policy, edriad_agent.load_policy(args.mean_with, env))
        rate = success_rate(policy, env, args.episodes, noise, args.seed)
        name = str(args.checkpoint) + ("" if args.mean_with is None else f" + {args.mean_with}")
        print(f"{name} noise {noise}: success {rate:.2f} over {args.episodes}")
        env.close()


if __name__ == "__main__":
    main()
