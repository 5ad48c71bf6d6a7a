"""examples/jam_probe.py: the peg jams part-way into a tilted socket unless it turns with it."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))

import jam_probe  # noqa: E402

ENV = "PegInsertRandom-v0"


def test_a_plug_square_to_the_world_stops_near_the_clearance_limit_of_a_tilted_socket():
    # 0.5 mm of clearance over a 0.05 rad lean: about 10 mm in, short of the 15 mm of success
    depth, inserted, lean = jam_probe.push_down_the_axis(ENV, 0.05, 0.05, turned=False, seed=0)
    assert 5.0 < depth < 14.0 and not inserted
    assert abs(lean - 0.05) < 0.01


def test_a_plug_turned_with_the_socket_goes_all_the_way_in():
    depth, inserted, lean = jam_probe.push_down_the_axis(ENV, 0.05, 0.05, turned=True, seed=0)
    assert depth > 20.0 and inserted and lean < 0.01


def test_a_plug_square_to_a_level_socket_goes_all_the_way_in():
    depth, inserted, _ = jam_probe.push_down_the_axis(ENV, 0.0, 0.05, turned=False, seed=0)
    assert depth > 20.0 and inserted


def test_the_demonstrators_table_counts_each_demonstrators_insertions():
    table = jam_probe.demonstrators_table(ENV, [0.05], seeds=1)
    rows = {
        line.split(" | ")[0].strip("| "): line.split(" | ")[1] for line in table.splitlines()[4:]
    }
    assert len(rows) == 4 and all(count.endswith("/ 2") for count in rows.values())
    assert rows["blind to the tilt, plug held"] == "0 / 2"  # jammed on both pans
    assert rows["sees the tilt (the default)"] == "2 / 2"
