"""examples/headline.py: the headline entry of an experiment comes from its finished trials."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))

import headline  # noqa: E402


def _trial(
    root: Path,
    name: str,
    success: list[int],
    result: dict | None,
    finished: list[int] | None = None,
) -> Path:
    """A trial whose every episode (40 steps) is visually rewarded and inserted as ``success``
    says; ``finished`` adds the ``charts/episode_finished`` column."""
    agent = root / "trials" / name / "agent"
    agent.mkdir(parents=True)
    header = "env_steps,charts/success_rate,charts/episode_return,charts/episode_success"
    lines = [header + (",charts/episode_finished" if finished else "")]
    for i, s in enumerate(success):
        rate = sum(success[: i + 1]) / (i + 1)  # as logged; the headline recounts it
        lines.append(f"{40 * (i + 1)},{rate},1.0,{s}" + (f",{finished[i]}" if finished else ""))
    (agent / "metrics.csv").write_text("\n".join(lines) + "\n")
    if result is not None:
        (root / "trials" / name / "result.json").write_text(json.dumps(result))
    return agent


def _result(success: float, time_s: float | None) -> dict:
    return {"env_id": "PegInsertRandom-v0", "success_rate": success,
            "pretrained_success_rate": 0.3, "insertion_time_s": time_s,
            "demonstrator_time_s": 6.0, "eval_episodes": 50}  # fmt: skip


def test_headline_averages_finished_trials_only(tmp_path):
    _trial(tmp_path, "edriad-seed0", [1, 1], _result(0.5, 4.0))
    _trial(tmp_path, "edriad-seed1", [1, 0], _result(0.7, None))
    _trial(tmp_path, "edriad-seed2", [1], None)  # still running: not counted
    entry = headline.headline(tmp_path, command="edriad experiment x")["PegInsertRandom-v0"]
    assert entry["seeds"] == 2
    assert entry["env_steps"] == 80
    assert entry["success_rate_last500"] == pytest.approx(0.75)
    assert entry["success_rate_last500_per_seed"] == [1.0, 0.5]
    assert entry["success_rate_last500_se"] == pytest.approx(0.25)
    assert entry["greedy_eval_success_rate"] == pytest.approx(0.6)
    assert entry["insertion_time_s"] == pytest.approx(4.0)  # the seed without insertions skipped
    assert entry["command"] == "edriad experiment x"
    assert entry["visually_rewarded_episodes"] == 4
    assert entry["visually_rewarded_and_inserted"] == 3
    row = headline.markdown_rows({"PegInsertRandom-v0": entry})
    assert row.startswith("| PegInsertRandom-v0 | 2 | 80 | 0.75 +- 0.25 | 0.60 / 0.30 |")


def test_the_episode_cut_by_the_step_budget_is_not_a_failure(tmp_path):
    """Logged with ``charts/episode_finished``, or before that column, told by the pipeline's
    ``episode_ends.csv`` (finished episodes only) having a row fewer."""
    flagged = _trial(tmp_path / "a", "x-seed0", [1, 0, 1, 0], _result(1.0, 3.0), [1, 1, 1, 0])
    rate = headline.trial_summary(flagged.parent)["success_rate_last500"]
    assert rate == pytest.approx(2 / 3)
    old = _trial(tmp_path / "b", "x-seed0", [1, 0, 1, 0], _result(1.0, 3.0))
    ends = old / "episode_ends.csv"
    ends.write_text("episode,steps,ended_by,inserted,depth_mm\n" + "0,40,time_limit,0,0\n" * 4)
    assert headline.trial_summary(old.parent)["success_rate_last500"] == pytest.approx(0.5)
    ends.write_text("episode,steps,ended_by,inserted,depth_mm\n" + "0,40,time_limit,0,0\n" * 3)
    assert headline.trial_summary(old.parent)["success_rate_last500"] == pytest.approx(2 / 3)


def test_headline_without_finished_trials_is_an_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no trials"):
        headline.headline(tmp_path, command="x")
    _trial(tmp_path, "edriad-seed0", [1], None)
    with pytest.raises(ValueError, match="no finished trial"):
        headline.headline(tmp_path, command="x")


def test_headline_joins_storages_of_one_variant(tmp_path):
    first, later = tmp_path / "a", tmp_path / "b"
    _trial(first, "ln-seed0", [1, 1], _result(0.9, 3.0))
    _trial(first, "edriad-seed0", [0], _result(0.0, None))
    _trial(later, "ln-seed1", [1, 0], _result(0.7, 4.0))
    with pytest.raises(ValueError, match="several variants"):
        headline.headline([first, later], command="x")
    entry = headline.headline([first, later], command="x", variant="ln")["PegInsertRandom-v0"]
    assert entry["trials"] == ["ln-seed0", "ln-seed1"]
    assert entry["variant"] == "ln"
    assert entry["success_rate_last500"] == pytest.approx(0.75)
    alone = headline.headline([first], command="x", variant="ln")["PegInsertRandom-v0"]
    assert alone["success_rate_last500_se"] is None  # undefined for one seed, not zero
    assert "1.00 (1 seed) |" in headline.markdown_rows({"PegInsertRandom-v0": alone})
    with pytest.raises(ValueError, match="no trial of variant"):
        headline.headline([first], command="x", variant="slow")
    _trial(later, "ln-seed0", [1], _result(0.5, 4.0))
    with pytest.raises(ValueError, match="same trials in several folders"):
        headline.headline([first, later], command="x", variant="ln")


def test_headline_reads_committed_copies_of_trials(tmp_path):
    """A trial folder kept in docs/runs (evaluation.json, a shortened name) counts as its
    experiment's trial, under the variant asked for."""
    copies = []
    for seed, success in ((0, [1, 1]), (1, [1, 0])):
        agent = _trial(tmp_path, f"short-seed{seed}", success, None)
        (agent.parent / "evaluation.json").write_text(json.dumps(_result(0.8, 3.0)))
        copies.append(agent.parent)
    entry = headline.headline(copies, command="x", variant="critic_ln")["PegInsertRandom-v0"]
    assert entry["trials"] == ["critic_ln-seed0", "critic_ln-seed1"]
    assert entry["variant"] == "critic_ln"
    assert entry["success_rate_last500"] == pytest.approx(0.75)
    assert headline.headline(copies, command="x")["PegInsertRandom-v0"]["variant"] == "short"
    (copies[0] / "evaluation.json").write_text("{not json")
    with pytest.raises(ValueError, match="evaluation.json: not valid JSON"):
        headline.headline(copies, command="x")


def test_named_trial_folders_of_several_variants_are_refused(tmp_path):
    a = _trial(tmp_path, "ln-seed0", [1], _result(0.9, 3.0)).parent
    b = _trial(tmp_path, "edriad-seed1", [1], _result(0.9, 3.0)).parent
    with pytest.raises(ValueError, match="several variants"):
        headline.headline([a, b], command="x")
