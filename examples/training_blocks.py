"""What happened in a training run, block by block of environment steps, as a Markdown table.

    python examples/training_blocks.py runs/experiments/peg_random/trials/edriad-seed0

Reads ``agent/metrics.csv`` of each run folder given (or a metrics.csv itself) and counts, per
block of ``--block`` env steps (an episode counts in the block where it ended): training
episodes; ground-truth insertions (``charts/episode_success``); episodes the reward paid
(``charts/episode_return > 0``: the visual reward, or the ground truth in a state-only run) and
how many of those were real insertions; safety stops (the
episode ended before the time limit without reward: with the pipeline's
``terminate_on_success=False`` nothing else ends an episode early); and, where the run logged
them, the critic's mean Q(s_0, a_0) beside the mean discounted return the episodes got. Where
the run folder also has ``episode_ends.csv`` (the pipeline's record of how each episode ended),
the safety stops are told by it (a stop on the time limit's last step included) and broken down
by the env's reason (workspace, orientation, beside_socket).
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from pipeline import read_metrics  # noqa: E402
from training_audit import run_file  # noqa: E402

#: ``read_ends``' mark for the episode the step budget cut (no row of its own).
CUT_BY_BUDGET = "budget"
#: Ways an episode ends (``episode_ends.csv``'s ``ended_by``) that are not safety stops.
NOT_SAFETY_STOPS = ("time_limit", "visual_reward", CUT_BY_BUDGET)

HEADER = (
    "| env steps | episodes | inserted | rewarded | of those inserted | safety stops "
    "| mean Q(s0, a0) | mean discounted return |\n|---|---|---|---|---|---|---|---|"
)


def metrics_file(path: Path) -> Path:
    return run_file(path, "metrics.csv")


def read_ends(metrics_path: Path, episodes: int) -> list[str] | None:
    """How each episode ended, from ``episode_ends.csv`` beside ``metrics_path``; None if absent
    or if it does not hold one row per episode (the last may be missing: cut by the budget; or
    one extra: in a live run the episode that is still learning has ended but is not logged)."""
    path = metrics_path.parent / "episode_ends.csv"
    if not path.is_file():
        return None
    with open(path, newline="") as f:
        ended_by = [row["ended_by"] for row in csv.DictReader(f)]
    if len(ended_by) == episodes + 1:
        ended_by = ended_by[:-1]
    if len(ended_by) not in (episodes, episodes - 1):
        print(f"{path}: {len(ended_by)} rows for {episodes} episodes (a resumed run?): not used")
        return None
    return ended_by + [CUT_BY_BUDGET] * (episodes - len(ended_by))


def blocks(
    metrics: dict[str, np.ndarray], block: int, time_limit: int, ended_by: list[str] | None = None
) -> list[dict]:
    """One dict per block of ``block`` env steps, in order (see the module docstring)."""
    steps = metrics["env_steps"]
    if not len(steps):
        return []
    length = metrics["charts/episode_length"]
    rewarded = metrics["charts/episode_return"] > 0
    inserted = metrics["charts/episode_success"] > 0
    # the run's last episode may have been cut by the step budget, not by a stop
    finished = metrics.get("charts/episode_finished", np.full(len(steps), np.nan))
    cut = finished == 0
    if np.isnan(finished[-1]):  # logged before that column existed: told by its length
        cut[-1] = length[-1] < time_limit
    if ended_by is None:
        stopped = (length < time_limit) & ~rewarded & ~cut
    else:  # the record also tells a stop on the time limit's own step from the time limit
        recorded = np.array([e not in NOT_SAFETY_STOPS for e in ended_by])
        stopped = recorded & ~rewarded & ~cut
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
        if ended_by is not None:
            reasons = Counter(e for e, s in zip(ended_by, sel & stopped, strict=True) if s)
            row["stops_by_reason"] = dict(sorted(reasons.items()))
        rows.append(row)
    return rows


def markdown(rows: list[dict]) -> str:
    def num(v: float | None) -> str:
        return "not logged" if v is None or np.isnan(v) else f"{v:.2f}"

    def stops(r: dict) -> str:
        reasons = r.get("stops_by_reason")
        if not reasons:
            return str(r["safety_stops"])
        return f"{r['safety_stops']} ({', '.join(f'{k} {v}' for k, v in reasons.items())})"

    lines = [HEADER]
    for r in rows:
        lines.append(
            f"| {r['start']}-{r['end']} | {r['episodes']} | {r['inserted']} | {r['rewarded']} | "
            f"{r['rewarded_and_inserted']} | {stops(r)} | {num(r['q_start'])} | "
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
        metrics = read_metrics(path)
        ended_by = read_ends(path, len(metrics["env_steps"]))
        print(f"\n{path}\n")
        print(markdown(blocks(metrics, args.block, args.time_limit, ended_by)))


if __name__ == "__main__":
    main()
