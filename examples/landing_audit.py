"""Where does a saved policy put the plug? Greedy rollouts, each summed up: how large its actions
are, when the tip first reaches the socket's face height and how far from the hole's axis it is
then, how deep it got, whether and when it was inserted (at any step, as training counts it),
where the tip ended (and, for the clip, how many prongs were seated) and how the episode ended;
for the clip also its yaw against the housing at the face and at the end, beside the socket's
pan (the holes leave about 0.05 rad of yaw: a clip that reaches the face turned further must
turn there); and how far the plug leans across the hole's axis at the face and at the end,
beside the socket's tilt (the peg's 0.25 mm a side of clearance: about 0.025 rad of lean over
10 mm of depth).

    python examples/landing_audit.py runs/experiments/peg_fixed_state/trials/edriad-seed0/agent \\
        --env PegInsertFixed-v0 --episodes 8
    python examples/landing_audit.py <trial>/agent --env PegInsertRandom-v0 \\
        --models <experiment>/shared/PegInsertRandom-v0-vision/reward_models

A policy that dives (large actions, at the face within a few steps, far off the axis, ended by
a safety stop) is told from one that comes down slowly and rests on the rim (a millimetre or two
off, ended by the time limit) or inserts. Without ``--models`` the policy is the state-only
agent's; with them, the agent that also sees the classifiers' features. ``--noise-std`` adds
training's Gaussian exploration noise (in the agent's [-1, 1] action units, seeded), to tell
what the noise costs a policy from what it cannot do greedily. ``--square-wrist`` (the clip) is
a counterfactual: the wrist joint's command is taken from the policy and given to a privileged
controller that turns the clip square to the housing, so that what the policy's misses would be
if it turned the clip right can be told from what else goes wrong.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from pipeline import INSERTION_NOISE_STD, PipelineConfig, make_env  # noqa: E402

import edriad_agent  # noqa: E402

#: Depth (m, positive into the bore) from which the tip counts as at the face's height.
FACE_DEPTH = -0.001
#: The wrist (the arm's last joint): turning it by q turns the clip about the housing's z axis
#: by about -q (-0.9 q on a tilted housing).
WRIST_JOINT = 6


def squaring_wrist_velocity(yaw: float, dt: float, bound: float) -> float:
    """The wrist velocity (rad/s) that would turn the clip square to the housing within one step
    of ``dt`` seconds, within the action's ``bound``."""
    return float(np.clip(yaw / dt, -bound, bound))


def rollout(policy, env, seed: int, noise_std: float = 0.0, square_wrist: bool = False) -> dict:
    """One episode, greedy or with Gaussian noise of ``noise_std`` (agent units, drawn from
    ``seed``), summed up (distances in mm); with ``square_wrist`` (the clip only) the wrist is
    turned by :func:`squaring_wrist_velocity` instead of by the policy."""
    base = env.unwrapped
    clip = hasattr(base, "yaw")
    if square_wrist and not clip:
        raise ValueError("square_wrist needs the clip (an env with a yaw())")
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    noise = edriad_agent.ExplorationNoise("gaussian", noise_std, env.action_space.shape[0])
    done, steps, sizes, landed, off_axis, deepest = False, 0, [], None, None, -np.inf
    lean_at_face = None
    bound = float(env.action_space.high[WRIST_JOINT])
    yaws = []  # the clip's, after each step
    inserted_at = None  # as training and the pipeline's evaluation count it: at any step
    while not done:
        action = policy.agent_action(obs) + noise.sample(rng)
        sizes.append(float(np.abs(action).mean()))
        env_action = policy.scaler.to_env(np.clip(action, -1.0, 1.0)).astype(np.float32)
        if square_wrist:
            env_action[WRIST_JOINT] = squaring_wrist_velocity(base.yaw(), base.dt, bound)
        obs, _, terminated, truncated, info = env.step(env_action)
        steps += 1
        done = terminated or truncated
        deepest = max(deepest, float(info["insertion_depth"]))
        if clip:
            yaws.append(base.yaw())
        if inserted_at is None and info["is_success"]:
            inserted_at = steps
        if landed is None and info["insertion_depth"] > FACE_DEPTH:
            local = base.tip_in_socket_frame()
            landed, off_axis = steps, 1000.0 * float(np.hypot(local[0], local[1]))
            lean_at_face = _lean(base)
    end = 1000.0 * base.tip_in_socket_frame()
    seated = info.get("prongs_seated")
    return {
        "steps": steps,
        "inserted": inserted_at is not None,
        "inserted_at_step": inserted_at,
        "ended_by": info.get("terminated_by") or ("time_limit" if truncated else "reward"),
        "mean_action": float(np.mean(sizes)),
        "at_face_step": landed,
        "off_axis_mm": off_axis,
        "deepest_mm": 1000.0 * deepest,
        # where the tip ended, socket frame (z: above the opening's plane)
        "end_mm": [round(float(v), 1) for v in end],
        "prongs_seated": None if seated is None else int(sum(seated)),
        "pan": base.socket_pose["pan"],
        "tilt": base.socket_pose["tilt"],
        # the plug's axis across the hole's (rad, x then y in the socket frame)
        "lean_at_face": lean_at_face,
        "lean_at_end": _lean(base),
        "yaw_at_face": yaws[landed - 1] if clip and landed is not None else None,
        "yaw_at_end": yaws[-1] if clip else None,
        "yaw_by_step": yaws,  # empty for the peg
    }


def _lean(base) -> list[float]:
    return [round(float(v), 4) for v in base.plug_axis_in_socket_frame()[:2]]


