"""Which socket poses a policy fails on: its episodes by the socket's pan (or tilt), as a
Markdown table.

    python examples/pose_audit.py <trial>/evaluation/final
    python examples/pose_audit.py <trial>/agent --first-step 4000   # training, from step 4000
    python examples/pose_audit.py <ends dir> --by tilt --signed --bins -3 -1.7 1.7 3
    python examples/pose_audit.py <seed 0 trial>/agent <seed 1 trial>/agent --pool --first-step 5500

Reads an ``episode_ends.csv`` (the pipeline's training in ``<trial>/agent``, its greedy
evaluation in ``<trial>/evaluation/{final,pretrained}``, or ``evaluate_checkpoint.py
--ends-dir``), written with the socket's ``pan`` and ``tilt`` (from bd81abc on), and groups the
episodes by the pan's size (``--bins``, degrees; ``--by tilt`` for the tilt, ``--signed`` to
bin the signed angle; ``--pool`` for one table over all the runs given, e.g. a setting's
seeds). An episode succeeded if it ended with the plug in. For the failures it gives what
ended them (the time limit, a safety stop, or a reward paid without the plug in), how many
stopped part-way in (the tip past the face, 1 mm or more), the median distance
of the tip off the hole's axis and, for the clip, the mean size of its yaw against the housing
(the holes leave about 0.05 rad), beside the successes' yaw: whether a policy fails where the
housing is turned because it did not turn the clip with it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from timeout_audit import ends_file, read_ends  # noqa: E402

#: Depth (mm into the bore) from which a failed episode counts as stopped part-way in.
PART_IN_MM = 1.0

#: What ends a failed episode, by ``ended_by``: the time limit, the reward (paid with the plug
#: not in: a false visual reward), else one of the env's safety stops.
FAILED_BY = ("time_limit", "safety", "reward")


def _failed_by(row: dict) -> str:
    ended_by = row["ended_by"]
    if ended_by == "time_limit":
        return "time_limit"
    return "reward" if ended_by in ("visual_reward", "success") else "safety"


def _mean_yaw(rows: list[dict]) -> float | None:
    """Mean |yaw| at the end over the rows that recorded one (the clip's), else None."""
    known = [abs(float(r["yaw"])) for r in rows if r.get("yaw")]
    return float(np.mean(known)) if known else None


def pose_bins(
    rows: list[dict], bins: list[float], first_step: int = 0, by: str = "pan", signed=False
) -> list[dict]:
    """One dict per bin of the socket's ``by`` angle ("pan" or "tilt"; its size unless
    ``signed``; degrees, edges ``bins``), over the episodes that ended after ``first_step``
    env steps."""
    if by not in ("pan", "tilt"):
        raise ValueError(f"by must be 'pan' or 'tilt', got {by!r}")
    if rows and rows[0].get(by) in (None, ""):
        raise ValueError(f"episode_ends.csv has no socket {by} (written before bd81abc)")
    rows = [r for r in rows if r["env_steps"] > first_step]
    out = []
    degrees = [float(np.degrees(float(r[by]))) for r in rows]
    if not signed:
        degrees = [abs(d) for d in degrees]
    for lo, hi in zip(bins[:-1], bins[1:], strict=True):
        sel = [r for r, d in zip(rows, degrees, strict=True) if lo <= d < hi]
        ok = [r for r in sel if int(r["inserted"])]
        failed = [r for r in sel if not int(r["inserted"])]
        off = [np.hypot(float(r["x_mm"]), float(r["y_mm"])) for r in failed]
        out.append(
            {"angle_deg": (lo, hi), "episodes": len(sel), "inserted": len(ok),
             "failed_by": {k: sum(_failed_by(r) == k for r in failed) for k in FAILED_BY},
             "failed_part_in": sum(float(r["depth_mm"]) >= PART_IN_MM for r in failed),
             "failed_off_axis_mm": float(np.median(off)) if off else None,
             "yaw_inserted": _mean_yaw(ok), "yaw_failed": _mean_yaw(failed)}
        )  # fmt: skip
    return out


def markdown(rows: list[dict], by: str = "pan") -> str:
    def num(v: float | None, fmt: str) -> str:
        return "-" if v is None else format(v, fmt)

    lines = [
        f"| socket {by} (deg) | episodes | ended in | failed by: time limit / safety stop / "
        "reward | failed: part-way in | failed: median mm off the axis "
        "| mean yaw at the end (rad): in / failed |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lo, hi = r["angle_deg"]
        failed_by = " / ".join(str(r["failed_by"][k]) for k in FAILED_BY)
        lines.append(
            f"| {lo:g} to {hi:g} | {r['episodes']} | {r['inserted']} | {failed_by} "
            f"| {r['failed_part_in']} | "
            f"{num(r['failed_off_axis_mm'], '.1f')} | "
            f"{num(r['yaw_inserted'], '.3f')} / {num(r['yaw_failed'], '.3f')} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+", help="folders or episode_ends.csv files")
    parser.add_argument("--bins", type=float, nargs="+", default=[0, 2, 4, 6, 12],
                        help="bin edges, degrees (the angle's size unless --signed)")  # fmt: skip
    parser.add_argument("--by", choices=("pan", "tilt"), default="pan")
    parser.add_argument("--signed", action="store_true", help="bin the signed angle")
    parser.add_argument("--first-step", type=int, default=0, help="episodes ending after it")
    parser.add_argument("--pool", action="store_true", help="one table over all the runs")
    args = parser.parse_args(argv)
    paths = [ends_file(run) for run in args.runs]
    for group in [paths] if args.pool else [[path] for path in paths]:
        print("\n" + "\n".join(map(str, group)) + "\n")
        # each run's env_steps count from its own start, so --first-step applies to each
        rows = [row for path in group for row in read_ends(path)]
        print(markdown(pose_bins(rows, args.bins, args.first_step, args.by, args.signed), args.by))


if __name__ == "__main__":
    main()
