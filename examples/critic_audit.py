"""Where does the critic believe in returns that never came? Q against what happened, per part of
the replay of a checkpoint.

    python examples/critic_audit.py runs/experiments/peg_random/trials/edriad-seed0/agent

Loads ``checkpoint.pt`` (networks and the whole replay: demonstrations first, then the agent's
transitions in the order they happened, one per environment step), splits the replay into its
episodes (an episode ends at a terminal transition or where the next row does not continue from
this row's next observation), and computes for every transition the critic's Q(s, a) and the
return that actually followed it in its episode, ``G_t = sum_k gamma^k r_{t+k}`` (nothing is
bootstrapped: an episode that timed out is worth what it collected), and how far the actor now
is from the action replayed there, ``|pi(s) - a|^2`` in the agent's [-1, 1] units (on positive
demos that is what L_BC measures), how large the actor's and the replayed actions are (mean
|a| per joint, and the share of the actor's outputs within 5 % of the bounds), and how alive
the critic's ReLU units are (per hidden layer, the share of units active on a row, and of
units active on none of a part's rows: a critic whose units have died gives nearly the same Q
everywhere, and the actor then no useful gradient). Rows: positive demos, negative demos, and
the agent's transitions per block of environment steps.

Q(s, a) values the actor the critic has now, G the behaviour that produced the data, so the two
may differ honestly where the policy improved; a large positive gap on data whose episodes almost
never succeeded, under a policy that does not succeed either, is overestimation.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from edriad_agent import EDRIADConfig
from edriad_agent.checkpoint import CHECKPOINT_NAME, load_checkpoint
from edriad_agent.learning import Learner
from edriad_agent.replay import ReplayBuffer


def episode_ends(replay: ReplayBuffer) -> np.ndarray:
    """Bool per transition: the last transition of its episode."""
    obs, next_obs = replay.field("obs"), replay.field("next_obs")
    ends = replay.field("terminated") > 0
    continues = np.all(next_obs[:-1] == obs[1:], axis=1)
    ends[:-1] |= ~continues
    ends[-1] = True
    return ends


def realised_returns(rewards: np.ndarray, ends: np.ndarray, discount: float) -> np.ndarray:
    """G_t within each episode, computed backwards; zero after an episode's last step."""
    g = np.zeros(len(rewards))
    future = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        if ends[t]:
            future = 0.0
        future = rewards[t] + discount * future
        g[t] = future
    return g


def dead_units(active: list[np.ndarray]) -> list[float]:
    """Per hidden layer, the share of units inactive on every row."""
    return [float(np.mean(~a.any(0))) for a in active]


def audit(state: dict, block: int = 1000, batch: int = 4096) -> list[dict]:
    config = EDRIADConfig.from_dict(state["config"])
    learner = Learner(state["obs_dim"], state["act_dim"], config)
    learner.load_state_dict(state["learner"])
    replay = ReplayBuffer.from_state_dict(state["replay"])
    obs = torch.from_numpy(replay.field("obs").copy())
    action = torch.from_numpy(replay.field("action").copy())
    q, pi, active = [], [], []
    with torch.no_grad():  # in chunks: the replay may hold many thousand transitions
        for i in range(0, len(replay), batch):
            o, a = obs[i : i + batch], action[i : i + batch]
            q.append(learner.q_value(o, a).numpy())
            pi.append(learner.actor(learner.normalize(o)).numpy())
            firing = learner.critic.hidden_activity(learner.normalize(o), a)
            active.append([f.numpy() for f in firing])
    q, pi, action = np.concatenate(q), np.concatenate(pi), action.numpy()
    active = [np.concatenate(layer) for layer in zip(*active, strict=True)]
    distance = ((pi - action) ** 2).sum(1)
    ends = episode_ends(replay)
    g = realised_returns(replay.field("reward").astype(np.float64), ends, config.discount)
    n_demo = int(state["num_demo_transitions"])
    # The demonstrations are the first rows (with ``self_imitation`` some agent rows are also
    # flagged expert; they count here as the agent's).
    demo, positive = np.arange(len(replay)) < n_demo, replay.field("positive") > 0
    groups = [("positive demos", demo & positive), ("negative demos", demo & ~positive)]
    env_step = np.arange(len(replay)) - n_demo + 1  # agent rows: the env step they were taken
    for start in range(0, int(state["env_steps"]), block):
        sel = (~demo) & (env_step > start) & (env_step <= start + block)
        groups.append((f"agent, steps {start}-{start + block}", sel))
    rows = []
    for name, sel in groups:
        if not sel.any():
            continue
        rows.append(
            {
                "group": name,
                "transitions": int(sel.sum()),
                "episodes": int((ends & sel).sum()),
                "rewarded_steps": int(((replay.field("reward") > 0) & sel).sum()),
                "q": float(q[sel].mean()),
                "realised": float(g[sel].mean()),
                "overestimated": float(np.mean(q[sel] > g[sel] + 0.1)),
                "actor_distance": float(distance[sel].mean()),
                "action_size": float(np.abs(action[sel]).mean()),
                "actor_size": float(np.abs(pi[sel]).mean()),
                "actor_saturated": float(np.mean(np.abs(pi[sel]) > 0.95)),
                "critic_active": [float(a[sel].mean()) for a in active],
                "critic_dead": dead_units([a[sel] for a in active]),
            }
        )
    return rows


def markdown(rows: list[dict]) -> str:
    lines = [
        "| replay part | transitions | episodes | rewarded steps | mean Q(s, a) "
        "| mean realised return | Q > return + 0.1 | actor's \\|pi(s) - a\\|^2 "
        "| mean \\|a\\| | mean \\|pi(s)\\| | \\|pi(s)\\| > 0.95 "
        "| critic units active per row, by layer | critic units dead on all these rows |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['group']} | {r['transitions']} | {r['episodes']} | {r['rewarded_steps']} | "
            f"{r['q']:.2f} | {r['realised']:.2f} | {r['overestimated']:.0%} | "
            f"{r['actor_distance']:.2f} | {r['action_size']:.2f} | {r['actor_size']:.2f} | "
            f"{r['actor_saturated']:.0%} | {_shares(r['critic_active'])} | "
            f"{_shares(r['critic_dead'])} |"
        )
    return "\n".join(lines)


def _shares(values: list[float]) -> str:
    return " / ".join(f"{v:.0%}" for v in values)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a checkpoint.pt, or the folder holding it")
    parser.add_argument("--block", type=int, default=1000, help="env steps per agent block")
    args = parser.parse_args()
    path = args.run / CHECKPOINT_NAME if args.run.is_dir() else args.run
    state = load_checkpoint(path)
    print(f"{path}: {state['env_steps']} env steps, {state['episodes']} episodes\n")
    print(markdown(audit(state, args.block)))


if __name__ == "__main__":
    main()
