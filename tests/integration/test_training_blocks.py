"""examples/training_blocks.py: per-block counts of a run's episodes from its metrics.csv."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
sys.path.insert(0, str(EXAMPLES))

import training_blocks  # noqa: E402

COLUMNS = (
    "env_steps,charts/episode_length,charts/episode_return,charts/episode_success,"
    "charts/discounted_return,values/q_episode_start"
)


def _write(path: Path, episodes: list[tuple[int, float, float, float]]) -> None:
    """episodes: (length, visual reward, inserted, Q(s0, a0)); env steps accumulate."""
    lines, steps = [COLUMNS], 0
    for length, reward, inserted, q in episodes:
        steps += length
        lines.append(f"{steps},{length},{reward},{inserted},{0.95 ** (length - 1) * reward},{q}")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")


def test_blocks_count_rewards_insertions_and_stops(tmp_path):
    csv = tmp_path / "run" / "agent" / "metrics.csv"
    _write(
        csv,
        [
            (40, 0.0, 0.0, 0.5),  # timed out
            (30, 1.0, 1.0, 0.7),  # rewarded, truly inserted
            (20, 1.0, 0.0, 0.6),  # rewarded, not inserted (a false positive)
            (10, 0.0, 0.0, 0.4),  # safety stop -> block 0-100 ends at step 100
            (15, 0.0, 0.0, 0.3),  # safety stop in block 100-200
            (25, 0.0, 0.0, 0.2),  # cut by the step budget: not a stop
        ],
    )
    rows = training_blocks.blocks(
        training_blocks.read_metrics(training_blocks.metrics_file(tmp_path / "run")), 100, 40
    )
    first, second = rows
    assert (first["episodes"], first["inserted"], first["rewarded"]) == (4, 1, 2)
    assert (first["rewarded_and_inserted"], first["safety_stops"]) == (1, 1)
    assert first["q_start"] == pytest.approx(0.55)
    assert first["discounted_return"] == pytest.approx((0.95**29 + 0.95**19) / 4)
    assert (second["episodes"], second["safety_stops"]) == (2, 1)
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / "training_blocks.py"), str(csv), "--block", "100"],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    assert "| 0-100 | 4 | 1 | 2 | 1 | 1 | 0.55 |" in out


def test_runs_without_the_q_columns_say_not_logged(tmp_path):
    csv = tmp_path / "metrics.csv"
    csv.write_text(
        "env_steps,charts/episode_length,charts/episode_return,charts/episode_success\n40,40,0,0\n"
    )
    rows = training_blocks.blocks(training_blocks.read_metrics(csv), 1000, 40)
    assert "not logged" in training_blocks.markdown(rows)
    with pytest.raises(FileNotFoundError, match="no metrics.csv"):
        training_blocks.metrics_file(tmp_path / "missing")


def test_safety_stops_broken_down_by_the_pipeline_record(tmp_path):
    csv = tmp_path / "agent" / "metrics.csv"
    _write(csv, [(40, 0.0, 0.0, 0.5), (10, 0.0, 0.0, 0.4), (12, 0.0, 0.0, 0.4), (5, 0, 0, 0.3)])
    ends = ["episode,steps,ended_by,inserted,depth_mm", "0,40,time_limit,0,-3.0",
            "1,10,beside_socket,0,-9.0", "2,12,workspace,0,-20.0"]  # fmt: skip
    (tmp_path / "agent" / "episode_ends.csv").write_text("\n".join(ends) + "\n")
    metrics = training_blocks.read_metrics(csv)
    ended_by = training_blocks.read_ends(csv, len(metrics["env_steps"]))
    assert ended_by == ["time_limit", "beside_socket", "workspace", "budget"]
    (row,) = training_blocks.blocks(metrics, 100, 40, ended_by)
    assert row["safety_stops"] == 2
    assert row["stops_by_reason"] == {"beside_socket": 1, "workspace": 1}
    assert "| 2 (beside_socket 1, workspace 1) |" in training_blocks.markdown([row])
    live = [*ends, "3,5,time_limit,0,0.0", "4,40,time_limit,0,0.0"]  # one more than logged
    (tmp_path / "agent" / "episode_ends.csv").write_text("\n".join(live) + "\n")
    assert training_blocks.read_ends(csv, 4)[-1] == "time_limit"
    (tmp_path / "agent" / "episode_ends.csv").write_text("\n".join(ends[:2]) + "\n")
    assert training_blocks.read_ends(csv, 4) is None  # rows missing: a resumed run, not used


def test_a_safety_stop_on_the_time_limits_step_is_a_stop_by_the_record(tmp_path):
    csv = tmp_path / "agent" / "metrics.csv"
    _write(csv, [(40, 0.0, 0.0, 0.5), (40, 0.0, 0.0, 0.4), (12, 1.0, 1.0, 0.4)])
    ends = ["episode,steps,ended_by,inserted,depth_mm", "0,40,time_limit,0,-3.0",
            "1,40,beside_socket,0,-9.0", "2,12,visual_reward,1,10.0"]  # fmt: skip
    (tmp_path / "agent" / "episode_ends.csv").write_text("\n".join(ends) + "\n")
    metrics = training_blocks.read_metrics(csv)
    assert training_blocks.blocks(metrics, 100, 40)[0]["safety_stops"] == 0  # by length alone
    ended_by = training_blocks.read_ends(csv, len(metrics["env_steps"]))
    (row,) = training_blocks.blocks(metrics, 100, 40, ended_by)
    assert row["safety_stops"] == 1
    assert row["stops_by_reason"] == {"beside_socket": 1}


def test_a_short_last_episode_that_finished_is_a_stop_where_the_run_logged_it(tmp_path):
    csv = tmp_path / "metrics.csv"
    _write(csv, [(40, 0.0, 0.0, 0.5), (10, 0.0, 0.0, 0.4)])
    metrics = training_blocks.read_metrics(csv)
    assert training_blocks.blocks(metrics, 100, 40)[0]["safety_stops"] == 0  # taken as cut
    metrics["charts/episode_finished"] = np.array([1.0, 1.0])  # the run says it finished
    assert training_blocks.blocks(metrics, 100, 40)[0]["safety_stops"] == 1
