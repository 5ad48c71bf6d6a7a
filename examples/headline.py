"""The headline figures of a finished experiment, as ``benchmarks/results/headline.json`` holds
them and ``docs/RESULTS.md`` tabulates them.

    python examples/headline.py runs/experiments/peg_random \\
        --command "edriad experiment peg_random --file examples/experiments.py --seeds 2"
    python examples/headline.py runs/a/peg_random_layer_norm runs/b/peg_random_layer_norm \\
        --variant critic_layer_norm --command "..."

    python examples/headline.py docs/runs/clip_random_ramps/hold3_offset_orientation-seed{0,1,2,3} \
        --variant critic_layer_norm_reward2000_hold3_offset_orientation --command "..."

Reads every trial of the experiment (``trials/<variant>-seed<k>/``: ``result.json`` and
``agent/metrics.csv``), of one or more storages of it (seeds run at different times), of one
variant (``--variant``, needed where the trials hold several), groups them by env id, and for
each env writes one entry: the training success rate over the last 500 env steps at the end of
the run (the paper's metric, exploration noise on; recounted from the episodes, so that the
episode the step budget cut short is not a failure, in runs logged before
``charts/episode_finished`` too) as the mean over seeds with its standard
error (null for one seed) and per seed, the greedy ground-truth evaluation of the final and the
pretrained policy, the learned policy's mean insertion time and the demonstrator's, and how many
training episodes the visual reward rewarded (and of those, how many had the plug truly in).
Only finished trials (those with a ``result.json``) count; the seeds and env steps written are
the ones found, never the protocol's.

A trial folder can also be named itself, as ``docs/runs`` keeps them once a storage is gone:
``agent/metrics.csv`` (with ``episode_ends.csv`` where the run predates
``charts/episode_finished``) beside ``result.json``, or the pipeline's ``evaluation.json``, which
is the same less ``total_reward``. Such a folder is taken as it is, not filtered by variant; its
name may shorten the variant's, so ``--variant``, when given, is the variant written for it.
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from pipeline import read_metrics  # noqa: E402
from training_blocks import CUT_BY_BUDGET, read_ends  # noqa: E402

from edriad_agent.experiments import trial_variant  # noqa: E402
from edriad_agent.metrics import SuccessTracker  # noqa: E402

HEADLINE = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "headline.json"


def _mean(values: list[float | None]) -> float | None:
    known = [v for v in values if v is not None]
    return float(np.mean(known)) if known else None


def _standard_error(values: list[float]) -> float | None:
    """Across seeds; None for one seed, where it is undefined (not zero)."""
    return float(np.std(values, ddof=1) / np.sqrt(len(values))) if len(values) > 1 else None


def final_success_rate(metrics: dict[str, np.ndarray], metrics_path: Path) -> float:
    """The success rate over the last 500 env steps at the run's end, counted as
    ``SuccessTracker`` counts it: the episode that the step budget cut short is left out unless
    it had already succeeded. Runs logged before ``charts/episode_finished`` existed counted it
    as a failure; for them the cut episode is the last one when the pipeline's
    ``episode_ends.csv`` beside ``metrics_path`` (finished episodes only) lacks it."""
    n = len(metrics["env_steps"])
    finished = metrics.get("charts/episode_finished", np.full(n, np.nan)).copy()
    if np.isnan(finished[-1]):
        ended_by = read_ends(metrics_path, n)
        finished[-1] = float(ended_by is None or ended_by[-1] != CUT_BY_BUDGET)
    tracker = SuccessTracker(500)
    for steps, success, done in zip(
        metrics["env_steps"], metrics["charts/episode_success"], finished, strict=True
    ):
        tracker.end_episode(int(steps), bool(success > 0), finished=bool(done != 0.0))
    return tracker.success_rate


def _result_file(trial_dir: Path) -> Path | None:
    """The trial's result: Tune's ``result.json``, or the pipeline's ``evaluation.json`` in a
    committed copy of the trial."""
    for name in ("result.json", "evaluation.json"):
        if (trial_dir / name).is_file():
            return trial_dir / name
    return None


def _is_trial(path: Path) -> bool:
    return (path / "agent" / "metrics.csv").is_file() and not (path / "trials").is_dir()


def trial_summary(trial_dir: Path, variant: str | None = None) -> dict[str, Any] | None:
    """One finished trial's figures, or None if it has not finished. ``variant`` names the
    trial's variant where its folder name does not."""
    result_file = _result_file(trial_dir)
    if result_file is None:
        return None
    try:
        result = json.loads(result_file.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{result_file}: not valid JSON ({err})") from err
    metrics_path = trial_dir / "agent" / "metrics.csv"
    metrics = read_metrics(metrics_path)
    if not len(metrics["env_steps"]):
        raise ValueError(f"{trial_dir}: finished, but agent/metrics.csv has no rows")
    rewarded = metrics["charts/episode_return"] > 0
    inserted = metrics["charts/episode_success"] > 0
    seed = trial_dir.name.rsplit("-seed", 1)[-1]
    return {
        # the trial's name in its experiment, which a copy's folder name may shorten
        "trial": f"{variant}-seed{seed}" if variant else trial_dir.name,
        "variant": variant or trial_variant(trial_dir.name),
        "env_id": result["env_id"],
        "env_steps": int(metrics["env_steps"][-1]),
        "training_episodes": len(rewarded),
        # the visual reward's record over training: episodes it rewarded, and how many of
        # those the plug was truly in (ground truth)
        "visually_rewarded_episodes": int(rewarded.sum()),
        "visually_rewarded_and_inserted": int((rewarded & inserted).sum()),
        "success_rate_last500": final_success_rate(metrics, metrics_path),
        "greedy_eval_success_rate": result["success_rate"],
        "pretrained_greedy_eval_success_rate": result["pretrained_success_rate"],
        "insertion_time_s": result["insertion_time_s"],
        "demonstrator_time_s": result["demonstrator_time_s"],
        "eval_episodes": result["eval_episodes"],
    }


def headline(
    experiment_dirs: Path | list[Path], command: str, variant: str | None = None
) -> dict[str, dict[str, Any]]:
    """Env id -> headline entry, over the finished trials of the experiment folders (of one
    variant: ``variant``, or the only one they hold) and of the trial folders named directly."""
    dirs = [experiment_dirs] if isinstance(experiment_dirs, Path) else experiment_dirs
    named = [d for d in dirs if _is_trial(d)]
    experiments = [d for d in dirs if d not in named]
    trials = sorted(t for d in experiments for t in (d / "trials").glob("*"))
    if not trials and not named:
        raise FileNotFoundError(
            f"no trials under {', '.join(str(d / 'trials') for d in experiments)}"
        )
    variants = sorted({trial_variant(t.name) for t in trials})
    if variant is None and len(variants) > 1:
        raise ValueError(f"the trials are of several variants {variants}: choose one (--variant)")
    if variant is not None and trials:
        if variant not in variants:
            raise ValueError(f"no trial of variant {variant!r}; have {variants}")
        trials = [t for t in trials if trial_variant(t.name) == variant]
    # a named trial folder's variant: the one asked for, else its name's
    chosen = [(t, None) for t in trials] + [(t, variant) for t in sorted(named)]
    mixed = sorted({label or trial_variant(t.name) for t, label in chosen})
    if len(mixed) > 1:
        raise ValueError(f"the trials are of several variants {mixed}: choose one (--variant)")
    names = [t.name for t, _ in chosen]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"the same trials in several folders: {repeated}")
    by_env: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for trial_dir, label in chosen:
        summary = trial_summary(trial_dir, label)
        if summary is not None:
            by_env[summary["env_id"]].append(summary)
    if not by_env:
        raise ValueError(f"no finished trial (with result.json) under {', '.join(map(str, dirs))}")
    entries = {}
    for env_id, runs in by_env.items():
        rates = [r["success_rate_last500"] for r in runs]
        steps = sorted({r["env_steps"] for r in runs})
        entries[env_id] = {
            "success_rate_last500": float(np.mean(rates)),
            "success_rate_last500_se": _standard_error(rates),
            "success_rate_last500_per_seed": rates,
            "seeds": len(runs),
            "env_steps": steps[0] if len(steps) == 1 else steps,
            "insertion_time_s": _mean([r["insertion_time_s"] for r in runs]),
            "demonstrator_time_s": _mean([r["demonstrator_time_s"] for r in runs]),
            "greedy_eval_success_rate": _mean([r["greedy_eval_success_rate"] for r in runs]),
            "pretrained_greedy_eval_success_rate": _mean(
                [r["pretrained_greedy_eval_success_rate"] for r in runs]
            ),
            "eval_episodes_per_seed": runs[0]["eval_episodes"],
            "visually_rewarded_episodes": sum(r["visually_rewarded_episodes"] for r in runs),
            "visually_rewarded_and_inserted": sum(
                r["visually_rewarded_and_inserted"] for r in runs
            ),
            "variant": runs[0]["variant"],
            "trials": [r["trial"] for r in runs],
            "date": datetime.date.today().isoformat(),
            "command": command,
        }
    return entries


