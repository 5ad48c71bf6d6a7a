"""examples/pose_audit.py: a policy's episodes by the socket's pan, from episode_ends.csv."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
sys.path.insert(0, str(EXAMPLES))

import pose_audit  # noqa: E402
from timeout_audit import read_ends  # noqa: E402

FIELDS = "episode,steps,ended_by,inserted,depth_mm,x_mm,y_mm,prongs,roll,yaw,pan,tilt"


def _write(path: Path, rows: list[str], fields: str = FIELDS) -> Path:
    path.write_text("\n".join([fields, *rows]) + "\n")
    return path


def test_episodes_grouped_by_the_size_of_the_pan(tmp_path):
    csv = _write(
        tmp_path / "episode_ends.csv",
        [
            "0,20,visual_reward,1,10.0,0.1,0.1,11,0.0,0.010,0.0100,0.0",  # 0.6 deg, in
            "1,40,time_limit,0,0.0,3.0,4.0,00,0.0,-0.020,-0.0200,0.0",  # 1.1 deg, failed
            "2,20,visual_reward,1,10.0,0.1,0.1,11,0.0,-0.030,-0.1500,0.0",  # 8.6 deg, in
            "3,40,time_limit,0,0.0,0.0,6.0,00,0.0,0.100,-0.1800,0.0",  # 10.3 deg, failed
            "4,40,time_limit,0,0.0,0.0,8.0,00,0.0,-0.120,0.1600,0.0",  # 9.2 deg, failed
        ],
    )
    small, large = pose_audit.pose_bins(read_ends(csv), [0, 2, 12])
    assert (small["episodes"], small["inserted"], small["failed_off_axis_mm"]) == (2, 1, 5.0)
    assert (small["yaw_inserted"], small["yaw_failed"]) == pytest.approx((0.01, 0.02))
    assert (large["episodes"], large["inserted"], large["failed_off_axis_mm"]) == (3, 1, 7.0)
    assert (large["yaw_inserted"], large["yaw_failed"]) == pytest.approx((0.03, 0.11))
    assert (small["failed_part_in"], large["failed_part_in"]) == (0, 0)  # all on the face
    assert large["failed_by"] == {"time_limit": 2, "safety": 0, "reward": 0}
    assert "| 2 to 12 | 3 | 1 | 2 / 0 / 0 | 0 | 7.0 | 0.030 / 0.110 |" in pose_audit.markdown(
        [large]
    )
    # from a step on: the first two episodes (60 steps) left out
    (later,) = pose_audit.pose_bins(read_ends(csv), [0, 12], first_step=60)
    assert later["episodes"] == 3


def test_episodes_grouped_by_the_signed_tilt(tmp_path):
    csv = _write(
        tmp_path / "episode_ends.csv",
        [
            "0,40,time_limit,0,11.3,0.3,0.0,,,,0.0100,0.0450",  # +2.6 deg, stuck 11 mm in
            "1,12,visual_reward,1,18.0,0.1,0.1,,,,0.0100,-0.0450",  # -2.6 deg, in
            "2,14,visual_reward,1,17.0,0.1,0.1,,,,0.0100,0.0100",  # +0.6 deg, in
            "3,40,time_limit,0,0.5,3.0,4.0,,,,0.0100,0.0400",  # +2.3 deg, on the face
        ],
    )
    below, level, above = pose_audit.pose_bins(read_ends(csv), [-3, -1.7, 1.7, 3], by="tilt",
                                               signed=True)  # fmt: skip
    assert [b["episodes"] for b in (below, level, above)] == [1, 1, 2]
    assert (above["inserted"], above["failed_part_in"], above["failed_off_axis_mm"]) == (0, 1, 2.65)
    assert "| socket tilt (deg) |" in pose_audit.markdown([above], by="tilt")
    # by its size, the two tilted ones share a bin
    (tilted,) = pose_audit.pose_bins(read_ends(csv), [1.7, 3], by="tilt")
    assert tilted["episodes"] == 3
    with pytest.raises(ValueError, match="'pan' or 'tilt'"):
        pose_audit.pose_bins(read_ends(csv), [0, 3], by="roll")


def test_failures_by_what_ended_them_and_seeds_pooled(tmp_path, capsys):
    rows = [
        "0,40,time_limit,0,0.0,3.0,4.0,00,0.0,0.020,0.0100,0.0",  # timed out
        "1,20,beside_socket,0,5.0,30.0,4.0,00,0.0,0.020,0.0100,0.0",  # a safety stop
        "2,15,visual_reward,0,9.8,0.2,0.5,10,0.0,0.020,0.0100,0.0",  # paid, one prong in
        "3,15,visual_reward,1,10.0,0.1,0.1,11,0.0,0.010,0.0100,0.0",  # in
    ]
    (a := tmp_path / "seed0").mkdir()
    (b := tmp_path / "seed1").mkdir()
    _write(a / "episode_ends.csv", rows)
    _write(b / "episode_ends.csv", rows[2:])  # its episodes end at steps 15 and 30
    (one,) = pose_audit.pose_bins(read_ends(a / "episode_ends.csv"), [0, 12])
    assert one["failed_by"] == {"time_limit": 1, "safety": 1, "reward": 1}
    assert one["failed_part_in"] == 2
    # pooled, --first-step applies to each run's own steps: all of seed 0, seed 1's last
    pose_audit.main([str(a), str(b), "--pool", "--first-step", "20", "--bins", "0", "12"])
    assert "| 0 to 12 | 5 | 2 | 1 / 1 / 1 | 2 | 5.0 | 0.010 / 0.020 |" in capsys.readouterr().out


def test_a_file_without_the_pan_is_named(tmp_path):
    before = FIELDS.removesuffix(",yaw,pan,tilt")
    old = _write(tmp_path / "episode_ends.csv", ["0,40,time_limit,0,0.0,1.0,0.0,,"], before)
    with pytest.raises(ValueError, match="no socket pan"):
        pose_audit.pose_bins(read_ends(old), [0, 12])
