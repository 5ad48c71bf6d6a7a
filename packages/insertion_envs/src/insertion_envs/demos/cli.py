"""``insertion-envs``: collect demonstrations, replay them, teleoperate.

insertion-envs collect --env PegInsertRandom-v0 --positive 25 --negative 25 --out demos/peg
insertion-envs show demos/peg --episode 0 --out episode0.gif
insertion-envs teleop --env PegInsertRandom-v0 --out demos/mine [--device spacemouse]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def _collect(args: argparse.Namespace) -> int:
    from insertion_envs.demos.collect import collect_demos
    from insertion_envs.demos.recording import dataset_size_bytes
    from insertion_envs.demos.scripted import tilt_blind_kwargs

    turn = {} if args.turn_compliance is None else {"turn_compliance": args.turn_compliance}
    demos = collect_demos(
        args.env,
        positive=args.positive,
        negative=args.negative,
        out=args.out,
        dataset_id=args.dataset_id,
        seed=args.seed,
        use_camera=not args.no_images,
        image_compression=args.image_compression,
        hold_after_success=args.hold,
        inserter_kwargs=(tilt_blind_kwargs(**turn) if args.tilt_blind else None),
        negative_strategies=args.negative_strategies,
    )
    stats = demos.storage.metadata.get("collection", {})
    size = dataset_size_bytes(demos.storage.data_path)
    print(
        f"wrote {demos.total_episodes} episodes ({demos.total_steps} steps) to "
        f"{demos.storage.data_path}: {size / 1e6:.1f} MB; positive demonstrator "
        f"{stats.get('positive_success_rate', float('nan')):.0%} successful, mean "
        f"{stats.get('positive_mean_steps', float('nan')):.1f} steps to insert"
    )
    return 0


def _show(args: argparse.Namespace) -> int:
    from insertion_envs.demos.recording import load_demos
    from insertion_envs.demos.video import write_episode_video

    demos = load_demos(args.dataset)
    if not 0 <= args.episode < demos.total_episodes:
        print(f"episode {args.episode} out of range (0..{demos.total_episodes - 1})")
        return 2
    episode = demos[args.episode]
    out = args.out or Path(f"episode_{args.episode}.gif")
    write_episode_video(episode, out, fps=args.fps, scale=args.scale)
    label = "positive" if bool(np.asarray(episode.infos["positive"])[0]) else "negative"
    print(f"episode {args.episode} ({label}, {len(episode)} steps) -> {out}")
    return 0


def _teleop(args: argparse.Namespace) -> int:
    import gymnasium as gym

    import insertion_envs  # noqa: F401
    from insertion_envs.demos.human import RecordingSession, run_viewer_session
    from insertion_envs.demos.recording import DemoRecorder, new_dataset_folder

    if args.device == "spacemouse":
        from insertion_envs.demos.spacemouse import SpaceMouseDevice

        device = SpaceMouseDevice()
    else:
        from insertion_envs.demos.keyboard import KeyboardDevice

        device = KeyboardDevice()
    if args.out:
        new_dataset_folder(args.out)  # refused now, not after the session
    env = gym.make(args.env, max_episode_steps=args.max_episode_steps)
    session = RecordingSession(env, seed=args.seed)

    def start_recording() -> None:
        # only once the viewer is open: where none can open MuJoCo ends the process, and a
        # dataset begun before would be left unreadable, its folder refused from then on
        session.recorder = DemoRecorder(env, args.out)

    run_viewer_session(session, device, on_open=start_recording if args.out else None)
    print(f"\n{session.feedback()}")
    if session.recorder is not None:
        session.recorder.close()
    env.close()
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="insertion-envs", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    collect = sub.add_parser("collect", help="collect scripted positive + negative demos")
    collect.add_argument("--env", default="PegInsertRandom-v0")
    collect.add_argument("--positive", type=int, default=25)
    collect.add_argument("--negative", type=int, default=25)
    collect.add_argument("--out", type=Path, help="dataset folder (default: Minari's, by id)")
    collect.add_argument("--dataset-id", help="Minari id (default edriad/<env>-demos-v0)")
    collect.add_argument("--seed", type=int, default=0)
    collect.add_argument("--no-images", action="store_true", help="state only (faster)")
    collect.add_argument("--image-compression", choices=("gzip", "jpeg", "none"), default="gzip")
    collect.add_argument(
        "--hold",
        type=int,
        default=8,
        help="steps a positive demo holds the plug in after inserting (classifier data)",
    )
    collect.add_argument(
        "--tilt-blind",
        action="store_true",
        help="the positive demonstrator takes the socket as level and turns the plug with the "
        "twist it feels in the bore (ScriptedInserter sees_tilt=False), as a policy must",
    )
    collect.add_argument(
        "--turn-compliance",
        type=float,
        help="with --tilt-blind: rad of turn per N m of contact moment, per step (default: "
        "insertion_envs.demos.TILT_BLIND_TURN_COMPLIANCE)",
    )
    collect.add_argument(
        "--negative-strategies",
        nargs="+",
        metavar="NAME",
        help="the failure strategies the negatives take in turn (default: all of the task's, "
        "insertion_envs.demos.negatives.NEGATIVE_STRATEGIES)",
    )
    collect.set_defaults(func=_collect)

    show = sub.add_parser("show", help="replay an episode's images to a GIF or video")
    show.add_argument("dataset", help="dataset folder or Minari id")
    show.add_argument("--episode", type=int, default=0)
    show.add_argument("--out", type=Path, help="output .gif (or .mp4 with imageio-ffmpeg)")
    show.add_argument("--fps", type=float, default=5.0)
    show.add_argument("--scale", type=int, default=2, help="integer upscaling of the frames")
    show.set_defaults(func=_show)

    teleop = sub.add_parser("teleop", help="drive the arm yourself and record demos")
    teleop.add_argument("--env", default="PegInsertRandom-v0")
    teleop.add_argument("--out", type=Path, help="dataset folder to record into")
    teleop.add_argument("--device", choices=("keyboard", "spacemouse"), default="keyboard")
    teleop.add_argument("--seed", type=int, default=0)
    teleop.add_argument(
        "--max-episode-steps",
        type=int,
        help="time limit in 0.2 s steps (default: the env's 40 = 8 s; a first-time keyboard "
        "user may want more)",
    )
    teleop.set_defaults(func=_teleop)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from insertion_envs.demos.recording import DemoDatasetError
    from insertion_envs.demos.spacemouse import SpaceMouseUnavailable

    try:
        return int(args.func(args))
    except (DemoDatasetError, FileExistsError, ValueError, SpaceMouseUnavailable) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
