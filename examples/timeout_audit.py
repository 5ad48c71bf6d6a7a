"""Where the episodes that ran out of time ended, block by block, as a Markdown table.

    python examples/timeout_audit.py runs/experiments/clip_random/trials/edriad-seed0
    python examples/timeout_audit.py <trial>/evaluation/final --block 10000   # greedy episodes

Reads ``agent/episode_ends.csv`` (written by ``training_audit.RewardAudit``) of each run folder
given, or the ``episode_ends.csv`` of a folder or file given (the pipeline's evaluation writes
one for the final and one for the pretrained policy's greedy episodes), and sorts the episodes
that ended on the time limit by where the plug was then: above the socket (its tip more than
``--face-mm`` above the opening), on the face (within ``--face-mm`` of it), part in (deeper, not
seated) or seated (truly in, but the reward was never paid, or not held long enough). For those
above and on the face it gives the median distance of the tip off the hole's axis: a policy that
reaches the face far off the hole could not find it, one above it near the axis did not push. An
episode counts in the block where it ended."""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from training_audit import run_file  # noqa: E402

HEADER = (
    "| env steps | episodes | timed out | above | on the face | part in | seated, not paid "
    "| median mm off the axis (above / face) |\n|---|---|---|---|---|---|---|---|"
)
PLACES = ("above", "face", "part_in", "seated")


def ends_file(path: Path) -> Path:
    return run_file(path, "episode_ends.csv")


def read_ends(path: Path) -> list[dict]:
    """The rows of ``episode_ends.csv`` with ``env_steps`` (the steps up to the episode's end)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    total = 0
    for row in rows:
        total += int(row["steps"])
        row["env_steps"] = total
    return rows


def place(row: dict, face_mm: float) -> str:
    """Where the plug ended: ``above``, ``face``, ``part_in`` or ``seated`` (see the module)."""
    if int(row["inserted"]):
        return "seated"
    depth = float(row["depth_mm"])
    if depth < -face_mm:
        return "above"
    return "face" if depth <= face_mm else "part_in"


def blocks(rows: list[dict], block: int, face_mm: float = 2.0) -> list[dict]:
    """One dict per block of ``block`` env steps, in order (see the module docstring)."""
    if not rows:
        return []
    out = []
    for start in range(0, rows[-1]["env_steps"], block):
        sel = [r for r in rows if start < r["env_steps"] <= start + block]
        timed_out = [r for r in sel if r["ended_by"] == "time_limit"]
        where = {p: [r for r in timed_out if place(r, face_mm) == p] for p in PLACES}
        off = {
            p: float(np.median([np.hypot(float(r["x_mm"]), float(r["y_mm"])) for r in where[p]]))
            if where[p]
            else None
            for p in ("above", "face")
        }
        out.append(
            {"start": start, "end": start + block, "episodes": len(sel),
             "timed_out": len(timed_out), **{p: len(where[p]) for p in PLACES},
             "off_axis_mm_above": off["above"], "off_axis_mm_face": off["face"]}
        )  # fmt: skip
    return out


def markdown(rows: list[dict]) -> str:
    def mm(v: float | None) -> str:
        return "-" if v is None else f"{v:.1f}"

    lines = [HEADER]
    for r in rows:
        lines.append(
            f"| {r['start']}-{r['end']} | {r['episodes']} | {r['timed_out']} | {r['above']} | "
            f"{r['face']} | {r['part_in']} | {r['seated']} | "
            f"{mm(r['off_axis_mm_above'])} / {mm(r['off_axis_mm_face'])} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+", help="run folders or episode_ends.csv files")
    parser.add_argument("--block", type=int, default=1000, help="env steps per block")
    parser.add_argument("--face-mm", type=float, default=2.0, help="on the face: |depth| <= this")
    args = parser.parse_args(argv)
    for run in args.runs:
        path = ends_file(run)
        print(f"\n{path}\n")
        print(markdown(blocks(read_ends(path), args.block, args.face_mm)))


if __name__ == "__main__":
    main()
