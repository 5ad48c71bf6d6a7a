"""examples/timeout_audit.py: where a run's timed-out episodes ended, from episode_ends.csv."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
sys.path.insert(0, str(EXAMPLES))

import timeout_audit  # noqa: E402

FIELDS = "episode,steps,ended_by,inserted,depth_mm,x_mm,y_mm,prongs,roll"


def _write(path: Path, rows: list[str]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join([FIELDS, *rows]) + "\n")
    return path


def test_timed_out_episodes_sorted_by_where_the_plug_ended(tmp_path):
    _write(
        tmp_path / "run" / "agent" / "episode_ends.csv",
        [
            "0,40,time_limit,0,-9.0,3.0,4.0,00,0.0",  # above, 5 mm off
            "1,40,time_limit,0,-0.5,0.0,6.0,00,0.0",  # on the face, 6 mm off
            "2,20,visual_reward,1,10.0,0.1,0.1,11,0.0",  # paid: not timed out
            "3,40,time_limit,0,5.0,0.2,0.1,10,0.0",  # part in
            "4,40,time_limit,1,10.0,0.2,0.1,11,0.0",  # seated, not paid
            "5,40,time_limit,0,1.5,-8.0,0.0,00,0.0",  # on the face, 8 mm off
            "6,10,beside_socket,0,-1.0,9.0,0.0,00,0.0",  # a safety stop
        ],
    )
    rows = timeout_audit.read_ends(timeout_audit.ends_file(tmp_path / "run"))
    first, second, third = timeout_audit.blocks(rows, 100)  # episodes end at 40, 80, 100, ...
    assert (first["episodes"], first["timed_out"], first["above"], first["face"]) == (3, 2, 1, 1)
    assert (first["off_axis_mm_above"], first["off_axis_mm_face"]) == (5.0, 6.0)
    assert (second["timed_out"], second["part_in"], second["seated"]) == (2, 1, 1)
    assert (third["episodes"], third["timed_out"], third["face"]) == (2, 1, 1)
    assert third["off_axis_mm_face"] == 8.0 and third["off_axis_mm_above"] is None
    assert "| 200-300 | 2 | 1 | 0 | 1 | 0 | 0 | - / 8.0 |" in timeout_audit.markdown([third])
    # a wider face takes the one above in
    assert timeout_audit.blocks(rows, 100, face_mm=10.0)[0]["face"] == 2


def test_command_line_prints_a_table_and_names_a_missing_file(tmp_path):
    csv = _write(tmp_path / "episode_ends.csv", ["0,40,time_limit,0,0.0,1.0,0.0,,"])
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / "timeout_audit.py"), str(csv), "--block", "50"],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    assert "| 0-50 | 1 | 1 | 0 | 1 | 0 | 0 | - / 1.0 |" in out
    with pytest.raises(FileNotFoundError, match="no episode_ends.csv"):
        timeout_audit.ends_file(tmp_path / "missing")
