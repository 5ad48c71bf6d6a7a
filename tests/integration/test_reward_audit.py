"""examples/reward_audit.py: rescoring saved rewarded frames, the plug held on the face, the clip
jabbed in rolled."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "vision"))

import reward_audit  # noqa: E402
from helpers import constant_ensemble  # noqa: E402


@pytest.fixture
def frames(tmp_path):
    folder = tmp_path / "rewarded_frames"
    folder.mkdir()
    image = np.zeros((128, 128, 3), np.uint8)
    for name in ("ep0000_step010_inserted_7.0mm", "ep0001_step008_NOT_inserted_-0.2mm",
                 "ep0002_step009_NOT_inserted_0.1mm",
                 "ep0003_step011_NOT_inserted_8.5mm"):  # fmt: skip
        Image.fromarray(image).save(folder / f"{name}.png")
    return folder


def test_rescore_counts_real_and_false_insertions(frames, tmp_path, capsys):
    assert reward_audit.rescore(constant_ensemble(5.0, 5.0), frames) == {
        "real": 1, "real_rewarded": 1, "false": 3, "false_rewarded": 3,
        "false_down": 1, "false_down_rewarded": 1,
    }  # fmt: skip
    # the reward needs every model above the threshold: one doubting model withholds it
    assert reward_audit.rescore(constant_ensemble(5.0, 0.0), frames)["false_rewarded"] == 0
    models = constant_ensemble(5.0, 5.0).save(tmp_path / "models")
    reward_audit.main(["rescore", str(models), str(frames)])
    out = capsys.readouterr().out
    assert "still rewarded: 1 of 1 real insertions, 3 of 3 false ones (of those 1 of 1" in out
    (frames / "odd.png").write_bytes(
        (frames / "ep0003_step011_NOT_inserted_8.5mm.png").read_bytes()
    )
    with pytest.raises(SystemExit, match="odd.png: not a rewarded frame's name"):
        reward_audit.rescore(constant_ensemble(5.0, 5.0), frames)
    with pytest.raises(SystemExit, match="no rewarded frames"):
        reward_audit.rescore(constant_ensemble(5.0, 5.0), tmp_path)


def test_face_holds_the_clip_on_the_face_without_inserting():
    rows = reward_audit.face(constant_ensemble(3.0, 4.0), "ClipInsertFixed-v0", [8.0], 7, 2)
    assert [r["offset_mm"] for r in rows] == [[8.0, 0.0], [-8.0, 0.0]]
    for r in rows:
        assert r["held"] >= 10 and r["inserted"] == 0
        assert r["rewarded"] == 1.0 and r["max_low_logit"] == pytest.approx(3.0, abs=1e-4)


def test_face_holds_the_clip_above_the_face_when_asked(tmp_path):
    env_id, ensemble = "ClipInsertFixed-v0", constant_ensemble(-1.0, 4.0)
    frames = tmp_path / "frames"
    (row,) = reward_audit.face(ensemble, env_id, [20.0], 7, 1, height_mm=4.0, frames_dir=frames)
    assert row["offset_mm"] == [20.0, 0.0] and row["held"] >= 10 and row["inserted"] == 0
    assert row["rewarded"] == 0.0 and row["max_low_logit"] == pytest.approx(-1.0, abs=1e-4)
    (saved,) = frames.glob("*.png")
    assert saved.name == "face_+20.0_+0.0mm.png"
    assert np.asarray(Image.open(saved)).shape == (128, 128, 3)


def test_roll_tells_rolled_insertions_from_rolled_clips_short_of_the_catch(capsys, tmp_path):
    rows = reward_audit.roll(constant_ensemble(3.0, 4.0), "ClipInsertFixed-v0", [0.0, 0.2], 7, 6.0)
    assert [r["roll"] for r in rows] == [0.0, 0.2, -0.2]
    straight, *rolled = rows
    # straight in, the clip is seated; rolled 0.2 rad (the floor ramps seat a jab rolled 0.15)
    # the lower prong goes to the floor, the point between the tips over 6 mm in, one prong short
    assert straight["prongs_seated"] == 2 and straight["real"] >= 5 and straight["false"] <= 2
    for r in rolled:
        assert r["end_depth_mm"] > 6.0 and r["prongs_seated"] <= 1 and r["real"] == 0
        assert r["false"] >= 10 and r["false_rewarded"] == r["false"]  # the ensemble pays all
    models = constant_ensemble(-1.0, 4.0).save(tmp_path / "models")
    frames = tmp_path / "frames"
    reward_audit.main(
        [
            "roll",
            str(models),
            "--env",
            "ClipInsertFixed-v0",
            "--rolls",
            "0.2",
            "--frames",
            str(frames),
        ]
    )
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 3 and lines[1].split()[:1] == ["+0.20"] and " 0 of " in lines[1]
    assert sorted(f.name for f in frames.glob("*.png")) == ["roll_+0.20.png", "roll_-0.20.png"]
