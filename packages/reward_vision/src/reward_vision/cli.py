"""``reward-vision``: train / eval the classifier ensemble, make a synthetic demo dataset.

reward-vision train --data <minari id | dataset path | image folder> --out <model_dir>
reward-vision eval  --data <same> --model <model_dir> [--split val|all] [--json out.json]
reward-vision synthetic --id <minari id> [--positive 25 --negative 25] [--folder <dir>]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .data import DataError, load_data
from .ensemble import ModelDirError, RewardEnsemble
from .evaluation import evaluate
from .training import TrainConfig, train_ensemble


def _fmt(r: dict) -> str:
    return (
        f"acc {100 * r['accuracy']:6.2f}%  FPR {100 * r['false_positive_rate']:5.2f}%  "
        f"FNR {100 * r['false_negative_rate']:5.2f}%  "
        f"(FP {r['false_positives']}/{r['n_not_inserted']}, FN {r['false_negatives']}/"
        f"{r['n_inserted']})"
    )


def print_metrics(m: dict) -> None:
    print(f"{m['n_images']} images in {m['n_episodes']} episodes")
    for i, r in enumerate(m["models"]):
        print(f"  model {i + 1}: {_fmt(r)}")
        print(
            f"           logit inserted {r['logit_inserted_mean']:+.2f} +- "
            f"{r['logit_inserted_std']:.2f}, not inserted {r['logit_not_inserted_mean']:+.2f} +- "
            f"{r['logit_not_inserted_std']:.2f}"
        )
    print(f"  ensemble: {_fmt(m['ensemble'])}")
    if "feature_mean" in m:
        print("  feature mean: " + " ".join(f"{v:+.2f}" for v in m["feature_mean"]))
        diag = [m["feature_covariance"][i][i] for i in range(len(m["feature_mean"]))]
        print("  feature var:  " + " ".join(f"{v:5.2f}" for v in diag))
    for name, r in m.get("perturbed", {}).items():
        print(f"  {name}: ensemble {_fmt(r['ensemble'])}")


def cmd_train(a: argparse.Namespace) -> int:
    if (Path(a.out) / "config.json").exists():
        raise ModelDirError(
            f"{a.out} already holds reward models; choose another --out or remove them "
            "(nothing was trained or written)"
        )
    try:
        cfg = TrainConfig(
            steps=a.steps,
            batch_size=a.batch_size,
            lr=a.lr,
            seeds=tuple(a.seeds),
            val_fraction=a.val_fraction,
            split_seed=a.split_seed,
            balanced=not a.uniform,
            num_threads=a.threads or None,
        )
    except ValueError as e:
        raise SystemExit(f"reward-vision train: {e}") from None
    data = load_data(a.data, a.kind)
    print(
        f"{len(data)} images ({int(data.inserted.sum())} inserted) in "
        f"{len(data.episode_ids)} episodes from {data.source}"
    )
    _, report = train_ensemble(data, cfg, a.out, progress=not a.no_progress)
    print(
        f"trained {len(cfg.seeds)} models in {report.seconds:.1f} s "
        f"({report.images_per_second:.0f} images/s incl. noisy copies); "
        f"held out episodes {report.val_episodes}"
    )
    print("held-out validation:")
    print_metrics(report.val_metrics)
    print(f"wrote {Path(a.out) / 'config.json'}")
    return 0


def cmd_eval(a: argparse.Namespace) -> int:
    ens = RewardEnsemble.load(a.model)
    data = load_data(a.data, a.kind)
    if a.split == "val":
        val = ens.config.get("val_episodes")
        if not val:
            raise DataError(f"{a.model}/config.json records no held-out episodes; use --split all")
        trained_on = ens.config.get("data_source")
        if trained_on and trained_on != data.source:
            print(
                f"note: the model was trained on {trained_on}, this is {data.source}; "
                "--split val selects the held-out episode ids of the training data",
                file=sys.stderr,
            )
        if not set(val) <= set(data.episode_ids.tolist()):
            raise DataError("the held-out episodes of the model are not all in this data")
        data = data.select_episodes(val)
    metrics = evaluate(ens, data, perturbations=not a.no_perturb)
    metrics["split"] = a.split
    metrics["data"] = a.data
    print_metrics(metrics)
    if a.json:
        Path(a.json).write_text(json.dumps(metrics, indent=2) + "\n")
        print(f"wrote {a.json}")
    return 0


def cmd_synthetic(a: argparse.Namespace) -> int:
    from .synthetic import make_folder_dataset, make_minari_dataset

    if a.folder:
        root = make_folder_dataset(a.folder, a.positive, a.negative, a.seed, a.steps)
        print(f"wrote {root}")
    else:
        ds = make_minari_dataset(a.id, a.positive, a.negative, a.seed, a.steps)
        print(f"wrote Minari dataset {a.id}: {ds.total_episodes} episodes, {ds.total_steps} steps")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="reward-vision", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    d = TrainConfig()

    def data_args(q: argparse.ArgumentParser) -> None:
        q.add_argument("--data", required=True, help="Minari id, Minari dataset path or folder")
        q.add_argument("--kind", default="auto", choices=["auto", "minari", "folder"])

    t = sub.add_parser("train", help="train the two-model ensemble")
    data_args(t)
    t.add_argument("--out", required=True, help="model directory to write")
    t.add_argument("--steps", type=int, default=d.steps, help="optimiser steps per model")
    t.add_argument("--batch-size", type=int, default=d.batch_size)
    t.add_argument("--lr", type=float, default=d.lr)
    t.add_argument("--seeds", type=int, nargs="+", default=list(d.seeds))
    t.add_argument("--val-fraction", type=float, default=d.val_fraction)
    t.add_argument("--split-seed", type=int, default=d.split_seed)
    t.add_argument("--uniform", action="store_true", help="uniform, not class-balanced, batches")
    t.add_argument(
        "--threads", type=int, default=d.num_threads, help="torch threads (0: torch's default)"
    )
    t.add_argument("--no-progress", action="store_true")
    t.set_defaults(func=cmd_train)

    e = sub.add_parser("eval", help="accuracy, FPR, FNR, logit and feature statistics")
    data_args(e)
    e.add_argument("--model", required=True, help="model directory")
    e.add_argument("--split", default="val", choices=["val", "all"], help="held-out or all")
    e.add_argument("--no-perturb", action="store_true", help="skip lighting / colour changes")
    e.add_argument("--json", help="also write the metrics to this file")
    e.set_defaults(func=cmd_eval)

    s = sub.add_parser("synthetic", help="write scripted demos of the synthetic square task")
    s.add_argument("--id", default="synthetic/square-demos-v0", help="Minari dataset id")
    s.add_argument("--folder", help="write the image-folder format here instead")
    s.add_argument("--positive", type=int, default=25)
    s.add_argument("--negative", type=int, default=25)
    s.add_argument("--steps", type=int, default=30)
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(func=cmd_synthetic)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (DataError, ModelDirError) as e:
        print(f"reward-vision: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
