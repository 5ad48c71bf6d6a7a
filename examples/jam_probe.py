"""How deep the peg goes when it does not turn with a tilted socket, as a Markdown table.

    python examples/jam_probe.py
    python examples/jam_probe.py --tilts 0 0.03 0.05 --compliances 0.05 0.15 0.3

A privileged controller (``CartesianController``, knowing the socket pose) brings the plug tip
over the opening and pushes it down the hole's axis for the rest of an episode, holding the plug
either square to the world, as a policy that cannot see the socket's tilt would leave it
(``square``), or turned with the socket (``turned``, as the scripted demonstrator does). The
0.5 mm diametral clearance lets a plug leaning by ``lean`` rad go about ``0.5 mm / lean`` deep;
success needs 15 mm. Each row gives the depth reached, whether it counted as inserted and the
plug's final lean across the hole, for each env compliance (the admittance layer's sigma): is
it the arm's compliance that should turn the plug, or must the policy?

    python examples/jam_probe.py --demonstrators

The scripted positive demonstrator (``ScriptedInserter``) on tilted sockets (pans +-0.15, a
few reset seeds): as it teaches by default, seeing the tilt; blind to it (``sees_tilt=False``)
and holding the plug as it came down; and blind, turning the plug with the twist it feels in
the bore (``turn_compliance``). Successes, mean steps of the successful episodes.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import insertion_envs  # noqa: F401  (registers the envs)
from insertion_envs.controllers import CartesianController, aligned_orientation
from insertion_envs.demos import TILT_BLIND_TURN_COMPLIANCE, ScriptedInserter, tilt_blind_kwargs

CLEARANCE_MM = 0.5
WORLD_UP = np.array([0.0, 0.0, 1.0])


def push_down_the_axis(
    env_id: str, tilt: float, compliance: float, turned: bool, seed: int
) -> tuple[float, bool, float]:
    """One episode: (deepest tip depth in mm, inserted at the end, final lean in rad)."""
    env = gym.make(env_id, use_camera=False, compliance=compliance, terminate_on_success=False)
    base = env.unwrapped
    env.reset(seed=seed)
    base.set_socket_pose(0.0, tilt)
    controller = CartesianController(base)
    deepest, info, done, descending = 0.0, {}, False, False
    while not done:
        opening, frame = base.socket_frame()
        axis = frame[:, 2]
        orientation = aligned_orientation(axis if turned else WORLD_UP)
        local = base.tip_in_socket_frame()
        descending = descending or np.hypot(local[0], local[1]) < 0.0007
        if descending:  # the target leads the tip 2 mm down the axis, as PrivilegedInserter's
            target = opening - (max(-local[2], 0.0) + 0.002) * axis
        else:
            target = opening + 0.01 * axis
        _, _, terminated, truncated, info = env.step(controller.action(target, orientation))
        deepest = max(deepest, 1000.0 * info["insertion_depth"])
        done = terminated or truncated
    lean = float(np.hypot(*base.plug_axis_in_socket_frame()[:2]))
    env.close()
    return deepest, bool(info["inserted"]), lean


def demonstrator_episode(
    env: gym.Env, tilt: float, pan: float, seed: int, **inserter_kwargs
) -> tuple[bool, int]:
    """One episode of the scripted demonstrator: (inserted, steps)."""
    demo = ScriptedInserter(env.unwrapped, np.random.default_rng(seed), **inserter_kwargs)
    obs, _ = env.reset(seed=seed, options={"socket_pose": {"pan": pan, "tilt": tilt}})
    demo.reset()
    steps, done, info = 0, False, {}
    while not done:
        obs, _, terminated, truncated, info = env.step(demo(obs))
        steps, done = steps + 1, terminated or truncated
    return bool(info["is_success"]), steps


def demonstrators_table(env_id: str, tilts: list[float], seeds: int) -> str:
    env = gym.make(env_id, use_camera=False)
    kinds = {
        "sees the tilt (the default)": {},
        "blind to the tilt, plug held": {"sees_tilt": False},
        "blind, turn compliance 0.2": tilt_blind_kwargs(0.2),
        f"blind, turn compliance {TILT_BLIND_TURN_COMPLIANCE:g} (TILT_BLIND_TURN_COMPLIANCE)": (
            tilt_blind_kwargs()
        ),
    }
    lines = ["| demonstrator | inserted | mean steps (inserted) |", "|---|---|---|"]
    for name, kwargs in kinds.items():
        runs = [
            demonstrator_episode(env, tilt, pan, seed, **kwargs)
            for tilt in tilts
            for pan in (-0.15, 0.15)
            for seed in range(seeds)
        ]
        steps = [n for ok, n in runs if ok]
        mean = f"{np.mean(steps):.1f}" if steps else "-"
        lines.append(f"| {name} | {len(steps)} / {len(runs)} | {mean} |")
    env.close()
    tilted = ", ".join(f"{t:+g}" for t in tilts)
    heading = f"tilts {tilted} rad, pans -0.15 and +0.15, reset seeds 0-{seeds - 1}"
    return "\n".join([heading, "", *lines])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="PegInsertRandom-v0")
    parser.add_argument(
        "--tilts", type=float, nargs="+",
        help="socket tilts (rad; default 0 0.02 0.035 0.05 -0.05, with --demonstrators "
        "-0.05 -0.04 0.04 0.05)",
    )  # fmt: skip
    parser.add_argument("--compliances", type=float, nargs="+", default=[0.02, 0.05, 0.15])
    parser.add_argument("--seed", type=int, default=0, help="reset seed (the joints' noise)")
    parser.add_argument(
        "--demonstrators", action="store_true",
        help="the scripted demonstrator's table (seeing the tilt, blind, blind and turning)",
    )  # fmt: skip
    parser.add_argument("--seeds", type=int, default=3, help="with --demonstrators: reset seeds")
    args = parser.parse_args()
    if args.demonstrators:
        print(demonstrators_table(args.env, args.tilts or [-0.05, -0.04, 0.04, 0.05], args.seeds))
        return
    args.tilts = args.tilts or [0.0, 0.02, 0.035, 0.05, -0.05]
    columns = ("tilt (rad)", "0.5 mm / tilt", "plug", "compliance", "deepest (mm)", "inserted")
    print("| " + " | ".join(columns) + " | final lean (rad) |\n" + "|---" * 7 + "|")
    for tilt in args.tilts:
        limit = f"{CLEARANCE_MM / abs(tilt):.0f} mm" if tilt else "-"
        for turned in (False, True):
            for compliance in args.compliances:
                depth, inserted, lean = push_down_the_axis(
                    args.env, tilt, compliance, turned, args.seed
                )
                plug = "turned" if turned else "square"
                print(
                    f"| {tilt:+.3f} | {limit} | {plug} | {compliance:g} | {depth:.1f} "
                    f"| {'yes' if inserted else 'no'} | {lean:.3f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