def markdown_rows(entries: dict[str, dict[str, Any]]) -> str:
    """One table row per env: env, seeds, steps, success (mean +- s.e.), greedy final /
    pretrained, insertion time learned / demonstrator."""

    def seconds(v: float | None) -> str:
        return "none inserted" if v is None else f"{v:.2f} s"

    lines = []
    for env_id, e in entries.items():
        se = e["success_rate_last500_se"]
        spread = "(1 seed)" if se is None else f"+- {se:.2f}"
        lines.append(
            f"| {env_id} | {e['seeds']} | {e['env_steps']} | "
            f"{e['success_rate_last500']:.2f} {spread} | "
            f"{e['greedy_eval_success_rate']:.2f} / {e['pretrained_greedy_eval_success_rate']:.2f}"
            f" | {seconds(e['insertion_time_s'])} / {seconds(e['demonstrator_time_s'])} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "experiment_dirs",
        type=Path,
        nargs="+",
        help="<storage>/<experiment>, or a trial folder (<storage>/<experiment>/trials/<trial>, "
        "or its copy in docs/runs)",
    )
    parser.add_argument("--variant", help="the variant to report (trials <variant>-seed<k>)")
    parser.add_argument("--command", required=True, help="the command(s) that ran the trials")
    parser.add_argument("--out", type=Path, default=HEADLINE, help="JSON file to update")
    args = parser.parse_args()
    entries = headline(args.experiment_dirs, args.command, args.variant)
    existing = json.loads(args.out.read_text()) if args.out.is_file() else {}
    existing.update(entries)
    args.out.write_text(json.dumps(existing, indent=2) + "\n")
    print(markdown_rows(entries))
    print(f"wrote {', '.join(entries)} to {args.out}")


if __name__ == "__main__":
    main()
