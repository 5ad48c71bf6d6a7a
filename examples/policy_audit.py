"""Does a trained agent's visual reward come when the plug is in? Its own episodes, run on past
the first visual reward.

Training and evaluation end the episode at the first visual reward; here the episode runs on
(``--after`` steps, by default to the time limit, the policy still acting). Each episode's
first reward is ``real`` (seated at it), ``early`` (seated only in the steps after: the reward
came too soon) or ``false`` (not seated then or after); one never rewarded but seated is
``missed``. "Seated" is the env's ``inserted``: for the clip both prongs, for the peg the plug
in to the success depth. Printed for the reward: the depth, the tip's place across the hole
and, for the clip, the prongs seated and its roll about the housing's x axis
(``ClipInsertEnv.roll``; + puts the right prong lower). Then how many episodes would have
succeeded (been seated at their end) under two other episode-end rules: the reward paid only
once the ensemble has said "in" for k steps in a row (k = 1-5; 1 is the training's and the
evaluation's rule), and the episode ended k steps after its first reward (k = 0-6).
``--noise`` adds the training's Gaussian exploration (std, a fraction of the action range).
Greedy on the evaluation's seeds (``--seed 10000`` for a trial of seed 0) it replays the
evaluation's episodes.

    python examples/policy_audit.py <trial>/agent <reward_models> --episodes 50 --seed 10000
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

import insertion_envs  # noqa: F401  (registers the envs)
from reward_vision import RewardEnsemble, held_rewards


def policy_episodes(
    checkpoint: Path,
    ensemble: RewardEnsemble,
    env_id: str,
    episodes: int,
    seed: int,
    after: int,
    noise: float = 0.0,
) -> list[dict]:
    """One row per episode of the policy in ``checkpoint``: its first visual reward (if any),
    the clip's state there, and the first step from then on with both prongs seated (for an
    episode never rewarded: the first such step at all, a missed insertion)."""
    import edriad_agent
    from reward_vision import VisualRewardWrapper

    # Neither the env nor the reward ends the episode on an insertion: the steps after the
    # first reward show whether it came early.
    env = VisualRewardWrapper(
        gym.make(env_id, terminate_on_success=False),
        ensemble,
        terminate_on_success=False,
        env_terminates_on_failure=True,
    )
    policy = edriad_agent.load_policy(checkpoint, env)
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        row: dict = {"episode": i, "rewarded_at": None, "seated_at": None}
        rewarded, seated = [], []  # per step
        step, done = 0, False
        while not done and (row["rewarded_at"] is None or step < row["rewarded_at"] + after):
            action = policy.perturbed(obs, rng.normal(0.0, noise, policy.actor.act_dim))
            obs, reward, terminated, truncated, info = env.step(action)
            step += 1
            done = terminated or truncated
            rewarded.append(bool(reward > 0))
            seated.append(bool(info["inserted"]))
            if row["rewarded_at"] is None and reward > 0:
                x, y, _ = 1e3 * env.unwrapped.tip_in_socket_frame()
                clip = hasattr(env.unwrapped, "roll")
                row.update(
                    rewarded_at=step,
                    seated_at=None,  # counted from the reward on
                    prongs_seated=tuple(int(p) for p in info.get("prongs_seated", ())),
                    depth_mm=1e3 * float(info["insertion_depth"]),
                    roll=env.unwrapped.roll() if clip else float("nan"),
                    x_mm=float(x),
                    y_mm=float(y),
                )
            if row["seated_at"] is None and info["inserted"]:
                row["seated_at"] = step
        row["steps"], row["rewarded"], row["seated"] = step, rewarded, seated
        row["ended_by"] = info.get("terminated_by") if terminated else "time_limit"
        row["kind"] = reward_kind(row["rewarded_at"], row["seated_at"])
        rows.append(row)
    env.close()
    return rows


def held_reward_success(row: dict, hold: int) -> bool | None:
    """Had the reward been paid only once the ensemble had said "in" for ``hold`` steps in a
    row (and the episode ended there): was the clip seated at that step? None if no such run
    of steps came within the audited steps."""
    paid = np.flatnonzero(held_rewards(np.asarray(row["rewarded"], np.float32), hold))
    return bool(row["seated"][paid[0]]) if len(paid) else None


def settled_success(row: dict, settle: int) -> bool | None:
    """Had the episode ended ``settle`` steps after its first visual reward (the policy still
    acting): was the clip seated then? None if never rewarded or stopped before."""
    if row["rewarded_at"] is None or row["rewarded_at"] + settle > len(row["seated"]):
        return None
    return row["seated"][row["rewarded_at"] + settle - 1]


def reward_kind(rewarded_at: int | None, seated_at: int | None) -> str | None:
    """``real``: seated at the first reward; ``early``: seated only after it; ``false``: not
    seated then or after; ``missed``: seated, never rewarded; None: neither."""
    if rewarded_at is None:
        return None if seated_at is None else "missed"
    if seated_at is None:
        return "false"
    return "real" if seated_at == rewarded_at else "early"


def print_policy_rows(rows: list[dict]) -> None:
    print(f"{'ep':>3} {'reward':>6} {'seated':>6} {'kind':>6} {'prongs':>6} {'mm in':>5} "
          f"{'roll':>6} {'x mm':>5} {'y mm':>5}  ended by")  # fmt: skip
    for r in rows:
        seated = "-" if r["seated_at"] is None else str(r["seated_at"])
        kind = r["kind"] or ""
        if r["rewarded_at"] is None:
            print(f"{r['episode']:3d} {'-':>6} {seated:>6} {kind:>6} {'':>6} {'':>5} {'':>6} "
                  f"{'':>5} {'':>5}  {r['ended_by']}")  # fmt: skip
            continue
        prongs = "".join(str(p) for p in r["prongs_seated"]) or "-"
        print(
            f"{r['episode']:3d} {r['rewarded_at']:6d} {seated:>6} {kind:>6} {prongs:>6} "
            f"{r['depth_mm']:5.1f} {r['roll']:+6.3f} {r['x_mm']:+5.1f} {r['y_mm']:+5.1f}  "
            f"{r['ended_by']}"
        )
    kinds = [r["kind"] for r in rows]
    counts = ", ".join(f"{kinds.count(k)} {k}" for k in ("real", "early", "false", "missed"))
    print(f"{len(rows)} episodes: {counts}")
    print("had the episode ended on the reward held for k steps in a row: success (seated then)")
    for hold in range(1, 6):
        ends = [held_reward_success(r, hold) for r in rows]
        print(f"  k={hold}: {ends.count(True)} of {len(rows)} ({ends.count(False)} not seated, "
              f"{ends.count(None)} never held so long)")  # fmt: skip
    print("had the episode ended k steps after its first reward: success (seated then)")
    for settle in range(0, 7):
        ends = [settled_success(r, settle) for r in rows]
        print(f"  k={settle}: {ends.count(True)} of {len(rows)} ({ends.count(False)} not seated, "
              f"{ends.count(None)} not rewarded or stopped before)")  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", type=Path, help="checkpoint file or the agent's run folder")
    parser.add_argument("models", type=Path, help="reward model folder")
    parser.add_argument("--env", default="ClipInsertRandom-v0")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=20_000)
    parser.add_argument("--after", type=int, default=40, help="steps run on after the reward")
    parser.add_argument("--noise", type=float, default=0.0, help="exploration std (action range)")
    args = parser.parse_args(argv)
    rows = policy_episodes(
        args.checkpoint, RewardEnsemble.load(args.models), args.env, args.episodes, args.seed,
        args.after, args.noise,
    )  # fmt: skip
    print_policy_rows(rows)


if __name__ == "__main__":
    main()
