"""What happened in a training run, block by block of environment steps, as a Markdown table.

    python examples/training_blocks.py runs/experiments/peg_random/trials/edriad-seed0

Reads ``agent/metrics.csv`` of each run folder given (or a metrics.csv itself) and counts, per
block of ``--block`` env steps (an episode counts in the block where it ended): training
episodes; ground-truth insertions (``charts/episode_success``); episodes the visual reward paid
(``charts/episode_return > 0``) and how many of those were real insertions; safety stops (the
episode ended before the time limit without reward: with the pipeline's
``terminate_on_success=False`` nothing else ends an episode early); and, where the run logged
them, the critic's mean Q(s_0, a_0) beside the mean discounted return the episodes got.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from pipeline import read_metrics  # noqa: E402

HEADER = (
    "| env steps | episodes | inserted | visually rewarded | of those inserted | safety stops "
    "| mean Q(s0, a0) | mean discounted return |\n|---|---|---|---|---|---|---|---|"
)


def metrics_file(path: Path) -> Path:
    for candidate in (path, path / "metrics.csv", path / "agent" / "metrics.csv"):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"no metrics.csv at {path} (nor in it, nor in its agent/)")


def blocks(metrics: dict[str, np.ndarray], block: int, time_limit: int) -> list[dict]:
    """One dict per block of ``block`` env steps, in order (see the module docstring)."""
    steps = metrics["env_steps"]
    if not len(steps):
        return []
    length = metrics["charts/episode_length"]
    rewarded = metrics["charts/episode_return"] > 0
    inserted = metrics["charts/episode_success"] > 0
    # the run's last episode may have been cut by the step budget, not by a stop
    cut = np.zeros(len(steps), bool)
    cut[-1] = length[-1] < time_limit
    stopped = (length < time_limit) & ~rewarded & ~cut
    q = metrics.get("values/q_episode_start")
    ret = metrics.get("charts/discounted_return")
    rows = []
    for start in range(0, int(steps[-1]), block):
        sel = (steps > start) & (steps <= start + block)
        row = {
            "start": start,
            "end": start + block,
            "episodes": int(sel.sum()),
            "inserted": int(inserted[sel].sum()),
            "rewarded": int(rewarded[sel].sum()),
            "rewarded_and_inserted": int((rewarded & inserted)[sel].sum()),
            "safety_stops": int(stopped[sel].sum()),
            "q_start": float(np.nanmean(q[sel])) if q is not None and sel.any() else None,
            "discounted_return": float(ret[sel].mean()) if ret is not None and sel.any() else None,
        }
        rows.append(row)
    return rows


def markdown(rows: list[dict]) -> str:
    def num(v: float | None) -> str:
        return "not logged" if v is None or np.isnan(v) else f"{v:.2f}"

    lines = [HEADER]
    for r in rows:
        lines.append(
            f"| {r['start']}-{r['end']} | {r['episodes']} | {r['inserted']} | {r['rewarded']} | "
            f"{r['rewarded_and_inserted']} | {r['safety_stops']} | {num(r['q_start'])} | "
            f"{num(r['discounted_return'])} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+", help="run folders or metrics.csv files")
    parser.add_argument("--block", type=int, default=1000, help="env steps per block")
    parser.add_argument("--time-limit", type=int, default=40, help="the env's episode steps")
    args = parser.parse_args()
    for run in args.runs:
        path = metrics_file(run)
        print(f"\n{path}\n")
        print(markdown(blocks(read_metrics(path), args.block, args.time_limit)))


if __name__ == "__main__":
    main()
