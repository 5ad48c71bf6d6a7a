"""Learning curves in the style of the paper's figures: mean and standard error across seeds of
the success rate over the last 500 steps and of the per-step reward, against environment steps.

Input: an experiment folder (``trials/<variant>-seed<k>/**/metrics.csv``, as written by
:mod:`edriad_agent.experiments`) or any folders holding ``metrics.csv`` files.
"""

from __future__ import annotations

import csv
import re
from collections import defaultdict
from pathlib import Path

import numpy as np

from edriad_agent.experiments import trial_variant

CURVES = {
    "charts/success_rate": "success rate (last 500 steps)",
    "charts/reward_per_step": "reward per step (last 500 steps)",
}
#: Panels of ``training_diagnostics.png``: what explains a curve (losses, the critic's value,
#: the schedule), one panel each, drawn where the CSVs have the column.
DIAGNOSTICS = (
    "losses/critic_td", "losses/classification", "losses/progress", "losses/bc",
    "losses/actor_critic", "values/q_mean", "values/q_episode_start", "charts/discounted_return",
    "values/critic_active_units", "schedule/demo_weight", "schedule/ac_weight",
    "charts/episode_length",
)  # fmt: skip


def read_columns(path: Path) -> dict[str, np.ndarray]:
    """Every column of a metrics.csv, as float arrays."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    keys = rows[0].keys() if rows else []
    return {k: np.array([float(r[k]) for r in rows]) for k in keys}


def read_curve(path: Path, key: str, columns: dict[str, np.ndarray] | None = None):
    """(env steps, values of ``key``) of a metrics.csv (or of its ``columns``, already read)."""
    columns = read_columns(path) if columns is None else columns
    if key not in columns:
        raise ValueError(f"{path} has no column {key!r}")
    return columns["env_steps"], columns[key]


def trial_curves(root: Path) -> dict[str, list[Path]]:
    """metrics.csv files grouped by variant (the trial folder name without ``-seed<k>``)."""
    groups: dict[str, list[Path]] = defaultdict(list)
    for path in sorted(Path(root).rglob("metrics.csv")):
        trial = next((p.name for p in path.parents if re.search(r"-seed\d+$", p.name)), None)
        variant = trial_variant(trial) if trial else path.parent.name
        groups[variant].append(path)
    if not groups:
        raise FileNotFoundError(f"no metrics.csv under {root}")
    return dict(groups)


def mean_and_stderr(curves: list[tuple[np.ndarray, np.ndarray]], grid: np.ndarray):
    """Each curve held constant between its episodes (a step function of env steps), on
    ``grid``; points past a curve's last step are left out of the mean."""
    values = np.full((len(curves), len(grid)), np.nan)
    for i, (steps, ys) in enumerate(curves):
        idx = np.searchsorted(steps, grid, side="right") - 1
        valid = (idx >= 0) & (grid <= steps[-1])
        values[i, valid] = ys[idx[valid]]
    count = np.sum(~np.isnan(values), axis=0)
    mean = np.nanmean(np.where(count > 0, values, 0.0), axis=0)
    std = np.nanstd(np.where(count > 0, values, 0.0), axis=0, ddof=0)
    stderr = np.where(count > 1, std / np.sqrt(np.maximum(count - 1, 1)), 0.0)
    return mean, stderr, count


def _draw_variants(ax, groups, tables, key: str, legend: bool = True) -> None:
    """Mean +- standard error of column ``key`` across each variant's seeds (``tables``: each
    metrics.csv's columns, read once)."""
    for variant, paths in sorted(groups.items()):
        curves = [read_curve(p, key, tables[p]) for p in paths]
        last = max(steps[-1] for steps, _ in curves)
        grid = np.linspace(0, last, 200)
        mean, stderr, count = mean_and_stderr(curves, grid)
        keep = count > 0
        seeds = f"{len(paths)} seed" + ("s" if len(paths) > 1 else "")
        ax.plot(grid[keep], mean[keep], label=f"{variant} ({seeds})")
        ax.fill_between(grid[keep], (mean - stderr)[keep], (mean + stderr)[keep], alpha=0.25)
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(fontsize=8)


def plot_experiment(root: str | Path, out: str | Path | None = None, title: str | None = None):
    """Write one PNG per curve (``success_rate.png``, ``reward_per_step.png``) and
    ``training_diagnostics.png`` (losses, Q, schedule, episode length); returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    root = Path(root)
    out = Path(out) if out is not None else root
    out.mkdir(parents=True, exist_ok=True)
    groups = trial_curves(root)
    tables = {p: read_columns(p) for paths in groups.values() for p in paths}
    written = []
    for key, label in CURVES.items():
        fig, ax = plt.subplots(figsize=(6, 4))
        _draw_variants(ax, groups, tables, key)
        ax.set(xlabel="environment steps", ylabel=label, title=title or root.name)
        if key == "charts/success_rate":
            ax.set_ylim(-0.02, 1.02)
        fig.tight_layout()
        path = out / f"{key.split('/')[-1]}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    present = set.intersection(*(set(columns) for columns in tables.values()))
    panels = [key for key in DIAGNOSTICS if key in present]
    if panels:
        rows = (len(panels) + 2) // 3
        fig, axes = plt.subplots(rows, 3, figsize=(12, 3 * rows), squeeze=False)
        for i, (ax, key) in enumerate(zip(axes.flat, panels, strict=False)):
            _draw_variants(ax, groups, tables, key, legend=i == 0)
            ax.set_title(key, fontsize=9)
            ax.set_xlabel("environment steps", fontsize=8)
        for ax in list(axes.flat)[len(panels) :]:
            ax.set_visible(False)
        fig.suptitle(f"{title or root.name}: training diagnostics")
        fig.tight_layout()
        path = out / "training_diagnostics.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written
