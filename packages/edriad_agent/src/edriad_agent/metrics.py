"""Metrics: the paper's success rate and per-step reward, written to CSV and TensorBoard.

- ``charts/success_rate``: successful episodes / episodes, over the episodes that ended within the
  last 500 environment steps (paper's metric). An episode is successful if any step's
  ``info["is_success"]`` is true; envs without that key fall back to ``reward > 0``. The last
  episode of a run, cut short by the run's step budget (neither terminated nor truncated), has
  no outcome yet: it counts if it has already succeeded and is left out otherwise, so that a
  run's final success rate does not count an unfinished episode as a failure.
- ``charts/reward_per_step``: mean reward over the last 500 environment steps.
- ``charts/episode_return``, ``charts/episode_length``, ``charts/episode_success``,
  ``charts/episode_finished`` (0 for the episode the step budget cut short, else 1).
- ``charts/discounted_return`` (sum_t gamma^t r_t of the episode) beside
  ``values/q_episode_start``, the critic's Q(s_0, a_0) when the agent took its first action: the
  gap between them is the critic's overestimation on the agent's own episodes.
- ``values/critic_active_units``: on the episode's own transitions after its learning updates,
  the share of the critic's ReLU units that fire on a row, in its least active hidden layer; a
  critic whose units die tends to a constant Q and gives the actor no useful gradient.
- ``losses/*`` and ``values/q_mean``: means over the learning updates after the episode
  (names in :data:`edriad_agent.learning.METRIC_NAMES`); ``schedule/demo_weight``,
  ``schedule/ac_weight``.

One CSV row per episode in ``metrics.csv`` (fixed columns), x axis = environment steps.
"""

from __future__ import annotations

import csv
import os
from collections import deque
from pathlib import Path

from edriad_agent.learning import METRIC_NAMES

EPISODE_FIELDS = (
    "env_steps",
    "episode",
    "updates",
    "charts/episode_return",
    "charts/episode_length",
    "charts/episode_success",
    "charts/episode_finished",
    "charts/success_rate",
    "charts/reward_per_step",
    "charts/discounted_return",
    "values/q_episode_start",
    "values/critic_active_units",
    "schedule/demo_weight",
    "schedule/ac_weight",
    *METRIC_NAMES,
)


class SuccessTracker:
    """Success rate and per-step reward over a window of the last ``window`` env steps."""

    def __init__(self, window: int = 500):
        self.window = window
        self.episodes: deque[tuple[int, bool]] = deque()  # (env step at episode end, success)
        self.rewards: deque[float] = deque(maxlen=window)

    def add_step(self, reward: float) -> None:
        self.rewards.append(float(reward))

    def end_episode(self, env_steps: int, success: bool, finished: bool = True) -> None:
        """``finished=False``: the run stopped the episode (its step budget), not the env; its
        outcome is known only if it has already succeeded."""
        if finished or success:
            self.episodes.append((env_steps, bool(success)))
        while self.episodes and self.episodes[0][0] <= env_steps - self.window:
            self.episodes.popleft()

    @property
    def success_rate(self) -> float:
        if not self.episodes:
            return 0.0
        return sum(s for _, s in self.episodes) / len(self.episodes)

    @property
    def reward_per_step(self) -> float:
        return sum(self.rewards) / len(self.rewards) if self.rewards else 0.0

    def state_dict(self) -> dict:
        return {
            "window": self.window,
            "episodes": list(self.episodes),
            "rewards": list(self.rewards),
        }

    def load_state_dict(self, state: dict) -> None:
        self.window = int(state["window"])
        self.episodes = deque((int(a), bool(b)) for a, b in state["episodes"])
        self.rewards = deque((float(r) for r in state["rewards"]), maxlen=self.window)


class MetricsLogger:
    """Appends episode rows to ``out_dir/metrics.csv`` and, optionally, TensorBoard."""

    def __init__(self, out_dir: str | os.PathLike | None, tensorboard: bool = True):
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.rows: list[dict[str, float]] = []
        self._writer = None
        if self.out_dir is not None:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            if tensorboard:
                from torch.utils.tensorboard import SummaryWriter

                self._writer = SummaryWriter(str(self.out_dir / "tensorboard"))

    @property
    def csv_path(self) -> Path | None:
        return None if self.out_dir is None else self.out_dir / "metrics.csv"

    def truncate(self, episodes: int) -> None:
        """Keep only the rows of the first ``episodes`` episodes (used on resume)."""
        path = self.csv_path
        if path is None or not path.exists():
            return
        with open(path, newline="") as f:
            kept = [r for r in csv.DictReader(f) if int(float(r["episode"])) <= episodes]
        tmp = path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="") as f:
            # rows of a run logged before a column existed get NaN there, not an empty field
            w = csv.DictWriter(f, fieldnames=EPISODE_FIELDS, restval="nan", extrasaction="ignore")
            w.writeheader()
            w.writerows(kept)
        os.replace(tmp, path)

    def log(self, row: dict[str, float]) -> None:
        row = {k: row.get(k, 0.0) for k in EPISODE_FIELDS}
        self.rows.append(row)
        path = self.csv_path
        if path is not None:
            new = not path.exists()
            with open(path, "a", newline="") as f:
                w = csv.DictWriter(f, fieldnames=EPISODE_FIELDS)
                if new:
                    w.writeheader()
                w.writerow(row)
        if self._writer is not None:
            step = int(row["env_steps"])
            for k in EPISODE_FIELDS[3:]:
                self._writer.add_scalar(k, float(row[k]), step)

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def read_csv(path: str | os.PathLike) -> list[dict[str, float]]:
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