def audit(
    policy, env, episodes: int, seed: int, noise_std: float = 0.0, square_wrist: bool = False
) -> list[dict]:
    return [rollout(policy, env, seed + i, noise_std, square_wrist) for i in range(episodes)]


def turn_per_pan(rows: list[dict], at: str) -> float | None:
    """For the clip: how far the policy turned it per radian of the housing's pan, by the face
    (``at="face"``) or the end (``"end"``), as the slope of a line fit over the episodes; 1
    squares it to the holes, 0 leaves it as it started. The clip starts square to an unturned
    housing, so its turn is its yaw against the housing plus the pan. None for the peg or with
    fewer than 2 episodes that got there."""
    known = [(r["pan"], r[f"yaw_at_{at}"]) for r in rows if r[f"yaw_at_{at}"] is not None]
    if len(known) < 2 or len({pan for pan, _ in known}) < 2:
        return None
    pan, yaw = np.array(known).T
    return float(np.polyfit(pan, yaw + pan, 1)[0])


def turn_profile(rows: list[dict], min_pan: float = 0.1, steps: int = 12) -> list[float]:
    """For the clip: the mean turn per radian of pan after each of the first ``steps`` steps,
    over the episodes whose housing is panned at least ``min_pan`` (rad) and that lasted that
    long: when a policy stops turning."""
    runs = [
        (np.asarray(r["yaw_by_step"][:steps]) + r["pan"]) / r["pan"]
        for r in rows
        if abs(r["pan"]) >= min_pan and len(r["yaw_by_step"]) >= steps
    ]
    return [float(v) for v in np.mean(runs, axis=0)] if runs else []


def summary(rows: list[dict]) -> str:
    """How many inserted, and after how many steps on average; for the clip, its turn per
    radian of pan by the face and by the end."""
    steps = [r["inserted_at_step"] for r in rows if r["inserted"]]
    mean = f", after {np.mean(steps):.1f} steps on average" if steps else ""
    text = f"inserted {len(steps)} of {len(rows)}{mean}"
    face, end = turn_per_pan(rows, "face"), turn_per_pan(rows, "end")
    if face is not None and end is not None:
        turned = f"{face:.2f} of the housing's pan by the face, {end:.2f} by the end"
        text += f"; the clip turned {turned}"
    profile = turn_profile(rows)
    if profile:
        text += "\nturn per radian of pan after steps 1-12 (|pan| >= 0.1): " + " ".join(
            f"{v:.2f}" for v in profile
        )
    return text


def markdown(rows: list[dict]) -> str:
    lines = [
        "| episode | steps | inserted | ended by | mean \\|a\\| | at the face by step "
        "| off the axis there (mm) | deepest (mm) | ended at x, y, z (mm) | prongs seated "
        "| socket pan (rad) | yaw at the face / at the end (rad) | socket tilt (rad) "
        "| lean x, y at the end (rad) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]

    def rad(v: float | None) -> str:
        return "-" if v is None else f"{v:+.3f}"

    for i, r in enumerate(rows):
        face = "-" if r["at_face_step"] is None else str(r["at_face_step"])
        off = "-" if r["off_axis_mm"] is None else f"{r['off_axis_mm']:.1f}"
        lines.append(
            f"| {i} | {r['steps']} | {'yes' if r['inserted'] else 'no'} | {r['ended_by']} | "
            f"{r['mean_action']:.2f} | {face} | {off} | {r['deepest_mm']:.1f} | "
            "{:+.1f}, {:+.1f}, {:+.1f} | ".format(*r["end_mm"])
            + ("-" if r["prongs_seated"] is None else str(r["prongs_seated"]))
            + f" | {r['pan']:+.3f} | {rad(r['yaw_at_face'])} / {rad(r['yaw_at_end'])} | "
            + f"{r['tilt']:+.3f} | "
            + "{:+.3f}, {:+.3f} |".format(*r["lean_at_end"])
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path, help="a checkpoint file, or the agent folder")
    parser.add_argument("--env", default="PegInsertFixed-v0")
    parser.add_argument("--models", type=Path, help="reward models (the vision agent's)")
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--seed", type=int, default=20_000, help="first reset seed")
    parser.add_argument("--hold", type=int, default=1, help="the run's reward_hold_steps")
    parser.add_argument(
        "--noise-std", type=float, default=0.0,
        help=f"exploration noise std, agent units (0: greedy; training: {INSERTION_NOISE_STD})",
    )  # fmt: skip
    parser.add_argument(
        "--square-wrist", action="store_true",
        help="the clip: a privileged controller turns the wrist to square it (counterfactual)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if not args.noise_std >= 0.0:
        parser.error(f"--noise-std must be >= 0, got {args.noise_std}")
    ensemble = None
    if args.models is not None:
        from reward_vision import RewardEnsemble

        ensemble = RewardEnsemble.load(args.models)
    config = PipelineConfig(
        env_id=args.env, vision=ensemble is not None, reward_hold_steps=args.hold
    )
    env = make_env(config, ensemble)
    if args.square_wrist and not hasattr(env.unwrapped, "yaw"):  # rollout's test of a clip
        env.close()
        parser.error(f"--square-wrist turns the clip; {args.env} has none")
    policy = edriad_agent.load_policy(args.checkpoint, env)
    acting = f"noise std {args.noise_std}" if args.noise_std > 0.0 else "greedy"
    if args.square_wrist:
        acting += ", the wrist squaring the clip (privileged)"
    print(f"{args.checkpoint} on {args.env}, seeds {args.seed}+, {acting}\n")
    rows = audit(policy, env, args.episodes, args.seed, args.noise_std, args.square_wrist)
    print(markdown(rows))
    print(f"\n{summary(rows)}")
    env.close()


if __name__ == "__main__":
    main()
